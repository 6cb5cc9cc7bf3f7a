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

The basis functions ``phiJ`` of a section are one of three mode bases (the link's ``basis``):
the modes of the cantilever loaded at its tip by what it carries (``"clamped-loaded"``, the
default: :class:`LoadedEulerBernoulli` or :class:`TimoshenkoShapes` with the load of :func:`tip_load`), the clamped–free modes, or
clamped–free modes with the static shapes of a tip force and moment (:class:`StaticCorrection`).
The generated code does not depend on the choice: it only changes the shape integrals.

Euler–Bernoulli clamped–free shapes are the exact eigenfunctions, normalised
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
#: mode bases of a flexible link's front section (see :class:`ShapeFunctions`)
BASES = ("clamped-loaded", "clamped-free", "static-correction")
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
    ``V = C1 cosh(alpha xi) + C2 sinh(alpha xi) + C3 cos(beta xi) + C4 sin(beta xi)`` (computed with
    decaying exponentials in place of cosh and sinh, :meth:`_fields`)
    with ``alpha^2, beta^2 = -/+ b^2 (1 + gamma) / (2 s^2) + b sqrt(b^2 (gamma - 1)^2 / (4 s^4) + 1)``.
    Clamped at 0 (``V = Psi = 0``) and free at 1 (``Psi' = 0``, ``V' - Psi = 0``):
    the frequency equation is the determinant of that 4x4 system; each root's
    null vector gives the mode pair, normalised to ``int_0^1 phi^2 = 1``, with
    ``phi = V / N`` and ``chi = Psi / N`` (so ``psi = chi a / l`` for a deflection
    ``v = phi a``).
    """

    def __init__(self, slenderness: float, gamma: float, n: int, tip: tuple[float, float] = (0.0, 0.0)):
        self.s, self.gamma, self.n = float(slenderness), float(gamma), int(n)
        self.mu, self.iota = map(float, tip)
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
        """Deflection and rotation (non-dimensional) from the four constants, d-th derivative.

        The hyperbolic part is written with the decaying exponentials ``exp(-alpha xi)`` and
        ``exp(alpha (xi - 1))`` (not cosh and sinh, which reach ``exp(alpha)`` and cancel), so that the
        boundary matrix stays well conditioned and the higher modes keep their digits (with cosh and
        sinh a slender beam's 7th mode missed ``phi(0) = 0`` by 3e-5)."""
        alpha, beta = self._wave_numbers(b)
        s2, g = self.s**2, self.gamma
        c1, c2, c3, c4 = coef
        # deflection phi = C1 exp(-alpha x) + C2 exp(alpha (x - 1)) + C3 cos(beta x) + C4 sin(beta x)
        # rotation chi  = k1 (-C1 exp(-alpha x) + C2 exp(alpha (x - 1))) + k2 (-C3 sin + C4 cos)
        k1 = (alpha**2 + g * b**2 / s2) / alpha
        k2 = (beta**2 - g * b**2 / s2) / beta
        bx = beta * xi
        e1 = (-alpha) ** d * np.exp(-alpha * xi)
        e2 = alpha**d * np.exp(alpha * (xi - 1.0))
        co, si = np.cos(bx), np.sin(bx)
        # (cos, sin) turn by a quarter period with each derivative
        cos_d = [co, -si, -co, si][d % 4]
        sin_d = [si, co, -si, -co][d % 4]
        phi = c1 * e1 + c2 * e2 + beta**d * (c3 * cos_d + c4 * sin_d)
        chi = k1 * (-c1 * e1 + c2 * e2) + k2 * beta**d * (-c3 * sin_d + c4 * cos_d)
        return phi, chi

    def _bc_matrix(self, b):
        """Clamped at 0 (phi = chi = 0), free at 1 (moment chi' = 0, shear phi' - chi = 0), or loaded there
        by the tip mass ``mu`` and rotary inertia ``iota`` (over ``rho A l`` and ``rho A l^3``):
        ``chi' = b^2 iota chi`` and ``phi' - chi = (gamma / s^2) b^2 mu phi``; for an array of ``b``, the
        matrices stacked along the first axis."""
        entries = []
        b2 = np.asarray(b, float) ** 2
        for xi, kind in ((0.0, "clamped"), (1.0, "free")):
            cols = []
            for e in np.eye(4):
                phi, chi = self._fields(b, xi, e)
                if kind == "clamped":
                    cols.append((phi, chi))
                else:
                    dphi, dchi = self._fields(b, xi, e, d=1)
                    cols.append((dchi - b2 * self.iota * chi,
                                 dphi - chi - self.gamma / self.s**2 * b2 * self.mu * phi))
            entries.append([c[0] for c in cols])
            entries.append([c[1] for c in cols])
        shape = np.shape(b)
        out = np.array([[np.broadcast_to(v, shape) for v in row] for row in entries])
        return np.moveaxis(out, (0, 1), (-2, -1))

    def _det(self, b):
        return np.linalg.det(self._bc_matrix(b))

    def _roots(self):
        """The first ``n`` roots, bracketed by sign changes of the determinant on a grid finer than their
        spacing (about ``2 pi sqrt(b)``), a block at a time."""
        from scipy.optimize import brentq

        roots, b = [], 0.5
        cutoff = self.s**2 / np.sqrt(self.gamma)
        f0 = self._det(b)
        while len(roots) < self.n:
            grid = [b]
            for _ in range(256):
                grid.append(grid[-1] + 0.03 * max(1.0, np.sqrt(grid[-1])))
            grid = np.array(grid[1:])
            beyond = grid >= cutoff
            values = self._det(grid[~beyond])
            for b1, f1 in zip(grid[~beyond], values):
                if np.sign(f1) != np.sign(f0):
                    roots.append(brentq(self._det, b, b1, xtol=1e-14))
                    if len(roots) == self.n:
                        return roots
                b, f0 = b1, f1
            if beyond.any():
                raise ValueError(
                    f"only {len(roots)} Timoshenko modes lie below the cut-off frequency at slenderness "
                    f"{self.s:.3g}; use modes = {max(len(roots), 1)} or a more slender beam")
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


@functools.lru_cache(maxsize=None)
def _gauss_square():
    """The nodes of ``int_0^xi`` at every quadrature node ``xi``: ``outer(x, x)``."""
    x, _ = _gauss()
    return np.outer(x, x)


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
    """Numeric basis functions of one beam theory and basis, evaluated at quadrature nodes or at 1.

    ``basis`` (:data:`BASES`):

    * ``"clamped-loaded"``: the modes of the cantilever carrying the tip mass ``load[0]`` and rotary inertia
      ``load[1]`` (non-dimensional; :class:`LoadedEulerBernoulli`, or :class:`TimoshenkoShapes` with a
      ``tip``), exact; with no load, the clamped–free modes themselves;
    * ``"clamped-free"``: the clamped–free modes;
    * ``"static-correction"``: the first ``modes - 2`` clamped–free modes and the static shapes of a unit
      tip force and a unit tip moment (the force's alone for ``modes = 1``), as the Ritz modes of the bare
      cantilever in that space (:class:`StaticCorrection`).
    """

    def __init__(self, theory: str, modes: int, slenderness: float | None = None, gamma: float | None = None,
                 basis: str = "clamped-free", load: tuple[float, float] = (0.0, 0.0)):
        if basis not in BASES:
            raise ValueError(f"unknown mode basis {basis!r}; expected one of {BASES}")
        if basis == "clamped-loaded" and not any(load):
            basis = "clamped-free"  # nothing on the tip: the clamped–free modes are the loaded ones
        self.theory, self.basis, self.modes = theory, basis, int(modes)
        kept = max(modes - 2, 0) if basis == "static-correction" else modes
        tip = load if basis == "clamped-loaded" else (0.0, 0.0)
        if theory == "timoshenko":
            self.tbt = TimoshenkoShapes(slenderness, gamma, kept, tip)
        elif basis == "clamped-loaded":
            self.eb = LoadedEulerBernoulli(modes, tip)
        if basis == "static-correction":
            self.ritz = StaticCorrection(self._clamped_free, modes, kept, theory, slenderness, gamma)

    def _clamped_free(self, kind, j, d, xi):
        """Mode ``j`` of the beam without static shapes: clamped–free, or clamped-loaded."""
        if self.theory == "timoshenko":
            return self.tbt.shape(kind, j, d, xi)
        if kind == "chi":  # Euler–Bernoulli: the section turns with the slope
            d += 1
        return self.eb.shape(j, d, xi) if self.basis == "clamped-loaded" else eb_shape(j, d, xi)

    def __call__(self, kind, j, d, xi):
        if self.basis == "static-correction":
            return self.ritz(kind, j, d, xi)
        return self._clamped_free(kind, j, d, xi)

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
        nodes = _gauss_square() if xi is x else np.outer(xi, x)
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


class _Combination:
    """Basis functions ``sum_a C[j, a] base_a`` of base functions; values of all base functions at the
    quadrature nodes (and their squares' nodes) are kept, so a function there costs one product."""

    def _table(self, kind, d, xi):
        canonical = xi is _gauss()[0] or xi is _gauss_square()
        key = (kind, d, id(xi))
        if canonical and key in self._tables:
            return self._tables[key]
        values = np.array([self._base(kind, a, d, xi) for a in range(self.coefficients.shape[1])])
        if canonical:
            self._tables[key] = values
        return values

    def __call__(self, kind, j, d, xi):
        xi = xi if isinstance(xi, np.ndarray) else np.asarray(xi, float)
        return np.tensordot(self.coefficients[j - 1], self._table(kind, d, xi), axes=1)


class StaticCorrection(_Combination):
    """The static-correction basis: clamped–free modes with the static shapes of the loads at the tip.

    A link whose tip carries a joint, further links or a payload is loaded there by a force and a
    moment; the clamped–free modes have no shear and no moment at the tip and converge slowly to that
    deflection. This basis keeps the first ``kept`` clamped–free modes and adds the static deflections of
    the cantilever under a unit tip force and a unit tip moment (non-dimensional in ``xi``):

    * Euler–Bernoulli: ``phi_F = xi^2/2 - xi^3/6``, ``phi_M = xi^2/2`` (``chi = phi'``);
    * Timoshenko (slenderness ``s``, ``gamma = E / (kappa G)``): ``chi_F = xi - xi^2/2``,
      ``phi_F = xi^2/2 - xi^3/6 + (gamma / s^2) xi`` (constant shear); ``chi_M = xi``, ``phi_M = xi^2/2``.

    (``modes = kept + 1``: the tip-force shape alone.) The static shapes less their parts along the kept
    modes (orthogonal to them in mass, hence in stiffness: those are eigenfunctions) are turned into the
    Ritz modes of the bare cantilever: the eigenvectors of ``K c = lambda M c`` with the beam theory's own
    stiffness and mass (:meth:`gram`). Every function is normalised to ``int phi^2 = 1``, the static ones
    with positive tip values, so the first ``kept`` are the clamped–free modes as they are.
    """

    def __init__(self, clamped_free, modes: int, kept: int, theory: str, slenderness=None, gamma=None):
        self.cf, self.modes, self.kept, self.theory = clamped_free, int(modes), int(kept), theory
        self.statics = ("F", "M")[: self.modes - self.kept]
        self._tables = {}
        self.g_s2 = float(gamma) / float(slenderness) ** 2 if theory == "timoshenko" else 0.0
        self.inv_s2 = 1.0 / float(slenderness) ** 2 if theory == "timoshenko" else 0.0
        count = self.modes
        eye = np.eye(count)
        self.coefficients = eye  # while the base is the basis
        modes_, statics = eye[:kept], eye[kept:]
        m_cf, _ = self.gram(modes_)
        m_x, _ = self.gram(statics, modes_)
        residual = statics - (m_x / np.diag(m_cf)[None, :]) @ modes_ if kept else statics
        m_r, k_r = self.gram(residual)
        scale = 1.0 / np.sqrt(np.diag(m_r))
        from scipy.linalg import eigh

        _, vec = eigh(scale[:, None] * k_r * scale[None, :], scale[:, None] * m_r * scale[None, :])
        C = np.vstack([modes_, (scale[:, None] * vec).T @ residual])  # row j: basis function j over the base
        x, w = _gauss()
        phi = C @ self._table("phi", 0, x)
        C /= np.sqrt(np.diag((phi * w) @ phi.T))[:, None]  # int phi^2 = 1
        tip = C[kept:] @ self._table("phi", 0, np.array([1.0]))[:, 0]
        C[kept:] *= np.sign(tip)[:, None]
        self.coefficients = C

    def gram(self, F, G=None):
        """The mass and stiffness matrices of functions ``F @ basis`` and ``G @ basis`` (rows of
        coefficients over the current basis, :attr:`coefficients`) in the bare cantilever: Euler–Bernoulli
        ``int phi phi`` and ``int phi'' phi''``; Timoshenko ``int phi phi + s^-2 int chi chi`` and
        ``int chi' chi' + (s^2/gamma) int (phi' - chi)(phi' - chi)``, the operator of
        :class:`TimoshenkoShapes`, whose modes are orthogonal in them."""
        G = F if G is None else G
        x, w = _gauss()
        f = {(k, d): F @ self.coefficients @ self._table(k, d, x) for k, d in _GRAM_FIELDS}
        g = {(k, d): G @ self.coefficients @ self._table(k, d, x) for k, d in _GRAM_FIELDS}
        mass = (f["phi", 0] * w) @ g["phi", 0].T + self.inv_s2 * (f["chi", 0] * w) @ g["chi", 0].T
        stiff = (f["chi", 1] * w) @ g["chi", 1].T
        if self.theory == "timoshenko":
            stiff = stiff + ((f["phi", 1] - f["chi", 0]) * w) @ (g["phi", 1] - g["chi", 0]).T / self.g_s2
        return mass, stiff

    def _base(self, kind, a, d, xi):
        """Base function ``a`` (0-based): clamped–free mode ``a + 1`` for ``a < kept``, then the tip-force
        and tip-moment static shapes."""
        if a < self.kept:
            return self.cf(kind, a + 1, d, xi)
        which = self.statics[a - self.kept]
        if self.theory == "timoshenko" and kind == "chi":
            coef = (0.0, 1.0, -0.5) if which == "F" else (0.0, 1.0)
        else:
            if kind == "chi":  # Euler–Bernoulli: the slope
                d += 1
            coef = (0.0, self.g_s2 if kind == "phi" else 0.0, 0.5, -1.0 / 6.0) if which == "F" else (0.0, 0.0, 0.5)
        poly = np.polynomial.Polynomial(coef)
        return poly.deriv(d)(xi) if d else poly(xi)


_GRAM_FIELDS = (("phi", 0), ("phi", 1), ("chi", 0), ("chi", 1))


class LoadedEulerBernoulli:
    """Modes of the Euler–Bernoulli cantilever clamped at 0 and carrying at 1 a point mass ``mu`` and a
    rotary inertia ``iota`` (over ``rho A l`` and ``rho A l^3``), "clamped-mass" modes (Bellezza, Lanari &
    Ulivi 1990; De Luca & Siciliano 1991), exact.

    ``phi = C1 exp(-beta xi) + C2 exp(beta (xi - 1)) + C3 cos(beta xi) + C4 sin(beta xi)`` (the decaying
    exponentials keep the boundary matrix well conditioned), clamped at 0 (``phi = phi' = 0``) and
    loaded at 1: ``phi''(1) = beta^4 iota phi'(1)``, ``phi'''(1) = -beta^4 mu phi(1)``. The roots ``beta_j``
    of the boundary determinant give ``omega_j = beta_j^2 sqrt(E I / (rho A l^4))``; each mode is
    normalised to ``int_0^1 phi^2 = 1`` with the clamped–free modes' tip signs ``(-1)^(j+1)``.
    """

    def __init__(self, n: int, tip: tuple[float, float]):
        self.n = int(n)
        self.mu, self.iota = map(float, tip)
        self.beta = self._roots()
        self.coef = [self._coefficients(b, j) for j, b in enumerate(self.beta, start=1)]

    @staticmethod
    def _value(beta, xi, coef, d=0):
        beta = np.asarray(beta, float)
        c1, c2, c3, c4 = coef
        x = beta * xi
        trig = [(np.cos(x), np.sin(x)), (-np.sin(x), np.cos(x)), (-np.cos(x), -np.sin(x)),
                (np.sin(x), -np.cos(x))][d % 4]
        return (c1 * (-beta) ** d * np.exp(-x) + c2 * beta**d * np.exp(beta * (xi - 1.0))
                + beta**d * (c3 * trig[0] + c4 * trig[1]))

    def _bc_matrix(self, beta):
        """Rows: ``phi(0)``, ``phi'(0)``, the moment and the shear conditions at 1; columns: the four
        constants; for an array of ``beta``, stacked along the first axis."""
        beta = np.asarray(beta, float)
        b4 = beta**4
        cols = []
        for e in np.eye(4):
            v = {(xi, d): self._value(beta, xi, e, d) for xi, d in ((0.0, 0), (0.0, 1), (1.0, 0), (1.0, 1),
                                                                   (1.0, 2), (1.0, 3))}
            cols.append((v[0.0, 0], v[0.0, 1], v[1.0, 2] - b4 * self.iota * v[1.0, 1],
                         v[1.0, 3] + b4 * self.mu * v[1.0, 0]))
        out = np.array([[np.broadcast_to(r, beta.shape) for r in col] for col in cols])  # [column][row]
        return np.moveaxis(out, (1, 0), (-2, -1))

    def _det(self, beta):
        return np.linalg.det(self._bc_matrix(beta))

    def _roots(self):
        from scipy.optimize import brentq

        grid = np.arange(0.05, (self.n + 2) * np.pi, 0.01)
        values = self._det(grid)
        found = [brentq(self._det, a, b, xtol=1e-15) for a, b, fa, fb in zip(grid, grid[1:], values, values[1:])
                 if np.sign(fa) != np.sign(fb)]
        return found[: self.n]

    def _coefficients(self, beta, j):
        _, _, vt = np.linalg.svd(self._bc_matrix(beta))
        coef = vt[-1]
        x, w = _gauss()
        coef = coef / np.sqrt(np.sum(w * self._value(beta, x, coef) ** 2))
        tip = float(self._value(beta, 1.0, coef))
        return coef if np.sign(tip) == (-1) ** (j + 1) else -coef

    def omega_nondim(self, j):
        """``beta_j^2``: ``omega_j = beta_j^2 sqrt(E I / (rho A l^4))``."""
        return self.beta[j - 1] ** 2

    def shape(self, j, d, xi):
        return self._value(self.beta[j - 1], np.asarray(xi, float), self.coef[j - 1], d)


def link_shapes(link, basis: str = "clamped-free", load: tuple[float, float] = (0.0, 0.0)) -> ShapeFunctions:
    """The shape functions of a flexible link's section in ``basis`` (with the non-dimensional tip
    ``load`` of ``"clamped-loaded"``)."""
    if basis != "clamped-loaded":
        load = (0.0, 0.0)
    if link.beam == "timoshenko":
        r = np.sqrt(min(link.section.Iy, link.section.Iz) / link.section.area)
        gamma = link.material.youngs_modulus / (link.material.shear_coefficient * link.material.shear_modulus)
        return _shapes("timoshenko", link.modes, float(link.front_length / r), float(gamma), basis, load)
    return _shapes("euler-bernoulli", link.modes, None, None, basis, load)


def section_shapes(spec, link, section: str = "front") -> ShapeFunctions:
    """The shape functions of ``link``'s ``"front"`` or ``"tail"`` section in ``spec``: the front in the
    link's ``basis`` (loaded by :func:`tip_load`), a flexible tail (whose end is free) clamped–free."""
    if section != "front":
        return link_shapes(link)
    return link_shapes(link, link.basis, tip_load(spec, link) if link.basis == "clamped-loaded" else (0.0, 0.0))


def tip_load(spec, link) -> tuple[float, float]:
    """The tip load of ``link``'s clamped-loaded modes, non-dimensional: ``(mu, iota)``, the mass and the
    rotary inertia the tip carries at rest over ``rho A l0`` and ``rho A l0^3`` of its front section.

    The mass is the payload's and every outboard link's (its beam or body and its payload). The rotary
    inertia, about the tip for the tip's turn in bending (the mean of its y and z axes), is the
    payload's and that of the outboard links the tip turns with: across fixed and prismatic joints and
    revolute joints that are locked or prescribed, up to the first free revolute joint (its link turns
    freely about its axis, the turn of the tip's in-plane bending). Evaluated at the reference
    configuration (every coordinate 0) with the spec's values; runtime parameters do not change it.
    """
    links = list(spec.links)
    i = next(k for k, other in enumerate(links) if other is link)
    rho_a_l = link.material.density * link.section.area * link.front_length
    mass = link.payload.mass if link.payload is not None else 0.0
    turn = _mean_bending(np.asarray(_inertia_matrix(link.payload.inertia))) if link.payload is not None else 0.0
    R, o, rigid = np.eye(3), np.zeros(3), True  # the outboard collar's frame in this tip's, while it turns with it
    for other in links[i + 1:]:
        body = other.rigid_body()
        mass += body.mass + (other.payload.mass if other.payload is not None else 0.0)
        free_turn = other.has_revolute and other.revolute is not None and other.revolute.mode == "free"
        rigid = rigid and not free_turn
        if not rigid:
            continue
        R, o = R @ _rpy(other.offset.rpy), o + R @ np.asarray(other.offset.xyz, float)
        parts = [(body.mass, np.asarray(body.com, float), np.asarray(_inertia_matrix(body.inertia)))]
        if other.payload is not None:
            parts.append((other.payload.mass, np.array([other.front_length, 0.0, 0.0]),
                          np.asarray(_inertia_matrix(other.payload.inertia))))
        for m, com, inertia in parts:
            d = o + R @ com
            turn += _mean_bending(R @ inertia @ R.T + m * (d @ d * np.eye(3) - np.outer(d, d)))
        R, o = R, o + R @ np.array([other.front_length, 0.0, 0.0])  # on to its tip
    return mass / rho_a_l, turn / (rho_a_l * link.front_length**2)


def _mean_bending(inertia) -> float:
    """The tip's turn in bending, about its y and z axes alike: the mean of those entries."""
    return 0.5 * float(inertia[1, 1] + inertia[2, 2])


def _inertia_matrix(entries):
    ixx, iyy, izz, ixy, ixz, iyz = entries
    return ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))


def _rpy(rpy):
    r, p, y = rpy
    cr, sr, cp, sp_, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp_], [0.0, 1.0, 0.0], [-sp_, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


@functools.lru_cache(maxsize=64)
def _shapes(theory, modes, slenderness, gamma, basis, load=(0.0, 0.0)):
    # the Timoshenko roots take a scan of the frequency equation: find them once per beam
    return ShapeFunctions(theory, modes, slenderness, gamma, basis, load)


_SHAPE_PARAM = re.compile(r"^(?P<link>[A-Za-z_]\w*)\.(?P<section>front|tail)\.(?P<kind>int|at1)\[(?P<key>[^\]]+)\]$")


def is_shape_param(name: str) -> bool:
    return bool(_SHAPE_PARAM.match(name))


def shape_param_value(spec, name: str) -> float:
    """The default value of a shape parameter of the generated code, from the spec's beam theory."""
    m = _SHAPE_PARAM.match(name)
    if not m:
        raise KeyError(f"{name!r} is not a shape parameter")
    link = next(link for link in spec.links if link.name == m["link"])
    shapes = section_shapes(spec, link, m["section"])
    return shapes.integral(m["key"]) if m["kind"] == "int" else shapes.at_tip(m["key"])
