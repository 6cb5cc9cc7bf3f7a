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


def stiffness(model, t, x, p=None):
    """``K = -df/dq`` at ``q`` of ``x`` with zero rates and no inputs: the analytic derivative of the
    inverse dynamics at zero accelerations (``f = u - tau(q, q_dot, 0)``)."""
    n = len(model.q_names)
    x0 = np.asarray(x, dtype=float).copy()
    x0[n:] = 0.0
    c = model.build_jacobian()
    return c.id_jacobian(t, x0, np.zeros(n), model.prescribed(t), model.params(p))[:, :n]


def linearised_modes(model, t, x, p=None) -> Modes:
    n = len(model.q_names)
    x0 = np.asarray(x, dtype=float).copy()
    x0[n:] = 0.0
    M = model.mass_matrix(t, x0, p)
    K = stiffness(model, t, x0, p)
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
