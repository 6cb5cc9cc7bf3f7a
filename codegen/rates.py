"""Directional derivatives of sympy expressions in one pass over the tree.

A link's kinematics need time derivatives along its coordinates: ``d/dt e =
sum_k (de/ds_k) s_k_dot`` over the coordinates, their rates and the named
intermediates with a registered rate. Done with ``sympy.diff`` that is one
pass over the tree per symbol, each through sympy's ``Derivative``
dispatch. :class:`Directional` walks the tree once, applies the chain rule
with every symbol's rate at once and memoises shared subtrees; a subtree that
holds none of the symbols costs one visit and yields zero.

The result equals ``sum_k diff(e, s_k) * rate_k`` as an expression (sympy's
automatic canonicalisation may order or group its terms differently).
"""

from __future__ import annotations

import sympy as sp

_ZERO = sp.S.Zero


class Directional:
    """``D e = sum_s (de/ds) rates[s]`` for sympy expressions ``e``, memoised over subtrees.

    ``rates`` maps symbols to their rates (for a partial derivative by ``s``: ``{s: 1}``).
    """

    def __init__(self, rates: dict):
        self.rates = {s: sp.sympify(r) for s, r in rates.items() if r != 0}
        self.memo: dict = {}

    def __call__(self, e):
        if not self.rates:
            return _ZERO
        e = sp.sympify(e)
        hit = self.memo.get(e)
        if hit is None:
            hit = self.memo[e] = self._d(e)
        return hit

    def _d(self, e):
        if e.is_Atom:
            return self.rates.get(e, _ZERO)
        if e.is_Add:
            terms = [d for d in map(self, e.args) if d is not _ZERO and d != 0]
            return sp.Add(*terms) if terms else _ZERO
        if e.is_Mul:
            args = e.args
            terms = []
            for k, a in enumerate(args):
                da = self(a)
                if da != 0:
                    terms.append(sp.Mul(da, *args[:k], *args[k + 1:]))
            return sp.Add(*terms) if terms else _ZERO
        if e.is_Pow:
            base, ex = e.args
            db, dx = self(base), self(ex)
            if dx == 0:
                return _ZERO if db == 0 else ex * base ** (ex - 1) * db
            return e * (dx * sp.log(base) + (ex * db / base if db != 0 else _ZERO))
        if isinstance(e, sp.Function) and not isinstance(e, (sp.core.function.AppliedUndef, sp.Piecewise)):
            terms = []
            try:
                for i, a in enumerate(e.args):
                    da = self(a)
                    if da != 0:
                        terms.append(e.fdiff(i + 1) * da)
                return sp.Add(*terms) if terms else _ZERO
            except sp.core.function.ArgumentIndexError:
                pass  # a function without a rule for some argument: sympy's own rules below
        # anything else (Piecewise, Derivative, an undefined function ...): sympy's own rules
        syms = e.free_symbols
        return sp.Add(*(sp.diff(e, s) * r for s, r in self.rates.items() if s in syms))


__all__ = ["Directional"]
