"""
URDF with a flexible overlay
============================

``appell.Spec.from_urdf`` reads a robot description (here UR3 from ``example-robot-data``, the
``urdf`` and ``test`` extras) and turns its chain into appell links; an overlay makes the upper
arm and the forearm aluminium beams with one mode per bending direction. The arm then falls under
gravity from its zero pose for 0.5 s, rigid and flexible side by side.
"""

import sysconfig
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import appell

ROBOTS = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
UR3 = ROBOTS / "ur_description" / "urdf" / "ur3_robot.urdf"
AL_BEAM = {"beam": "euler-bernoulli", "modes": 1, "tail": "none",
           "material": {"density": 2700.0, "youngs_modulus": 7.0e10},
           "section": {"area": 4.0e-4, "Iy": 2e-8, "Iz": 2e-8}}

rigid = appell.build(appell.Spec.from_urdf(UR3))
flexible = appell.build(appell.Spec.from_urdf(UR3, overlay={"forearm_link": AL_BEAM, "upper_arm_link": AL_BEAM}))
print("rigid:", rigid.q_names)
print("flexible adds:", [n for n in flexible.q_names if n not in rigid.q_names])

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
for model, style in ((rigid, "--"), (flexible, "-")):
    result = appell.simulate(model, (0.0, 0.5), method="dopri5", rtol=1e-9, atol=1e-11)
    for name in ("upper_arm_link.q", "forearm_link.q"):
        a.plot(result.t, result[name], style, label=f"{name} ({'flexible' if model is flexible else 'rigid'})")
    if model is flexible:
        points = result.points()
        for name in ("upper_arm_link.tip_v", "upper_arm_link.tip_w", "forearm_link.tip_v", "forearm_link.tip_w"):
            b.plot(result.t, 1e3 * points[name], label=name)
a.set(xlabel="t (s)", ylabel="rad", title="joints falling under gravity")
a.legend(fontsize=7)
b.set(xlabel="t (s)", ylabel="mm", title="tip deflections of the overlay beams")
b.legend(fontsize=7)
fig.tight_layout()
