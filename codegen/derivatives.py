"""Analytic derivatives of the emitted equations, by forward differentiation of the recursion.

The equations of an :class:`~appell.codegen.eom.EquationsOfMotion` are a chain
of intermediate definitions (the link-by-link recursion) and a few outputs
written in them. Their derivatives with respect to chosen input symbols (the
directions: ``q`` and ``q_dot``) are found the way the recursion is built, by
the chain rule one definition at a time: a definition ``d = e(s_1, ...)``
that depends on the directions through its symbols ``s_k`` gets one new
intermediate per direction ``j`` it depends on,

    d_j = sum_k (de/ds_k) s_k_j,

with ``de/ds_k`` the local partial derivative of its own (short) expression.
Nothing is expanded, and a definition that does not depend on a direction gets
no symbol for it, so the derivative code keeps the recursion's structure and
its sparsity (an outboard link's kinematics do not depend on inboard ... and
the forward kinematics of link ``i`` not on the coordinates of links after it).
This is forward-mode automatic differentiation carried out on the symbolic
recursion (as Carpentier & Mansard 2018 differentiate RNEA), and the result is
emitted and op-counted like every other function.

Kinks are differentiated on each side: ``d sign(v) = 0``, ``d |v| = sign(v) dv``
and ``min``/``max`` take the derivative of the argument that is active (half of
each on a tie), written with ``sign`` so the C stays branch-free.

Everything here works on symengine expressions (the emitter's own), which
differentiate an order of magnitude faster than sympy's.
"""

from __future__ import annotations

import functools

import symengine as se

from .printer import to_symengine

_ZERO, _ONE, _HALF = se.Integer(0), se.Integer(1), se.Rational(1, 2)


def _step(z):
    """1 for ``z > 0``, 0 for ``z < 0``, 1/2 at 0, branch-free."""
    return _HALF * (_ONE + se.sign(z))


_Z = se.Symbol("_appell_z")


@functools.lru_cache(maxsize=None)
def _outer(func):
    """``f'(z)`` of a one-argument function, found once per function."""
    outer = func(_Z).diff(_Z)
    if "Derivative" in str(outer):
        raise NotImplementedError(f"no derivative rule for {func}")
    return outer


class _Partial:
    """``de/ds`` of symengine trees for one symbol ``s``, memoised over shared subtrees."""

    def __init__(self, s):
        self.s = s
        self.memo: dict = {}

    def __call__(self, e):
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        out = self._d(e)
        self.memo[e] = out
        return out

    def _d(self, e):
        s = self.s
        if isinstance(e, se.Symbol):
            return _ONE if e == s else _ZERO
        if e.is_Number or s not in e.free_symbols:
            return _ZERO
        if isinstance(e, se.Add):
            return se.Add(*[self(a) for a in e.args])
        if isinstance(e, se.Mul):
            args = e.args
            terms = []
            for k, a in enumerate(args):
                da = self(a)
                if da != _ZERO:
                    terms.append(se.Mul(da, *args[:k], *args[k + 1:]))
            return se.Add(*terms)
        if isinstance(e, se.Pow):
            base, ex = e.args
            if s not in ex.free_symbols:
                return ex * se.Pow(base, ex - 1) * self(base)
            if type(base).__name__ == "Exp1":
                return e * self(ex)
            return e * (self(ex) * se.log(base) + ex * self(base) / base)
        name = type(e).__name__
        if name in ("Min", "Max"):
            a, rest = e.args[0], e.args[1:]
            b = rest[0] if len(rest) == 1 else e.func(*rest)
            first = _step(b - a) if name == "Min" else _step(a - b)  # a is the active one
            return first * self(a) + (_ONE - first) * self(b)
        if name == "sign":
            return _ZERO  # on each side of the kink
        if name == "Abs":
            return se.sign(e.args[0]) * self(e.args[0])
        if name == "atan2":
            y, x = e.args
            return (x * self(y) - y * self(x)) / (x**2 + y**2)
        if len(e.args) == 1:
            a = e.args[0]
            return _outer(e.func).subs({_Z: a}) * self(a)
        raise NotImplementedError(f"no derivative rule for {name}: {e}")


#: functions symengine differentiates itself (in C++, 9x faster than :class:`_Partial`); an
#: expression with any other (sign, abs, min, max, ...) takes the rules of :class:`_Partial`
_SMOOTH = frozenset({"sin", "cos", "tan", "exp", "log", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh"})


def _smooth(e) -> bool:
    """Whether every function in ``e`` is one of :data:`_SMOOTH`."""
    return all(type(a).__name__ in _SMOOTH for a in e.atoms(se.Function))


def forward_derivatives(eom, outputs, directions, prefix="D", tangent=None):
    """Derivatives of ``outputs`` (sympy or symengine expressions) with respect to the input
    symbols ``directions``, by the chain rule through the intermediates of ``eom``.

    Returns ``(defs, jac)``: ``defs`` the ordered ``(symbol, symengine expression)``
    intermediates the derivatives need (the original ones the outputs use, each followed
    by its derivative intermediates), ``jac[i][j]`` the derivative of output ``i`` along
    direction ``j`` (symengine, in those intermediates).

    With ``tangent`` (one symbol per direction, the inputs of the code: a tangent vector)
    there is one direction instead, ``sum_k tangent_k d/d directions_k``, and ``jac[i]``
    has the one entry: the directional derivative (a Jacobian-vector product), as cheap as
    one column of the Jacobian whatever the number of directions. A list of such tangents
    gives one entry per tangent (vector mode): the values and the local partials are
    computed once for all of them.
    """
    exprs = list(outputs)
    needed = eom.needed_defs(exprs)
    dirs = [se.Symbol(d.name) for d in directions]
    if tangent is None:
        seed = {d: {j: _ONE} for j, d in enumerate(dirs)}
        ndir = len(dirs)
    else:
        columns = tangent if tangent and isinstance(tangent[0], (list, tuple)) else [tangent]
        if any(len(col) != len(dirs) for col in columns):
            raise ValueError(f"tangents of {[len(c) for c in columns]} symbols for {len(dirs)} directions")
        seed = {d: {j: se.Symbol(col[k].name) for j, col in enumerate(columns)} for k, d in enumerate(dirs)}
        ndir = len(columns)
    taken = {sym.name for sym in eom.defs}
    D: dict = {}  # intermediate (symengine symbol) -> {direction: symbol of its derivative}
    defs = []

    count = [0]

    def grad(e):
        """{direction: derivative} of ``e`` through the chain."""
        rel = [f for f in e.free_symbols if f in seed or f in D]
        if not rel:
            return {}
        out: dict = {}
        smooth = _smooth(e)
        for f in sorted(rel, key=lambda f: f.name):
            local = e.diff(f) if smooth else _Partial(f)(e)
            if local == _ZERO:
                continue
            chain = seed.get(f) or D[f]
            if len(chain) > 1 and not (local.is_Number or isinstance(local, se.Symbol)):
                # a partial used along several directions: an intermediate of its own
                name = f"{prefix}p{count[0]}"
                count[0] += 1
                while name in taken:
                    name = "_" + name
                taken.add(name)
                sym = se.Symbol(name)
                defs.append((sym, local))
                local = sym
            for j, dj in chain.items():
                term = local if dj == _ONE else local * dj
                out[j] = out[j] + term if j in out else term
        return {j: v for j, v in sorted(out.items()) if v != _ZERO}

    for sym, _ in needed:
        e = eom.symengine_def(sym)
        s = se.Symbol(sym.name)
        defs.append((s, e))
        g = grad(e)
        if not g:
            continue
        D[s] = {}
        for j, v in g.items():
            name = f"{prefix}{j}_{sym.name}"
            while name in taken:
                name = "_" + name
            taken.add(name)
            dj = se.Symbol(name)
            defs.append((dj, v))
            D[s][j] = dj
    jac = []
    for e in exprs:
        g = grad(to_symengine(e))
        jac.append([g.get(j, _ZERO) for j in range(ndir)])
    return defs, jac


__all__ = ["forward_derivatives"]
