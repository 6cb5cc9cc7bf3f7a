"""
Linearisation and natural frequencies
=====================================

``model.modes(t, x)`` linearises a model at a state (``K = -df/dq`` from the analytic derivative of
the inverse dynamics, with gravity and geometric stiffening at that configuration) and solves
``K v = ω² M v``; ``model.linearize`` gives the state space ``A, B, C, D``. Here the Fig. 2 beam of
Yüksel & Gürgöze (1997), frozen at instants of its manoeuvre: as the front section slides out from
0.35 m to 1.05 m its first bending frequency falls, close to those of a clamped–free beam of the
current length carrying the payload (the tip-mass frequency equation, dashed).
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import brentq

import appell

HERE = Path(__file__).resolve().parent
model = appell.build(HERE / "yuksel1997_fig2.toml")
spec_arm = model.spec.links[1]
EI_z = spec_arm.material.youngs_modulus * spec_arm.section.Iz  # bends v
mu = spec_arm.material.density * spec_arm.section.area  # kg/m
m_tip = spec_arm.payload.mass

result = appell.simulate(model, (0.0, 0.5), samples=11)
lengths, first = [], []
for t, x in zip(result.t, result.x):
    x = x.copy()
    x[len(model.q_names):] = 0.0  # at rest in the instant's configuration
    modes = model.modes(t, x)
    lengths.append(spec_arm.front_length + model.prescribed(t)[model.prescribed_names.index("arm.eta")])
    v1 = modes.names.index("arm.v1")
    k = next(k for k in range(len(modes.frequency)) if np.argmax(np.abs(modes.vectors[:, k])) == v1)
    first.append(modes.frequency[k])  # the first bending mode of the front section in the v plane
lengths, first = np.array(lengths), np.array(first)


def tip_mass_frequency(length):
    """First bending frequency (Hz) of a clamped-free EB beam with a tip mass, from its frequency
    equation 1 + cos b cosh b + (m_tip / m_beam) b (cos b sinh b - sin b cosh b) = 0."""
    ratio = m_tip / (mu * length)
    f = lambda b: 1 + np.cos(b) * np.cosh(b) + ratio * b * (np.cos(b) * np.sinh(b) - np.sin(b) * np.cosh(b))
    beta = brentq(f, 0.1, 1.8751) / length
    return beta**2 * np.sqrt(EI_z / mu) / (2 * np.pi)


grid = np.linspace(lengths.min(), lengths.max(), 60)
fig, ax = plt.subplots(figsize=(6.4, 4))
ax.plot(lengths, first, "o-", label="appell: first v mode of the front, at the instant")
ax.plot(grid, [tip_mass_frequency(l) for l in grid], "k--", label="clamped-free beam + tip mass (v plane)")
ax.set(xlabel="front length l (m)", ylabel="frequency (Hz)", yscale="log",
       title="the sliding beam's first bending frequency")
ax.legend()
fig.tight_layout()
for l, f in zip(lengths, first):
    print(f"l = {l:.3f} m: {f:8.3f} Hz (appell), {tip_mass_frequency(l):8.3f} Hz (clamped-free + tip mass)")
print(modes.table(4))

# %%
# The state space of the rigid arm
# --------------------------------
# ``examples/two_link_rp.toml`` linearised at its initial state, with the tip position as output:
# the poles, the input names and the size of ``C``.

arm = appell.build(HERE / "two_link_rp.toml")
ss = arm.linearize(0.0, arm.x0, outputs=["arm.tip"])
print("u:", ss.u_names, " y:", ss.y_names)
print("eigenvalues:", np.round(ss.eigenvalues(), 4))
print("C:", ss.C.shape, " frequencies (Hz):", ss.frequencies())
