"""Flexible links: beam sections on assumed modes of non-dimensional form.

A flexible link is a uniform beam sliding through its collar. Its front
section (collar to tip, length ``l = l0 + eta``) and, where asked, its tail
section (behind the collar, length ``L - l``) are cantilevers clamped at the
collar. In a section's own frame (the collar frame for the front, the collar
frame turned by pi about z for the tail) a material point at arc length
``x = xi l`` from the clamp sits at

    r(xi) = (xi l + u_f, sum_j phi_j(xi) a_j, sum_j phi_j(xi) b_j),
    u_f   = -1/(2 l) sum_jk (a_j a_k + b_j b_k) H_jk(xi)      (geometric stiffening, optional;
                                                              kept to second order: .truncation),

and, with rotary inertia, its cross-section carries the directors
``e_y = (-psi_v, 1, 0)`` and ``e_z = (-psi_w, 0, 1)`` (``psi = v'`` for
Euler–Bernoulli, the independent section rotation for Timoshenko). Every
mass point of the section is ``r + y e_y + z e_z``, a map that is linear in the
fields, so the accelerations are exact second material derivatives and the
Gibbs function ``1/2 int (rho A |a_r|^2 + rho Iz |a_ey|^2 + rho Iy |a_ez|^2) dx``
gives conservative equations with a symmetric mass matrix.

The tip frame of the front section carries the tip deflection, the
foreshortening and the tip rotations, composed exactly as ``Rz(theta_z) Ry(theta_y)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .fields import ONE, Field, ShapeIntegrals, basis, cross, cross_const, diff, dot, material_derivative, outer_sym
from .links import LinkModel
from .spatial import SpatialInertia, Wrench
from .truncation import EPSILON
from .vectors import ZERO, ZERO3, add, matTvec


class EulerBernoulli:
    """Section rotation is the slope; strain energy ``E I v''^2 / 2``."""

    name = "euler-bernoulli"

    @staticmethod
    def rotation_factor(j):
        return ("phi", j, 1)

    @staticmethod
    def strain_energy(reg, l, E, I, kGA, coords):
        terms = []
        for j, cj in coords:
            for k, ck in coords:
                terms.append(cj * ck * reg.integral(basis(0, ("phi", j, 2), ("phi", k, 2))))
        return E * I / (2 * l**3) * sp.Add(*terms)


class Timoshenko:
    """Independent section rotation ``psi = chi a / l``; bending ``E I psi'^2`` and shear ``kappa G A (v' - psi)^2``."""

    name = "timoshenko"

    @staticmethod
    def rotation_factor(j):
        return ("chi", j, 0)

    @staticmethod
    def strain_energy(reg, l, E, I, kGA, coords):
        bend, shear = [], []
        for j, cj in coords:
            for k, ck in coords:
                bend.append(cj * ck * reg.integral(basis(0, ("chi", j, 1), ("chi", k, 1))))
                s = (reg.integral(basis(0, ("phi", j, 1), ("phi", k, 1)))
                     - reg.integral(basis(0, ("phi", j, 1), ("chi", k, 0)))
                     - reg.integral(basis(0, ("chi", j, 0), ("phi", k, 1)))
                     + reg.integral(basis(0, ("chi", j, 0), ("chi", k, 0))))
                shear.append(cj * ck * s)
        return E * I / (2 * l**3) * sp.Add(*bend) + kGA / (2 * l) * sp.Add(*shear)


THEORIES = {"euler-bernoulli": EulerBernoulli, "timoshenko": Timoshenko}


class Section:
    """One cantilever section: its fields in the collar frame and what they integrate to."""

    def __init__(self, owner, tag, length, v, w, flip):
        self.owner, self.tag, self.flip = owner, tag, flip
        self.l = length  # expression of the internal coordinates and parameters
        self.v, self.w = v, w  # [(mode index, coordinate symbol)] per bending direction
        self.reg = ShapeIntegrals(f"{owner.name}.{tag}", owner.s.p)
        link, p, n = owner.link, owner.p, owner.name
        theory = owner.theory
        rho, A, Iy, Iz = p[f"{n}.density"], p[f"{n}.area"], p[f"{n}.Iy"], p[f"{n}.Iz"]
        l = self.l
        # centreline, section frame
        x = Field({basis(1): (l, 0, 0)})
        if link.stiffening:
            mark = EPSILON if link.stiffening == "second-order" else 1  # see .truncation
            terms = {}
            for plane in (v, w):
                for j, cj in plane:
                    for k, ck in plane:
                        b = basis(0, ("H", min(j, k), max(j, k)))
                        terms[b] = terms.get(b, 0) - mark * cj * ck / (2 * l)
            x = x + Field({b: (c, 0, 0) for b, c in terms.items()})
        y = Field({basis(0, ("phi", j, 0)): (0, cj, 0) for j, cj in v})
        z = Field({basis(0, ("phi", j, 0)): (0, 0, cj) for j, cj in w})
        self.local = x + y + z  # section frame, for the deflection outputs
        self.fields = [(rho * A, self._to_collar(self.local), True)]
        if link.rotary_inertia or link.beam == "timoshenko":
            ey = Field({ONE: (0, 1, 0)}) + Field({basis(0, theory.rotation_factor(j)): (-cj / l, 0, 0) for j, cj in v})
            ez = Field({ONE: (0, 0, 1)}) + Field({basis(0, theory.rotation_factor(j)): (-cj / l, 0, 0) for j, cj in w})
            self.fields += [(rho * Iz, self._to_collar(ey), False), (rho * Iy, self._to_collar(ez), False)]

    def _to_collar(self, F):
        if not self.flip:
            return F
        return F.map(lambda c: (-c[0], -c[1], c[2]))  # Rz(pi)

    def strain_energy(self):
        o, p, n = self.owner, self.owner.p, self.owner.name
        E, Iy, Iz = p[f"{n}.youngs_modulus"], p[f"{n}.Iy"], p[f"{n}.Iz"]
        kGA = p[f"{n}.shear_coefficient"] * p[f"{n}.shear_modulus"] * p[f"{n}.area"] if o.link.beam == "timoshenko" else None
        return (o.theory.strain_energy(self.reg, self.l, E, Iz, kGA, self.v)
                + o.theory.strain_energy(self.reg, self.l, E, Iy, kGA, self.w))


@dataclass
class FieldMotion:
    """One weighted field of a section: its position, rate and acceleration fields (named)."""

    weight: sp.Expr  # mass per unit length (rho A) or section inertia (rho I) of a director
    P: Field  # position relative to the collar, collar frame
    V: Field  # material rate
    A: Field  # material acceleration
    A0: Field  # the same with the free coordinates' accelerations set to zero
    partials: dict  # coordinate name -> partial velocity field d(V)/d(q_dot)
    translates: bool  # points (True) or directors (False, no force, no a_C)


class FlexibleLink(LinkModel):
    """A uniform beam: front section, optional tail section, payload at the deformed tip."""

    def __init__(self, link, layout, symbols, b, frame):
        super().__init__(link, layout, symbols, b, frame)
        self.theory = THEORIES[link.beam]
        n, p = self.name, self.p
        modal = {c.info.kind: c for c in self.internal}
        m = link.modes
        front = ([(j, modal[f"v{j}"].q) for j in range(1, m + 1)], [(j, modal[f"w{j}"].q) for j in range(1, m + 1)])
        l_front = frame.l0 + frame.eta
        self.sections = [Section(self, "front", l_front, *front, flip=False)]
        if link.tail != "none":
            l_tail = p[f"{n}.length"] - frame.l0 - frame.eta
            if link.tail == "flexible":
                tail = ([(j, modal[f"tail_v{j}"].q) for j in range(1, m + 1)],
                        [(j, modal[f"tail_w{j}"].q) for j in range(1, m + 1)])
            else:
                tail = ([], [])
            self.sections.append(Section(self, "tail", l_tail, *tail, flip=True))
        self._prepare()

    # -- kinematics of the fields --------------------------------------------------------
    def _prepare(self):
        """Material derivatives of every field, and the tip frame, named once."""
        b = self.b
        self.kin = []  # per section: (section, [FieldMotion])
        self.air = []  # per section: (transverse velocity, {name: its partial by the rate})
        zero = self.free_qdd_zero()
        for sec in self.sections:
            rate = self.dt(sec.l) / sec.l
            rows = []
            for k, (weight, P, translates) in enumerate(sec.fields):
                V = material_derivative(P, self.dt, rate)
                A = material_derivative(V, self.dt, rate)
                if k == 0:
                    Vt = V.transverse()
                    dVt = {c.info.name: Vt.map_scalars(lambda e, c=c: sp.diff(e, c.qd)) for c in self.internal}
                    hint0 = f"{self.name}_{sec.tag}air"
                    self.air.append((sec, self._name(Vt, hint0 + "V"),
                                     {n: self._name(F, hint0 + "d") for n, F in dVt.items() if F.terms}))
                A0 = A.map_scalars(lambda e: e.xreplace(zero))
                # partial velocities (= partial accelerations): d(DP)/d(q_dot), which for eta is not
                # dP/d(eta) at fixed xi, because sliding also carries the material along xi
                partial = {c.info.name: diff(V, c.qd) for c in self.internal}
                hint = f"{self.name}_{sec.tag}{k}"
                rows.append(FieldMotion(
                    weight,
                    self._name(P, hint + "P"),
                    self._name(V, hint + "V"),
                    self._name(A, hint + "A"),
                    self._name(A0, hint + "A0"),
                    {n: self._name(F, hint + "d") for n, F in partial.items() if F.terms},
                    translates,
                ))
            self.kin.append((sec, rows))
        front = self.sections[0]
        reg = front.reg
        P = front.fields[0][1]
        p_raw = reg.evaluate_at_tip(P)
        l = front.l
        tz = sp.Add(*(c * reg.at_tip(basis(0, self.theory.rotation_factor(j))) for j, c in front.v)) / l
        ty = -sp.Add(*(c * reg.at_tip(basis(0, self.theory.rotation_factor(j))) for j, c in front.w)) / l
        cz, sz, cy, sy = sp.cos(tz), sp.sin(tz), sp.cos(ty), sp.sin(ty)
        R_raw = ((cz * cy, -sz, cz * sy), (sz * cy, cz, sz * sy), (-sy, 0, cy))  # Rz(tz) Ry(ty)
        tzd, tyd = self.dt(tz), self.dt(ty)
        w_raw = (-sz * tyd, cz * tyd, tzd)
        dp_raw = tuple(self.dt(e) for e in p_raw)
        ddp_raw = tuple(self.dt(e) for e in dp_raw)
        dw_raw = tuple(self.dt(e) for e in w_raw)
        n = self.name
        self.tip_R = b.mat(R_raw, f"{n}_RT")
        self._p = b.vec(p_raw, f"{n}_pT")
        self._w = b.vec(w_raw, f"{n}_wT")
        self._dp = b.vec(dp_raw, f"{n}_dpT")
        self._ddp = b.vec(ddp_raw, f"{n}_ddpT")
        self._ddp0 = b.vec(tuple(e.xreplace(zero) for e in ddp_raw), f"{n}_ddpT0")
        self._dw = b.vec(dw_raw, f"{n}_dwT")
        self._dw0 = b.vec(tuple(e.xreplace(zero) for e in dw_raw), f"{n}_dwT0")
        self._screws = {}
        for c in self.internal:
            v = tuple(sp.diff(e, c.qd) for e in dp_raw)
            w = tuple(sp.diff(e, c.qd) for e in w_raw)
            self._screws[c.info.name] = (b.vec(matTvec(self.tip_R, v), f"{c.info.name}_sv"),
                                         b.vec(matTvec(self.tip_R, w), f"{c.info.name}_sw"))
        self._deflections = {"tip_v": front.reg.evaluate_at_tip(front.local)[1],
                             "tip_w": front.reg.evaluate_at_tip(front.local)[2]}
        if len(self.sections) > 1 and self.link.tail == "flexible":
            tail = self.sections[1]
            at = tail.reg.evaluate_at_tip(tail.local)
            self._deflections.update(tail_tip_v=at[1], tail_tip_w=at[2])

    def _name(self, F, hint):
        b = self.b
        counter = iter(range(10**6))
        return F.map(lambda c: tuple(b.let(x, f"{hint}{next(counter)}") for x in c))

    # -- interface --------------------------------------------------------------------------
    def tip_p(self):
        return self._p

    def tip_w_rel(self):
        return self._w

    def tip_dp(self):
        return self._dp

    def tip_ddp(self, bias):
        return self._ddp0 if bias else self._ddp

    def tip_dw(self, bias):
        return self._dw0 if bias else self._dw

    def tip_screw(self, name):
        return self._screws[name]

    def own_gibbs(self, aC, alC, wC, bias):
        f_acc, n_acc, g = [], [], {c.info.name: [] for c in self.internal}
        for sec, rows in self.kin:
            ig = sec.reg.integrate
            for fm in rows:
                P = fm.P
                acc = cross_const(alC, P) + cross_const(wC, cross_const(wC, P)) + cross_const(wC, fm.V).scale(2)
                acc = acc + (fm.A0 if bias else fm.A)
                k = fm.weight * sec.l
                if fm.translates:
                    acc = acc + Field.constant(aC)
                    f_acc.append(tuple(k * e for e in ig(acc)))
                n_acc.append(tuple(k * e for e in ig(cross(P, acc))))
                for name, dF in fm.partials.items():
                    g[name].append(k * ig(dot(dF, acc))[0])
        f = add(*f_acc) if f_acc else ZERO3
        nn = add(*n_acc) if n_acc else ZERO3
        return Wrench(f, nn), {name: sp.Add(*terms) for name, terms in g.items()}

    def own_inertia(self):
        if not hasattr(self, "_inertia"):
            self._inertia = self._own_inertia()
        return self._inertia

    def _own_inertia(self):
        m, h, I6 = [], [], []
        coupling = {c.info.name: Wrench.zero() for c in self.internal}
        block = {}
        names = [c.info.name for c in self.internal]
        for sec, rows in self.kin:
            ig = sec.reg.integrate
            for fm in rows:
                P, dP, k = fm.P, fm.partials, fm.weight * sec.l
                if fm.translates:
                    m.append(k)
                    h.append(tuple(k * e for e in ig(P)))
                sq = ig(dot(P, P))[0]
                pp = ig(outer_sym(P))
                I6.append(tuple(k * e for e in (sq - pp[0], sq - pp[1], sq - pp[2], -pp[3], -pp[4], -pp[5])))
                for name, dF in dP.items():
                    f = tuple(k * e for e in ig(dF)) if fm.translates else ZERO3
                    nmom = tuple(k * e for e in ig(cross(P, dF)))
                    coupling[name] = coupling[name] + Wrench(f, nmom)
                for i, a in enumerate(names):
                    for bname in names[i:]:
                        if a in dP and bname in dP:
                            block[(a, bname)] = block.get((a, bname), ZERO) + k * ig(dot(dP[a], dP[bname]))[0]
        inertia = SpatialInertia(sp.Add(*m), add(*h) if h else ZERO3, add(*I6))
        return inertia, coupling, block

    def kinetic_energy(self, vC, wC):
        T = []
        for sec, rows in self.kin:
            for fm in rows:
                vel = cross_const(wC, fm.P) + fm.V
                if fm.translates:
                    vel = vel + Field.constant(vC)
                T.append(fm.weight * sec.l * sec.reg.integrate(dot(vel, vel))[0] / 2)
        return sp.Add(*T)

    def elastic_potential(self):
        return sp.Add(*(sec.strain_energy() for sec in self.sections))

    def generalized_forces(self):
        """``-dV/dq`` (including the stiffness change with ``eta``), Kelvin–Voigt and air damping.

        Kelvin–Voigt: ``-K_v d2V/dq dq q_dot`` over the modal coordinates (the strain-rate
        terms at fixed ``xi``). Air damping: a force ``-gamma`` times the transverse velocity of
        the centreline *relative to the collar frame* per unit length (so an undeformed beam
        turning rigidly feels none); its power ``-gamma int |v_rel,transverse|^2`` is never positive.
        """
        V = self.elastic_potential()
        p, n = self.p, self.name
        Q = {}
        modal = [c for c in self.internal if c.info.kind != "eta"]
        for c in self.internal:
            Q[c.info.name] = -sp.diff(V, c.q)
        kv = p[f"{n}.kelvin_voigt"]
        for c in modal:
            dV = sp.diff(V, c.q)
            Q[c.info.name] += -kv * sp.Add(*(sp.diff(dV, o.q) * o.qd for o in modal))
        gamma = p[f"{n}.air"]
        for sec, Vt, dVt in self.air:
            for name, dV in dVt.items():
                Q[name] += -gamma * sec.l * sec.reg.integrate(dot(dV, Vt))[0]
        return Q

    def deflections(self):
        return self._deflections

