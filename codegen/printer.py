"""C printing and operation counting of the emitted assignments."""

from __future__ import annotations

from collections import Counter

import sympy as sp
from sympy.printing.c import C99CodePrinter


class CPrinter(C99CodePrinter):
    """C99 with input symbols mapped to array elements and small powers as products."""

    def __init__(self, names: dict):
        super().__init__()
        self._names = names

    def _print_Symbol(self, expr):
        return self._names.get(expr, expr.name)

    def _print_Rational(self, expr):
        return repr(float(expr))

    def _print_Integer(self, expr):
        return f"{int(expr)}.0" if abs(int(expr)) < 2**53 else repr(float(expr))

    def _print_Pow(self, expr):
        base, e = expr.base, expr.exp
        if e.is_Integer and 2 <= int(e) <= 4:
            # parenthesised: a power may stand in a denominator, where x/l*l would be wrong
            b = self.parenthesize(base, 100)
            return "(" + "*".join([b] * int(e)) + ")"
        if e == -1:
            return f"1.0/{self.parenthesize(base, 100)}"
        if e.is_Integer and -4 <= int(e) <= -2:
            b = self.parenthesize(base, 100)
            return f"1.0/({'*'.join([b] * -int(e))})"
        return super()._print_Pow(expr)


def count_ops(expr) -> Counter:
    """Additions, multiplications, divisions and function calls as printed.

    Counted the way symbolic-robotics papers do: ``x**2`` is one
    multiplication, a unary minus and a sign change of a term are free.
    """
    ops = Counter()
    _count(sp.sympify(expr), ops)
    return ops


def _count(e, ops):
    if e.is_Atom:
        return
    if e.is_Add:
        ops["add"] += len(e.args) - 1
    elif e.is_Mul:
        coeff, factors = e.as_coeff_mul()
        num = [f for f in factors if not (f.is_Pow and f.exp.is_negative)]
        den = [f for f in factors if f.is_Pow and f.exp.is_negative]
        n_num = len(num) + (0 if abs(coeff) == 1 else 1)
        ops["mul"] += max(n_num - 1, 0)
        if den:
            ops["div"] += 1
            ops["mul"] += len(den) - 1
            for f in den:
                _count(sp.Pow(f.base, -f.exp), ops)
        for f in num:
            _count(f, ops)
        return
    elif e.is_Pow:
        if e.exp.is_Integer and e.exp > 0:
            ops["mul"] += int(e.exp) - 1
        elif e.exp.is_Integer and e.exp < 0:
            ops["div"] += 1
            ops["mul"] += -int(e.exp) - 1
        else:
            ops["call"] += 1
        _count(e.base, ops)
        return
    elif isinstance(e, sp.Function) or e.is_Function:
        ops["call"] += 1
    for a in e.args:
        _count(a, ops)


def total(ops: Counter) -> int:
    return sum(ops.get(k, 0) for k in ("add", "mul", "div", "call"))


def cholesky_ops(n: int) -> Counter:
    """Operations of the emitted Cholesky factorisation and two triangular solves."""
    ops = Counter()
    for j in range(n):
        ops["mul"] += j
        ops["add"] += j
        ops["call"] += 1  # sqrt
        for _ in range(j + 1, n):
            ops["mul"] += j
            ops["add"] += j
            ops["div"] += 1
    for i in range(n):  # forward and backward substitution
        ops["mul"] += 2 * i
        ops["add"] += 2 * i
        ops["div"] += 2
    return ops
