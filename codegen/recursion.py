"""The 3x3 recursions that Gibbs–Appell and Newton–Euler share.

Both formulations move the same frames: the forward recursion of angular
velocity, angular acceleration and origin acceleration of every collar and tip
frame (gravity as the base acceleration ``-g``), the base-frame placements,
and the composite-inertia pass that turns each link's spatial inertia into the
mass matrix. They differ in where a link's inertial wrench and spatial inertia
come from (the Hessian of its Gibbs function, or Newton's and Euler's
equations of its bodies), which the callers pass in.

Every vector is named in the builder ``b``, so the cost stays linear in N for
velocities, accelerations and inverse dynamics, and quadratic for the mass
matrix.
"""

from __future__ import annotations

from appell.layout import Layout

from .builder import Builder
from .chain import build_chain
from .links import link_model
from .spatial import SpatialInertia, Wrench
from .symbols import Symbols
from .vectors import (
    E_Z,
    IDENTITY,
    ZERO,
    ZERO3,
    add,
    cross,
    matmul,
    matTvec,
    matvec,
    scale,
)

SCREW_Q = (ZERO3, E_Z)  # the revolute coordinate's motion screw at its collar, collar frame


class Mechanism:
    """What every formulation starts from: the layout, the input symbols, a builder with them
    reserved, the joint chain, the link models and the gravity parameters."""

    def __init__(self, spec):
        self.spec = spec
        self.layout = Layout(spec)
        self.s = Symbols(self.layout)
        self.b = Builder()
        self.b.reserve(self.s.all_names())
        self.frames = build_chain(spec, self.layout, self.s, self.b)
        self.links = [link_model(link, self.layout, self.s, self.b, f) for link, f in zip(spec.links, self.frames)]
        self.gravity = tuple(self.s.p[k] for k in ("gravity_x", "gravity_y", "gravity_z"))


class Recursive3x3(Mechanism):
    """A mechanism moved by the 3x3 recursions below (Gibbs–Appell and Newton–Euler)."""

    def velocities(self):
        return velocities(self.frames, self.links, self.b)

    def accelerations(self, vel, bias: bool):
        return accelerations(self.frames, self.links, self.b, self.gravity, vel, bias)

    def positions(self):
        return positions(self.frames, self.links, self.b)


def tip_rows(model):
    """Rows of the rotation tip -> collar of a link model (identity when it has none)."""
    return model.tip_R if model.tip_R is not None else IDENTITY


def is_free(frame, kind):
    return any(c.info.kind == kind and c.info.is_free for c in frame.coordinates)


def velocities(frames, links, b):
    """Per link ``(w_parent, w_C, v_C, w_T, v_T)``: collar and tip, each in its own frame."""
    out = []
    wT, vT = ZERO3, ZERO3
    for f, m in zip(frames, links):
        wp = matTvec(f.R, wT)
        wC = b.vec(add(wp, scale(f.qd, E_Z)), f"{f.name}_w")
        vC = b.vec(matTvec(f.R, add(vT, cross(wT, f.d))), f"{f.name}_v")
        RT, p = tip_rows(m), m.tip_p()
        wT = b.vec(matTvec(RT, add(wC, m.tip_w_rel())), f"{f.name}_wT")
        vT = b.vec(matTvec(RT, add(vC, cross(wC, p), m.tip_dp())), f"{f.name}_vT")
        out.append((wp, wC, vC, wT, vT))
    return out


def accelerations(frames, links, b, gravity, vel, bias: bool):
    """Per link collar ``(alpha, a)`` and tip ``(alpha, a)``; the base accelerates at ``-gravity``.

    ``bias``: the free coordinates' accelerations are zero.
    """
    out, tag = [], "0" if bias else ""
    alT, aT, wT = ZERO3, scale(-1, gravity), ZERO3
    for f, m, (wp, wC, _, wT_next, _) in zip(frames, links, vel):
        qdd = ZERO if (bias and is_free(f, "q")) else f.qdd
        alC = b.vec(add(matTvec(f.R, alT), scale(qdd, E_Z), cross(wp, scale(f.qd, E_Z))), f"{f.name}_alpha{tag}")
        aC = b.vec(matTvec(f.R, add(aT, cross(alT, f.d), cross(wT, cross(wT, f.d)))), f"{f.name}_a{tag}")
        RT, p, w_rel = tip_rows(m), m.tip_p(), m.tip_w_rel()
        alT = b.vec(matTvec(RT, add(alC, m.tip_dw(bias), cross(wC, w_rel))), f"{f.name}_alphaT{tag}")
        aT = add(aC, cross(alC, p), cross(wC, cross(wC, p)), scale(2, cross(wC, m.tip_dp())), m.tip_ddp(bias))
        aT = b.vec(matTvec(RT, aT), f"{f.name}_aT{tag}")
        wT = wT_next
        out.append((alC, aC, alT, aT))
    return out


def positions(frames, links, b):
    """Base-frame rotation and origin of every collar and tip frame: ``(R_C, o_C, R_T, o_T)``."""
    out = []
    R0, o0 = IDENTITY, ZERO3
    for f, m in zip(frames, links):
        oC = b.vec(add(o0, matvec(R0, f.d)), f"{f.name}_collar")
        RC = b.mat(matmul(R0, f.R), f"{f.name}_R0")
        oT = b.vec(add(oC, matvec(RC, m.tip_p())), f"{f.name}_tip")
        RT = RC if m.tip_R is None else b.mat(matmul(RC, m.tip_R), f"{f.name}_RT0")
        out.append((RC, oC, RT, oT))
        R0, o0 = RT, oT
    return out


class MassMatrix:
    """An ``nq x nq`` matrix over ``layout.q_names`` filled symmetrically; motor rows stay zero
    (the joint layer adds them)."""

    def __init__(self, frames, layout, b):
        self.b = b
        self.free = [(f.index, c) for f in frames for c in f.coordinates if c.info.is_free]
        self.index = {n: k for k, n in enumerate(layout.q_names)}
        self.n = len(self.index)
        self.M = [[ZERO] * self.n for _ in range(self.n)]
        self.first = self.free[0][0] if self.free else 0

    def put(self, k_name, l_name, expr):
        k, l = self.index.get(k_name), self.index.get(l_name)
        if k is not None and l is not None:
            self.M[k][l] = self.M[l][k] = self.b.let(expr, f"M{min(k, l)}_{max(k, l)}")

    def before(self, k_name, l_name):
        """True if coordinate ``k_name`` is a free one at or before ``l_name`` (its entry is kept)."""
        return self.index.get(k_name, self.n) <= self.index[l_name]

    def project_inwards(self, frames, links, name, FC, i):
        """Carry column ``name``'s wrench at the collar of link ``i`` to the base, projecting it on
        the screws of every inboard coordinate."""
        b = self.b
        for j in range(i - 1, self.first - 1, -1):
            fj, mj = frames[j], links[j]
            FT = FC.to_parent(frames[j + 1].R, frames[j + 1].d).named(b, f"{name}_FT{j}")
            for ck in fj.coordinates:
                if ck.info.kind != "q":
                    self.put(ck.info.name, name, FT.power(*mj.tip_screw(ck.info.name)))
            FC = FT.to_parent(tip_rows(mj), mj.tip_p()).named(b, f"{name}_F{j}")
            if fj.coordinates and fj.coordinates[0].info.kind == "q":
                self.put(fj.coordinates[0].info.name, name, FC.n[2])


def composite_mass_matrix(frames, links, layout, b, own, payloads):
    """The mass matrix by composite inertias (O(N^2)).

    ``own[i]``: ``(SpatialInertia at the collar, {name: coupling Wrench}, {(k, l): h_kl})`` of link
    ``i``'s own mass; ``payloads[i]``: the SpatialInertia at its tip frame (or a zero one).
    Everything outboard of a frame moves with it for that frame's coordinates, so a column is the
    composite inertia applied to the coordinate's screw, carried inwards and projected.
    """
    n_links = len(frames)
    IC, IT = [None] * n_links, [None] * n_links
    child_IC = None
    for i in reversed(range(n_links)):
        f, m = frames[i], links[i]
        It = payloads[i]
        if child_IC is not None and not child_IC.is_zero:
            It = It + child_IC.to_parent(frames[i + 1].R, frames[i + 1].d)
        IT[i] = It.named(b, f"{f.name}_ITc") if not It.is_zero else It
        Ic = own[i][0] + (IT[i].to_parent(tip_rows(m), m.tip_p()) if not IT[i].is_zero else SpatialInertia.zero())
        IC[i] = Ic.named(b, f"{f.name}_ICc") if not Ic.is_zero else Ic
        child_IC = IC[i]
    mm = MassMatrix(frames, layout, b)
    for i, c in mm.free:
        f, m = frames[i], links[i]
        name = c.info.name
        if c.info.kind == "q":
            FC = IC[i].apply(*SCREW_Q).named(b, f"{name}_F")
            mm.put(name, name, FC.n[2])
        else:
            sv, sw = m.tip_screw(name)
            FT = (IT[i].apply(sv, sw) if not IT[i].is_zero else Wrench.zero()).named(b, f"{name}_FT")
            _, coupling, block = own[i]
            for ck in f.coordinates:
                if ck.info.kind == "q" or not mm.before(ck.info.name, name):
                    continue
                h = block.get((ck.info.name, name), block.get((name, ck.info.name), ZERO))
                mm.put(ck.info.name, name, h + FT.power(*m.tip_screw(ck.info.name)))
            FC = (coupling.get(name, Wrench.zero()) + FT.to_parent(tip_rows(m), m.tip_p())).named(b, f"{name}_F")
            if f.coordinates[0].info.kind == "q":
                mm.put(f.coordinates[0].info.name, name, FC.n[2])
        mm.project_inwards(frames, links, name, FC, i)
    return mm.M


__all__ = ["SCREW_Q", "MassMatrix", "Mechanism", "Recursive3x3", "accelerations", "composite_mass_matrix", "is_free", "positions",
           "tip_rows", "velocities"]
