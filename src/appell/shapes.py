"""Assumed-mode shapes of clamped–free beams and the shape integrals the generated code uses.

A flexible section of current length ``l`` deflects as ``v = sum_j phi_j(xi) a_j``
with ``xi = x / l``; every integral along it is ``l`` times a numeric shape
integral ``int_0^1 B_1 B_2 ... dxi`` of basis functions. The generated code takes
those integrals (and the basis values at the tip, ``xi = 1``) as runtime
parameters named ``"<link>.<section>.int[<key>]"`` and ``"<link>.<section>.at1[<key>]"``,
where ``<key>`` is a product of factors joined by ``*``:

* ``xi^p``: a power of ``xi``;
* ``phiJ``, ``phiJ'``, ``phiJ''``...: mode ``J`` (deflection shape) and its ``xi`` derivatives;
* ``chiJ``, ``chiJ'``: the section-rotation shape of mode ``J`` (Timoshenko; ``phiJ'`` for
  Euler–Bernoulli);
* ``HJK``: the foreshortening shape ``int_0^xi phiJ' phiK' dxi'``.

This module computes them with numpy (Gauss–Legendre quadrature); it never
imports sympy.

Euler–Bernoulli shapes are the exact clamped–free eigenfunctions, normalised
to ``int_0^1 phi^2 = 1``. Timoshenko shapes are the clamped–free mode pairs of
Han, Benaroya & Wei (1999) at the slenderness of the link's front section at
``eta = 0``, normalised the same way; when the length changes they are kept as
admissible functions (non-dimensional form), so their frequencies are exact at
the reference length only.
"""

from __future__ import annotations

import functools
import re

import numpy as np

_GAUSS_POINTS = 96
_FACTOR = re.compile(r"^(?:xi\^(\d+)|(phi|chi)(\d+)('*)|([HTD])(\d+)_(\d+))$")


# -- Euler–Bernoulli ----------------------------------------------------------

@functools.lru_cache(maxsize=None)
def eb_roots(n: int) -> tuple[float, ...]:
    """First ``n`` roots ``beta`` of ``1 + cos(beta) cosh(beta) = 0`` (clamped–free)."""
    from scipy.optimize import brentq  # here, not at the top: importing appell stays cheap
    f = lambda b: np.cos(b) * np.cosh(b) + 1.0  # noqa: E731
    roots = []
    for k in range(n):
        guess = (2 * k + 1) * np.pi / 2
        roots.append(brentq(f, guess - 1.0, guess + 1.0, xtol=1e-15, rtol=1e-15))
    return tuple(roots)


def eb_shape(j: int, d: int, xi):
    """``d``-th ``xi`` derivative of the normalised Euler–Bernoulli clamped–free mode ``j`` (1-based)."""
    beta = eb_roots(j)[j - 1]
    xi = np.asarray(xi, dtype=float)
    # sigma = (cosh b + cos b) / (sinh b + sin b); write cosh - sigma sinh with
    # exponentials so that large beta loses no digits
    den = np.sinh(beta) + np.sin(beta)
    one_minus_sigma = (np.sin(beta) - np.cos(beta) - np.exp(-beta)) / den
    sigma = 1.0 - one_minus_sigma
    x = beta * xi
    if d % 2 == 0:
        hyper = 0.5 * (one_minus_sigma * np.exp(x) + (1.0 + sigma) * np.exp(-x))  # cosh - sigma sinh
    else:
        hyper = 0.5 * (one_minus_sigma * np.exp(x) - (1.0 + sigma) * np.exp(-x))  # sinh - sigma cosh
    trig = [np.cos(x) - sigma * np.sin(x), -np.sin(x) - sigma * np.cos(x),
            -np.cos(x) + sigma * np.sin(x), np.sin(x) + sigma * np.cos(x)][d % 4]
    # this eigenfunction has int_0^1 phi^2 dxi = 1 as it stands (a test checks it)
    return beta**d * (hyper - trig)


# -- Timoshenko -----------------------------------------------------------------

class TimoshenkoShapes:
    """Clamped–free Timoshenko mode pairs ``(phi_j, chi_j)`` at slenderness ``s = l / r``.

    ``r = sqrt(I / A)``, ``gamma = E / (kappa G)``, ``b^2 = rho A l^4 omega^2 / (E I)``.
    With ``v = l V(xi)`` and the section rotation ``psi = Psi(xi)``, the
    non-dimensional Timoshenko equations (Han, Benaroya & Wei 1999)

        Psi'' + (s^2/gamma)(V' - Psi) + (b^2/s^2) Psi = 0,   V'' - Psi' + (gamma b^2/s^2) V = 0

    have, below the cut-off ``b < s^2 / sqrt(gamma)``, the solutions
    ``V = C1 cosh(alpha xi) + C2 sinh(alpha xi) + C3 cos(beta xi) + C4 sin(beta xi)``
    with ``alpha^2, beta^2 = -/+ b^2 (1 + gamma) / (2 s^2) + b sqrt(b^2 (gamma - 1)^2 / (4 s^4) + 1)``.
    Clamped at 0 (``V = Psi = 0``) and free at 1 (``Psi' = 0``, ``V' - Psi = 0``):
    the frequency equation is the determinant of that 4x4 system; each root's
    null vector gives the mode pair, normalised to ``int_0^1 phi^2 = 1``, with
    ``phi = V / N`` and ``chi = Psi / N`` (so ``psi = chi a / l`` for a deflection
    ``v = phi a``).
    """

    def __init__(self, slenderness: float, gamma: float, n: int):
        self.s, self.gamma, self.n = float(slenderness), float(gamma), int(n)
        self.b = self._roots()
        self.coef = [self._coefficients(b) for b in self.b]

    def _wave_numbers(self, b):
        s2 = self.s**2
        g = self.gamma
        root = np.sqrt((g - 1.0) ** 2 * b**2 / (4.0 * s2**2) + 1.0) * b
        alpha2 = -(1.0 + g) * b**2 / (2.0 * s2) + root  # > 0 below the cut-off
        beta2 = (1.0 + g) * b**2 / (2.0 * s2) + root
        return np.sqrt(alpha2), np.sqrt(beta2)

    def _fields(self, b, xi, coef, d=0):
        """Deflection and rotation (non-dimensional) from the four constants, d-th derivative."""
        alpha, beta = self._wave_numbers(b)
        s2, g = self.s**2, self.gamma
        c1, c2, c3, c4 = coef
        # deflection phi = C1 cosh(alpha x) + C2 sinh(alpha x) + C3 cos(beta x) + C4 sin(beta x)
        # rotation chi  = k1 (C1 sinh + C2 cosh) + k2 (-C3 sin + C4 cos)   (non-dimensional psi l)
        k1 = (alpha**2 + g * b**2 / s2) / alpha
        k2 = (beta**2 - g * b**2 / s2) / beta
        ax, bx = alpha * xi, beta * xi
        ch, sh = np.cosh(ax), np.sinh(ax)
        co, si = np.cos(bx), np.sin(bx)
        # d-th derivatives: cosh <-> sinh alternate; (cos, sin) turn by a quarter period each time
        even = d % 2 == 0
        ch_d, sh_d = (ch, sh) if even else (sh, ch)
        cos_d = [co, -si, -co, si][d % 4]
        sin_d = [si, co, -si, -co][d % 4]
        phi = alpha**d * (c1 * ch_d + c2 * sh_d) + beta**d * (c3 * cos_d + c4 * sin_d)
        chi = k1 * alpha**d * (c1 * sh_d + c2 * ch_d) + k2 * beta**d * (-c3 * sin_d + c4 * cos_d)
        return phi, chi

    def _bc_matrix(self, b):
        """Clamped at 0 (phi = chi = 0), free at 1 (moment chi' = 0, shear phi' - chi = 0)."""
        alpha, beta = self._wave_numbers(b)
        rows = []
        for xi, kind in ((0.0, "clamped"), (1.0, "free")):
            cols = []
            for e in np.eye(4):
                phi, chi = self._fields(b, xi, e)
                if kind == "clamped":
                    cols.append((phi, chi))
                else:
                    dphi, dchi = self._fields(b, xi, e, d=1)
                    cols.append((dchi, dphi - chi))
            rows.append([c[0] for c in cols])
            rows.append([c[1] for c in cols])
        return np.array(rows)

    def _det(self, b):
        return np.linalg.det(self._bc_matrix(b))

    def _roots(self):
        from scipy.optimize import brentq

        roots, b = [], 0.5
        step = 0.01
        f0 = self._det(b)
        cutoff = self.s**2 / np.sqrt(self.gamma)
        while len(roots) < self.n:
            b1 = b + step
            if b1 >= cutoff:
                raise ValueError(
                    f"only {len(roots)} Timoshenko modes lie below the cut-off frequency at slenderness "
                    f"{self.s:.3g}; use modes = {max(len(roots), 1)} or a more slender beam")
            f1 = self._det(b1)
            if np.sign(f1) != np.sign(f0):
                roots.append(brentq(self._det, b, b1, xtol=1e-14))
            b, f0 = b1, f1
        return roots

    def _coefficients(self, b):
        A = self._bc_matrix(b)
        _, _, vt = np.linalg.svd(A)
        coef = vt[-1]
        x, w = _gauss()
        phi, _ = self._fields(b, x, coef)
        coef = coef / np.sqrt(np.sum(w * phi**2))
        phi1, _ = self._fields(b, 1.0, coef)
        return coef if phi1 >= 0 else -coef  # the sign of the EB shapes' tip values alternates; fix it here

    def omega_nondim(self, j):
        """Non-dimensional frequency ``b_j``: ``omega_j = b_j sqrt(E I / (rho A l^4))``."""
        return self.b[j - 1]

    def shape(self, kind, j, d, xi):
        phi, chi = self._fields(self.b[j - 1], np.asarray(xi, float), self.coef[j - 1], d)
        return phi if kind == "phi" else chi


@functools.lru_cache(maxsize=None)
def _gauss(n: int = _GAUSS_POINTS):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


# -- shape integrals --------------------------------------------------------------

def parse_key(key: str):
    """``"xi^2*phi1''*H1_2"`` -> list of factors ``("xi", 2)``, ``("phi", 1, 2)``, ``("H", 1, 2)``."""
    factors = []
    for part in key.split("*"):
        m = _FACTOR.match(part)
        if not m:
            raise ValueError(f"unknown shape factor {part!r} in {key!r}")
        if m.group(1):
            factors.append(("xi", int(m.group(1))))
        elif m.group(2):
            factors.append((m.group(2), int(m.group(3)), len(m.group(4))))
        else:
            factors.append((m.group(5), int(m.group(6)), int(m.group(7))))
    return factors


class ShapeFunctions:
    """Numeric basis functions of one beam theory, evaluated at quadrature nodes or at 1."""

    def __init__(self, theory: str, modes: int, slenderness: float | None = None, gamma: float | None = None):
        self.theory = theory
        if theory == "timoshenko":
            self.tbt = TimoshenkoShapes(slenderness, gamma, modes)

    def __call__(self, kind, j, d, xi):
        if self.theory == "timoshenko":
            return self.tbt.shape(kind, j, d, xi)
        if kind == "chi":  # Euler–Bernoulli: the section turns with the slope
            return eb_shape(j, d + 1, xi)
        return eb_shape(j, d, xi)

    def factor(self, f, xi):
        if f[0] == "xi":
            return np.asarray(xi, float) ** f[1]
        if f[0] == "H":
            return self._running(("phi", f[1], 1), ("phi", f[2], 1), xi)
        if f[0] == "T":
            return self._running(("chi", f[1], 1), ("chi", f[2], 0), xi)
        if f[0] == "D":
            j, k = f[1], f[2]
            return self("chi", j, 1, xi) * self("chi", k, 0, xi) + self("chi", j, 0, xi) * self("chi", k, 1, xi)
        return self(f[0], f[1], f[2], xi)

    def _running(self, f, g, xi):
        """``int_0^xi f g dxi'`` at every ``xi`` (Gauss–Legendre on each ``[0, xi]``)."""
        xi = np.atleast_1d(np.asarray(xi, float))
        x, w = _gauss()
        nodes = np.outer(xi, x)
        return xi * np.sum(w * self._evaluated(f, nodes) * self._evaluated(g, nodes), axis=1)

    def _evaluated(self, f, xi):
        """``self(*f, xi)``, remembered: the running integrals of a model take the same few shapes on
        the same nodes over and over (``H12``, ``H13`` ... all need ``phi1'``)."""
        memo = self.__dict__.setdefault("_memo", {})
        key = (f, xi.shape, xi.tobytes())
        if key not in memo:
            memo[key] = self(*f, xi)
        return memo[key]

    @functools.lru_cache(maxsize=None)
    def _on_nodes(self, f):
        """``factor(f)`` at the quadrature nodes: a model's integrals share a few dozen factors."""
        values = self.factor(f, _gauss()[0])
        values.setflags(write=False)
        return values

    @functools.lru_cache(maxsize=None)
    def integral(self, key: str) -> float:
        x, w = _gauss()
        values = np.ones_like(x)
        for f in parse_key(key):
            values = values * self._on_nodes(f)
        return float(np.sum(w * values))

    @functools.lru_cache(maxsize=None)
    def at_tip(self, key: str) -> float:
        value = 1.0
        for f in parse_key(key):
            value *= float(np.squeeze(self.factor(f, np.array([1.0]))))
        return value


def link_shapes(link) -> ShapeFunctions:
    """The shape functions a flexible link's sections use."""
    if link.beam == "timoshenko":
        r = np.sqrt(min(link.section.Iy, link.section.Iz) / link.section.area)
        gamma = link.material.youngs_modulus / (link.material.shear_coefficient * link.material.shear_modulus)
        return _shapes("timoshenko", link.modes, float(link.front_length / r), float(gamma))
    return _shapes("euler-bernoulli", link.modes, None, None)


@functools.lru_cache(maxsize=64)
def _shapes(theory, modes, slenderness, gamma):
    # the Timoshenko roots take a scan of the frequency equation: find them once per beam
    return ShapeFunctions(theory, modes, slenderness, gamma)


_SHAPE_PARAM = re.compile(r"^(?P<link>[A-Za-z_]\w*)\.(?P<section>front|tail)\.(?P<kind>int|at1)\[(?P<key>[^\]]+)\]$")


def is_shape_param(name: str) -> bool:
    return bool(_SHAPE_PARAM.match(name))


def shape_param_value(spec, name: str) -> float:
    """The default value of a shape parameter of the generated code, from the spec's beam theory."""
    m = _SHAPE_PARAM.match(name)
    if not m:
        raise KeyError(f"{name!r} is not a shape parameter")
    link = next(link for link in spec.links if link.name == m["link"])
    shapes = link_shapes(link)
    return shapes.integral(m["key"]) if m["kind"] == "int" else shapes.at_tip(m["key"])
