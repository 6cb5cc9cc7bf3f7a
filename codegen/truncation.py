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
intermediate ``d = e(s_1, ...)`` that carries the mark gets its
``epsilon``-free part ``d_e`` and the coefficients ``d_f0, d_f1, d_f2`` of its
``epsilon`` part by order in the deformation (truncated polynomial arithmetic,
one new intermediate per nonzero coefficient); a product needs the Taylor
coefficients of the other factor, which are found (and named) only for the
intermediates that meet a foreshortening term. The recursion's structure and
sharing are kept, and intermediates without the mark are left as they are.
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


def deformation_symbols(eom):
    """``q``, ``q_dot``, ``q_ddot`` of every modal coordinate (order 1), and the coordinates' names."""
    names = [c.name for c in eom.layout.coordinates if c.kind not in JOINT_KINDS]
    return {x for n in names for x in eom.symbols.coordinate[n]}, names


def _mul(a, b):
    """Product of two truncated series ``(c_0, c_1, c_2)`` (``None`` is zero)."""
    if a is None or b is None:
        return None
    return tuple(sp.Add(*(a[i] * b[k - i] for i in range(k + 1) if a[i] is not ZERO and b[k - i] is not ZERO))
                 for k in range(3))


def _add(*series):
    series = [c for c in series if c is not None]
    return tuple(sp.Add(*(c[k] for c in series)) for k in range(3)) if series else None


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
    """Every expression as ``E + epsilon F``: ``E`` its ``epsilon``-free part (exact), ``F`` the series
    ``(F_0, F_1, F_2)`` of its ``epsilon^1`` part in the deformation (``None``: zero); ``epsilon^2``
    and beyond are dropped. ``F`` of a product needs the series of the other factor's ``E``
    (:meth:`series`), which is found, and named, only where that happens."""

    def __init__(self, first_order, taken, defs):
        self.first = set(first_order)
        self.expr = {}  # intermediate -> the expression of its epsilon-free part
        self.origin = {}  # symbol of an epsilon-free part -> its intermediate
        self.deform = set(first_order)  # intermediates whose epsilon-free part depends on the deformation
        self.E, self.F = {EPSILON: ZERO}, {EPSILON: (ONE, ZERO, ZERO)}
        self.T = {}  # intermediate -> the named series of its epsilon-free part
        self.taken = set(taken)
        self.defs = defs  # the new intermediates are added here, each after what it uses
        self._ef, self._series = {}, {}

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
        """Split intermediate ``sym = expr``."""
        E, F = self.of(expr)
        self.expr[sym] = E
        if F is not None:
            self.E[sym] = self._name(sym, "e", E)
            if self.E[sym] is not E:  # a new symbol: its series is the one of E
                self.origin[self.E[sym]] = sym
            self.F[sym] = tuple(self._name(sym, f"f{k}", c) for k, c in enumerate(F))
        if any(self.origin.get(x, x) in self.deform for x in E.free_symbols):
            self.deform.add(sym)

    # -- the epsilon split ---------------------------------------------------------------------
    def of(self, e):
        """``(E, F)`` of ``e``."""
        if e.is_Symbol:
            return self.E.get(e, e), self.F.get(e)
        if e.is_Number or not e.args:
            return e, None
        hit = self._ef.get(e)
        if hit is None:
            parts = [self.of(a) for a in e.args]
            if all(F is None for _, F in parts):
                E = [p[0] for p in parts]
                hit = (e if all(x is a for x, a in zip(E, e.args)) else e.func(*E)), None
            else:
                hit = self._combine(e, parts)
            self._ef[e] = hit
        return hit

    def _times(self, a, b):
        Fs = []
        if b[1] is not None:
            Fs.append(_mul(self._t(a[0]), b[1]))
        if a[1] is not None:
            Fs.append(_mul(a[1], self._t(b[0])))
        return a[0] * b[0], _add(*Fs)

    def _combine(self, e, parts):
        if e.is_Add:
            return sp.Add(*(p[0] for p in parts)), _add(*(p[1] for p in parts))
        if e.is_Mul:
            out = parts[0]
            for p in parts[1:]:
                out = self._times(out, p)
            return out
        if e.is_Pow:
            base, ex = parts
            if ex[1] is not None:
                raise NotImplementedError(f"the foreshortening in an exponent: {e}")
            n = ex[0]
            if n.is_Integer and 0 < n <= 4:
                out = base
                for _ in range(int(n) - 1):
                    out = self._times(out, base)
                return out
            return self._unary_split(lambda x: x**n, base)
        if len(parts) == 1:
            return self._unary_split(e.func, parts[0])
        raise NotImplementedError(f"no second-order rule for {type(e).__name__} of the foreshortening: {e}")

    def _unary_split(self, f, part):
        E, F = part
        _, slope = _taylor(f, self._t(E))
        return f(E), _mul(slope, F)

    # -- series of epsilon-free parts in the deformation --------------------------------------------
    def _t(self, e):
        """The series of ``e`` (an epsilon-free expression), ``(e, 0, 0)`` where it has no deformation."""
        s = self.series(e)
        return (e, ZERO, ZERO) if s is None else s

    def series(self, e):
        """``(e_0, e_1, e_2)`` of an epsilon-free expression, ``None`` where it has no deformation."""
        if e.is_Symbol:
            if e in self.first:
                return ZERO, e, ZERO
            sym = self.origin.get(e, e)
            if sym not in self.deform:
                return None
            if sym not in self.T:
                self.T[sym] = tuple(self._name(sym, f"t{k}", c) for k, c in enumerate(self.series(self.expr[sym])))
            return self.T[sym]
        if e.is_Number or not e.args:
            return None
        if e in self._series:
            return self._series[e]
        args = [self.series(a) for a in e.args]
        out = None
        if any(a is not None for a in args):
            args = [(a, ZERO, ZERO) if c is None else c for a, c in zip(e.args, args)]
            if e.is_Add:
                out = _add(*args)
            elif e.is_Mul:
                out = args[0]
                for a in args[1:]:
                    out = _mul(out, a)
            elif e.is_Pow and args[1][1] == ZERO and args[1][2] == ZERO and args[1][0].is_Integer \
                    and 0 < args[1][0] <= 4:
                out = args[0]
                for _ in range(int(args[1][0]) - 1):
                    out = _mul(out, args[0])
            elif e.is_Pow and args[1][1] == ZERO and args[1][2] == ZERO:
                n = args[1][0]
                out = _taylor(lambda x: x**n, args[0])[0]
            elif len(args) == 1:
                out = _taylor(e.func, args[0])[0]
            else:
                raise NotImplementedError(f"no second-order rule for {type(e).__name__} of the deformation: {e}")
        self._series[e] = out
        return out


def truncate(eom: EquationsOfMotion) -> EquationsOfMotion:
    """``eom`` with its foreshortening terms (marked by :data:`EPSILON`) kept to second order in the
    deformation: mass matrix, forcing, inverse dynamics, reactions and energies are replaced;
    positions, frames and joint forces keep the whole map (``EPSILON = 1``)."""
    outputs = [*(e for row in eom.mass_matrix or [] for e in row), *(eom.forcing or []), *eom.inverse_dynamics, *eom.reactions,
               eom.kinetic_energy, eom.potential_energy, *eom.points, *eom.frames, *(e for _, e in eom.joint_forces)]
    if not any(EPSILON in sp.sympify(e).free_symbols for e in (*eom.defs.values(), *outputs)):
        return eom
    first, names = deformation_symbols(eom)
    whole = {EPSILON: ONE}
    defs = {}
    split = _Split(first, [s.name for s in eom.defs] + eom.symbols.all_names(), defs)
    for sym, expr in eom.defs.items():
        defs[sym] = expr.xreplace(whole) if EPSILON in expr.free_symbols else expr
        split.define(sym, expr)
    order = {n: 1 for n in names}

    def cut(e, budget):
        """The equation ``e`` with its foreshortening part to order ``budget``."""
        E, F = split.of(sp.sympify(e))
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
