"""3-vector and 3x3-matrix algebra on plain tuples of sympy expressions.

sympy's ``Matrix`` is general and slow to build; the recursions only need
these few operations, and tuples keep structural zeros visible to sympy's
automatic simplification (``0*x -> 0``), which is where the 3x3 formulation
saves its operations.
"""

from __future__ import annotations

import sympy as sp

ZERO = sp.Integer(0)
ONE = sp.Integer(1)
E_X = (ONE, ZERO, ZERO)
E_Y = (ZERO, ONE, ZERO)
E_Z = (ZERO, ZERO, ONE)
ZERO3 = (ZERO, ZERO, ZERO)
IDENTITY = (E_X, E_Y, E_Z)  # rows of the 3x3 identity


def add(*vs):
    return tuple(sp.Add(*c) for c in zip(*vs))


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def scale(k, v):
    return tuple(k * x for x in v)


def dot(a, b):
    return sp.Add(*(x * y for x, y in zip(a, b)))


def cross(a, b):
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def matvec(m, v):
    """``m @ v`` for ``m`` given as three rows."""
    return tuple(dot(row, v) for row in m)


def matTvec(m, v):
    """``m.T @ v`` for ``m`` given as three rows."""
    return tuple(sp.Add(*(m[i][j] * v[i] for i in range(3))) for j in range(3))


def matmul(a, b):
    return tuple(tuple(sp.Add(*(a[i][k] * b[k][j] for k in range(3))) for j in range(3)) for i in range(3))


def column(m, j):
    return (m[0][j], m[1][j], m[2][j])


def sym_matrix(ixx, iyy, izz, ixy, ixz, iyz):
    """The symmetric 3x3 matrix of the six independent tensor entries."""
    return ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
