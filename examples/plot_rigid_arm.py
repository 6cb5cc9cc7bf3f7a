"""
A rigid arm: a shoulder and a telescoping arm
=============================================

``examples/two_link_rp.toml``: a shoulder turning about the vertical, then an arm that pitches
about a horizontal axis and telescopes along a prescribed cycloid, with a payload at its tip.
The run is the spec's two seconds; then a PD drive in C closes the loop on the shoulder.
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import appell

HERE = Path(__file__).resolve().parent
model = appell.build(HERE / "two_link_rp.toml")  # a preset: compiled at install, opened here
print("free:", model.q_names, " prescribed:", model.prescribed_names)

result = appell.simulate(model, (0.0, 2.0), method="dopri5", rtol=1e-10, atol=1e-12)
print(result.stats)

# %%
# Coordinates, energy and the tip path
# ------------------------------------
# With no damping, friction or input work the energy would be constant; here the shoulder's sine
# torque and the prescribed slide do work on the arm.

kinetic, potential = result.energy()
tip = result.points()["arm.tip"]
fig = plt.figure(figsize=(10, 3.6))
ax = fig.add_subplot(1, 3, 1)
for name in ("shoulder.q", "arm.q", "arm.eta"):
    ax.plot(result.t, result[name], label=name)
ax.set(xlabel="t (s)", ylabel="rad or m", title="coordinates")
ax.legend()
ax = fig.add_subplot(1, 3, 2)
ax.plot(result.t, kinetic, label="kinetic")
ax.plot(result.t, potential, label="potential")
ax.set(xlabel="t (s)", ylabel="J", title="energy")
ax.legend()
ax = fig.add_subplot(1, 3, 3, projection="3d")
ax.plot(*tip.T)
ax.set(title="tip path", xlabel="x", ylabel="y", zlabel="z")
fig.tight_layout()

# %%
# Closing the loop in C
# ---------------------
# A PD drive tracks a quintic from 0 to 1 rad on the shoulder; ``result.inputs()`` is what the
# actuator gives.

pd = appell.Controller("shoulder.q", "pd", appell.Quintic(0.0, 1.0, 1.0), kp=200.0, kd=20.0)
closed = appell.simulate(model, (0.0, 2.0), controllers=[pd])
reference = appell.Quintic(0.0, 1.0, 1.0)
fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.2))
a.plot(closed.t, closed["shoulder.q"], label="shoulder.q")
a.plot(closed.t, [reference(t)[0] for t in closed.t], "--", label="reference")
a.set(xlabel="t (s)", ylabel="rad", title="PD tracking")
a.legend()
b.plot(closed.t, closed.inputs()[:, model.q_names.index("shoulder.q")])
b.set(xlabel="t (s)", ylabel="N m", title="shoulder torque")
fig.tight_layout()
print("final tracking error:", float(closed["shoulder.q"][-1] - 1.0), "rad")
