"""Core benchmark: spatial revolute chains of N links, asv style.

:class:`RevoluteChain` follows airspeed velocity's conventions (``params``,
``setup``, ``time_*`` timed, ``track_*`` reported as values), so ``asv`` can
run it, and :mod:`benchmarks.__main__` runs it without asv. The expensive
part, deriving, emitting and compiling a model, happens once per ``N`` in the
shared :class:`ChainFixture` (the idea of Pinocchio's ``ModelFixture``), and
each pipeline stage is timed on its own there, by :class:`TimedBuild` (which
:mod:`benchmarks.bench_flexible` shares):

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
#: the memo tables of every fixture class, emptied by :func:`cleanup`
FIXTURE_CACHES: list[dict] = []


def scratch_root() -> Path:
    """One temporary directory per process for the fresh caches; removed by :func:`cleanup`."""
    global _scratch_root
    if _scratch_root is None:
        _scratch_root = Path(tempfile.mkdtemp(prefix="appell-bench-"))
    return _scratch_root


def cleanup_fixtures() -> None:
    """Forget the memoised fixtures (their models), keeping the scratch caches."""
    for cache in FIXTURE_CACHES:
        cache.clear()


def cleanup() -> None:
    """Remove the fresh caches made by this process (the loaded extensions keep working) and forget the fixtures."""
    global _scratch_root
    if _scratch_root is not None:
        shutil.rmtree(_scratch_root, ignore_errors=True)
        _scratch_root = None
    for cache in FIXTURE_CACHES:
        cache.clear()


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


def forget_shape_caches() -> None:
    """Empty the memo tables of :mod:`appell.shapes` (mode roots, shape functions, integrals).

    They live for the process, so without this a model built after one with the
    same beams would time its ``Model()`` without the shape integrals, which a
    fresh process (a user loading the model) always computes.
    """
    from appell import shapes

    for obj in list(vars(shapes).values()):
        members = vars(obj).values() if isinstance(obj, type) else (obj,)
        for member in members:
            if callable(getattr(member, "cache_clear", None)):
                member.cache_clear()


def count_parts(eom, name: str, parts=("mass_matrix", "forcing")) -> dict:
    """Op counts of the mass matrix and/or the forcing alone, each with its own CSE.

    The C computes them together (``rhs_terms``), so ``generate_sources`` does not
    count them apart; this emits only the asked-for parts (not the whole model
    again, as ``emit(..., count_parts=True)`` does), with the emitter's own
    :func:`~appell.codegen.emit.emit_function` and printer.
    """
    from appell.codegen.emit import emit_function, functions, input_names

    names = input_names(eom)
    out = {}
    for fn in functions(eom, name, True):
        part = fn.name[len(name) + 1:]
        if part in parts:
            ops = emit_function(eom, fn, names).ops
            out[part] = {k: int(ops.get(k, 0)) for k in OP_KINDS}
            out[part]["total"] = total_ops(out[part])
    return out


class TimedBuild:
    """One spec derived, emitted and compiled into a fresh empty cache, each stage timed.

    The shared core of the fixtures (:class:`ChainFixture`,
    :class:`benchmarks.bench_flexible.FlexibleFixture`) and of the runner's jobs
    (:mod:`benchmarks.jobs`). Attributes:
    ``derive_seconds`` and ``emit_seconds`` as ``generate_sources`` reports them,
    ``compile_seconds`` of ``compile_module`` into a new ``APPELL_CACHE`` (a cache
    hit raises, so a real build is always timed), ``build_seconds`` their sum;
    ``ops[function]`` the add/mul/div/call counts and their ``total`` of
    ``inverse_dynamics`` and ``rhs`` (Cholesky included) and of the ``parts``
    (``mass_matrix``, ``forcing``) counted apart, outside the timed emission
    (``count_seconds``); ``eom``, ``module``, ``model`` (an
    :class:`appell.models.Model`, whose construction from cold shape caches
    takes ``model_seconds``, not part of ``build_seconds``) and ``nq``.

    ``formulation`` is passed to ``generate_sources``; with ``compile=False``
    only derivation, emission and counting run (``compile_seconds``,
    ``build_seconds``, ``module``, ``model``, ``model_seconds`` are None and
    ``nq`` comes from the layout). ``tag`` names the fresh cache directory;
    ``progress`` is an optional callable given one line per stage.
    """

    def __init__(self, spec, tag: str, progress=None, formulation: str = "gibbs-appell", compile: bool = True,
                 parts=("mass_matrix", "forcing")):
        from appell.extensions import compile_module
        from appell.layout import Layout
        from appell.models import Model, generate_sources, module_name

        say = progress or (lambda msg: None)
        self.formulation = formulation
        files, info = generate_sources(spec, formulation, progress=progress)
        self.derive_seconds = float(info["derive_seconds"])
        self.emit_seconds = float(info["emit_seconds"])
        self.eom = info["eom"]
        name = module_name(spec, formulation)
        self.ops = {}
        for fn in ("inverse_dynamics", "rhs"):
            self.ops[fn] = {k: int(info["ops"][fn].get(k, 0)) for k in OP_KINDS}
            self.ops[fn]["total"] = total_ops(self.ops[fn])
        say(f"counting the ops of {' and '.join(parts)} apart (untimed) ...")
        start = time.perf_counter()
        self.ops.update(count_parts(self.eom, name, parts))
        self.count_seconds = time.perf_counter() - start
        self.c_bytes = len(files[f"{name}.c"])
        self.compile_seconds = self.build_seconds = self.module = self.model = self.model_seconds = None
        if not compile:
            self.nq = Layout(spec).nq
            return

        with fresh_cache(tag) as cache:
            say(f"compiling {name} into a fresh cache ...")
            start = time.perf_counter()
            module = compile_module(name, files)
            self.compile_seconds = time.perf_counter() - start
            if not any(p.name.startswith(f"{name}-") for p in cache.iterdir()):
                # compile_module answered from its in-process table: no compile was timed
                raise RuntimeError(f"{name} was not compiled into the fresh cache {cache}; the compile time is void")
        say(f"compiled in {self.compile_seconds:.1f} s")
        self.build_seconds = self.derive_seconds + self.emit_seconds + self.compile_seconds
        self.module = module
        # Model() computes the default parameters, shape integrals included; a user pays it on every load
        say("making the Model (default parameters, shape integrals) ...")
        forget_shape_caches()
        start = time.perf_counter()
        self.model = Model(module, spec, formulation)
        self.model_seconds = time.perf_counter() - start
        self.nq = len(self.model.q_names)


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

        self.n = n
        self.spec = revolute_chain(n)
        built = TimedBuild(self.spec, f"N{n}")
        self.derive_seconds, self.emit_seconds = built.derive_seconds, built.emit_seconds
        self.compile_seconds, self.build_seconds = built.compile_seconds, built.build_seconds
        self.ops, self.model, self.module, self.nq = built.ops, built.model, built.module, built.nq
        eom = built.eom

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


FIXTURE_CACHES.append(ChainFixture._cache)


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
