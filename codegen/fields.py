"""Fields along a beam section as sums of basis functions of ``xi = x / l``.

A vector field is ``sum_b c_b B_b(xi)`` with 3-vector coefficients ``c_b``
(sympy expressions of the link's coordinates) and basis functions ``B_b``
that are products of ``xi^p`` and shape factors (``phiJ`` and its derivatives,
``chiJ``, the foreshortening shape ``HJK``, the twist shape ``TJK``, the slope-product rate ``DJK``; see :mod:`appell.shapes`). Products
of fields stay in that form, and every integral over the section becomes a sum
of coefficients times numeric shape integrals, which the generated code takes
as runtime parameters: nothing is integrated symbolically.

The material derivative of a field follows a material point, which moves in
``xi`` at ``xi_dot = (l_dot / l) (1 - xi)`` when the material slides through
the clamp at the rate the section's length ``l`` changes.
"""

from __future__ import annotations

from collections import defaultdict

import sympy as sp

from .vectors import cross as _vcross

ONE = (0, ())  # the basis function 1


def basis(p=0, *factors):
    return (p, tuple(sorted(factors)))


def mul_basis(a, b):
    return (a[0] + b[0], tuple(sorted(a[1] + b[1])))


def key(b) -> str:
    """The printable key of a basis function (``"xi^2*phi1''*H1_2"``)."""
    parts = [f"xi^{b[0]}"] if b[0] else []
    for f in b[1]:
        if f[0] in ("H", "T", "D"):
            parts.append(f"{f[0]}{f[1]}_{f[2]}")
        else:
            parts.append(f"{f[0]}{f[1]}" + "'" * f[2])
    return "*".join(parts) or "1"


def dxi(b):
    """``d/dxi`` of a basis function: list of ``(integer coefficient, basis)``."""
    p, factors = b
    out = []
    if p:
        out.append((p, (p - 1, factors)))
    for i, f in enumerate(factors):
        rest = factors[:i] + factors[i + 1 :]
        if f[0] == "H":  # H_jk' = phi_j' phi_k'
            new = (("phi", f[1], 1), ("phi", f[2], 1))
        elif f[0] == "T":  # T_jk' = chi_j' chi_k (the twist of a torsionally rigid beam, see .flexible)
            new = (("chi", f[1], 1), ("chi", f[2], 0))
        elif f[0] == "D":  # D_jk = (chi_j chi_k)', D_jk' = chi_j'' chi_k + 2 chi_j' chi_k' + chi_j chi_k''
            j, k = f[1], f[2]
            for c, pair in ((1, (("chi", j, 2), ("chi", k, 0))), (2, (("chi", j, 1), ("chi", k, 1))),
                            (1, (("chi", j, 0), ("chi", k, 2)))):
                out.append((c, (p, tuple(sorted(rest + pair)))))
            continue
        else:
            new = ((f[0], f[1], f[2] + 1),)
        out.append((1, (p, tuple(sorted(rest + new)))))
    return out


class Field:
    """``{basis: (cx, cy, cz)}``; scalar fields use 1-tuples."""

    def __init__(self, terms=None, dim=3):
        self.dim = dim
        self.terms = {}
        for b, c in (terms or {}).items():
            self._add(b, c)

    def _add(self, b, c):
        c = tuple(sp.sympify(x) for x in c)
        if b in self.terms:
            c = tuple(x + y for x, y in zip(self.terms[b], c))
        if all(x == 0 for x in c):
            self.terms.pop(b, None)
        else:
            self.terms[b] = c

    @staticmethod
    def constant(vec):
        return Field({ONE: tuple(vec)}, len(vec))

    def copy(self):
        f = Field(dim=self.dim)
        f.terms = dict(self.terms)
        return f

    def __add__(self, other):
        out = self.copy()
        for b, c in other.terms.items():
            out._add(b, c)
        return out

    def scale(self, k):
        return Field({b: tuple(k * x for x in c) for b, c in self.terms.items()}, self.dim)

    def map(self, fn):
        """Apply ``fn`` to every coefficient vector (e.g. a rotation, or naming)."""
        return Field({b: tuple(fn(c)) for b, c in self.terms.items()}, self.dim)

    def map_scalars(self, fn):
        return Field({b: tuple(fn(x) for x in c) for b, c in self.terms.items()}, self.dim)

    def component(self, i):
        return Field({b: (c[i],) for b, c in self.terms.items()}, 1)

    def transverse(self):
        return Field({b: (sp.Integer(0), c[1], c[2]) for b, c in self.terms.items()}, 3)


def cross_const(v, F: Field) -> Field:
    """``v x F`` for a constant vector ``v``."""
    return F.map(lambda c: _vcross(v, c))


def cross(F: Field, G: Field) -> Field:
    out = Field()
    for b1, c1 in F.terms.items():
        for b2, c2 in G.terms.items():
            out._add(mul_basis(b1, b2), _vcross(c1, c2))
    return out


def dot(F: Field, G: Field) -> Field:
    out = Field(dim=1)
    for b1, c1 in F.terms.items():
        for b2, c2 in G.terms.items():
            out._add(mul_basis(b1, b2), (sp.Add(*(x * y for x, y in zip(c1, c2))),))
    return out


def outer_sym(F: Field) -> Field:
    """The six entries ``(xx, yy, zz, xy, xz, yz)`` of ``F F^T`` as a 6-dim field."""
    idx = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    out = Field(dim=6)
    items = list(F.terms.items())
    for b1, c1 in items:
        for b2, c2 in items:
            out._add(mul_basis(b1, b2), tuple(c1[i] * c2[j] for i, j in idx))
    return out


def material_derivative(F: Field, dt, rate) -> Field:
    """``D F = sum_b dt(c_b) B_b + c_b B_b'(xi) rate (1 - xi)``, ``rate = l_dot / l``.

    ``dt`` differentiates a coefficient along the coordinate rates.
    """
    out = Field(dim=F.dim)
    for b, c in F.terms.items():
        out._add(b, tuple(dt(x) for x in c))
        for k, db in dxi(b):
            out._add(db, tuple(k * rate * x for x in c))
            out._add((db[0] + 1, db[1]), tuple(-k * rate * x for x in c))
    return out


class ShapeIntegrals:
    """Registers the shape integrals (and tip values) a section's equations use as parameters."""

    def __init__(self, prefix: str, params: dict):
        self.prefix = prefix  # e.g. "arm.front"
        self.params = params  # name -> Symbol, extended in first-use order

    def _symbol(self, name):
        if name not in self.params:
            self.params[name] = sp.Symbol("p__" + name.replace(".", "__").replace("[", "_").replace("]", "_")
                                          .replace("*", "_x_").replace("'", "d").replace("^", "p"), real=True)
        return self.params[name]

    def integral(self, b):
        """``int_0^1 B_b dxi``: a number for powers of ``xi``, else a parameter."""
        if not b[1]:
            return sp.Rational(1, b[0] + 1)
        return self._symbol(f"{self.prefix}.int[{key(b)}]")

    def at_tip(self, b):
        """``B_b(1)``."""
        if not b[1]:
            return sp.Integer(1)
        return self._symbol(f"{self.prefix}.at1[{key((0, b[1]))}]")

    def integrate(self, F: Field):
        """``int_0^1 F dxi`` as a tuple of expressions."""
        return self._contract(F, self.integral)

    def evaluate_at_tip(self, F: Field):
        """``F(1)`` as a tuple of expressions."""
        return self._contract(F, self.at_tip)

    @staticmethod
    def _contract(F: Field, value_of):
        acc = defaultdict(list)
        for b, c in F.terms.items():
            s = value_of(b)
            for i, x in enumerate(c):
                acc[i].append(s * x)
        return tuple(sp.Add(*acc[i]) for i in range(F.dim))
