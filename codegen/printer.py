"""C printing and operation counting of the emitted assignments, over symengine expressions.

The emitter runs its CSE in symengine (:mod:`appell.codegen.emit`), so the
expressions it prints are symengine trees; this module prints them as C99 and
counts their operations in one walk each, without going back to sympy (whose
printer spends most of its time ordering terms). Terms and factors are printed
in symengine's own argument order, which depends only on the expression, not
on the process (no hash seed), so the output is deterministic.

Operations are counted the way symbolic-robotics papers count them:
``x**2`` is one multiplication, a unary minus and a sign change of a term are
free, a quotient is one division whatever its denominator holds.
"""

from __future__ import annotations

from collections import Counter

import symengine as se

# precedence levels of the printed C
_ADD, _MUL, _ATOM = 1, 2, 3

#: symengine function type name -> C99 function
_FUNCTIONS = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "log": "log", "Abs": "fabs", "atan2": "atan2",
}


def to_symengine(expr):
    """``expr`` (sympy or symengine) as a symengine expression."""
    return expr if isinstance(expr, se.Basic) else se.sympify(expr)


class CPrinter:
    """C99 spelling of symengine expressions; ``names`` maps a symbol's name to its C spelling
    (array elements for inputs, ``w[k]`` for values kept in the work vector)."""

    def __init__(self, names: dict[str, str]):
        self.names = names

    def doprint(self, e) -> str:
        return self._print(e, 0)

    def _print(self, e, prec: int) -> str:
        text, own = self._expr(e)
        return f"({text})" if own < prec else text

    def _expr(self, e):
        """``(text, precedence)`` of ``e``."""
        if isinstance(e, se.Symbol):
            return self.names.get(e.name, e.name), _ATOM
        name = type(e).__name__
        if name == "NaN":
            return "NAN", _ATOM
        if name in ("Infinity", "NegativeInfinity", "ComplexInfinity"):
            raise ValueError(f"the equations hold an infinite value ({e}); this is a bug in the derivation, "
                             "please report it with the spec")
        if e.is_Number:
            return _number(e)
        if isinstance(e, se.Add):
            return self._add(e), _ADD
        if isinstance(e, se.Mul):
            neg, text = self._mul(e)
            return (f"-{text}", _ADD) if neg else (text, _MUL)
        if isinstance(e, se.Pow):
            return self._pow(e)
        if name == "Exp1":
            return "M_E", _ATOM
        if name == "Pi":
            return "M_PI", _ATOM
        if name in ("Max", "Min"):
            fn = "fmax" if name == "Max" else "fmin"
            args = [self._print(a, 0) for a in e.args]
            text = args[-1]
            for a in reversed(args[:-1]):
                text = f"{fn}({a}, {text})"
            return text, _ATOM
        if name == "sign":
            a = self._print(e.args[0], 0)
            return f"(double)(({a} > 0.0) - ({a} < 0.0))", _ATOM
        if name in _FUNCTIONS:
            return f"{_FUNCTIONS[name]}({', '.join(self._print(a, 0) for a in e.args)})", _ATOM
        raise NotImplementedError(f"no C spelling for {name}: {e}")

    def _add(self, e) -> str:
        parts = []
        for k, term in enumerate(e.args):
            neg, text = self._term(term)
            if k == 0:
                parts.append(f"-{text}" if neg else text)
            else:
                parts.append(f" - {text}" if neg else f" + {text}")
        return "".join(parts)

    def _term(self, t):
        """``(negative, text)`` of a term of a sum, its sign taken out."""
        if isinstance(t, se.Mul):
            return self._mul(t)
        if t.is_Number and t.is_negative:
            return True, _number(-t)[0]
        return False, self._print(t, _ADD + 1)

    def _mul(self, e):
        """``(negative, text)`` of a product: numerator factors, then one quotient."""
        coeff, num, den = _split(e)
        neg = coeff.is_negative
        coeff = -coeff if neg else coeff
        top = [] if coeff == 1 else [_number(coeff)[0]]
        top += [self._print(f, _MUL) for f in num]
        text = "*".join(top) if top else "1.0"
        if den:
            bottom = [self._print(f, _MUL + 1) for f in den]
            text += "/" + (bottom[0] if len(bottom) == 1 else "(" + "*".join(bottom) + ")")
        return neg, text

    def _pow(self, e):
        base, ex = e.args
        if type(base).__name__ == "Exp1":
            return f"exp({self._print(ex, 0)})", _ATOM
        if ex.is_Integer:
            n = int(ex)
            b = self._print(base, _ATOM)
            if 2 <= n <= 4:
                # parenthesised: a power may stand in a denominator, where x/l*l would be wrong
                return "(" + "*".join([b] * n) + ")", _ATOM
            if n == -1:
                return f"1.0/{b}", _MUL
            if -4 <= n <= -2:
                return f"1.0/({'*'.join([b] * -n)})", _MUL
        if ex == se.Rational(1, 2):
            return f"sqrt({self._print(base, 0)})", _ATOM
        if ex == se.Rational(-1, 2):
            return f"1.0/sqrt({self._print(base, 0)})", _MUL
        return f"pow({self._print(base, 0)}, {self._print(ex, 0)})", _ATOM


def _number(e):
    if e.is_Integer:
        n = int(e)
        text = f"{n}.0" if abs(n) < 2**53 else repr(float(n))
    else:
        text = repr(float(e))
    return (text, _ADD) if text.startswith("-") else (text, _ATOM)


def _split(e):
    """``(coefficient, numerator factors, denominator factors)`` of a product."""
    coeff, num, den = se.Integer(1), [], []
    for f in e.args:
        if f.is_Number:
            coeff = coeff * f
        elif isinstance(f, se.Pow) and f.args[1].is_Number and f.args[1].is_negative \
                and type(f.args[0]).__name__ != "Exp1":
            den.append(f.args[0] if f.args[1] == -1 else se.Pow(f.args[0], -f.args[1]))
        else:
            num.append(f)
    return coeff, num, den


def count_ops(expr) -> Counter:
    """Additions, multiplications, divisions and function calls of ``expr`` as printed."""
    ops = Counter()
    _count(to_symengine(expr), ops)
    return ops


def _count(e, ops):
    if isinstance(e, se.Symbol) or e.is_Number or not e.args:
        return
    if isinstance(e, se.Add):
        ops["add"] += len(e.args) - 1
        for a in e.args:
            _count(a, ops)
        return
    if isinstance(e, se.Mul):
        coeff, num, den = _split(e)
        n_num = len(num) + (0 if abs(coeff) == 1 else 1)
        ops["mul"] += max(n_num - 1, 0)
        if den:
            ops["div"] += 1
            ops["mul"] += len(den) - 1
        for f in num + den:
            _count(f, ops)
        return
    if isinstance(e, se.Pow):
        base, ex = e.args
        if type(base).__name__ == "Exp1":
            ops["call"] += 1
            _count(ex, ops)
            return
        if ex.is_Integer and 0 < ex <= 4:  # printed as products, as the printer does
            ops["mul"] += int(ex) - 1
        elif ex.is_Integer and -4 <= ex < 0:
            ops["div"] += 1
            ops["mul"] += -int(ex) - 1
        else:  # sqrt, pow
            ops["call"] += 1
        _count(base, ops)
        return
    # a function; fmin/fmax of n arguments are printed as n - 1 nested calls
    ops["call"] += max(len(e.args) - 1, 1) if type(e).__name__ in ("Max", "Min") else 1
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
    return ops + solve_ops(n)


def solve_ops(n: int) -> Counter:
    """Operations of the forward and backward substitution with a Cholesky factor of order ``n``."""
    ops = Counter()
    for i in range(n):
        ops["mul"] += 2 * i
        ops["add"] += 2 * i
        ops["div"] += 2
    return ops
