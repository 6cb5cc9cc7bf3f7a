"""Rigid-body inertia and wrenches moved between link frames with 3x3 rotations.

A frame change is a pair ``(R, r)``: ``R`` turns child-frame vectors into the
parent frame, ``r`` is the child origin in the parent frame. Motions are
``(v, w)`` (velocity of the frame origin, angular velocity), forces are
``(f, n)`` (force, moment about the frame origin).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .vectors import ZERO, ZERO3, add, cross, dot, matmul, matvec, scale, sym_matrix


@dataclass(frozen=True)
class Wrench:
    f: tuple
    n: tuple

    @staticmethod
    def zero():
        return Wrench(ZERO3, ZERO3)

    def __add__(self, other):
        return Wrench(add(self.f, other.f), add(self.n, other.n))

    def to_parent(self, R, r):
        f = matvec(R, self.f)
        return Wrench(f, add(matvec(R, self.n), cross(r, f)))

    def power(self, v, w):
        """The generalised force of a motion screw ``(v, w)``: ``f.v + n.w``."""
        return dot(self.f, v) + dot(self.n, w)

    def named(self, b, hint):
        return Wrench(b.vec(self.f, f"{hint}f"), b.vec(self.n, f"{hint}n"))


@dataclass(frozen=True)
class SpatialInertia:
    """Mass ``m``, first moment ``h = m c`` and rotational inertia ``I`` about the origin.

    ``I`` is stored as its six entries ``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)``.
    """

    m: sp.Expr
    h: tuple
    I: tuple

    @staticmethod
    def zero():
        return SpatialInertia(ZERO, ZERO3, (ZERO,) * 6)

    @property
    def is_zero(self):
        return self.m == 0 and all(c == 0 for c in self.h) and all(c == 0 for c in self.I)

    def matrix(self):
        return sym_matrix(*self.I)

    def __add__(self, other):
        return SpatialInertia(self.m + other.m, add(self.h, other.h), add(self.I, other.I))

    def apply(self, v, w):
        """Momentum ``(m v + w x h, h x v + I w)`` of the motion ``(v, w)``."""
        f = add(scale(self.m, v), cross(w, self.h))
        n = add(cross(self.h, v), matvec(self.matrix(), w))
        return Wrench(f, n)

    def kinetic_energy(self, v, w):
        return (self.m * dot(v, v) + dot(w, matvec(self.matrix(), w))) / 2 + dot(v, cross(w, self.h))

    def to_parent(self, R, r):
        """Parallel-axis transport: ``I' = R I R^T - (r h'^T + h' r^T) + 2 (h'.r) 1 - m (r r^T - |r|^2 1)``,

        written per entry so that no term cancels at run time.
        """
        m = self.m
        h = matvec(R, self.h)
        RI = matmul(R, self.matrix())
        rot = tuple(tuple(dot(RI[i], R[j]) for j in range(3)) for i in range(3))  # R I R^T
        idx = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
        out = []
        for i, j in idx:
            if i == j:
                o = [k for k in range(3) if k != i]
                e = rot[i][i] + sp.Add(*(2 * h[k] * r[k] + m * r[k] * r[k] for k in o))
            else:
                e = rot[i][j] - (r[i] * h[j] + h[i] * r[j]) - m * r[i] * r[j]
            out.append(e)
        return SpatialInertia(m, add(h, scale(m, r)), tuple(out))

    def named(self, b, hint):
        keys = ("xx", "yy", "zz", "xy", "xz", "yz")
        return SpatialInertia(
            b.let(self.m, f"{hint}m"),
            b.vec(self.h, f"{hint}h"),
            tuple(b.let(c, f"{hint}I{k}") for c, k in zip(self.I, keys)),
        )
