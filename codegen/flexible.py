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

from .fields import ONE, Field, ShapeIntegrals, basis, cross_const, dot, material_derivative, mul_basis, outer_sym
from .links import LinkModel
from .spatial import SpatialInertia, Wrench
from .truncation import EPSILON
from .vectors import ZERO, ZERO3, add, cross, matTvec


class EulerBernoulli:
    """Section rotation is the slope; strain energy ``E I v''^2 / 2``."""

    name = "euler-bernoulli"

    @staticmethod
    def rotation_factor(j):
        return ("phi", j, 1)

    @staticmethod
    def curvature_factor(j):
        return ("phi", j, 2)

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
    def curvature_factor(j):
        return ("chi", j, 1)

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
        if link.stiffening == "consistent":
            x = x + self._fourth_order_foreshortening()
        y = Field({basis(0, ("phi", j, 0)): (0, cj, 0) for j, cj in v})
        z = Field({basis(0, ("phi", j, 0)): (0, 0, cj) for j, cj in w})
        self.local = x + y + z  # section frame, for the deflection outputs
        self.fields = [(rho * A, self._to_collar(self.local), True)]
        if link.rotary_inertia or link.beam == "timoshenko":
            ey = Field({ONE: (0, 1, 0)}) + Field({basis(0, theory.rotation_factor(j)): (-cj / l, 0, 0) for j, cj in v})
            ez = Field({ONE: (0, 0, 1)}) + Field({basis(0, theory.rotation_factor(j)): (-cj / l, 0, 0) for j, cj in w})
            self.fields += [(rho * Iz, self._to_collar(ey), False), (rho * Iy, self._to_collar(ez), False)]

    def _fourth_order_foreshortening(self):
        """The foreshortening's fourth-order part, ``u_4 = -1/8 int_0^x (v'^2 + w'^2)^2``, as the quadratic
        ``e_1 xi + e_2 xi^2`` with the same integral and first moment, and its exact tip value for the tip
        frame (``self.u4_tip_correction``, what the tip adds to the quadratic's value at 1).

        ``u_4`` is of fourth order, so to fourth order it enters the Lagrangian only linearly, times the
        rigid motion of the section: the collar's acceleration and gravity (``int u_4``), the turning
        of the section (``int x u_4``: its centrifugal stiffening and its share of the joint's inertia),
        the sliding (``int (1 - xi) u_4'`` and ``int xi (1 - xi) u_4'``, which integrate to the same two)
        and the tip that carries the payload and the next link (``u_4(1)``). Those three numbers are
        exact here (the distributed mass needs only the first two: the sliding terms integrate by parts to
        them), so the model is the fourth-order one, at the cost of three quadratic forms in the
        slope-pair products ``C_r`` (``v'^2 + w'^2 = (1/l^2) sum_r C_r phi_j' phi_k'``) with the shape
        integrals ``G^p_rs = int xi^p P_r P_s`` (``p = 0, 1, 2``), instead of a field with a new shape
        function per product of four modes. The map stays one map, so ``M`` stays a Gram matrix.

        The forms are named, with their rates registered for :meth:`LinkModel.dt` (``z = C.y``,
        ``y = G C``: ``z_dot = 2 C_dot.y``, ``y_dot = G C_dot``); the accelerations stay explicit.
        """
        o, b, reg, l = self.owner, self.owner.b, self.reg, self.l
        modes = sorted({j for j, _ in self.v} | {j for j, _ in self.w})
        self.u4_tip_correction = ZERO
        if not modes:
            return Field()
        pairs = [(j, k) for i, j in enumerate(modes) for k in modes[i:]]
        v, w = dict(self.v), dict(self.w)
        C = [(1 if j == k else 2) * (v.get(j, 0) * v.get(k, 0) + w.get(j, 0) * w.get(k, 0)) for j, k in pairs]
        Cd = [o.dt(c) for c in C]
        slope = lambda j: ("phi", j, 1)  # noqa: E731  (the centreline's slope, both theories)
        hint = f"{o.name}_{self.tag}_u4"
        z = []
        for p in range(3):
            G = [[reg.integral(basis(p, slope(j), slope(k), slope(m), slope(n))) for m, n in pairs] for j, k in pairs]
            y = [b.let(sp.Add(*(g * c for g, c in zip(row, C))), f"{hint}y{p}_") for row in G]
            yd = [b.let(sp.Add(*(g * c for g, c in zip(row, Cd))), f"{hint}yd{p}_") for row in G]
            for ys, yds in zip(y, yd):
                o.rate_of(ys, yds)
            zp = b.let(sp.Add(*(c * ys for c, ys in zip(C, y))), f"{hint}z{p}_")
            o.rate_of(zp, 2 * sp.Add(*(c * ys for c, ys in zip(Cd, y))))
            z.append(zp)
        kappa = -1 / (8 * l**3)
        # integral and first moment of u_4 (Q_rs = int_0^xi P_r P_s: int Q = G^0 - G^1,
        # int xi Q = (G^0 - G^2) / 2), matched by e_1 xi + e_2 xi^2; the tip value Q(1) = G^0 goes to the tip
        mean, moment = kappa * (z[0] - z[1]), kappa * (z[0] - z[2]) / 2
        e1, e2 = 18 * mean - 24 * moment, -24 * mean + 36 * moment  # int (e1 xi + e2 xi^2) = mean, int xi (...) = moment
        self.u4_tip_correction = kappa * z[0] - (e1 + e2)
        return Field({basis(1): (e1, 0, 0), basis(2): (e2, 0, 0)})

    def _to_collar(self, F):
        if not self.flip:
            return F
        return F.map(lambda c: (-c[0], -c[1], c[2]))  # Rz(pi)

    def strain_energy(self):
        """The linear bending (and shear) strain energy."""
        o, p, n = self.owner, self.owner.p, self.owner.name
        E, Iy, Iz = p[f"{n}.youngs_modulus"], p[f"{n}.Iy"], p[f"{n}.Iz"]
        kGA = p[f"{n}.shear_coefficient"] * p[f"{n}.shear_modulus"] * p[f"{n}.area"] if o.link.beam == "timoshenko" else None
        return (o.theory.strain_energy(self.reg, self.l, E, Iz, kGA, self.v)
                + o.theory.strain_energy(self.reg, self.l, E, Iy, kGA, self.w))

    def curvature_energy(self):
        """``(V4, {coordinate symbol: dV4/dq})``: the strain energy's fourth-order part, the curvature
        nonlinearity of an inextensible, torsionally rigid beam (Crespo da Silva & Glynn 1978).

        With slope ``s = v'`` (Timoshenko: the section rotation) and curvature ``k = s'`` per plane, the
        bending curvatures of the zero-twist section frame (3-2-1 angles, torsional strain zero, so the
        twist angle is ``phi = -int_0^x k_v s_w``) are, to third order,
        ``k_z = k_v + s_v^2 k_v / 2 + s_v k_v s_w k_w + k_w phi`` and ``k_y = -k_w - s_w^2 k_w / 2 + k_v phi``,
        so ``1/2 int (EIz k_z^2 + EIy k_y^2)`` gains

            1/8 int [EIz ((s_v^2)')^2 + 2 EIz (s_v^2)' (s_w^2)' + EIy ((s_w^2)')^2] + (EIz - EIy) int k_v k_w phi

        (for a round section ``1/2 EI int (s_v k_v + s_w k_w)^2``, the curvature of the space curve). In
        modal form the first part is ``1/(8 l^5)`` times a quadratic form in the pair products
        ``P_v = (a_j a_k)`` and ``P_w = (b_j b_k)`` (``j <= k``, off-diagonal pairs counted twice) with the
        symmetric matrix ``K_rs = int D_r D_s`` (``D_jk = (s_j s_k)'``, shape factor ``Djk``); the twist
        part is ``-(EIz - EIy)/l^5`` times a bilinear form in ``c_jk = a_j b_k`` with
        ``X_jk,lm = int curv_j curv_k T_lm``. Both are named and differentiated by hand (the gradient
        of ``x^T K x`` is ``2 K x``), so their cost grows with the square of the pairs, not faster.
        """
        if not self.v and not self.w:
            return sp.Integer(0), {}
        o, p, n, reg, l, b = self.owner, self.owner.p, self.owner.name, self.reg, self.l, self.owner.b
        E = p[f"{n}.youngs_modulus"]
        EIz, EIy = E * p[f"{n}.Iz"], E * p[f"{n}.Iy"]
        curv = o.theory.curvature_factor
        hint = f"{n}_{self.tag}_k"
        modes = sorted({j for j, _ in self.v} | {j for j, _ in self.w})
        pairs = [(j, k) for i, j in enumerate(modes) for k in modes[i:]]
        K = [[reg.integral(basis(0, ("D", *r), ("D", *s_))) for s_ in pairs] for r in pairs]

        def pair_products(plane):
            c = dict(plane)
            return [(c[j] * c[k] * (1 if j == k else 2)) if j in c and k in c else ZERO for j, k in pairs]

        Pv, Pw = pair_products(self.v), pair_products(self.w)
        KPv = [b.let(sp.Add(*(K[r][s_] * Pv[s_] for s_ in range(len(pairs)))), f"{hint}Pv") for r in range(len(pairs))]
        KPw = [b.let(sp.Add(*(K[r][s_] * Pw[s_] for s_ in range(len(pairs)))), f"{hint}Pw") for r in range(len(pairs))]
        # the pair products' gradients: dV/dP_v = (EIz (K P_v + K P_w)) / (4 l^5), dV/dP_w = (EIz K P_v + EIy K P_w) / (4 l^5)
        gv = [b.let(EIz * (KPv[r] + KPw[r]), f"{hint}gv") for r in range(len(pairs))]
        gw = [b.let(EIz * KPv[r] + EIy * KPw[r], f"{hint}gw") for r in range(len(pairs))]
        scale = 1 / (8 * l**5)
        V = scale * sp.Add(*(Pv[r] * (EIz * KPv[r] + 2 * EIz * KPw[r]) + Pw[r] * EIy * KPw[r] for r in range(len(pairs))))
        grad = {}
        for plane, g in ((self.v, gv), (self.w, gw)):
            P = pair_products(plane)
            for _, c in plane:
                grad[c] = 2 * scale * sp.Add(*(o.partial(P[r], c) * g[r] for r in range(len(pairs)) if P[r] != 0))
        if self.v and self.w:
            mixed = [(j, k, cj, ck) for j, cj in self.v for k, ck in self.w]
            X = {(r[:2], q[:2]): reg.integral(basis(0, curv(r[0]), curv(r[1]), ("T", q[0], q[1])))
                 for r in mixed for q in mixed}
            # Y_lm = sum_jk X_jk,lm c_jk, Z_jk = sum_lm X_jk,lm c_lm: V_t = -(EIz - EIy)/l^5 sum c_lm Y_lm
            Y = {q[:2]: b.let(sp.Add(*(X[r[:2], q[:2]] * r[2] * r[3] for r in mixed)), f"{hint}Y") for q in mixed}
            Z = {r[:2]: b.let(sp.Add(*(X[r[:2], q[:2]] * q[2] * q[3] for q in mixed)), f"{hint}Z") for r in mixed}
            k_t = -(EIz - EIy) / l**5
            V += k_t * sp.Add(*(q[2] * q[3] * Y[q[:2]] for q in mixed))
            for j, k, cj, ck in mixed:  # d(c_jk)/d(a_j) = b_k, d(c_jk)/d(b_k) = a_j
                grad[cj] = grad.get(cj, ZERO) + k_t * ck * (Y[j, k] + Z[j, k])
                grad[ck] = grad.get(ck, ZERO) + k_t * cj * (Y[j, k] + Z[j, k])
        return V, grad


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


def _dot3(c, g):
    return sp.Add(*(x * y for x, y in zip(c, g) if x != 0))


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
                    dVt = {c.info.name: Vt.map_scalars(lambda e, c=c: self.partial(e, c.qd)) for c in self.internal}
                    hint0 = f"{self.name}_{sec.tag}air"
                    self.air.append((sec, self._name(Vt, hint0 + "V"),
                                     {n: self._name(F, hint0 + "d") for n, F in dVt.items() if F.terms}))
                A0 = A.map_scalars(lambda e: e.xreplace(zero))
                # partial velocities (= partial accelerations): d(DP)/d(q_dot), which for eta is not
                # dP/d(eta) at fixed xi, because sliding also carries the material along xi
                partial = {c.info.name: V.map_scalars(lambda e, c=c: self.partial(e, c.qd)) for c in self.internal}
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
        if self.link.stiffening == "consistent":  # the tip carries u_4 exactly (the field: its moments)
            p_raw = (p_raw[0] + front.u4_tip_correction, *p_raw[1:])
        l = front.l
        s_v = sp.Add(*(c * reg.at_tip(basis(0, self.theory.rotation_factor(j))) for j, c in front.v)) / l
        s_w = sp.Add(*(c * reg.at_tip(basis(0, self.theory.rotation_factor(j))) for j, c in front.w)) / l
        tz, ty = s_v, -s_w
        tx = self._tip_twist(front) if self.link.stiffening == "consistent" else 0
        cz, sz, cy, sy = sp.cos(tz), sp.sin(tz), sp.cos(ty), sp.sin(ty)
        Rzy = ((cz * cy, -sz, cz * sy), (sz * cy, cz, sz * sy), (-sy, 0, cy))  # Rz(tz) Ry(ty)
        tzd, tyd = self.dt(tz), self.dt(ty)
        w_raw = (-sz * tyd, cz * tyd, tzd)
        if tx == 0:
            R_raw = Rzy
        else:  # Rz(tz) Ry(ty) Rx(tx)
            cx, sx = sp.cos(tx), sp.sin(tx)
            R_raw = tuple((r[0], r[1] * cx + r[2] * sx, -r[1] * sx + r[2] * cx) for r in Rzy)
            txd = self.dt(tx)
            w_raw = tuple(w + Rzy[i][0] * txd for i, w in enumerate(w_raw))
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
            v = tuple(self.partial(e, c.qd) for e in dp_raw)
            w = tuple(self.partial(e, c.qd) for e in w_raw)
            self._screws[c.info.name] = (b.vec(matTvec(self.tip_R, v), f"{c.info.name}_sv"),
                                         b.vec(matTvec(self.tip_R, w), f"{c.info.name}_sw"))
        self._deflections = {"tip_v": front.reg.evaluate_at_tip(front.local)[1],
                             "tip_w": front.reg.evaluate_at_tip(front.local)[2]}
        if len(self.sections) > 1 and self.link.tail == "flexible":
            tail = self.sections[1]
            at = tail.reg.evaluate_at_tip(tail.local)
            self._deflections.update(tail_tip_v=at[1], tail_tip_w=at[2])

    def _tip_twist(self, front):
        """The twist of the zero-torsion section frame at the tip of a beam bent in both planes,
        ``tx = -int_0^l k_v s_w dx`` (see :meth:`Section.curvature_energy`; second order)."""
        if not (front.v and front.w):
            return 0
        reg, l = front.reg, front.l
        curv, slope = self.theory.curvature_factor, self.theory.rotation_factor
        tx = sp.Add(*(cj * ck * reg.integral(basis(0, curv(j), slope(k))) for j, cj in front.v for k, ck in front.w))
        return -tx / l**2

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
                # the integrals against acc of P's and the partial fields' basis functions (and of 1)
                ones = [Field.constant((1, 1, 1))] if fm.translates else []
                against = self._against(sec, acc, [*ones, *fm.partials.values()], [P], "A0" if bias else "A")
                if fm.translates:
                    f_acc.append(tuple(k * e for e in against[ONE]))
                n_acc.append(tuple(k * e for e in add(*(cross(c, against[b1]) for b1, c in P.terms.items()))))
                for name, dF in fm.partials.items():
                    g[name].append(k * sp.Add(*(_dot3(c, against[b1]) for b1, c in dF.terms.items())))
        f = add(*f_acc) if f_acc else ZERO3
        nn = add(*n_acc) if n_acc else ZERO3
        return Wrench(f, nn), {name: sp.Add(*terms) for name, terms in g.items()}

    def _against(self, sec, F, dotted, crossed, hint):
        """``{B: int_0^1 B F dxi}`` (a 3-vector, named) for every basis function ``B`` of the fields
        ``dotted`` and ``crossed``, each component only where a dot product (or cross product) with
        those fields' coefficients needs it: a field's integral against ``F`` is then one dot (cross)
        product per basis function, and coordinates whose partial fields share basis functions share
        the work."""
        need = {}
        for G in dotted:
            for b1, c in G.terms.items():
                need.setdefault(b1, set()).update(i for i, x in enumerate(c) if x != 0)
        for G in crossed:
            for b1, c in G.terms.items():
                need.setdefault(b1, set()).update(j for i, x in enumerate(c) if x != 0 for j in range(3) if j != i)
        out = {}
        for b1 in sorted(need):
            vec = [[] for _ in range(F.dim)]
            for b2, c in F.terms.items():
                s = None
                for i, x in enumerate(c):
                    if x != 0 and i in need[b1]:
                        s = sec.reg.integral(mul_basis(b1, b2)) if s is None else s
                        vec[i].append(s * x)
            out[b1] = self.b.vec(tuple(sp.Add(*v) for v in vec), f"{self.name}_{sec.tag}_{hint}g")
        return out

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
                for i, a in enumerate(names):
                    if a not in dP:
                        continue
                    # dP[a] against the basis functions of 1, P and the partial fields from a on
                    ones = [Field.constant((1, 1, 1))] if fm.translates else []
                    against = self._against(sec, dP[a], [*ones, *(dP[o] for o in names[i:] if o in dP)], [P], "M")
                    f = tuple(k * e for e in against[ONE]) if fm.translates else ZERO3
                    nmom = tuple(k * e for e in add(*(cross(c, against[b1]) for b1, c in P.terms.items())))
                    coupling[a] = coupling[a] + Wrench(f, nmom)
                    for bname in names[i:]:
                        if bname in dP:
                            dot_ab = sp.Add(*(_dot3(c, against[b1]) for b1, c in dP[bname].terms.items()))
                            block[(a, bname)] = block.get((a, bname), ZERO) + k * dot_ab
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
        return sp.Add(*(sec.strain_energy() + self._curvature(sec)[0] for sec in self.sections))

    def _curvature(self, sec):
        """The section's curvature nonlinearity ``(V4, gradient)`` (named once), zero without
        ``stiffening = "consistent"``."""
        if self.link.stiffening != "consistent":
            return ZERO, {}
        if not hasattr(sec, "_curvature"):
            sec._curvature = sec.curvature_energy()
        return sec._curvature

    def generalized_forces(self):
        """``-dV/dq`` (including the stiffness change with ``eta``), Kelvin–Voigt and air damping.

        Kelvin–Voigt: ``-K_v d2V/dq dq q_dot`` over the modal coordinates (the strain-rate
        terms at fixed ``xi``) of the linear strain energy ``V``; the curvature nonlinearity of
        ``stiffening = "consistent"`` (:meth:`Section.curvature_energy`, differentiated by hand, its
        ``l^-5`` giving the force on ``eta``) is elastic only. Air damping: a force ``-gamma`` times the transverse velocity of
        the centreline *relative to the collar frame* per unit length (so an undeformed beam
        turning rigidly feels none); its power ``-gamma int |v_rel,transverse|^2`` is never positive.
        """
        V = sp.Add(*(sec.strain_energy() for sec in self.sections))
        p, n = self.p, self.name
        Q = {}
        modal = [c for c in self.internal if c.info.kind != "eta"]
        for c in self.internal:
            Q[c.info.name] = -self.partial(V, c.q)
        for sec in self.sections:
            V4, grad = self._curvature(sec)
            if V4 == 0:
                continue
            for c in self.internal:
                if c.info.kind == "eta":  # V4 = (...) / l^5
                    Q[c.info.name] += 5 * V4 * self.partial(sec.l, c.q) / sec.l
                elif c.q in grad:
                    Q[c.info.name] -= grad[c.q]
        kv = p[f"{n}.kelvin_voigt"]
        for c in modal:
            dV = self.partial(V, c.q)
            Q[c.info.name] += -kv * sp.Add(*(self.partial(dV, o.q) * o.qd for o in modal))
        gamma = p[f"{n}.air"]
        for sec, Vt, dVt in self.air:
            for name, dV in dVt.items():
                Q[name] += -gamma * sec.l * sec.reg.integrate(dot(dV, Vt))[0]
        return Q

    def deflections(self):
        return self._deflections

