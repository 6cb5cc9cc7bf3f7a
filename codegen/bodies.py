"""The Gibbs function of the rigid parts of a link, and what follows from it.

A link's rigid mass (its body or rigid beam) and its payload are rigid bodies
fixed in the link's material frame, whose origin ``O`` slides with the
prismatic coordinate. For a body of mass ``m``, centre of mass ``c`` (from
``O``) and inertia ``J`` about the centre of mass, the Gibbs function is

    S = 1/2 m a_c.a_c + 1/2 alpha.J alpha + alpha.(w x J w),
    a_c = a_O + alpha x c + w x (w x c),

with ``a_O`` the acceleration of ``O``, ``w`` and ``alpha`` the angular
velocity and acceleration. Its gradient with respect to ``(a_O, alpha)`` is the
inertial wrench about ``O``, its Hessian the spatial inertia; both are taken by
differentiating ``S`` with sympy on placeholder symbols, so a new kind of
section only has to state its Gibbs function.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from .spatial import SpatialInertia, Wrench
from .vectors import add, cross, dot, matvec, sym_matrix

_A = sp.symbols("A_x A_y A_z", real=True)
_ALPHA = sp.symbols("alpha_x alpha_y alpha_z", real=True)
_W = sp.symbols("w_x w_y w_z", real=True)


@dataclass(frozen=True)
class RigidBody:
    """Mass ``m``, centre of mass ``c`` and inertia entries ``J`` (about ``c``), in the link frame."""

    m: sp.Expr
    c: tuple
    J: tuple  # (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)

    def gibbs(self, a, alpha, w):
        J = sym_matrix(*self.J)
        ac = add(a, cross(alpha, self.c), cross(w, cross(w, self.c)))
        Jw = matvec(J, w)
        return self.m * dot(ac, ac) / 2 + dot(alpha, matvec(J, alpha)) / 2 + dot(alpha, cross(w, Jw))


class LinkGibbs:
    """The Gibbs function of the rigid bodies of one link, differentiated once and for all.

    Differentiated once per number of bodies, on placeholder masses, centres and
    inertias (:func:`_generic_gibbs`); a link substitutes its own, so a chain of
    N links does not differentiate N times the same function.
    """

    def __init__(self, bodies):
        self.bodies = list(bodies)
        placeholders, grad_a, grad_alpha, inertia = _generic_gibbs(len(self.bodies))
        subs = {}
        for ph, b in zip(placeholders, self.bodies):
            subs[ph.m] = sp.sympify(b.m)
            subs.update(zip(ph.c, map(sp.sympify, b.c)))
            subs.update(zip(ph.J, map(sp.sympify, b.J)))
        self._grad_a = [g.xreplace(subs) for g in grad_a]
        self._grad_alpha = [g.xreplace(subs) for g in grad_alpha]
        self.inertia = SpatialInertia(inertia.m.xreplace(subs), tuple(e.xreplace(subs) for e in inertia.h),
                                      tuple(e.xreplace(subs) for e in inertia.I))

    @property
    def is_empty(self):
        return not self.bodies

    def wrench(self, a, alpha, w) -> Wrench:
        """``(dS/da_O, dS/dalpha)`` at the given accelerations and angular velocity."""
        subs = dict(zip((*_A, *_ALPHA, *_W), (*a, *alpha, *w)))
        return Wrench(
            tuple(g.xreplace(subs) for g in self._grad_a),
            tuple(g.xreplace(subs) for g in self._grad_alpha),
        )


@functools.lru_cache(maxsize=None)
def _generic_gibbs(n: int):
    """Placeholder bodies, gradients of their Gibbs function (``dS/da_O``, ``dS/dalpha``) and spatial inertia."""
    placeholders = [RigidBody(sp.Symbol(f"_m{k}", real=True), sp.symbols(f"_c{k}x _c{k}y _c{k}z", real=True),
                              sp.symbols(" ".join(f"_J{k}{e}" for e in ("xx", "yy", "zz", "xy", "xz", "yz")), real=True))
                    for k in range(n)]
    S = sp.Add(*(b.gibbs(_A, _ALPHA, _W) for b in placeholders))
    # factor_terms: d(m/2 a.a)/da is m/2 (2 a_x ...); the 2s would cost a product each
    grad_a = [sp.factor_terms(sp.diff(S, x)) for x in _A]
    grad_alpha = [sp.factor_terms(sp.diff(S, x)) for x in _ALPHA]
    H = [[sp.expand(sp.diff(g, y)) for y in (*_A, *_ALPHA)] for g in (*grad_a, *grad_alpha)]
    return placeholders, grad_a, grad_alpha, _inertia_from_hessian(H)


def _inertia_from_hessian(H) -> SpatialInertia:
    """Read ``m``, ``h`` and ``I`` off the 6x6 Hessian ``[[m 1, -[h]x], [[h]x, I]]`` of ``S``."""
    m = H[0][0]
    if any(sp.simplify(H[i][j] - (m if i == j else 0)) != 0 for i in range(3) for j in range(3)):
        raise AssertionError("Gibbs function is not that of rigid bodies: translational block is not m*1")
    h = (H[1][5], H[2][3], H[0][4])
    I = (H[3][3], H[4][4], H[5][5], H[3][4], H[3][5], H[4][5])
    return SpatialInertia(m, h, I)
