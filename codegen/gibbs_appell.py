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


from appell.layout import Layout

from .builder import Builder
from .chain import build_chain
from .eom import EquationsOfMotion
from .links import link_model
from .spatial import SpatialInertia, Wrench
from .symbols import Symbols
from .vectors import E_Z, IDENTITY, ZERO, ZERO3, add, cross, dot, matTvec, matmul, matvec, scale

SCREW_Q = (ZERO3, E_Z)  # the revolute coordinate's screw at the collar


def _tip_rows(model):
    return model.tip_R if model.tip_R is not None else IDENTITY


class GibbsAppell:
    """Derives the :class:`EquationsOfMotion` of a spec."""

    formulation = "gibbs-appell"

    def __init__(self, spec):
        self.spec = spec
        self.layout = Layout(spec)
        self.s = Symbols(self.layout)
        self.b = Builder()
        self.b.reserve(self.s.all_names())
        self.frames = build_chain(spec, self.layout, self.s, self.b)
        self.links = [link_model(link, self.layout, self.s, self.b, f) for link, f in zip(spec.links, self.frames)]
        self.gravity = tuple(self.s.p[k] for k in ("gravity_x", "gravity_y", "gravity_z"))

    # -- forward recursion ---------------------------------------------------
    def velocities(self):
        """Per link: collar ``(w, v)`` and tip ``(w, v)``, each in its own frame."""
        b, out = self.b, []
        wT, vT = ZERO3, ZERO3
        for f, m in zip(self.frames, self.links):
            wp = matTvec(f.R, wT)
            wC = b.vec(add(wp, scale(f.qd, E_Z)), f"{f.name}_w")
            vC = b.vec(matTvec(f.R, add(vT, cross(wT, f.d))), f"{f.name}_v")
            RT, p = _tip_rows(m), m.tip_p()
            wT = b.vec(matTvec(RT, add(wC, m.tip_w_rel())), f"{f.name}_wT")
            vT = b.vec(matTvec(RT, add(vC, cross(wC, p), m.tip_dp())), f"{f.name}_vT")
            out.append((wp, wC, vC, wT, vT))
        return out

    def accelerations(self, vel, bias: bool):
        """Per link: collar ``(alpha, a)`` and tip ``(alpha, a)``; gravity as base acceleration ``-g``.

        ``bias``: free coordinates' accelerations set to zero.
        """
        b, out, tag = self.b, [], "0" if bias else ""
        alT, aT, wT = ZERO3, scale(-1, self.gravity), ZERO3
        for f, m, (wp, wC, _, wT_next, _) in zip(self.frames, self.links, vel):
            qdd = ZERO if (bias and _is_free(f, "q")) else f.qdd
            alC = add(matTvec(f.R, alT), scale(qdd, E_Z), cross(wp, scale(f.qd, E_Z)))
            alC = b.vec(alC, f"{f.name}_alpha{tag}")
            aC = matTvec(f.R, add(aT, cross(alT, f.d), cross(wT, cross(wT, f.d))))
            aC = b.vec(aC, f"{f.name}_a{tag}")
            RT, p, w_rel = _tip_rows(m), m.tip_p(), m.tip_w_rel()
            alT = add(alC, m.tip_dw(bias), cross(wC, w_rel))
            alT = b.vec(matTvec(RT, alT), f"{f.name}_alphaT{tag}")
            aT = add(aC, cross(alC, p), cross(wC, cross(wC, p)), scale(2, cross(wC, m.tip_dp())), m.tip_ddp(bias))
            aT = b.vec(matTvec(RT, aT), f"{f.name}_aT{tag}")
            wT = wT_next
            out.append((alC, aC, alT, aT))
        return out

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
            WC = (own + WT.to_parent(_tip_rows(m), m.tip_p())).named(b, f"{f.name}_WC{tag}")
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
        """Composite-inertia accumulation of the Hessians, free coordinates only."""
        b = self.b
        n_links = len(self.frames)
        own = [m.own_inertia() for m in self.links]
        IC, IT = [None] * n_links, [None] * n_links
        child_IC = None
        for i in reversed(range(n_links)):
            f, m = self.frames[i], self.links[i]
            It = SpatialInertia.zero() if m.payload is None else m.payload.inertia
            if child_IC is not None and not child_IC.is_zero:
                It = It + child_IC.to_parent(self.frames[i + 1].R, self.frames[i + 1].d)
            IT[i] = It.named(b, f"{f.name}_ITc") if not It.is_zero else It
            Ic = own[i][0] + (IT[i].to_parent(_tip_rows(m), m.tip_p()) if not IT[i].is_zero else SpatialInertia.zero())
            IC[i] = Ic.named(b, f"{f.name}_ICc") if not Ic.is_zero else Ic
            child_IC = IC[i]
        free = [(f.index, c) for f in self.frames for c in f.coordinates if c.info.is_free]
        index = {n: k for k, n in enumerate(self.layout.q_names)}  # motor rows stay zero (joint layer)
        n = len(index)
        M = [[ZERO] * n for _ in range(n)]
        first = free[0][0] if free else 0

        def put(k_name, l_name, expr):
            k, l = index.get(k_name), index.get(l_name)
            if k is not None and l is not None:
                M[k][l] = M[l][k] = b.let(expr, f"M{min(k, l)}_{max(k, l)}")

        for i, c in free:
            f, m = self.frames[i], self.links[i]
            name = c.info.name
            if c.info.kind == "q":
                FC = IC[i].apply(*SCREW_Q).named(b, f"{name}_F")
                put(name, name, FC.n[2])
            else:
                sv, sw = m.tip_screw(name)
                FT = IT[i].apply(sv, sw) if not IT[i].is_zero else Wrench.zero()
                FT = FT.named(b, f"{name}_FT")
                _, coupling, block = own[i]
                for ck in f.coordinates:
                    if ck.info.kind == "q" or index.get(ck.info.name, n) > index[name]:
                        continue
                    kv, kw = m.tip_screw(ck.info.name)
                    h = block.get((ck.info.name, name), block.get((name, ck.info.name), ZERO))
                    put(ck.info.name, name, h + FT.power(kv, kw))
                FC = (coupling.get(name, Wrench.zero()) + FT.to_parent(_tip_rows(m), m.tip_p())).named(b, f"{name}_F")
                if f.coordinates[0].info.kind == "q":
                    put(f.coordinates[0].info.name, name, FC.n[2])
            for j in range(i - 1, first - 1, -1):
                fj, mj = self.frames[j], self.links[j]
                FT = FC.to_parent(self.frames[j + 1].R, self.frames[j + 1].d).named(b, f"{name}_FT{j}")
                for ck in fj.coordinates:
                    if ck.info.kind != "q":
                        kv, kw = mj.tip_screw(ck.info.name)
                        put(ck.info.name, name, FT.power(kv, kw))
                FC = FT.to_parent(_tip_rows(mj), mj.tip_p()).named(b, f"{name}_F{j}")
                if fj.coordinates and fj.coordinates[0].info.kind == "q":
                    put(fj.coordinates[0].info.name, name, FC.n[2])
        return M

    # -- energy and points -----------------------------------------------------
    def positions(self):
        """Base-frame rotation and origin of every collar and tip frame."""
        b, out = self.b, []
        R0, o0 = IDENTITY, ZERO3
        for f, m in zip(self.frames, self.links):
            oC = b.vec(add(o0, matvec(R0, f.d)), f"{f.name}_collar")
            RC = b.mat(matmul(R0, f.R), f"{f.name}_R0")
            oT = b.vec(add(oC, matvec(RC, m.tip_p())), f"{f.name}_tip")
            RT = RC if m.tip_R is None else b.mat(matmul(RC, m.tip_R), f"{f.name}_RT0")
            out.append((RC, oC, RT, oT))
            R0, o0 = RT, oT
        return out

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
        layout, s = self.layout, self.s
        vel = self.velocities()
        tau = self.generalized_forces(vel, self.accelerations(vel, False), False)
        reactions = [e for W in self.reactions for e in (*W.f, *W.n)]
        bias = self.generalized_forces(vel, self.accelerations(vel, True), True)
        Q = {}
        for m in self.links:
            Q.update(m.generalized_forces())
        M = self.mass_matrix()
        forcing = [u - bias.get(n, ZERO) + Q.get(n, ZERO) for u, n in zip(s.u, layout.q_names)]
        inverse = [tau.get(n, ZERO) - Q.get(n, ZERO) for n in layout.effort_names]
        pos = self.positions()
        T, V = self.energies(vel, pos)
        points = []
        for RC, oC, RT, oT in pos:
            points += [*oC, *oT]
        deflections = []
        for m in self.links:
            deflections += list(m.deflections().values())
        return EquationsOfMotion(
            formulation=self.formulation,
            layout=layout,
            symbols=s,
            defs=self.b.defs,
            mass_matrix=M,
            forcing=forcing,
            inverse_dynamics=inverse,
            kinetic_energy=T,
            potential_energy=V,
            points=points + deflections,
            reactions=reactions,
            seconds=time.perf_counter() - t0,
        )


def _is_free(frame, kind):
    return any(c.info.kind == kind and c.info.is_free for c in frame.coordinates)


def derive(spec) -> EquationsOfMotion:
    """The Gibbs–Appell equations of motion of ``spec``."""
    return GibbsAppell(spec).derive()
