"""Intermediate symbols: the recursions name what they compute, link by link.

Naming every vector of every link (angular velocity, collar acceleration,
wrench, composite inertia...) keeps each expression small, so inverse dynamics
grows linearly with the number of links instead of exploding as a nested chain
would. The emitter later prunes names a function does not need and runs one
CSE over the rest.
"""

from __future__ import annotations

import re

import sympy as sp


def _trivial(expr) -> bool:
    if expr.is_Number or expr.is_Symbol:
        return True
    # -x and 2*x cost at most one operation: naming them saves nothing
    return expr.is_Mul and len(expr.args) == 2 and expr.args[0].is_Number and expr.args[1].is_Symbol


class Builder:
    """Collects ordered definitions ``symbol = expression``."""

    def __init__(self):
        self.defs: dict[sp.Symbol, sp.Expr] = {}
        self._used: set[str] = set()

    def _fresh(self, hint: str) -> sp.Symbol:
        base = re.sub(r"\W", "_", hint)
        name, k = base, 1
        while name in self._used:
            k += 1
            name = f"{base}_{k}"
        self._used.add(name)
        return sp.Symbol(name, real=True)

    def reserve(self, names):
        """Keep the names of input symbols from being reused for definitions."""
        self._used.update(names)

    def let(self, expr, hint: str):
        """Name ``expr`` unless it is trivial; returns what to use in its place."""
        expr = sp.sympify(expr)
        if _trivial(expr):
            return expr
        sym = self._fresh(hint)
        self.defs[sym] = expr
        return sym

    def vec(self, v, hint: str):
        return tuple(self.let(c, f"{hint}{axis}") for c, axis in zip(v, "xyz"))

    def mat(self, m, hint: str):
        return tuple(tuple(self.let(m[i][j], f"{hint}{i + 1}{j + 1}") for j in range(3)) for i in range(3))
