"""Recursive Gibbs–Appell equations with 3x3 rotations.

The Gibbs function is the sum of the links' own ``S_i`` (:mod:`.links`: rigid
bodies, beam sections) and their payloads. Everything outboard of a link's
tip frame moves, for that link's coordinates, as a rigid body attached to the
tip frame: the partial accelerations of a coordinate ``k`` of link ``j`` at
any outboard mass point are the motion screw ``s_k`` of link ``j``'s tip frame
carried outwards (for the revolute coordinate: the screw of the collar).
Hence

    dS/dq_ddot_k = dS_j/dq_ddot_k + s_k . W_j,

with ``W_j`` the gradients of the outboard Gibbs functions with respect to
their frame accelerations (inertial wrenches), accumulated from the last link
inwards. Gravity enters as the generalised force of ``m g`` through the same
partial accelerations, which is the same as giving the base the acceleration
``-g``. The forward recursion names angular velocity, angular acceleration
and origin acceleration of every collar and tip frame, so inverse dynamics
grows linearly with the number of links.

The mass matrix ``M_kl = sum_i (dA_i/dq_ddot_k) . H_i . (dA_i/dq_ddot_l)``, with
``H_i`` the Hessian of ``S_i``, is accumulated the same way from composite
Hessians (composite rigid-body inertias of everything outboard of a frame),
which costs O(N^2).
"""

from __future__ import annotations

import time

from . import recursion
from .eom import EquationsOfMotion
from .recursion import tip_rows
from .spatial import SpatialInertia, Wrench
from .vectors import ZERO, add, dot, matvec, scale


class GibbsAppell(recursion.Recursive3x3):
    """Derives the :class:`EquationsOfMotion` of a spec."""

    formulation = "gibbs-appell"

    # -- backward recursion --------------------------------------------------
    def generalized_forces(self, vel, acc, bias: bool):
        """``dS/dq_ddot_k - Q_gravity_k`` for every coordinate (elastic forces not included)."""
        b, tag = self.b, "0" if bias else ""
        tau = {}
        self.reactions = [None] * len(self.frames)
        W_child = Wrench.zero()  # at the collar of the next link, its frame
        child = None
        for f, m, (_, wC, _, wT, _), (alC, aC, alT, aT) in reversed(list(zip(self.frames, self.links, vel, acc))):
            WT = Wrench.zero() if m.payload is None else m.payload.wrench(aT, alT, wT)
            if m.tip_load is not None:  # the applied wrench, negated: it balances the inertial ones
                WT = WT + m.tip_load
            if child is not None:
                WT = WT + W_child.to_parent(child.R, child.d)
            WT = WT.named(b, f"{f.name}_WT{tag}")
            own, g = m.own_gibbs(aC, alC, wC, bias)
            WC = (own + WT.to_parent(tip_rows(m), m.tip_p())).named(b, f"{f.name}_WC{tag}")
            self.reactions[f.index] = WC
            for c in f.coordinates:
                if c.info.kind == "q":
                    tau[c.info.name] = WC.n[2]
                else:
                    v, w = m.tip_screw(c.info.name)
                    tau[c.info.name] = g.get(c.info.name, ZERO) + WT.power(v, w)
            W_child, child = WC, f
        return tau

    def mass_matrix(self):
        """Composite-inertia accumulation of the Hessians (the links' own and the payloads')."""
        own = [m.own_inertia() for m in self.links]
        payloads = [SpatialInertia.zero() if m.payload is None else m.payload.inertia for m in self.links]
        return recursion.composite_mass_matrix(self.frames, self.links, self.layout, self.b, own, payloads)

    # -- energy and points -----------------------------------------------------
    def energies(self, vel, pos):
        T, V = ZERO, ZERO
        for m, (_, wC, vC, wT, vT), (RC, oC, RT, oT) in zip(self.links, vel, pos):
            T += m.kinetic_energy(vC, wC)
            I, _, _ = m.own_inertia()
            V -= dot(self.gravity, add(scale(I.m, oC), matvec(RC, I.h)))
            V += m.elastic_potential()
            if m.payload is not None:
                P = m.payload.inertia
                T += P.kinetic_energy(vT, wT)
                V -= dot(self.gravity, scale(P.m, oT))
        return T, V

    def derive(self) -> EquationsOfMotion:
        t0 = time.perf_counter()
        vel = self.velocities()
        tau = self.generalized_forces(vel, self.accelerations(vel, False), False)
        reactions = [e for W in self.reactions for e in (*W.f, *W.n)]
        bias = self.generalized_forces(vel, self.accelerations(vel, True), True)
        pos = self.positions()
        T, V = self.energies(vel, pos)
        return EquationsOfMotion.assemble(
            self.formulation, self.layout, self.s, self.b, self.links, mass_matrix=self.mass_matrix(),
            inertial=tau, inertial_bias=bias, origins=[(oC, oT) for _, oC, _, oT in pos], collar_rotations=[RC for RC, _, _, _ in pos], tip_rotations=[RT for _, _, RT, _ in pos],
            kinetic_energy=T, potential_energy=V, reactions=reactions, started=t0)


def derive(spec) -> EquationsOfMotion:
    """The Gibbs–Appell equations of motion of ``spec``."""
    return GibbsAppell(spec).derive()
