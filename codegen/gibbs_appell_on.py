"""O(N) forward dynamics from the recursive Gibbs–Appell equations (articulated bodies).

The default formulation (:mod:`.gibbs_appell`) forms ``M`` and ``f`` and the C
solves ``M q_ddot = f`` by Cholesky: O(N^2) expressions and an O(N^3) solve.
This one emits ``q_ddot`` itself by three passes over the links, with the same
kinematics, link models and Gibbs functions:

1. **outward**: velocities and the *bias* accelerations of every collar and
   tip frame, ``A0`` (free accelerations zero, prescribed ones known, gravity
   as the base acceleration ``-g``); the rest of the actual accelerations,
   ``dA = A - A0``, is linear in the free ``q_ddot``.
2. **inward**: everything outboard of link ``i``'s tip frame answers a tip
   acceleration with the inertial wrench ``W_T = I_T dA_T + p_T`` (``I_T`` the
   articulated inertia, a symmetric 6x6; ``p_T`` the articulated bias). Link
   ``i``'s internal coordinates ``y`` (prismatic and modal) move the tip,
   ``dA_T = X_T dA_C + S y`` (``S`` the tip screws), and its own mass (the
   Hessian blocks of its Gibbs function: spatial inertia ``I_own``, couplings
   ``c_k``, internal block ``H``). Their equations
   ``dS/dy_ddot + S^T W_T = Q`` read ``D y = u - U^T dA_C`` with

       D = H + S^T I_T S (+ rotor inertias),  U = c + X_T^* I_T S,
       u = Q - dS0/dy_ddot - S^T p_T,

   solved with a symbolic LDL^T of the small dense block ``D`` (one pivot
   per coordinate); then the revolute coordinate (screw ``e_z`` at the collar)
   is condensed the same way, a block of one. What is left is the link's
   articulated inertia and bias at the collar, carried to the parent's tip:
   ``I_T,parent += X^* I_C X``. Each condensation is ``I <- I - z z^T / lambda``,
   ``p <- p + z u~ / lambda``.
3. **outward**: ``dA_C = X dA_T,parent (+ e_z q_ddot)``,
   ``y = D^-1 (u - U^T dA_C)``, ``dA_T = X_T dA_C + S y``.

Every vector is named, so the rhs grows linearly with the number of links
(each link's block costs O(m^3) in its own coordinates ``m``). The joint models
(:mod:`.joints`) enter each coordinate's block: rotor inertias on its diagonal,
transmission and friction forces in its ``Q``; a flexible transmission's motor
coordinate has only its rotor inertia (the rotor's gyroscopic coupling is
neglected, as in the default), so ``q_ddot_motor = Q_motor / J``.

The other outputs (inverse dynamics, energy, points, reactions, frames, the
Jacobian) are the default formulation's; the mass matrix and the forcing are
not derived (``None``): the C computes them from the inverse dynamics
(``M e_j = tau(e_j) - tau(0)``, ``f = u - tau(0)``), so neither derivation nor
emission has an O(N^2) part.
Not covered: ``stiffening = "second-order"``, whose truncated Gibbs function is
not the one the link models state (it is applied to M and f after the
derivation); building it raises.
"""

from __future__ import annotations

import time

import sympy as sp

from appell.errors import AppellError

from .eom import EquationsOfMotion
from .gibbs_appell import GibbsAppell
from .joints import joint_terms
from .recursion import tip_rows
from .spatial import SpatialInertia, Wrench
from .vectors import ZERO, ZERO3, add, cross, dot, matTvec, matvec, scale

_IDX = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def _sym3(entries):
    """Full 3x3 rows of a symmetric matrix given as its six entries ``(xx, yy, zz, xy, xz, yz)``."""
    xx, yy, zz, xy, xz, yz = entries
    return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))


def _rot_sym(R, M):
    """Six entries of ``R M R^T`` (``M`` symmetric, full rows)."""
    MR = [matvec(M, R[j]) for j in range(3)]  # M R_j (R_j a row of R)
    return tuple(dot(R[i], MR[j]) for i, j in _IDX)


def _rot(R, M):
    """``R M R^T`` for a general 3x3 ``M`` (rows)."""
    MR = [matvec(M, R[j]) for j in range(3)]
    return tuple(tuple(dot(R[i], MR[j]) for j in range(3)) for i in range(3))


class Articulated:
    """A symmetric 6x6 inertia ``[[A, B], [B^T, C]]`` from motions ``(a, alpha)`` to wrenches
    ``(f, n)`` (moments about the frame origin), frame as :mod:`.spatial`.

    ``A`` and ``C`` are kept as their six entries, ``B`` as full rows.
    """

    def __init__(self, A, B, C):
        self.A, self.B, self.C = tuple(A), tuple(tuple(r) for r in B), tuple(C)

    @staticmethod
    def zero():
        return Articulated((ZERO,) * 6, ((ZERO,) * 3,) * 3, (ZERO,) * 6)

    @staticmethod
    def rigid(I: SpatialInertia):
        """The 6x6 of a rigid-body inertia: ``f = m a + alpha x h``, ``n = h x a + I alpha``."""
        hx, hy, hz = I.h
        B = ((ZERO, hz, -hy), (-hz, ZERO, hx), (hy, -hx, ZERO))  # -[h]x
        return Articulated((I.m, I.m, I.m, ZERO, ZERO, ZERO), B, I.I)

    @property
    def is_zero(self):
        return all(e == 0 for e in (*self.A, *self.C, *(x for r in self.B for x in r)))

    def __add__(self, o):
        return Articulated(add(self.A, o.A), tuple(add(r, s) for r, s in zip(self.B, o.B)), add(self.C, o.C))

    def apply(self, a, al) -> Wrench:
        A, C = _sym3(self.A), _sym3(self.C)
        f = add(matvec(A, a), matvec(self.B, al))
        n = add(matTvec(self.B, a), matvec(C, al))
        return Wrench(f, n)

    def column(self, k):
        """The wrench of the unit motion ``k`` (0..5: a_x .. alpha_z)."""
        e = [ZERO] * 6
        e[k] = sp.Integer(1)
        return self.apply(tuple(e[:3]), tuple(e[3:]))

    def to_parent(self, R, r):
        """``X^* I X`` for the child frame at ``(R, r)`` in the parent (``R`` rows child -> parent,
        ``r`` the child origin in the parent frame): rotate, then shift the reference point by ``r``
        (``B' = B - A [r]x``, ``C' = C + [r]x B' - B^T [r]x``)."""
        A = _sym3(_rot_sym(R, _sym3(self.A)))
        B = _rot(R, self.B)
        C = _sym3(_rot_sym(R, _sym3(self.C)))

        rx = ((ZERO, -r[2], r[1]), (r[2], ZERO, -r[0]), (-r[1], r[0], ZERO))

        def mm(P, Q):
            return tuple(tuple(sp.Add(*(P[i][k] * Q[k][j] for k in range(3) if P[i][k] != 0 and Q[k][j] != 0))
                               for j in range(3)) for i in range(3))

        Bs = tuple(tuple(B[i][j] - x for j, x in enumerate(row)) for i, row in enumerate(mm(A, rx)))
        rB = mm(rx, Bs)
        BTr = mm(tuple(tuple(B[j][i] for j in range(3)) for i in range(3)), rx)
        Cs = tuple(C[i][j] + rB[i][j] - BTr[i][j] for i, j in _IDX)
        return Articulated(tuple(A[i][j] for i, j in _IDX), Bs, Cs)

    def minus_outer(self, z: Wrench, w: Wrench):
        """``I - z w^T`` where ``w = z / lambda`` (symmetric result: only the kept entries)."""
        zz, ww = (*z.f, *z.n), (*w.f, *w.n)
        A = tuple(self.A[k] - zz[i] * ww[j] for k, (i, j) in enumerate(_IDX))
        B = tuple(tuple(self.B[i][j] - zz[i] * ww[3 + j] for j in range(3)) for i in range(3))
        C = tuple(self.C[k] - zz[3 + i] * ww[3 + j] for k, (i, j) in enumerate(_IDX))
        return Articulated(A, B, C)

    def without_alpha_z(self):
        """The inertia with row and column ``alpha_z`` zero (after condensing a revolute coordinate
        about z with no inertia of its own, they are zero exactly)."""
        A = self.A
        B = tuple((r[0], r[1], ZERO) for r in self.B)
        xx, yy, _, xy, _, _ = self.C
        return Articulated(A, B, (xx, yy, ZERO, xy, ZERO, ZERO))

    def named(self, b, hint):
        if self.is_zero:
            return self
        keys = ("xx", "yy", "zz", "xy", "xz", "yz")
        return Articulated(tuple(b.let(e, f"{hint}A{k}") for e, k in zip(self.A, keys)),
                           tuple(tuple(b.let(e, f"{hint}B{i}{j}") for j, e in enumerate(row)) for i, row in
                                 enumerate(self.B)),
                           tuple(b.let(e, f"{hint}C{k}") for e, k in zip(self.C, keys)))


def _motion_to_child(R, r, a, al):
    """A rigid frame's acceleration increment moved to a frame at ``(R, r)`` (no velocity terms)."""
    return matTvec(R, add(a, cross(al, r))), matTvec(R, al)


UNSUPPORTED = {
    "stiffening": ("second-order",),
}


def check_supported(spec):
    """Raise :class:`AppellError` naming a feature the O(N) forward dynamics does not cover."""
    for link in spec.links:
        if link.beam != "rigid" and link.stiffening in UNSUPPORTED["stiffening"]:
            raise AppellError(
                f"formulation 'gibbs-appell-on' does not cover link {link.name!r}'s stiffening = "
                f"{link.stiffening!r} (its Gibbs function is truncated after the derivation, which the O(N) "
                f"recursion does not see); use formulation='gibbs-appell' (the default), or stiffening = "
                f"'consistent' or 'exact-map'")


class GibbsAppellON(GibbsAppell):
    """The default equations plus the O(N) forward dynamics :attr:`EquationsOfMotion.accelerations`."""

    formulation = "gibbs-appell-on"

    def derive(self) -> EquationsOfMotion:
        """The default's inverse dynamics, reactions, energies and points, and the O(N) forward dynamics;
        no mass matrix and no forcing (``None``: the C gets them from the inverse dynamics), so the
        derivation, like the rhs, stays linear in N."""
        check_supported(self.spec)
        t0 = time.perf_counter()
        vel = self.velocities()
        tau = self.generalized_forces(vel, self.accelerations(vel, False), False)
        reactions = [e for W in self.reactions for e in (*W.f, *W.n)]
        pos = self.positions()
        T, V = self.energies(vel, pos)
        eom = EquationsOfMotion.assemble(
            self.formulation, self.layout, self.s, self.b, self.links, mass_matrix=None,
            inertial=tau, inertial_bias=None, origins=[(oC, oT) for _, oC, _, oT in pos],
            collar_rotations=[RC for RC, _, _, _ in pos], tip_rotations=[RT for _, _, RT, _ in pos],
            kinetic_energy=T, potential_energy=V, reactions=reactions, started=t0)
        eom.accelerations, eom.pivots = self.forward_dynamics(vel)
        eom.seconds = time.perf_counter() - t0
        return eom

    def forward_dynamics(self, vel=None):
        """``q_ddot`` of every free coordinate (layout order) and the pivots of the condensations
        (one per free coordinate, layout order): ``(accelerations, pivots)``."""
        b, s, layout = self.b, self.s, self.layout
        inertia, forces, _, _, _ = joint_terms(layout, s, self.spec)
        u = dict(zip(layout.q_names, s.u))
        Q = {n: u[n] + sp.Add(*forces.get(n, [])) for n in layout.q_names}
        for m in self.links:
            for n, e in m.generalized_forces().items():
                if n in Q:
                    Q[n] += e
        vel = self.velocities() if vel is None else vel
        acc0 = self.accelerations(vel, True)
        frames, links = self.frames, self.links
        n = len(frames)

        # -- inward: articulated inertias and biases -------------------------------------
        IT, pT = None, None  # at the tip of link i, from everything outboard (incl. its payload)
        child = None  # (I_C, p_C) of link i+1 at its collar, after condensing its coordinates
        steps = [None] * n
        pivots = {}
        for i in reversed(range(n)):
            f, m = frames[i], links[i]
            _, wC, _, wT, _ = vel[i]
            alC0, aC0, alT0, aT0 = acc0[i]
            It, pt = Articulated.zero(), Wrench.zero()
            if m.payload is not None:
                It = It + Articulated.rigid(m.payload.inertia)
                pt = pt + m.payload.wrench(aT0, alT0, wT)
            if m.tip_load is not None:
                pt = pt + m.tip_load
            if child is not None:
                cI, cp = child
                fc = frames[i + 1]
                It = It + cI.to_parent(fc.R, fc.d)
                pt = pt + cp.to_parent(fc.R, fc.d)
            It = It.named(b, f"{f.name}_IA_T")
            pt = pt.named(b, f"{f.name}_pA_T")
            own_W, g0 = m.own_gibbs(aC0, alC0, wC, True)
            I_own, coupling, block = m.own_inertia()
            RT, pp = tip_rows(m), m.tip_p()
            free = [c.info.name for c in f.coordinates if c.info.kind != "q" and c.info.is_free]
            # the internal block
            S = {k: m.tip_screw(k) for k in free}
            F = {k: It.apply(*S[k]).named(b, f"{k}_IS") for k in free}
            Ic = (Articulated.rigid(I_own) + It.to_parent(RT, pp)).named(b, f"{f.name}_IC")
            pc = (own_W + pt.to_parent(RT, pp)).named(b, f"{f.name}_pC")
            U = {k: (coupling.get(k, Wrench.zero()) + F[k].to_parent(RT, pp)).named(b, f"{k}_U") for k in free}
            D = {}
            for x, k in enumerate(free):
                for l in free[x:]:
                    h = block.get((k, l), block.get((l, k), ZERO))
                    D[(k, l)] = h + Wrench(F[l].f, F[l].n).power(*S[k]) + (inertia.get(k, ZERO) if k == l else ZERO)
            uu = {k: Q[k] - g0.get(k, ZERO) - pt.power(*S[k]) for k in free}
            # LDL^T of D, with the columns U and the right side u forward-substituted: z_k, u~_k
            L, lam, invs, z, ut = {}, {}, {}, {}, {}
            for x, k in enumerate(free):
                d = D[(k, k)] - sp.Add(*(L[(k, j)] ** 2 * lam[j] for j in free[:x]))
                lam[k] = b.let(d, f"{k}_lambda")
                inv = invs[k] = b.let(1 / lam[k], f"{k}_inv")
                pivots[k] = lam[k]
                zk = U[k]
                uk = uu[k]
                for j in free[:x]:
                    zk = zk + Wrench(scale(-L[(k, j)], z[j].f), scale(-L[(k, j)], z[j].n))
                    uk = uk - L[(k, j)] * ut[j]
                z[k] = zk.named(b, f"{k}_z")
                ut[k] = b.let(uk, f"{k}_ut")
                for l in free[x + 1:]:
                    e = D[(k, l)] - sp.Add(*(L[(l, j)] * L[(k, j)] * lam[j] for j in free[:x]))
                    L[(l, k)] = b.let(e * inv, f"{l}_L_{k}")
            winv = {}
            for k in free:
                w = Wrench(scale(invs[k], z[k].f), scale(invs[k], z[k].n)).named(b, f"{k}_w")
                winv[k] = (w, invs[k])
                Ic = Ic.minus_outer(z[k], w)
                pc = pc + Wrench(scale(ut[k], w.f), scale(ut[k], w.n))
            if free:
                Ic, pc = Ic.named(b, f"{f.name}_Ia"), pc.named(b, f"{f.name}_pa")
            # the revolute coordinate
            rq = next((c for c in f.coordinates if c.info.kind == "q" and c.info.is_free), None)
            qstep = None
            if rq is not None:
                name = rq.info.name
                zq = Ic.column(5).named(b, f"{name}_z")
                lq = b.let(zq.n[2] + inertia.get(name, ZERO), f"{name}_lambda")
                pivots[name] = lq
                inv = b.let(1 / lq, f"{name}_inv")
                uq = b.let(Q[name] - pc.n[2], f"{name}_ut")
                wq = Wrench(scale(inv, zq.f), scale(inv, zq.n)).named(b, f"{name}_w")
                Ic = Ic.minus_outer(zq, wq)
                if name not in inertia:  # I e_z - z (e_z.z) / lambda = z (1 - z_nz / lambda) = 0: drop the round-off
                    Ic = Ic.without_alpha_z()
                Ic = Ic.named(b, f"{f.name}_Iq")
                pc = (pc + Wrench(scale(uq, wq.f), scale(uq, wq.n))).named(b, f"{f.name}_pq")
                qstep = (name, zq, inv, uq)
            steps[i] = (free, S, L, z, ut, winv, qstep)
            child = (Ic, pc)

        # -- outward: accelerations ---------------------------------------------------------
        qdd = {}
        aT, alT = ZERO3, ZERO3  # acceleration increment of the parent's tip frame
        for i in range(n):
            f, m = frames[i], links[i]
            free, S, L, z, ut, winv, qstep = steps[i]
            a, al = _motion_to_child(f.R, f.d, aT, alT)
            if qstep is not None:
                name, zq, inv, uq = qstep
                qdd[name] = b.let((uq - zq.power(a, al)) * inv, f"{name}_qdd")
                al = add(al, (ZERO, ZERO, qdd[name]))
            a, al = b.vec(a, f"{f.name}_dA"), b.vec(al, f"{f.name}_dal")
            r = {k: (ut[k] - z[k].power(a, al)) * winv[k][1] for k in free}
            for x in reversed(range(len(free))):
                k = free[x]
                y = r[k] - sp.Add(*(L[(l, k)] * qdd[l] for l in free[x + 1:]))
                qdd[k] = b.let(y, f"{k}_qdd")
            RT, pp = tip_rows(m), m.tip_p()
            aT, alT = _motion_to_child(RT, pp, a, al)
            for k in free:
                v, w = S[k]
                aT, alT = add(aT, scale(qdd[k], v)), add(alT, scale(qdd[k], w))
            aT, alT = b.vec(aT, f"{f.name}_dAT"), b.vec(alT, f"{f.name}_dalT")
        # motors: their rows have the rotor inertia only
        for name in layout.q_names:
            if name not in qdd:
                J = inertia.get(name)
                if J is None:
                    raise AppellError(f"gibbs-appell-on: coordinate {name!r} has no inertia of its own; "
                                      "use formulation='gibbs-appell'")
                pivots[name] = J
                qdd[name] = b.let(Q[name] / J, f"{_c(name)}_qdd")
        return [qdd[nm] for nm in layout.q_names], [pivots[nm] for nm in layout.q_names]


def _c(name):
    return name.replace(".", "__")


def derive(spec) -> EquationsOfMotion:
    """The equations of motion of ``spec`` with the O(N) forward dynamics."""
    return GibbsAppellON(spec).derive()
