"""The one-pass directional derivative of the link kinematics equals sympy's term-by-term diff."""

import pytest
import sympy as sp

from appell.codegen.rates import Directional

q1, q2, u1, u2, a1, a2, c, y = sp.symbols("q1 q2 u1 u2 a1 a2 c y", real=True)
RATES = {q1: u1, q2: u2, u1: a1, u2: a2, y: 2 * c * u1}  # y: a named intermediate with a registered rate

EXPRESSIONS = [
    sp.sin(q1) * sp.cos(q2) + q1**3 / q2,
    sp.sqrt(1 + q1**2 * u2) * sp.exp(-q2),
    (q1 + q2) ** (q1 * u1),  # a symbolic exponent
    sp.atan2(q1, q2) + sp.Abs(q1 - 3),
    sp.Max(q1, q2) * u1 + y**2 * sp.cos(y),  # Max: sympy's own rules
    c * q1 + 7,  # c has no rate
    sp.Integer(5),
    sp.Piecewise((q1**2, q2 > 0), (u1, True)),
]


@pytest.mark.parametrize("e", EXPRESSIONS, ids=range(len(EXPRESSIONS)))
def test_time_derivative_equals_the_sum_of_partials(e):
    want = sp.Add(*(sp.diff(e, s) * r for s, r in RATES.items()))
    got = Directional(RATES)(e)
    assert not any(isinstance(a, sp.Derivative) for a in sp.preorder_traversal(got))
    for k in range(5):  # equal as functions: at points on both sides of the kinks
        point = {s: 0.37 * (k + 1) * (-1) ** (k + i) + 0.11 * i for i, s in enumerate((q1, q2, u1, u2, a1, a2, c, y))}
        point[q2] = abs(point[q2]) + 0.5  # keep the base of the symbolic power positive
        point[q1], point[u2] = abs(point[q1]), abs(point[u2])  # and of the square root
        g, w = float(got.subs(point)), float(want.subs(point))
        assert abs(g - w) <= 1e-12 * max(1.0, abs(w))


def test_partial_derivative_and_shared_subtrees():
    d = Directional({q1: 1})
    inner = sp.sin(q1 * q2)
    e = inner**2 + inner * u1
    assert sp.expand(d(e) - sp.diff(e, q1)) == 0
    assert inner in d.memo  # the shared subtree was differentiated once and kept
    assert d(u1 * q2) == 0  # no dependence: zero, not an unevaluated derivative
