"""Linearised natural frequencies and mode shapes of a built model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass
class Modes:
    """``omega`` (rad/s) and ``frequency`` (Hz), ascending; ``vectors[:, k]`` over ``names``
    (mass-normalised); ``M`` and ``K`` the matrices they came from."""

    names: list
    omega: np.ndarray
    frequency: np.ndarray
    vectors: np.ndarray
    M: np.ndarray
    K: np.ndarray

    def table(self, count=None) -> str:
        rows = [f"{'mode':>4}  {'f [Hz]':>12}  {'omega [rad/s]':>14}  largest entries"]
        for k in range(len(self.omega) if count is None else min(count, len(self.omega))):
            v = self.vectors[:, k]
            big = np.argsort(-np.abs(v))[:3]
            entries = ", ".join(f"{self.names[i]} {v[i]:+.3g}" for i in big)
            rows.append(f"{k + 1:>4}  {self.frequency[k]:>12.6g}  {self.omega[k]:>14.6g}  {entries}")
        return "\n".join(rows)


def stiffness(model, t, x, p=None, step=1e-7):
    """``K = -df/dq`` at ``q`` of ``x`` with zero rates and no inputs (central differences)."""
    n = len(model.q_names)
    x0 = np.asarray(x, dtype=float).copy()
    x0[n:] = 0.0
    u0 = np.zeros(n)
    K = np.empty((n, n))
    for j in range(n):
        h = step * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        K[:, j] = -(model.forcing(t, xp, p, u0) - model.forcing(t, xm, p, u0)) / (2 * h)
    return K


def linearised_modes(model, t, x, p=None, step=1e-7) -> Modes:
    n = len(model.q_names)
    x0 = np.asarray(x, dtype=float).copy()
    x0[n:] = 0.0
    M = model.mass_matrix(t, x0, p)
    K = stiffness(model, t, x0, p, step)
    w2, vecs = scipy.linalg.eig(K, M)
    w2 = w2.real
    order = np.argsort(w2)
    w2, vecs = w2[order], vecs[:, order].real
    for k in range(n):  # mass-normalise
        s = vecs[:, k] @ M @ vecs[:, k]
        if s > 0:
            vecs[:, k] /= np.sqrt(s)
    omega = np.sqrt(np.clip(w2, 0.0, None))
    return Modes(list(model.q_names), omega, omega / (2 * np.pi), vecs, M, K)
