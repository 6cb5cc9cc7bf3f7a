"""Core benchmark: spatial revolute chains of N links, asv style.

:class:`RevoluteChain` follows airspeed velocity's conventions (``params``,
``setup``, ``time_*`` timed, ``track_*`` reported as values), so ``asv`` can
run it, and :mod:`benchmarks.__main__` runs it without asv. The expensive
part, deriving, emitting and compiling a model, happens once per ``N`` in the
shared :class:`ChainFixture` (the idea of Pinocchio's ``ModelFixture``), and
each pipeline stage is timed on its own there:

- derivation (sympy, recursive Gibbs–Appell) and C emission, as reported by
  ``generate_sources``;
- compilation (Cython and the C compiler) into a fresh, empty
  ``APPELL_CACHE``, so a real build is timed and never a cache hit;
- evaluation: ``model.rhs(t, x)`` called from Python, the compiled extension's
  ``rhs`` called directly, ``pinocchio.aba`` and the sympy-lambdified
  ``np.linalg.solve(M(q), f(q, qd))``, all at the same seeded random state.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import ClassVar

import numpy as np

from .chains import (
    SEED,
    check_against_pinocchio,
    pinocchio_model,
    random_state,
    revolute_chain,
)

#: Chain lengths of the full run.
SIZES = (1, 2, 4, 6, 8, 12)
#: Chain lengths of ``--quick`` (the test suite's run).
QUICK_SIZES = (1, 2)
#: Functions whose operation counts are reported.
OPS_FUNCTIONS = ("mass_matrix", "forcing", "inverse_dynamics", "rhs")
OP_KINDS = ("add", "mul", "div", "call")


def total_ops(ops: dict) -> int:
    """``add + mul + div + call`` of one function's op counts."""
    return int(sum(ops.get(k, 0) for k in OP_KINDS))


_scratch_root: Path | None = None


def scratch_root() -> Path:
    """One temporary directory per process for the fresh caches; removed by :func:`cleanup`."""
    global _scratch_root
    if _scratch_root is None:
        _scratch_root = Path(tempfile.mkdtemp(prefix="appell-bench-"))
    return _scratch_root


def cleanup() -> None:
    """Remove the fresh caches made by this process (the loaded extensions keep working)."""
    global _scratch_root
    if _scratch_root is not None:
        shutil.rmtree(_scratch_root, ignore_errors=True)
        _scratch_root = None
    ChainFixture._cache.clear()


@contextlib.contextmanager
def fresh_cache(tag: str):
    """Point ``APPELL_CACHE`` at a new empty directory for the duration of the block."""
    path = Path(tempfile.mkdtemp(prefix=f"{tag}-", dir=scratch_root()))
    old = os.environ.get("APPELL_CACHE")
    os.environ["APPELL_CACHE"] = str(path)
    try:
        yield path
    finally:
        if old is None:
            os.environ.pop("APPELL_CACHE", None)
        else:
            os.environ["APPELL_CACHE"] = old


class ChainFixture:
    """A revolute chain of ``n`` links built once: spec, timings, op counts, models, state.

    Use :meth:`get`, which memoises per ``n`` so every benchmark class and
    every ``time_*`` method shares one build.
    """

    _cache: ClassVar[dict[int, ChainFixture]] = {}

    @classmethod
    def get(cls, n: int) -> ChainFixture:
        if n not in cls._cache:
            cls._cache[n] = cls(n)
        return cls._cache[n]

    def __init__(self, n: int):
        import pinocchio as pin

        from appell.extensions import compile_module
        from appell.models import Model, generate_sources, module_name

        self.n = n
        self.spec = revolute_chain(n)
        files, info = generate_sources(self.spec)
        self.derive_seconds = float(info["derive_seconds"])
        self.emit_seconds = float(info["emit_seconds"])
        # M and f are emitted together (rhs_terms); count each alone, outside the timed emission
        from appell.codegen.emit import emit

        _, parts = emit(info["eom"], module_name(self.spec), count_parts=True)
        self.ops = {name: {k: int(parts["ops"][name].get(k, 0)) for k in OP_KINDS} for name in OPS_FUNCTIONS}
        for o in self.ops.values():
            o["total"] = total_ops(o)
        eom = info["eom"]

        name = module_name(self.spec)
        with fresh_cache(f"N{n}") as cache:
            start = time.perf_counter()
            module = compile_module(name, files)
            self.compile_seconds = time.perf_counter() - start
            if not any(p.name.startswith(f"{name}-") for p in cache.iterdir()):
                # compile_module answered from its in-process table: no compile was timed
                raise RuntimeError(f"{name} was not compiled into the fresh cache {cache}; the compile time is void")
        self.build_seconds = self.derive_seconds + self.emit_seconds + self.compile_seconds

        self.model = Model(module, self.spec)
        self.module = module
        self.nq = len(self.model.q_names)

        start = time.perf_counter()
        lam = eom.lambdify()
        self.lambdify_seconds = time.perf_counter() - start
        self.M_lam, self.f_lam = lam["mass_matrix"], lam["forcing"]

        self.pin_model = pinocchio_model(self.spec)
        self.pin_data = self.pin_model.createData()
        self.aba = pin.aba

        rng = np.random.default_rng([SEED, n, 1])
        self.q, self.qd = random_state(self.nq, rng)
        self.x = np.concatenate([self.q, self.qd])
        self.tau = np.zeros(self.nq)
        self.pr = []
        self.p = self.model.params(None)
        self.u = np.zeros(self.nq)
        # The compiled extension's own argument vectors, as model.rhs passes them.
        self.c_pr = np.zeros(3 * len(self.model.prescribed_names))
        self.c_u = np.zeros(self.nq)

        # Make sure all timed paths compute the same accelerations.
        self.pin_rel_error = check_against_pinocchio(self.model, self.pin_model, np.random.default_rng([SEED, n, 2]))
        qdd = self.model.rhs(0.0, self.x)[self.nq :]
        qdd_lam = self.lambdified_rhs()
        self.lambdify_rel_error = float(np.abs(qdd - qdd_lam).max() / max(np.abs(qdd).max(), 1e-300))

    def lambdified_rhs(self) -> np.ndarray:
        """Accelerations from the sympy-lambdified mass matrix and forcing."""
        return np.linalg.solve(self.M_lam(self.q, self.pr, self.p), self.f_lam(self.q, self.qd, self.pr, self.p, self.u))

    def namespace(self) -> dict:
        """Globals for the statements in :attr:`RevoluteChain.STATEMENTS`."""
        return {
            "rhs": self.model.rhs,
            "c_rhs": self.module.rhs,
            "aba": self.aba,
            "M": self.M_lam,
            "f": self.f_lam,
            "solve": np.linalg.solve,
            "pm": self.pin_model,
            "data": self.pin_data,
            "t": 0.0,
            "x": self.x,
            "q": self.q,
            "qd": self.qd,
            "v": self.qd,
            "tau": self.tau,
            "pr": self.pr,
            "c_pr": self.c_pr,
            "p": self.p,
            "u": self.u,
            "c_u": self.c_u,
        }


class RevoluteChain:
    """Spatial revolute chain of ``N`` rigid links: build cost, code size, evaluation speed."""

    params: ClassVar[list] = list(SIZES)
    param_names: ClassVar[list] = ["N"]
    timeout = 900.0

    #: The evaluation statements, shared by the ``time_*`` methods and by the
    #: runner, which times the bare statement with ``timeit`` so no extra
    #: Python frame is charged to any of them.
    STATEMENTS: ClassVar[dict[str, str]] = {
        "rhs": "rhs(t, x)",
        "rhs_ext": "c_rhs(t, x, c_pr, p, c_u)",
        "aba": "aba(pm, data, q, v, tau)",
        "lambdify_rhs": "solve(M(q, pr, p), f(q, qd, pr, p, u))",
    }

    def setup(self, N):
        self.fx = ChainFixture.get(N)
        ns = self.fx.namespace()
        self._rhs, self._c_rhs, self._aba = ns["rhs"], ns["c_rhs"], ns["aba"]

    # -- evaluation (timed) --------------------------------------------------
    def time_rhs(self, N):
        """``model.rhs(t, x)``: compiled rhs through the Python model wrapper."""
        self._rhs(0.0, self.fx.x)

    def time_rhs_ext(self, N):
        """The compiled extension's ``rhs`` called directly (no wrapper)."""
        fx = self.fx
        self._c_rhs(0.0, fx.x, fx.c_pr, fx.p, fx.c_u)

    def time_aba(self, N):
        """``pinocchio.aba``: articulated-body forward dynamics."""
        fx = self.fx
        self._aba(fx.pin_model, fx.pin_data, fx.q, fx.qd, fx.tau)

    def time_lambdify_rhs(self, N):
        """``np.linalg.solve(M, f)`` with ``M`` and ``f`` from ``EquationsOfMotion.lambdify``."""
        self.fx.lambdified_rhs()

    # -- pipeline stages and code size (tracked values) ---------------------
    def track_derive_seconds(self, N):
        return self.fx.derive_seconds

    def track_emit_seconds(self, N):
        return self.fx.emit_seconds

    def track_compile_seconds(self, N):
        return self.fx.compile_seconds

    def track_build_seconds(self, N):
        return self.fx.build_seconds

    def track_ops_mass_matrix(self, N):
        return self.fx.ops["mass_matrix"]["total"]

    def track_ops_forcing(self, N):
        return self.fx.ops["forcing"]["total"]

    def track_ops_inverse_dynamics(self, N):
        return self.fx.ops["inverse_dynamics"]["total"]

    def track_ops_rhs(self, N):
        return self.fx.ops["rhs"]["total"]

    def track_pinocchio_rel_error(self, N):
        return self.fx.pin_rel_error

    for _name in ("derive", "emit", "compile", "build"):
        locals()[f"track_{_name}_seconds"].unit = "seconds"
    for _name in OPS_FUNCTIONS:
        locals()[f"track_ops_{_name}"].unit = "operations"
    track_pinocchio_rel_error.unit = "relative"
    del _name
