"""Geometric stiffening consistent at second order in the deformation.

A flexible link's kinematic map (:mod:`.flexible`) carries the foreshortening
of the bent centreline, ``u_f = -1/2 int (v'^2 + w'^2)``, quadratic in the modal
coordinates. Kept inside the exact Gibbs function, it brings inertial terms of
third and fourth order (``u_f`` times the deflection's own accelerations,
``|u_f_ddot|^2``), while the strain energy keeps the linear curvature only and
so misses the curvature nonlinearity of the same order (for a cantilever the two
nearly cancel: Crespo da Silva & Glynn 1978). Such a model is consistent at no
order; measured against a geometrically exact beam it converges, with more
modes, to a history a few per cent of the peak away (``stiffening =
"exact-map"`` keeps it).

``stiffening = "second-order"`` (``true``) keeps ``u_f`` consistently: the
derivation marks every foreshortening term with a symbol ``epsilon``, counts the
order of each term in the modal coordinates (``a``, ``a_dot``, ``a_ddot`` are of
order 1; joint coordinates, rates, parameters and inputs of order 0), and keeps

    S' = [S]_(epsilon^0) + [S]_(epsilon^1, order <= 2),      V' likewise,

the Gibbs function with the linear fields exact and the foreshortening to the
second order it is known to. Differentiation by an order-``o`` variable lowers
the order by ``o``, so the equation of coordinate ``k`` is

    dS'/dq_ddot_k = [dS/dq_ddot_k]_(epsilon^0) + [dS/dq_ddot_k]_(epsilon^1, order <= 2 - o_k):

for a single beam on a moving collar exactly the consistent second-order
truncation (linear elastic equations with the centrifugal stiffening and
Coriolis couplings of the rigid motion, quadratic deformation terms in the
joint equations, the linear centrifugal-stiffening model ``K + Omega^2 (S - M)``
for a spinning cantilever). The mass matrix is the Hessian of ``S'``: the Gram
matrix of the linear fields (symmetric positive definite) plus the
foreshortening's second-order terms. Truncation commutes with ``d/dt`` (a
coordinate and its rates share their order), so the equations are Lagrange's
equations of ``T'`` and ``V'`` built the same way: the model conserves
``T' + V'``, which its energy output returns. The rigid-body rotation of the
tip frame (the next link, the payload) stays exact. Positions (points, frames,
shapes) keep the whole map: they are outputs, not equations.

The truncation runs on the derivation itself, whatever the formulation: every
intermediate ``d = e(s_1, ...)`` gets its ``epsilon``-free part ``d_e``, the
Taylor coefficients of ``d_e`` in the deformation (orders 0, 1, 2, where a
foreshortening part multiplies them) and the coefficients of its
``epsilon``-part (truncated polynomial arithmetic, one new intermediate per
nonzero coefficient), so the recursion's structure and sharing are kept.
"""

from __future__ import annotations

import sympy as sp

from .eom import EquationsOfMotion

ZERO, ONE = sp.Integer(0), sp.Integer(1)
ORDER = 2  # of the foreshortening terms kept in the Gibbs function and the potential
#: marks the foreshortening terms of links with ``stiffening = "second-order"`` during the derivation
EPSILON = sp.Symbol("_appell_foreshortening", real=True)
JOINT_KINDS = ("q", "eta", "q_motor", "eta_motor")

_X = sp.Symbol("_appell_x")
_NONE = (None, None)


def deformation_symbols(eom):
    """``q``, ``q_dot``, ``q_ddot`` of every modal coordinate (order 1), and the coordinates' names."""
    names = [c.name for c in eom.layout.coordinates if c.kind not in JOINT_KINDS]
    return {x for n in names for x in eom.symbols.coordinate[n]}, names


def _mul(a, b):
    """Product of two truncated series ``(c_0, c_1, c_2)``."""
    return (a[0] * b[0], a[0] * b[1] + a[1] * b[0], a[0] * b[2] + a[1] * b[1] + a[2] * b[0])


def _add(*series):
    return tuple(sp.Add(*(c[k] for c in series)) for k in range(3))


def _taylor(f, t):
    """``f(t_0 + t_1 + t_2)`` to second order, and the same of ``f'``."""
    fx = f(_X)
    d1 = sp.diff(fx, _X)
    d2 = sp.diff(d1, _X)
    d3 = sp.diff(d2, _X)
    at = {_X: t[0]}
    f0, f1, f2, f3 = (g.xreplace(at) for g in (fx, d1, d2, d3))
    return ((f0, f1 * t[1], f1 * t[2] + f2 * t[1] ** 2 / 2),
            (f1, f2 * t[1], f2 * t[2] + f3 * t[1] ** 2 / 2))


class _Split:
    """Every expression as ``(E, T, F)``: ``E`` its ``epsilon``-free part (exact), ``T`` the Taylor
    series of ``E`` in the deformation (``None``: ``E`` does not depend on it), ``F`` the series of
    its ``epsilon^1`` part (``None``: zero); ``epsilon^2`` and beyond are dropped."""

    def __init__(self, first_order, taken):
        self.E, self.T, self.F = {}, {}, {}
        for x in first_order:
            self.T[x] = (ZERO, x, ZERO)
        self.E[EPSILON], self.T[EPSILON], self.F[EPSILON] = ZERO, None, (ONE, ZERO, ZERO)
        self.taken = set(taken)
        self.defs = {}

    def _name(self, sym, tag, value):
        if value.is_Number or value.is_Symbol:
            return value
        name = f"{sym.name}__{tag}"
        while name in self.taken:
            name = "_" + name
        self.taken.add(name)
        new = sp.Symbol(name, real=True)
        self.defs[new] = value
        return new

    def define(self, sym, expr):
        """Split intermediate ``sym = expr``; the new intermediates go to :attr:`defs`."""
        E, T, F = self.of(expr, {})
        if F is not None:
            self.E[sym] = E if E is ZERO else self._name(sym, "e", E)
            self.F[sym] = tuple(self._name(sym, f"f{k}", c) for k, c in enumerate(F))
        if T is not None:
            self.T[sym] = tuple(self._name(sym, f"t{k}", c) for k, c in enumerate(T))

    def of(self, e, memo):
        if e.is_Symbol:
            return self.E.get(e, e), self.T.get(e), self.F.get(e)
        if e.is_Number or not e.args:
            return e, None, None
        hit = memo.get(e)
        if hit is not None:
            return hit
        parts = [self.of(a, memo) for a in e.args]
        if all(T is None and F is None for _, T, F in parts):
            E = [p[0] for p in parts]
            out = (e if all(x is a for x, a in zip(E, e.args)) else e.func(*E), None, None)
        else:
            out = self._combine(e, parts)
        memo[e] = out
        return out

    @staticmethod
    def _t(part):
        E, T, _ = part
        return (E, ZERO, ZERO) if T is None else T

    def _times(self, a, b):
        Ta, Tb = self._t(a), self._t(b)
        T = None if a[1] is None and b[1] is None else _mul(Ta, Tb)
        Fs = [_mul(Ta, b[2])] if b[2] is not None else []
        if a[2] is not None:
            Fs.append(_mul(a[2], Tb))
        return a[0] * b[0], T, (_add(*Fs) if Fs else None)

    def _combine(self, e, parts):
        if e.is_Add:
            T = None if all(p[1] is None for p in parts) else _add(*(self._t(p) for p in parts))
            Fs = [p[2] for p in parts if p[2] is not None]
            return sp.Add(*(p[0] for p in parts)), T, (_add(*Fs) if Fs else None)
        if e.is_Mul:
            out = parts[0]
            for p in parts[1:]:
                out = self._times(out, p)
            return out
        if e.is_Pow:
            base, ex = parts
            if ex[1] is not None or ex[2] is not None:
                raise NotImplementedError(f"deformation in an exponent: {e}")
            n = ex[0]
            if n.is_Integer and 0 < n <= 4:
                out = base
                for _ in range(int(n) - 1):
                    out = self._times(out, base)
                return out
            return self._unary(lambda x: x**n, base)
        if len(parts) == 1:
            return self._unary(e.func, parts[0])
        raise NotImplementedError(f"no second-order rule for {type(e).__name__} of the deformation: {e}")

    def _unary(self, f, part):
        E, T, F = part
        series, slope = _taylor(f, self._t(part))
        return f(E), (None if T is None else series), (None if F is None else _mul(slope, F))


def truncate(eom: EquationsOfMotion) -> EquationsOfMotion:
    """``eom`` with its foreshortening terms (marked by :data:`EPSILON`) kept to second order in the
    deformation: mass matrix, forcing, inverse dynamics, reactions and energies are replaced;
    positions, frames and joint forces keep the whole map (``EPSILON = 1``)."""
    outputs = [*(e for row in eom.mass_matrix for e in row), *eom.forcing, *eom.inverse_dynamics, *eom.reactions,
               eom.kinetic_energy, eom.potential_energy, *eom.points, *eom.frames, *(e for _, e in eom.joint_forces)]
    if not any(EPSILON in sp.sympify(e).free_symbols for e in (*eom.defs.values(), *outputs)):
        return eom
    first, names = deformation_symbols(eom)
    split = _Split(first, [s.name for s in eom.defs] + eom.symbols.all_names())
    whole = {EPSILON: ONE}
    defs = {}
    for sym, expr in eom.defs.items():
        split.defs = {}
        split.define(sym, expr)
        defs[sym] = expr.xreplace(whole) if EPSILON in expr.free_symbols else expr
        defs.update(split.defs)
    order = {n: 1 for n in names}

    def cut(e, budget):
        """The equation ``e`` with its foreshortening part to order ``budget``."""
        E, _, F = split.of(sp.sympify(e), {})
        return E if F is None else E + sp.Add(*F[:budget + 1])

    layout = eom.layout
    o = [order.get(n, 0) for n in layout.q_names]
    mass = [[cut(eom.mass_matrix[k][l], ORDER - o[k] - o[l]) for l in range(len(o))] for k in range(len(o))]
    forcing = [cut(f, ORDER - ok) for f, ok in zip(eom.forcing, o)]
    inverse = [cut(t, ORDER - order.get(n, 0)) for t, n in zip(eom.inverse_dynamics, layout.effort_names)]
    exact = lambda items: [sp.sympify(e).xreplace(whole) for e in items]  # noqa: E731
    notes = dict(eom.notes)
    notes["stiffening"] = {"order": ORDER, "coordinates": names}
    return EquationsOfMotion(
        formulation=eom.formulation, layout=layout, symbols=eom.symbols, defs=defs, mass_matrix=mass,
        forcing=forcing, inverse_dynamics=inverse, kinetic_energy=cut(eom.kinetic_energy, ORDER),
        potential_energy=cut(eom.potential_energy, ORDER), points=exact(eom.points),
        joint_forces=[(n, sp.sympify(e).xreplace(whole)) for n, e in eom.joint_forces],
        reactions=[cut(r, ORDER) for r in eom.reactions], frames=exact(eom.frames), seconds=eom.seconds,
        notes=notes,
    )


__all__ = ["EPSILON", "truncate", "deformation_symbols"]
