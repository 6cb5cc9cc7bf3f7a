"""Flexible benchmark: spatial chains of flexible links on RP joints, and the Fig. 2 model, asv style.

:class:`FlexibleChain` has ``params`` theory x N: ``N`` flexible aluminium
beams (:func:`benchmarks.chains.flexible_chain`), Euler–Bernoulli or
Timoshenko, two assumed modes per bending direction, each on a joint ``"RP"``
whose revolute and prismatic coordinates are both free. :class:`YukselFig2` is
``examples/yuksel1997_fig2.toml``: one beam sliding through a turning, rising
collar, all three joint motions prescribed, flexible front and tail.

As in :mod:`benchmarks.bench_core`, each model is built once in the shared
:class:`FlexibleFixture` by :class:`~benchmarks.bench_core.TimedBuild`
(derivation, emission, compilation into a fresh empty cache, each timed alone;
op counts of ``mass_matrix`` and ``forcing`` apart, outside the timed
emission; the seconds of constructing the ``Model``, whose default parameters
include the shape integrals, apart), and the ``time_*`` methods time ``model.rhs(t, x)`` and the
compiled extension's ``rhs`` at a seeded random small state
(:func:`benchmarks.chains.random_flexible_state`).

No external tool models a flexible link sliding through a turning joint, so
there is no reference column. What the fixture checks instead, so no wrong
code is timed: the accelerations are finite, the mass matrix is symmetric
positive definite at the state, and inverse dynamics fed the accelerations of
``rhs`` returns the applied (zero) forces on the free coordinates.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .bench_core import FIXTURE_CACHES, OPS_FUNCTIONS, TimedBuild
from .chains import SEED, THEORIES, flexible_chain, random_flexible_state, yuksel_fig2

#: Chain lengths of the full run.
SIZES = (1, 2, 3, 4, 5, 6)
#: Beam theories of the full run.
THEORY_NAMES = tuple(THEORIES)
#: ``--quick``: Euler–Bernoulli, one link.
QUICK_CASES = (("euler-bernoulli", 1),)
#: time of the Fig. 2 evaluation (s): mid-manoeuvre, where every prescribed rate is non-zero
FIG2_TIME = 0.25


class FlexibleFixture:
    """A flexible model built once: spec, stage timings, op counts, model, state, checks.

    :meth:`chain` and :meth:`fig2` memoise, so every benchmark class and every
    ``time_*`` method shares one build; ``progress`` (a callable given one line
    per stage) only matters on the call that builds.
    """

    _cache: ClassVar[dict[tuple, FlexibleFixture]] = {}

    @classmethod
    def chain(cls, theory: str, n: int, progress=None) -> FlexibleFixture:
        key = (theory, n)
        if key not in cls._cache:
            cls._cache[key] = cls(flexible_chain(n, theory), f"flex-{THEORIES[theory]}-N{n}", 0.0,
                                  np.random.default_rng([SEED, n, list(THEORIES).index(theory), 1]), progress)
        return cls._cache[key]

    @classmethod
    def fig2(cls, progress=None) -> FlexibleFixture:
        key = ("fig2",)
        if key not in cls._cache:
            cls._cache[key] = cls(yuksel_fig2(), "fig2", FIG2_TIME, np.random.default_rng([SEED, 2, 1]), progress)
        return cls._cache[key]

    def __init__(self, spec, tag: str, t: float, rng: np.random.Generator, progress=None,
                 formulation: str = "gibbs-appell", parts=("mass_matrix", "forcing")):
        """Build ``spec`` by ``formulation`` (fresh cache directory named after ``tag``; ``parts`` counted
        apart, see :class:`~benchmarks.bench_core.TimedBuild`) and draw its state from ``rng``;
        ``t`` (s) is the time of every evaluation."""
        self.spec = spec
        built = TimedBuild(spec, tag, progress, formulation, parts=parts)
        self.derive_seconds, self.emit_seconds = built.derive_seconds, built.emit_seconds
        self.compile_seconds, self.build_seconds = built.compile_seconds, built.build_seconds
        self.count_seconds, self.model_seconds = built.count_seconds, built.model_seconds
        self.ops, self.model, self.module, self.nq = built.ops, built.model, built.module, built.nq
        self.c_bytes = built.c_bytes
        del built  # the sympy equations of a long chain are large; nothing below needs them

        model = self.model
        self.t = float(t)
        self.x = random_flexible_state(model.layout, rng)
        self.p = model.params(None)
        # The compiled extension's own argument vectors, as model.rhs passes them at t.
        self.c_pr = np.ascontiguousarray(model.prescribed(self.t))
        self.c_u = np.zeros(self.nq)
        self.checks = self._check()

    def _check(self) -> dict:
        """Consistency of the timed code at the benchmark state (see the module docstring), with no inputs."""
        c, t, x, nq, p, pr = self.module, self.t, self.x, self.nq, self.p, self.c_pr
        u = np.zeros(nq)
        qdd = np.asarray(c.rhs(t, x, pr, p, u))[nq:]
        M = np.asarray(c.mass_matrix(t, x, pr, p)).reshape(nq, nq)
        f = np.asarray(c.forcing(t, x, pr, p, u))
        tau = np.asarray(c.inverse_dynamics(t, x, qdd, pr, p))[:nq]
        scale = max(float(np.abs(f).max()), float(np.abs(M @ qdd).max()), 1e-300)
        return {
            "rhs_finite": bool(np.all(np.isfinite(qdd))),
            "mass_matrix_asymmetry": float(np.abs(M - M.T).max() / np.abs(M).max()),
            "mass_matrix_min_eigenvalue": float(np.linalg.eigvalsh(0.5 * (M + M.T)).min()),
            "inverse_dynamics_rel_error": float(np.abs(tau).max() / scale),
        }

    def namespace(self) -> dict:
        """Globals for the statements in :attr:`FlexibleChain.STATEMENTS`."""
        return {"rhs": self.model.rhs, "c_rhs": self.module.rhs, "t": self.t, "x": self.x,
                "c_pr": self.c_pr, "p": self.p, "c_u": self.c_u}


FIXTURE_CACHES.append(FlexibleFixture._cache)


class _FlexibleTracks:
    """``time_*`` and ``track_*`` shared by the flexible benchmarks; ``setup`` sets ``self.fx``."""

    #: The evaluation statements, timed bare by the runner (see ``RevoluteChain.STATEMENTS``).
    STATEMENTS: ClassVar[dict[str, str]] = {
        "rhs": "rhs(t, x)",
        "rhs_ext": "c_rhs(t, x, c_pr, p, c_u)",
    }

    fx: FlexibleFixture

    def time_rhs(self, *args):
        """``model.rhs(t, x)``: compiled rhs through the Python model wrapper."""
        self.fx.model.rhs(self.fx.t, self.fx.x)

    def time_rhs_ext(self, *args):
        """The compiled extension's ``rhs`` called directly (no wrapper)."""
        fx = self.fx
        fx.module.rhs(fx.t, fx.x, fx.c_pr, fx.p, fx.c_u)

    def track_derive_seconds(self, *args):
        return self.fx.derive_seconds

    def track_emit_seconds(self, *args):
        return self.fx.emit_seconds

    def track_compile_seconds(self, *args):
        return self.fx.compile_seconds

    def track_build_seconds(self, *args):
        return self.fx.build_seconds

    def track_model_seconds(self, *args):
        """Seconds of ``Model(module, spec)``: default parameters, the shape integrals among them."""
        return self.fx.model_seconds

    def track_ops_mass_matrix(self, *args):
        return self.fx.ops["mass_matrix"]["total"]

    def track_ops_forcing(self, *args):
        return self.fx.ops["forcing"]["total"]

    def track_ops_inverse_dynamics(self, *args):
        return self.fx.ops["inverse_dynamics"]["total"]

    def track_ops_rhs(self, *args):
        return self.fx.ops["rhs"]["total"]

    def track_inverse_dynamics_rel_error(self, *args):
        return self.fx.checks["inverse_dynamics_rel_error"]

    for _name in ("derive", "emit", "compile", "build", "model"):
        locals()[f"track_{_name}_seconds"].unit = "seconds"
    for _name in OPS_FUNCTIONS:
        locals()[f"track_ops_{_name}"].unit = "operations"
    track_inverse_dynamics_rel_error.unit = "relative"
    del _name


class FlexibleChain(_FlexibleTracks):
    """Spatial chain of ``N`` flexible RP links (2 modes per direction): build cost, code size, rhs speed."""

    params: ClassVar[list] = [list(THEORY_NAMES), list(SIZES)]
    param_names: ClassVar[list] = ["theory", "N"]
    timeout = 1800.0

    def setup(self, theory, N):
        self.fx = FlexibleFixture.chain(theory, N)


class YukselFig2(_FlexibleTracks):
    """``examples/yuksel1997_fig2.toml``: prescribed turning, rising, extending flexible beam."""

    timeout = 900.0

    def setup(self):
        self.fx = FlexibleFixture.fig2()
