"""Recursive Gibbs–Appell equations with 3x3 rotations.

The Gibbs function is the sum of the links' ``S_i(a_i, alpha_i, w_i)``
(:mod:`.bodies`). The accelerations of link ``i``, ``A_i = (a_i, alpha_i)`` at its
material origin, are affine in the accelerations of the coordinates, and for a
coordinate ``k`` of link ``j <= i`` the partial acceleration is the motion
screw ``s_k`` of that joint carried out to link ``i``. Hence

    dS/dq_ddot_k = sum_{i >= j} (dA_i/dq_ddot_k) . dS_i/dA_i = s_k . W_j,

with ``W_j`` the gradients ``dS_i/dA_i`` (the links' inertial wrenches)
accumulated from the last link inwards. Gravity enters as the generalised
force of ``m g`` through the same partial accelerations, which is the same as
giving the base the acceleration ``-g``. The forward recursion names the
angular velocity, angular acceleration and origin acceleration of every link,
so inverse dynamics grows linearly with the number of links.

The mass matrix ``M_kl = sum_i (dA_i/dq_ddot_k) . H_i . (dA_i/dq_ddot_l)``, with
``H_i`` the Hessian of ``S_i``, is accumulated the same way from composite
Hessians (composite rigid-body inertias), which costs O(N^2).
"""

from __future__ import annotations

import time

import sympy as sp

from appell.layout import INERTIA_KEYS, Layout

from .bodies import LinkGibbs, RigidBody
from .builder import Builder
from .chain import build_chain
from .eom import EquationsOfMotion
from .spatial import SpatialInertia, Wrench
from .symbols import Symbols
from .vectors import E_X, E_Z, ZERO, ZERO3, add, column, cross, dot, matTvec, matmul, matvec, scale


def link_gibbs(link, layout, symbols, frame):
    """The rigid bodies of a link (its mass and its payload) in its material frame."""
    p = symbols.p
    n = link.name
    bodies = []
    if layout.massive[frame.index]:
        bodies.append(
            RigidBody(
                p[f"{n}.mass"],
                (p[f"{n}.com_x"], p[f"{n}.com_y"], p[f"{n}.com_z"]),
                tuple(p[f"{n}.{k}"] for k in INERTIA_KEYS),
            )
        )
    if layout.payloads[frame.index]:
        bodies.append(
            RigidBody(p[f"{n}.payload_mass"], (frame.l0, ZERO, ZERO), tuple(p[f"{n}.payload_{k}"] for k in INERTIA_KEYS))
        )
    return LinkGibbs(bodies)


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
        self.gibbs = [link_gibbs(link, self.layout, self.s, f) for link, f in zip(spec.links, self.frames)]
        self.gravity = tuple(self.s.p[k] for k in ("gravity_x", "gravity_y", "gravity_z"))

    # -- forward recursion ---------------------------------------------------
    def velocities(self):
        """Angular velocity and origin velocity of every link, in its frame."""
        b, out = self.b, []
        w_prev, v_prev = ZERO3, ZERO3
        for f in self.frames:
            wp = matTvec(f.R, w_prev)
            w = b.vec(add(wp, scale(f.qd, E_Z)), f"{f.name}_w")
            vc = matTvec(f.R, add(v_prev, cross(w_prev, f.r)))
            ex = scale(f.eta, E_X)
            v = b.vec(add(vc, cross(w, ex), scale(f.etad, E_X)), f"{f.name}_v")
            out.append((wp, w, v))
            w_prev, v_prev = w, v
        return out

    def accelerations(self, vel, qdd_free_zero: bool, tag: str):
        """Angular and origin accelerations (gravity included as base acceleration ``-g``)."""
        b, out = self.b, []
        al_prev, a_prev, w_prev = ZERO3, scale(-1, self.gravity), ZERO3
        for f, (wp, w, _) in zip(self.frames, vel):
            qdd = f.qdd
            etadd = f.etadd
            if qdd_free_zero:
                qdd = ZERO if _is_free(f, "q") else qdd
                etadd = ZERO if _is_free(f, "eta") else etadd
            al = add(matTvec(f.R, al_prev), scale(qdd, E_Z), cross(wp, scale(f.qd, E_Z)))
            al = b.vec(al, f"{f.name}_alpha{tag}")
            ac = add(a_prev, cross(al_prev, f.r), cross(w_prev, cross(w_prev, f.r)))
            ac = matTvec(f.R, ac)
            ex = scale(f.eta, E_X)
            a = add(ac, cross(al, ex), cross(w, cross(w, ex)), scale(2, cross(w, scale(f.etad, E_X))), scale(etadd, E_X))
            a = b.vec(a, f"{f.name}_a{tag}")
            out.append((al, a))
            al_prev, a_prev, w_prev = al, a, w
        return out

    # -- backward recursion --------------------------------------------------
    def generalized_forces(self, vel, acc, tag):
        """``dS/dq_ddot_k - Q_gravity_k`` for every coordinate, in layout order."""
        b = self.b
        tau = {}
        W = Wrench.zero()
        for f, g, (_, w, _), (al, a) in reversed(list(zip(self.frames, self.gibbs, vel, acc))):
            own = Wrench.zero() if g.is_empty else g.wrench(a, al, w).named(b, f"{f.name}_S{tag}")
            W = (own + W).named(b, f"{f.name}_W{tag}")
            for c in f.coordinates:
                tau[c.info.name] = W.power(c.v, c.w)
            if f.index > 0:
                W = W.to_parent(f.R, f.child_origin)
        return tau

    def mass_matrix(self):
        """Composite-inertia accumulation of the Hessians, free coordinates only."""
        b = self.b
        composite = [None] * len(self.frames)
        Ic = SpatialInertia.zero()
        for f, g in reversed(list(zip(self.frames, self.gibbs))):
            own = SpatialInertia.zero() if g.is_empty else g.inertia
            Ic = own + Ic
            if not Ic.is_zero:
                Ic = Ic.named(b, f"{f.name}_Ic")
            composite[f.index] = Ic
            Ic = Ic.to_parent(f.R, f.child_origin) if f.index > 0 else Ic
        free = [(f, c) for f in self.frames for c in f.coordinates if c.info.is_free]
        index = {c.info.name: k for k, (_, c) in enumerate(free)}
        n = len(free)
        M = [[ZERO] * n for _ in range(n)]
        first_link = free[0][0].index if free else 0
        for f, c in free:
            l = index[c.info.name]
            F = composite[f.index].apply(c.v, c.w).named(b, f"{c.info.name}_F")
            for fr in reversed(self.frames[first_link : f.index + 1]):
                for ck in fr.coordinates:
                    k = index.get(ck.info.name)
                    if k is not None and k <= l:
                        M[k][l] = M[l][k] = b.let(F.power(ck.v, ck.w), f"M{k}_{l}")
                if fr.index > first_link:
                    F = F.to_parent(fr.R, fr.child_origin).named(b, f"{c.info.name}_F{fr.index}")
        return M

    # -- energy and points -----------------------------------------------------
    def positions(self):
        """Base-frame rotation and material origin of every link; collar and tip points."""
        b, out, points = self.b, [], []
        R0, o0 = ((1, 0, 0), (0, 1, 0), (0, 0, 1)), ZERO3
        R0 = tuple(tuple(sp.Integer(x) for x in row) for row in R0)
        for f in self.frames:
            collar = b.vec(add(o0, matvec(R0, f.r)), f"{f.name}_collar")
            R0 = b.mat(matmul(R0, f.R), f"{f.name}_R0")
            ex0 = column(R0, 0)
            o0 = b.vec(add(collar, scale(f.eta, ex0)), f"{f.name}_o0")
            tip = add(o0, scale(f.l0, ex0))
            out.append((R0, o0))
            points += [*collar, *tip]
        return out, points

    def energies(self, vel, pos):
        T, V = ZERO, ZERO
        for g, (_, w, v), (R0, o0) in zip(self.gibbs, vel, pos):
            if g.is_empty:
                continue
            I = g.inertia
            T += I.kinetic_energy(v, w)
            V -= dot(self.gravity, add(scale(I.m, o0), matvec(R0, I.h)))
        return T, V

    def derive(self) -> EquationsOfMotion:
        t0 = time.perf_counter()
        layout, s = self.layout, self.s
        vel = self.velocities()
        tau = self.generalized_forces(vel, self.accelerations(vel, False, ""), "")
        bias = self.generalized_forces(vel, self.accelerations(vel, True, "0"), "0")
        M = self.mass_matrix()
        forcing = [u - bias[n] for u, n in zip(s.u, layout.q_names)]
        pos, points = self.positions()
        T, V = self.energies(vel, pos)
        return EquationsOfMotion(
            formulation=self.formulation,
            layout=layout,
            symbols=s,
            defs=self.b.defs,
            mass_matrix=M,
            forcing=forcing,
            inverse_dynamics=[tau[n] for n in layout.effort_names],
            kinetic_energy=T,
            potential_energy=V,
            points=points,
            seconds=time.perf_counter() - t0,
        )


def _is_free(frame, kind):
    return any(c.info.kind == kind and c.info.is_free for c in frame.coordinates)


def derive(spec) -> EquationsOfMotion:
    """The Gibbs–Appell equations of motion of ``spec``."""
    return GibbsAppell(spec).derive()
