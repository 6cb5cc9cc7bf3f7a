"""The one object every formulation hands to the emitter, the tests and the benchmarks."""

from __future__ import annotations

from dataclasses import dataclass, field

import time

import sympy as sp

ZERO = sp.Integer(0)


@dataclass
class EquationsOfMotion:
    """``M(q) q_ddot = f(q, q_dot, u)`` and what goes with it, for the free coordinates.

    Every expression is written in the input symbols of :attr:`symbols` and the
    intermediate symbols of :attr:`defs` (ordered: each definition uses only
    inputs and earlier definitions).

    ``inverse_dynamics`` holds the generalised forces that realise given
    accelerations, for the free coordinates and then the prescribed ones;
    ``forcing`` includes the applied forces ``u``; ``points`` holds the base-frame
    positions of :attr:`Layout.point_names`, three entries each; ``joint_forces``
    the transmission and friction forces of :attr:`Layout.joint_force_names`;
    ``reactions`` per link the wrench (force, then moment about the collar origin,
    in the collar frame) that the parent exerts on the link and everything
    outboard of it, for the accelerations ``qdd`` of inverse dynamics.
    """

    formulation: str
    layout: object
    symbols: object
    defs: dict
    mass_matrix: list | None  # nq x nq (None: not derived, see accelerations)
    forcing: list | None  # nq (None: not derived)
    inverse_dynamics: list  # nq + npr
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    points: list  # 3 * npoints
    joint_forces: list = field(default_factory=list)  # (name, expr): Layout.joint_force_names
    reactions: list = field(default_factory=list)  # 6 per link: force, moment at the collar, collar frame
    frames: list = field(default_factory=list)  # 12 per link: collar origin, then collar rotation (rows), base frame
    # the O(N) forward dynamics, where a formulation emits it (.gibbs_appell_on): q_ddot of the free
    # coordinates (with u) and the pivots of its condensations (one per free coordinate, > 0 iff M is
    # positive definite); None: rhs solves M q_ddot = f
    accelerations: list | None = None
    pivots: list | None = None
    seconds: float = 0.0
    notes: dict = field(default_factory=dict)
    # found once per model by needed_defs / symengine_def, shared by every emitted function
    _uses: dict = field(default_factory=dict, repr=False, compare=False)
    _symengine: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def assemble(cls, formulation, layout, symbols, builder, links, *, mass_matrix, inertial, inertial_bias,
                 origins, collar_rotations, tip_rotations, kinetic_energy, potential_energy, reactions=(),
                 started=None, notes=None):
        """The equations from a formulation's pieces, the same way for every formulation.

        ``inertial`` / ``inertial_bias``: ``dS/dq_ddot`` (inertia minus gravity) of every coordinate
        by name, with the actual accelerations / with the free ones zero; the links'
        elastic and damping forces are added here, and the foreshortening is truncated at second order
        where a link asks for it (:mod:`.truncation`); ``origins``: base-frame collar and tip
        origins per link; ``collar_rotations`` / ``tip_rotations``: base-frame rotations (rows) of
        each collar frame (the ``frames`` output) and tip frame (which carries the named points).
        """
        Q = {}
        for m in links:
            Q.update(m.generalized_forces())
        forcing = None if inertial_bias is None else \
            [u - inertial_bias.get(n, ZERO) + Q.get(n, ZERO) for u, n in zip(symbols.u, layout.q_names)]
        inverse = [inertial.get(n, ZERO) - Q.get(n, ZERO) for n in layout.effort_names]
        points = [e for oC, oT in origins for e in (*oC, *oT)]
        for i, name in layout.extra_points:  # named points, fixed in the tip frame: o_T + R_T r
            R, oT = tip_rotations[i], origins[i][1]
            r = [symbols.p[f"{layout.links[i]}.{name}_{a}"] for a in "xyz"]
            points += [oT[k] + sum(R[k][j] * r[j] for j in range(3)) for k in range(3)]
        for m in links:
            points += list(m.deflections().values())
        frames = [e for (oC, _), R in zip(origins, collar_rotations) for e in (*oC, *(x for row in R for x in row))]
        symbols.order_parameters(len(layout.param_names))
        from .truncation import truncate

        return truncate(cls(
            formulation=formulation, layout=layout, symbols=symbols, defs=builder.defs, mass_matrix=mass_matrix,
            forcing=forcing, inverse_dynamics=inverse, kinetic_energy=kinetic_energy,
            potential_energy=potential_energy, points=points, reactions=list(reactions), frames=frames,
            seconds=0.0 if started is None else time.perf_counter() - started, notes=dict(notes or {}),
        ))

    @property
    def param_names(self):
        """Runtime parameters: the layout's physical ones, then the shape integrals the derivation used."""
        return list(self.symbols.p)

    def expand(self, expr):
        """``expr`` with every intermediate substituted."""
        subs = {}
        for sym, value in self.defs.items():
            subs[sym] = value.xreplace(subs)
        return sp.sympify(expr).xreplace(subs)

    def lambdify(self):
        """Numeric Python functions of the same expressions, through ``sympy.lambdify``.

        Returns a dict of functions with the argument order of the C interface:
        ``mass_matrix(q, pr, p)``, ``forcing(q, qd, pr, p, u)``,
        ``inverse_dynamics(q, qd, qdd, pr, p)``, ``energy(q, qd, pr, p)``,
        ``points(q, pr, p)``, ``joint_forces(q, qd, pr, p)``, ``reactions(q, qd, qdd, pr, p)`` and, where
        the formulation has them, ``accelerations(q, qd, pr, p, u)`` and ``pivots(q, qd, pr, p, u)``. The intermediates go in as sympy's ``cse`` hook, so
        nothing is expanded.
        """
        s = self.symbols

        def make(args, outputs):
            if outputs is None:  # not derived by this formulation (see accelerations)
                return None
            defs = self.needed_defs(outputs)
            return sp.lambdify(args, outputs, modules="math", cse=lambda exprs: (defs, exprs), dummify=False)

        return {
            "mass_matrix": make([s.q, s.pr, s.params], self.mass_matrix),
            "forcing": make([s.q, s.qd, s.pr, s.params, s.u], self.forcing),
            "inverse_dynamics": make([s.q, s.qd, s.qdd, s.pr, s.params], self.inverse_dynamics),
            "energy": make([s.q, s.qd, s.pr, s.params], [self.kinetic_energy, self.potential_energy]),
            "points": make([s.q, s.pr, s.params], self.points),
            "joint_forces": make([s.q, s.qd, s.pr, s.params], [e for _, e in self.joint_forces]),
            "reactions": make([s.q, s.qd, s.qdd, s.pr, s.params], self.reactions),
            **({} if self.accelerations is None else
               {"accelerations": make([s.q, s.qd, s.pr, s.params, s.u], self.accelerations),
                "pivots": make([s.q, s.qd, s.pr, s.params, s.u], self.pivots)}),
        }

    def needed_defs(self, outputs):
        """The definitions ``outputs`` depend on, in definition order."""
        uses = self._uses  # definition -> the definitions it uses
        need = set()
        stack = [s for e in _flatten(outputs) for s in sp.sympify(e).free_symbols if s in self.defs]
        while stack:
            sym = stack.pop()
            if sym in need:
                continue
            need.add(sym)
            if sym not in uses:
                uses[sym] = [s for s in self.defs[sym].free_symbols if s in self.defs]
            stack.extend(s for s in uses[sym] if s not in need)
        return [(sym, expr) for sym, expr in self.defs.items() if sym in need]

    def symengine_def(self, sym):
        """The definition of ``sym`` as a symengine expression, converted once."""
        if sym not in self._symengine:
            from .printer import to_symengine

            self._symengine[sym] = to_symengine(self.defs[sym])
        return self._symengine[sym]


def _flatten(outputs):
    for item in outputs:
        if isinstance(item, (list, tuple)):
            yield from _flatten(item)
        else:
            yield item
