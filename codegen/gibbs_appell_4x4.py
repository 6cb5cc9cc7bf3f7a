"""Recursive Gibbs–Appell equations with 4x4 homogeneous transforms (for comparison).

This is the formulation that Korayem & Dehkordi (2017) say the 3x3 one
(:mod:`.gibbs_appell`) beats: the recursive Lagrangian of Hollerbach (1980) and
Book (1984), written as Gibbs–Appell equations. It returns the same
:class:`EquationsOfMotion`, so the two can be compared operation by operation.

Kinematics (all 4x4, base frame on the left)
    Every link has two frames, the collar ``C_i`` and the tip ``T_i``, placed by
    homogeneous matrices ``T = [[R, p], [0, 1]]`` (base <- frame) that are built
    recursively from the joint transform ``A_C,i = [[R_off Rz(q), d], [0, 1]]``
    (tip of link i-1 -> collar) and the link transform ``A_T,i = [[R_T, p_T],
    [0, 1]]`` (collar -> tip, from the link model)::

        T_C = T_T' A_C                                   T_T = T_C A_T
        Td_C = (Td_T' A_C) + T_C Q qd                    Td_T = Td_C A_T + T_C Ad_T
        Tdd_C = Tdd_T' A_C + 2 (Td_T' A_C) Q qd          Tdd_T = Tdd_C A_T + 2 Td_C Ad_T + T_C Add_T
                + T_C (Q qdd + Q^2 qd^2)

    with the revolute derivative operator ``Q`` (Uicker's ``dA/dq = A Q``) and
    ``Ad_T = [[w^ R_T, p_T'], [0, 0]]``, ``Add_T = [[(dw^ + w^ w^) R_T, p_T''], [0, 0]]``
    from the link's relative tip motion. Gravity is the base acceleration:
    ``Tdd_0 = [[0, -g], [0, 0]]``. A mass point fixed in a frame at ``r = (r, 1)``
    accelerates at ``Tdd r``. Every entry of every ``T``, ``Td``, ``Tdd`` is an
    intermediate symbol (Builder), link by link.

Gibbs function and inverse dynamics (4x4)
    A rigid body fixed in a frame has ``S = 1/2 tr(Tdd J Tdd^T)`` with the 4x4
    pseudo-inertia ``J = int r r^T dm``. The partial acceleration of a
    coordinate ``k`` of frame ``j`` at any outboard frame ``i`` is
    ``dTdd_i/dqdd_k = dT_i/dq_k = T_j Delta_k A_j+1 ... A_i`` (``Delta`` the
    derivative operator, so ``Y_k = dT_j/dq_k`` is one matrix per coordinate), hence

        dS/dqdd_k = tr(Y_k D_j),     D_j = J_j Tdd_j^T + A_j+1 D_j+1,

    Hollerbach's backward recursion (O(N), not the O(N^4) sum of Uicker and
    Kahn). A rigid link's body (fixed relative to its tip frame) and every payload
    are pseudo-inertias in their tip frames. The bias forces are the same
    recursion with the free accelerations set to zero.

Mass matrix (4x4)
    ``M_kl = d2S/dqdd_k dqdd_l = sum_i tr(dT_i/dq_k J_i dT_i/dq_l^T)``: the Hessian
    of each body's ``S`` is ``J`` between the partials. Summing over the bodies
    outboard of coordinate ``l``'s frame gives the composite pseudo-inertias
    ``Jc_j = J_j + A_j+1 Jc_j+1 A_j+1^T`` (10 entries each, it is symmetric), and
    column ``l`` is ``M_kl = tr(Y_k D_j)`` with ``D = Jc Y_l^T`` at ``l``'s frame
    carried inwards by ``D_j-1 = A_j D_j``: O(N^2).

Shared with the 3x3 formulation (not 4x4)
    * the chain (:mod:`.chain`: offsets, ``R_off Rz(q)``) and the link models'
      tip transforms ``R_T, p_T`` and their rates (:mod:`.links`, :mod:`.flexible`);
    * a flexible link's own mass (beam sections): its Gibbs function is the link
      model's (``own_gibbs``, ``own_inertia``, ``kinetic_energy``), fed with the
      collar motion extracted from the matrices, ``w^ = R^T Rd``,
      ``alpha^ = R^T Rdd - w^ w^`` (three entries each), ``a_C = R^T pdd``,
      ``v_C = R^T pd``. Its inertial wrench ``(f, n)`` about the collar goes back into
      the 4x4 recursion as ``D = [[-1/2 n^ R^T, 0], [(R f)^T, 0]]`` (the matrix
      whose trace with any ``T_C Delta`` is ``f.v + n.w``); its Hessian at the collar
      becomes the pseudo-inertia ``[[tr(I)/2 1 - I, h], [h^T, m]]``, and its coupling
      wrenches go in as ``D`` the same way. Its payload is 4x4 as above;
    * elastic, damping and gravity-free generalised forces of the links
      (``generalized_forces``), strain energy, and the tip deflections.
"""

from __future__ import annotations

import time

import sympy as sp

from .eom import EquationsOfMotion
from .links import RigidLink
from .recursion import Mechanism, is_free
from .vectors import IDENTITY, ZERO, ZERO3, scale

ONE = sp.Integer(1)
HALF = sp.Rational(1, 2)
Z4 = tuple((ZERO,) * 4 for _ in range(4))


# -- 4x4 algebra on tuples ---------------------------------------------------------------
def mm(A, B):
    """``A @ B`` (any conforming tuple matrices; sympy drops the 0 and 1 products)."""
    k, m = len(B), len(B[0])
    return tuple(tuple(sp.Add(*(row[c] * B[c][j] for c in range(k))) for j in range(m)) for row in A)


def mT(A):
    return tuple(zip(*A))


def madd(*Ms):
    return tuple(tuple(sp.Add(*xs) for xs in zip(*rows)) for rows in zip(*Ms))


def mscale(k, A):
    return tuple(tuple(k * x for x in row) for row in A)


def trace_mm(A, B):
    """``tr(A @ B)``."""
    return sp.Add(*(A[i][j] * B[j][i] for i in range(len(A)) for j in range(len(B))))


def is_zero(A):
    return all(x == 0 for row in A for x in row)


def homogeneous(R, p):
    """``[[R, p], [0, 1]]`` from the rows of ``R``."""
    return tuple(tuple(R[i]) + (p[i],) for i in range(3)) + ((ZERO, ZERO, ZERO, ONE),)


def hat(w):
    return ((ZERO, -w[2], w[1]), (w[2], ZERO, -w[0]), (-w[1], w[0], ZERO))


def twist(v, w):
    """The derivative operator ``[[w^, v], [0, 0]]`` of a motion screw (frame coordinates)."""
    return homogeneous(hat(w), v)[:3] + ((ZERO,) * 4,)


Q_REV = twist(ZERO3, (ZERO, ZERO, ONE))  # revolute about z
Q_REV2 = mm(Q_REV, Q_REV)


def name4(b, A, hint):
    return tuple(tuple(b.let(A[i][j], f"{hint}{i + 1}{j + 1}") for j in range(len(A[0]))) for i in range(len(A)))


def name_sym(b, A, hint):
    """Name the upper triangle of a symmetric matrix and mirror it."""
    n = len(A)
    up = {(i, j): b.let(A[i][j], f"{hint}{i + 1}{j + 1}") for i in range(n) for j in range(i, n)}
    return tuple(tuple(up[min(i, j), max(i, j)] for j in range(n)) for i in range(n))


def sandwich(A, J):
    """``A J A^T`` for symmetric ``J``: the 10 independent entries, mirrored."""
    B = mm(A, J)
    n = len(A)
    up = {(i, j): sp.Add(*(B[i][c] * A[j][c] for c in range(n))) for i in range(n) for j in range(i, n)}
    return tuple(tuple(up[min(i, j), max(i, j)] for j in range(n)) for i in range(n))


def pseudo_inertia(m, h, second):
    """``[[int r r^T, h], [h^T, m]]`` from the mass, first moment and second-moment rows."""
    return tuple(tuple(second[i]) + (h[i],) for i in range(3)) + (tuple(h) + (m,),)


def body_pseudo_inertia(body, origin):
    """Pseudo-inertia of a :class:`RigidBody` (link frame data) about ``origin`` of the link frame."""
    ixx, iyy, izz, ixy, ixz, iyz = body.J
    I = ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
    half_tr = (ixx + iyy + izz) / 2
    r = tuple(c - o for c, o in zip(body.c, origin))
    m = body.m
    second = tuple(tuple((half_tr if i == j else ZERO) - I[i][j] + m * r[i] * r[j] for j in range(3)) for i in range(3))
    return pseudo_inertia(m, scale(m, r), second)


def spatial_pseudo_inertia(I):
    """Pseudo-inertia of a :class:`SpatialInertia` (``I`` about the origin): ``tr(I)/2 1 - I``."""
    M = I.matrix()
    half_tr = (M[0][0] + M[1][1] + M[2][2]) / 2
    second = tuple(tuple((half_tr if i == j else ZERO) - M[i][j] for j in range(3)) for i in range(3))
    return pseudo_inertia(I.m, I.h, second)


def wrench_D(W, R):
    """``[[-1/2 n^ R^T, 0], [(R f)^T, 0]]``: the 4x4 form of a wrench about a frame (its coordinates)."""
    top = mm(hat(scale(-HALF, W.n)), mT(R))
    f = tuple(sp.Add(*(R[i][j] * W.f[j] for j in range(3))) for i in range(3))
    return tuple(tuple(top[i]) + (ZERO,) for i in range(3)) + (f + (ZERO,),)


def rotation(T):
    return tuple(tuple(T[i][:3]) for i in range(3))


def translation(T):
    return tuple(T[i][3] for i in range(3))


class GibbsAppell4x4(Mechanism):
    """Derives the :class:`EquationsOfMotion` of a spec with 4x4 transforms."""

    formulation = "gibbs-appell-4x4"

    def __init__(self, spec):
        super().__init__(spec)
        b = self.b
        self.rigid = [isinstance(m, RigidLink) for m in self.links]
        self.A_C = [homogeneous(f.R, f.d) for f in self.frames]
        self.A_T, self.J_T = [], []
        for f, m, rigid in zip(self.frames, self.links, self.rigid):
            RT = m.tip_R if m.tip_R is not None else IDENTITY
            self.A_T.append(homogeneous(RT, m.tip_p()))
            J = Z4
            if rigid:  # the body is fixed relative to the tip frame, which sits at (l0, 0, 0) from it
                for body in m.gibbs.bodies:
                    J = madd(J, body_pseudo_inertia(body, (f.l0, ZERO, ZERO)))
            if m.payload is not None:
                for body in m.payload.bodies:
                    J = madd(J, body_pseudo_inertia(body, ZERO3))
            self.J_T.append(J if is_zero(J) else name_sym(b, J, f"{f.name}_J"))
        self.Ad_T, self.Add_T, self.Add0_T = [], [], []
        for f, m, rigid, A in zip(self.frames, self.links, self.rigid, self.A_T):
            RT, w = rotation(A), m.tip_w_rel()
            wR = mm(hat(w), RT)
            if not rigid:
                wR = name4(b, wR, f"{f.name}_wRT")
            Ad = name4(b, homogeneous(wR, m.tip_dp())[:3] + ((ZERO,) * 4,), f"{f.name}_AdT")
            self.Ad_T.append(Ad)
            for bias, out in ((False, self.Add_T), (True, self.Add0_T)):
                rot = madd(mm(hat(m.tip_dw(bias)), RT), mm(hat(w), wR))
                out.append(name4(b, homogeneous(rot, m.tip_ddp(bias))[:3] + ((ZERO,) * 4,),
                                 f"{f.name}_AddT{'0' if bias else ''}"))

    # -- forward recursion -------------------------------------------------------
    def placements(self):
        """Per link: ``(T_C, T_T)``, base <- frame."""
        b, out, T = self.b, [], homogeneous(IDENTITY, ZERO3)
        for f, AC, AT in zip(self.frames, self.A_C, self.A_T):
            TC = name4(b, mm(T, AC), f"{f.name}_TC")
            T = name4(b, mm(TC, AT), f"{f.name}_TT")
            out.append((TC, T))
        return out

    def velocities(self, pos):
        """Per link: ``(Td_T' A_C, Td_C, Td_T)``."""
        b, out, Td = self.b, [], Z4
        for f, AC, AT, AdT, (TC, _) in zip(self.frames, self.A_C, self.A_T, self.Ad_T, pos):
            P = name4(b, mm(Td, AC), f"{f.name}_TdA")
            TdC = P if f.q == 0 else madd(P, mscale(f.qd, mm(TC, Q_REV)))
            TdC = name4(b, TdC, f"{f.name}_TdC")
            Td = name4(b, madd(mm(TdC, AT), mm(TC, AdT)), f"{f.name}_TdT")
            out.append((P, TdC, Td))
        return out

    def accelerations(self, pos, vel, bias: bool):
        """Per link: ``(Tdd_C, Tdd_T)``; gravity as the base acceleration ``-g``.

        ``bias``: free coordinates' accelerations set to zero.
        """
        b, out, tag = self.b, [], "0" if bias else ""
        Tdd = tuple((ZERO, ZERO, ZERO, -g) for g in self.gravity) + ((ZERO,) * 4,)
        for i, (f, AC, AT) in enumerate(zip(self.frames, self.A_C, self.A_T)):
            (TC, _), (P, TdC, _) = pos[i], vel[i]
            AdT, AddT = self.Ad_T[i], (self.Add0_T if bias else self.Add_T)[i]
            TddC = mm(Tdd, AC)
            if f.q != 0:
                qdd = ZERO if (bias and is_free(f, "q")) else f.qdd
                TddC = madd(TddC, mscale(2 * f.qd, mm(P, Q_REV)),
                            mm(TC, madd(mscale(qdd, Q_REV), mscale(f.qd**2, Q_REV2))))
            TddC = name4(b, TddC, f"{f.name}_TddC{tag}")
            Tdd = madd(mm(TddC, AT), mscale(2, mm(TdC, AdT)), mm(TC, AddT))
            Tdd = name4(b, Tdd, f"{f.name}_TddT{tag}")
            out.append((TddC, Tdd))
        return out

    def partials(self, pos):
        """``Y_k = dT/dq_k`` (base frame) of every coordinate, at its frame (collar or tip)."""
        b, Y = self.b, {}
        for f, m, (TC, TT) in zip(self.frames, self.links, pos):
            for c in f.coordinates:
                if c.info.kind == "q":
                    Y[c.info.name] = mm(TC, Q_REV)
                else:
                    Y[c.info.name] = name4(b, mm(TT, twist(*m.tip_screw(c.info.name))), f"{c.info.name}_Y")
        return Y

    @staticmethod
    def _rel(R, X, i, j):
        """``(R^T X)_ij``."""
        return sp.Add(*(R[c][i] * X[c][j] for c in range(3)))

    def collar_velocity(self, T, Td):
        """``(w, v)`` of a frame in its own coordinates, read off the matrices: ``w^ = R^T Rd``."""
        R, Rd, rel = rotation(T), rotation(Td), self._rel
        w = (rel(R, Rd, 2, 1), rel(R, Rd, 0, 2), rel(R, Rd, 1, 0))
        v = tuple(sp.Add(*(R[c][i] * Td[c][3] for c in range(3))) for i in range(3))
        return w, v

    def collar_acceleration(self, T, Tdd, w):
        """``(alpha, a)`` of a frame in its own coordinates: ``alpha^ = R^T Rdd - w^ w^``."""
        R, Rdd, rel = rotation(T), rotation(Tdd), self._rel
        al = (rel(R, Rdd, 2, 1) - w[2] * w[1], rel(R, Rdd, 0, 2) - w[0] * w[2], rel(R, Rdd, 1, 0) - w[1] * w[0])
        a = tuple(sp.Add(*(R[c][i] * Tdd[c][3] for c in range(3))) for i in range(3))
        return al, a

    def flexible_motion(self, pos, vel):
        """Named collar angular velocity and velocity of every flexible link (else None)."""
        out = []
        for f, rigid, (TC, _), (_, TdC, _) in zip(self.frames, self.rigid, pos, vel):
            if rigid:
                out.append(None)
                continue
            w, v = self.collar_velocity(TC, TdC)
            out.append((self.b.vec(w, f"{f.name}_w"), self.b.vec(v, f"{f.name}_v")))
        return out

    # -- backward recursion ------------------------------------------------------
    def generalized_forces(self, pos, fvel, acc, Y, bias: bool):
        """``dS/dq_ddot_k`` including gravity (elastic forces not included)."""
        b, tag = self.b, "0" if bias else ""
        tau, D_child = {}, None
        for i in reversed(range(len(self.frames))):
            f, m, AT = self.frames[i], self.links[i], self.A_T[i]
            (TC, _), (TddC, TddT) = pos[i], acc[i]
            terms = []
            if not is_zero(self.J_T[i]):
                terms.append(mm(self.J_T[i], mT(TddT)))
            if D_child is not None and not is_zero(D_child):
                terms.append(mm(self.A_C[i + 1], D_child))
            if m.tip_load is not None:  # the applied wrench, negated, at the tip frame
                terms.append(wrench_D(m.tip_load, rotation(pos[i][1])))
            DT = name4(b, madd(*terms), f"{f.name}_DT{tag}") if terms else Z4
            DC = mm(AT, DT)
            g = {}
            if not self.rigid[i]:
                wC, _ = fvel[i]
                alC, aC = self.collar_acceleration(TC, TddC, wC)
                alC, aC = b.vec(alC, f"{f.name}_alpha{tag}"), b.vec(aC, f"{f.name}_a{tag}")
                own, g = m.own_gibbs(aC, alC, wC, bias)
                DC = madd(DC, wrench_D(own, rotation(TC)))
            DC = name4(b, DC, f"{f.name}_DC{tag}")
            for c in f.coordinates:
                n = c.info.name
                tau[n] = trace_mm(Y[n], DC if c.info.kind == "q" else DT) + g.get(n, ZERO)
            D_child = DC
        return tau

    def mass_matrix(self, pos, Y):
        """Composite pseudo-inertias and one inward sweep per free column, free coordinates only."""
        b, n_links = self.b, len(self.frames)
        JT, JC = [None] * n_links, [None] * n_links
        own = [None if rigid else m.own_inertia() for m, rigid in zip(self.links, self.rigid)]
        child = None
        for i in reversed(range(n_links)):
            f = self.frames[i]
            J = self.J_T[i]
            if child is not None and not is_zero(child):
                J = madd(J, sandwich(self.A_C[i + 1], child))
            JT[i] = name_sym(b, J, f"{f.name}_JcT")
            Jc = Z4 if is_zero(JT[i]) else sandwich(self.A_T[i], JT[i])
            if own[i] is not None:
                Jc = madd(Jc, spatial_pseudo_inertia(own[i][0]))
            JC[i] = child = name_sym(b, Jc, f"{f.name}_JcC")
        free = [(f.index, c) for f in self.frames for c in f.coordinates if c.info.is_free]
        index = {n: k for k, n in enumerate(self.layout.q_names)}  # motor rows stay zero (joint layer)
        n = len(index)
        M = [[ZERO] * n for _ in range(n)]
        first = free[0][0] if free else 0

        def put(k_name, l_name, expr):
            k, l = index.get(k_name), index.get(l_name)
            if k is not None and l is not None:
                M[k][l] = M[l][k] = b.let(expr, f"M{min(k, l)}_{max(k, l)}")

        def revolute(frame):
            return frame.coordinates[0] if frame.coordinates and frame.coordinates[0].info.kind == "q" else None

        for i, c in free:
            f, name = self.frames[i], c.info.name
            if c.info.kind == "q":
                D = name4(b, mm(JC[i], mT(Y[name])), f"{name}_D")
                put(name, name, trace_mm(Y[name], D))
            else:
                D = name4(b, mm(JT[i], mT(Y[name])), f"{name}_DT")
                block = own[i][2] if own[i] is not None else {}
                for ck in f.coordinates:
                    if ck.info.kind == "q" or index.get(ck.info.name, n) > index[name]:
                        continue
                    h = block.get((ck.info.name, name), block.get((name, ck.info.name), ZERO))
                    put(ck.info.name, name, h + trace_mm(Y[ck.info.name], D))
                D = mm(self.A_T[i], D)
                if own[i] is not None and name in own[i][1]:
                    D = madd(D, wrench_D(own[i][1][name], rotation(pos[i][0])))
                D = name4(b, D, f"{name}_D")
                if revolute(f) is not None:
                    put(revolute(f).info.name, name, trace_mm(Y[revolute(f).info.name], D))
            for j in range(i - 1, first - 1, -1):
                fj = self.frames[j]
                D = name4(b, mm(self.A_C[j + 1], D), f"{name}_DT{j}")
                for ck in fj.coordinates:
                    if ck.info.kind != "q":
                        put(ck.info.name, name, trace_mm(Y[ck.info.name], D))
                D = name4(b, mm(self.A_T[j], D), f"{name}_D{j}")
                if revolute(fj) is not None:
                    put(revolute(fj).info.name, name, trace_mm(Y[revolute(fj).info.name], D))
        return M

    # -- energy and points -------------------------------------------------------
    def energies(self, pos, vel, fvel):
        T, V = ZERO, ZERO
        gbar = (*self.gravity, ZERO)
        for i, m in enumerate(self.links):
            (TC, TT), (_, _, TdT), J = pos[i], vel[i], self.J_T[i]
            if not is_zero(J):
                K = mm(TdT, J)
                T += sp.Add(*(K[a][c] * TdT[a][c] for a in range(3) for c in range(4))) / 2
                V -= sp.Add(*(gbar[a] * TT[a][c] * J[c][3] for a in range(3) for c in range(4)))
            if not self.rigid[i]:
                wC, vC = fvel[i]
                T += m.kinetic_energy(vC, wC)
                I = m.own_inertia()[0]
                V -= sp.Add(*(gbar[a] * sp.Add(*(TC[a][c] * x for c, x in enumerate((*I.h, I.m))))
                              for a in range(3)))
            V += m.elastic_potential()
        return T, V

    def derive(self) -> EquationsOfMotion:
        t0 = time.perf_counter()
        pos = self.placements()
        vel = self.velocities(pos)
        fvel = self.flexible_motion(pos, vel)
        Y = self.partials(pos)
        tau = self.generalized_forces(pos, fvel, self.accelerations(pos, vel, False), Y, False)
        bias = self.generalized_forces(pos, fvel, self.accelerations(pos, vel, True), Y, True)
        T, V = self.energies(pos, vel, fvel)
        return EquationsOfMotion.assemble(
            self.formulation, self.layout, self.s, self.b, self.links, mass_matrix=self.mass_matrix(pos, Y),
            inertial=tau, inertial_bias=bias, origins=[(translation(TC), translation(TT)) for TC, TT in pos],
            collar_rotations=[[row[:3] for row in TC[:3]] for TC, _ in pos],
            tip_rotations=[[row[:3] for row in TT[:3]] for _, TT in pos],
            kinetic_energy=T, potential_energy=V, started=t0)


def derive(spec) -> EquationsOfMotion:
    """The Gibbs–Appell equations of motion of ``spec``, with 4x4 homogeneous transforms."""
    return GibbsAppell4x4(spec).derive()


__all__ = ["GibbsAppell4x4", "derive"]
