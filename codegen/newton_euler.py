"""Recursive Newton–Euler equations with 3x3 rotations (the comparison formulation).

Forward recursion: angular velocity, angular acceleration and origin
acceleration of every collar and tip frame, link by link, each vector named in
the builder (gravity enters as the base acceleration ``-g``). Backward
recursion: the wrench that the inboard side must apply at each collar to give
everything outboard of it its motion,

    W_T,i = W_payload,i + X_{i+1} W_C,i+1          (tip reaction of the outboard link)
    W_C,i = W_own,i + X_T,i W_T,i                  (moved to the collar),

and the generalised force of each coordinate is the projection of these
wrenches on its motion screw: the revolute coordinate takes the z moment of
``W_C``; an internal coordinate (``eta``, a modal amplitude) takes its own
mass's inertial forces on its partial velocities plus the tip reaction on the
tip screw. The elastic and damping forces of a flexible link are subtracted
as generalised forces.

What is formulation-specific (here) and what is shared:

* rigid links and payloads: ``F = m a_c``, ``N_c = J alpha + w x J w`` about
  the centre of mass, moved to the collar (``N = N_c + r_c x F``). Nothing
  differentiates a Gibbs function; :class:`.bodies.LinkGibbs` is only read for
  its list of bodies (mass, centre of mass, inertia). Kinetic and potential
  energy of rigid bodies are written out here as well;
* flexible links: the d'Alembert force density ``mu a(xi)`` of every
  weighted field of a section (centreline with ``rho A``, cross-section
  directors with ``rho I``), with ``a = a_C + alpha x r + w x (w x r) +
  2 w x Dr + D^2 r``, integrated along the beam into the force and the moment
  about the collar, and projected on the partial velocities (mode shapes, and
  the sliding field of ``eta``) for the modal equations. The *integration
  machinery* is shared with Gibbs–Appell: the named position, material rate
  and acceleration fields and their partial velocities of
  :class:`.flexible.FlexibleLink` (``kin``), the basis-function fields and
  the numeric shape integrals of :mod:`.fields`. So are the kinematics of the
  tip frame (``tip_R``, ``tip_p``, ``tip_dp``, ``tip_ddp``, ``tip_w_rel``,
  ``tip_dw``, ``tip_screw``), the joint chain (:func:`.chain.build_chain`),
  the strain energy and the elastic/damping generalised forces
  (``generalized_forces``), the kinetic energy of a beam section and the
  spatial inertia of a flexible link for the mass matrix (``own_inertia``,
  integrals of the same fields; for rigid bodies the inertia is assembled
  here from ``m``, ``c`` and ``J``).

Mass matrix. Two ways are implemented (``NewtonEuler(spec, mass_matrix=...)``):

* ``"unit"``: one inverse-dynamics pass per free coordinate with zero
  velocity and gravity and a unit acceleration of that coordinate (at zero
  velocity the accelerations are the motion screws, so each pass is a pure
  screw propagation outwards from the coordinate's link plus a backward pass
  of body wrenches to the base); by symmetry only the entries of the
  coordinates at or before the column's are kept;
* ``"composite"`` (default): the composite-inertia pass. The spatial inertia
  of everything outboard of each collar and tip is accumulated once from the
  last link inwards; a column is then the composite inertia applied to the
  coordinate's screw, moved inwards and projected on the inboard screws.

The composite pass is the default because it is cheaper beyond one link: a
unit pass recomputes, for every column, the accelerations and the body
wrenches of all links outboard of the coordinate (O(N) work per column, and
the emitter's CSE cannot share it between columns, since the accelerations
differ), where the composite pass needs one inertia-times-screw product per
column after O(N) composite inertias shared by all columns. Measured op counts
(add + mul + div + call after the emitter's CSE, ``appell.codegen.printer.total``)
of the emitted mass matrix, rigid chains of N RP links, each with a body and a
payload (every inertia entry a parameter):

    N                      1     2     4     6
    unit-acceleration     16   252  1915  5008
    composite             19   169   913  2025
    (Gibbs–Appell         20   169   911  2021)

(only at N = 1, where there is nothing outboard to recompute, are the unit
passes a few ops cheaper). A flexible Euler–Bernoulli RP link (2 modes per
plane, flexible tail, rotary inertia, stiffening, payload) carrying a rigid RP
link: 3878 (unit) against 3177 (composite; Gibbs–Appell 3176). The derivative of inverse dynamics with respect to
``q_ddot`` was not tried: it needs the chain rule through every named
intermediate and yields the unit passes' expressions again. Inverse dynamics
of the same chains costs 68, 337, 1015, 1693 ops (Gibbs–Appell 69, 341, 1025,
1709): linear in N.
"""

from __future__ import annotations

import time

import sympy as sp

from . import recursion
from .eom import EquationsOfMotion
from .fields import Field, cross_const
from .fields import cross as fcross
from .fields import dot as fdot
from .links import RigidLink
from .recursion import SCREW_Q, tip_rows
from .spatial import SpatialInertia, Wrench
from .vectors import (
    E_X,
    IDENTITY,
    ZERO,
    ZERO3,
    add,
    cross,
    dot,
    matTvec,
    matvec,
    scale,
    sym_matrix,
)

# -- rigid bodies: Newton and Euler -----------------------------------------------------


def body_wrench(body, aO, alpha, w):
    """Inertial wrench about the body frame origin ``O``: ``F = m a_c``, ``N = J alpha + w x J w + c x F``."""
    m, c = body.m, body.c
    J = sym_matrix(*body.J)
    ac = add(aO, cross(alpha, c), cross(w, cross(w, c)))
    F = scale(m, ac)
    N = add(matvec(J, alpha), cross(w, matvec(J, w)), cross(c, F))
    return Wrench(F, N)


def body_inertia(body):
    """Spatial inertia of a body about its frame origin: ``(m, m c, J + m (|c|^2 1 - c c^T))``."""
    m, c, J = body.m, body.c, body.J
    idx = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    I = []
    for k, (i, j) in enumerate(idx):
        if i == j:
            I.append(J[k] + m * sp.Add(*(c[o] ** 2 for o in range(3) if o != i)))
        else:
            I.append(J[k] - m * c[i] * c[j])
    return SpatialInertia(m, scale(m, c), tuple(I))


def body_kinetic_energy(body, vO, w):
    vc = add(vO, cross(w, body.c))
    return body.m * dot(vc, vc) / 2 + dot(w, matvec(sym_matrix(*body.J), w)) / 2


def _bodies(gibbs):
    return [] if gibbs is None else list(gibbs.bodies)


class NewtonEuler(recursion.Recursive3x3):
    """Derives the :class:`EquationsOfMotion` of a spec by recursive Newton–Euler."""

    formulation = "newton-euler"

    def __init__(self, spec, mass_matrix: str = "composite"):
        if mass_matrix not in ("composite", "unit"):
            raise ValueError(f"mass_matrix must be 'composite' or 'unit', not {mass_matrix!r}")
        super().__init__(spec)
        self.mass_method = mass_matrix

    # -- one link's own inertial forces ------------------------------------------------------
    def own_wrench(self, m, aC, alC, wC, rel, tag):
        """``(W about the collar, {internal coordinate: inertial force on its partial velocity})``.

        ``rel`` selects the link's own motion relative to its collar: ``"full"``,
        ``"bias"`` (free coordinates' accelerations zero) or ``("unit", name)`` (zero
        velocity, unit acceleration of ``name``; ``wC`` must be zero then).
        """
        if isinstance(m, RigidLink):
            return self._rigid_wrench(m, aC, alC, wC, rel, tag)
        return self._beam_wrench(m, aC, alC, wC, rel)

    def _rigid_wrench(self, m, aC, alC, wC, rel, tag):
        f = m.frame
        bodies = _bodies(m.gibbs)
        g = {c.info.name: ZERO for c in m.internal}
        if not bodies:
            return Wrench.zero(), g
        rho = m.rho
        if isinstance(rel, tuple):
            a_rel = E_X if (m.eta is not None and rel[1] == m.eta.info.name) else ZERO3
        else:
            etadd = f.etadd.xreplace(m.free_qdd_zero()) if rel == "bias" else f.etadd
            a_rel = add(scale(2, cross(wC, scale(f.etad, E_X))), scale(etadd, E_X))
        aO = self.b.vec(add(aC, cross(alC, rho), cross(wC, cross(wC, rho)), a_rel), f"{m.name}_ne_aO{tag}")
        W = Wrench.zero()
        for body in bodies:
            W = W + body_wrench(body, aO, alC, wC)
        W = W.named(self.b, f"{m.name}_ne_Wo{tag}")
        if m.eta is not None:
            g[m.eta.info.name] = W.f[0]  # the slide's partial velocity of the material is e_x
        return W.to_parent(IDENTITY, rho), g

    def _beam_wrench(self, m, aC, alC, wC, rel):
        unit = rel[1] if isinstance(rel, tuple) else None
        forces, moments = [], []
        g = {c.info.name: [] for c in m.internal}
        for sec, rows in m.kin:
            integrate = sec.reg.integrate
            for fm in rows:
                P = fm.P
                # acceleration field of the material points (or directors) of this field
                if unit is None:
                    acc = (cross_const(alC, P) + cross_const(wC, cross_const(wC, P)) + cross_const(wC, fm.V).scale(2)
                           + (fm.A0 if rel == "bias" else fm.A))
                else:
                    acc = cross_const(alC, P)
                    if unit in fm.partials:  # at zero velocity, D^2 r = sum_k q_ddot_k dr/dq_dot_k
                        acc = acc + fm.partials[unit]
                if fm.translates:
                    acc = acc + Field.constant(aC)
                mu = fm.weight * sec.l  # d(mass) = mu dxi
                if fm.translates:
                    forces.append(scale(mu, integrate(acc)))
                moments.append(scale(mu, integrate(fcross(P, acc))))
                for name, dF in fm.partials.items():  # projection on the mode shapes (and the slide)
                    g[name].append(mu * integrate(fdot(dF, acc))[0])
        F = add(*forces) if forces else ZERO3
        N = add(*moments) if moments else ZERO3
        return Wrench(F, N), {name: sp.Add(*terms) for name, terms in g.items()}

    def payload_wrench(self, m, aT, alT, wT):
        W = Wrench.zero()
        for body in _bodies(m.payload):
            W = W + body_wrench(body, aT, alT, wT)
        return W

    # -- backward recursion ------------------------------------------------------------------
    def generalized_forces(self, vel, acc, bias: bool):
        """Inertial minus gravity generalised forces of every coordinate (elastic forces not included)."""
        b, tag = self.b, "0" if bias else ""
        rel = "bias" if bias else "full"
        tau = {}
        self.reactions = [None] * len(self.frames)
        W_child, child = Wrench.zero(), None
        for f, m, (_, wC, _, wT, _), (alC, aC, alT, aT) in reversed(list(zip(self.frames, self.links, vel, acc))):
            WT = self.payload_wrench(m, aT, alT, wT)
            if m.tip_load is not None:  # the applied wrench enters negated, as the inertial ones
                WT = WT + m.tip_load
            if child is not None:
                WT = WT + W_child.to_parent(child.R, child.d)
            WT = WT.named(b, f"{f.name}_ne_WT{tag}")
            own, g = self.own_wrench(m, aC, alC, wC, rel, tag)
            WC = (own + WT.to_parent(tip_rows(m), m.tip_p())).named(b, f"{f.name}_ne_WC{tag}")
            self.reactions[f.index] = WC  # what the parent exerts on link i and all outboard (gravity included)
            for c in f.coordinates:
                if c.info.kind == "q":
                    tau[c.info.name] = WC.n[2]
                else:
                    v, w = m.tip_screw(c.info.name)
                    tau[c.info.name] = g.get(c.info.name, ZERO) + WT.power(v, w)
            W_child, child = WC, f
        return tau

    # -- mass matrix ---------------------------------------------------------------------------
    def mass_matrix(self):
        return self._composite_mass_matrix() if self.mass_method == "composite" else self._unit_mass_matrix()

    def own_inertia(self, m):
        """``(SpatialInertia at the collar, {name: coupling wrench}, {(k, l): h_kl})`` of a link's own mass."""
        if not isinstance(m, RigidLink):
            return m.own_inertia()  # integrals of the beam's fields (shared with Gibbs–Appell)
        bodies = _bodies(m.gibbs)
        if not bodies:
            return SpatialInertia.zero(), {}, {}
        I = SpatialInertia.zero()
        for body in bodies:
            I = I + body_inertia(body)
        coupling, block = {}, {}
        if m.eta is not None:
            name = m.eta.info.name
            coupling[name] = I.apply(E_X, ZERO3).to_parent(IDENTITY, m.rho)
            block[(name, name)] = I.m
        return I.to_parent(IDENTITY, m.rho), coupling, block

    def _payload_inertia(self, m):
        I = SpatialInertia.zero()
        for body in _bodies(m.payload):
            I = I + body_inertia(body)
        return I

    def _composite_mass_matrix(self):
        own = [self.own_inertia(m) for m in self.links]
        payloads = [self._payload_inertia(m) for m in self.links]
        return recursion.composite_mass_matrix(self.frames, self.links, self.layout, self.b, own, payloads)

    def _unit_mass_matrix(self):
        """Column ``k``: inverse dynamics at zero velocity and gravity with ``q_ddot = e_k``."""
        b = self.b
        mm = recursion.MassMatrix(self.frames, self.layout, b)
        for i, c in mm.free:
            name = c.info.name
            tag = f"_u{mm.index[name]}"
            # forward: zero inboard of link i; the unit acceleration enters at link i
            acc = {}
            alT = aT = None
            for j in range(i, len(self.frames)):
                f, m = self.frames[j], self.links[j]
                if j == i:
                    alC = SCREW_Q[1] if c.info.kind == "q" else ZERO3
                    aC = ZERO3
                else:
                    alC = b.vec(matTvec(f.R, alT), f"{f.name}_ne_al{tag}")
                    aC = b.vec(matTvec(f.R, add(aT, cross(alT, f.d))), f"{f.name}_ne_a{tag}")
                sv, sw = m.tip_screw(name) if (j == i and c.info.kind != "q") else (ZERO3, ZERO3)
                RT = tip_rows(m)
                alT = b.vec(add(matTvec(RT, alC), sw), f"{f.name}_ne_alT{tag}")
                aT = b.vec(add(matTvec(RT, add(aC, cross(alC, m.tip_p()))), sv), f"{f.name}_ne_aT{tag}")
                acc[j] = (alC, aC, alT, aT)
            # backward down to link i, then carry inwards
            W_child, child = Wrench.zero(), None
            for j in reversed(range(i, len(self.frames))):
                f, m = self.frames[j], self.links[j]
                alC, aC, alT, aT = acc[j]
                WT = self.payload_wrench(m, aT, alT, ZERO3)
                if child is not None:
                    WT = WT + W_child.to_parent(child.R, child.d)
                WT = WT.named(b, f"{f.name}_ne_WT{tag}")
                own, g = self.own_wrench(m, aC, alC, ZERO3, ("unit", name), tag)
                WC = (own + WT.to_parent(tip_rows(m), m.tip_p())).named(b, f"{f.name}_ne_WC{tag}")
                W_child, child = WC, f
            f, m = self.frames[i], self.links[i]
            for ck in f.coordinates:
                if not mm.before(ck.info.name, name):
                    continue
                if ck.info.kind == "q":
                    mm.put(ck.info.name, name, WC.n[2])
                else:
                    v, w = m.tip_screw(ck.info.name)
                    mm.put(ck.info.name, name, g.get(ck.info.name, ZERO) + WT.power(v, w))
            mm.project_inwards(self.frames, self.links, name, WC, i)
        return mm.M

    # -- positions, energies, points -------------------------------------------------------------
    def energies(self, vel, pos):
        T, V = ZERO, ZERO
        g = self.gravity
        for m, (_, wC, vC, wT, vT), (RC, oC, RT, oT) in zip(self.links, vel, pos):
            if isinstance(m, RigidLink):
                f = m.frame
                vO = add(vC, cross(wC, m.rho), scale(f.etad, E_X))
                for body in _bodies(m.gibbs):
                    T += body_kinetic_energy(body, vO, wC)
                    V -= body.m * dot(g, add(oC, matvec(RC, add(m.rho, body.c))))
            else:
                T += m.kinetic_energy(vC, wC)
                I, _, _ = m.own_inertia()
                V -= dot(g, add(scale(I.m, oC), matvec(RC, I.h)))
            V += m.elastic_potential()
            for body in _bodies(m.payload):
                T += body_kinetic_energy(body, vT, wT)
                V -= body.m * dot(g, add(oT, matvec(RT, body.c)))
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
            kinetic_energy=T, potential_energy=V, reactions=reactions, started=t0,
            notes={"mass_matrix": self.mass_method})




def derive(spec, mass_matrix: str = "composite") -> EquationsOfMotion:
    """The Newton–Euler equations of motion of ``spec`` (``mass_matrix``: ``"composite"`` or ``"unit"``)."""
    return NewtonEuler(spec, mass_matrix).derive()
