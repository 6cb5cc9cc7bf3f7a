"""
A flexible beam sliding through a turning joint (Yüksel & Gürgöze 1997)
=======================================================================

Seed 000: an Euler–Bernoulli arm slides through a prismatic joint that turns by π and rises by
0.5 m in 0.5 s, all along cycloids (the paper's eq. 28), with a flexible tail behind the collar,
gravity, rotary inertia, geometric stiffening and a payload. ``examples/yuksel1997_fig2.toml`` …
``fig7.toml`` are the paper's six cases: one compiled model, six parameter sets.
"""

from pathlib import Path

import matplotlib.pyplot as plt

import appell

HERE = Path(__file__).resolve().parent
fig, axes = plt.subplots(2, 3, figsize=(11, 5.6), sharex=True)
for ax, k in zip(axes.flat, range(2, 8)):
    model = appell.build(HERE / f"yuksel1997_fig{k}.toml")  # the same topology: one library for all six
    result = appell.simulate(model, (0.0, model.spec.simulate.t_end))
    points = result.points()
    for name in ("arm.tip_v", "arm.tip_w", "arm.tail_tip_v", "arm.tail_tip_w"):
        ax.plot(result.t, 1e3 * points[name], label=name.split(".")[1])
    ax.set_title(f"Fig. {k}")
    ax.grid(alpha=0.3)
    print(f"Fig. {k}: {result.stats['nfev']} rhs calls, peak front deflection "
          f"{1e3 * abs(points['arm.tip_v']).max():.2f} mm (v), {1e3 * abs(points['arm.tip_w']).max():.2f} mm (w)")
for ax in axes[1]:
    ax.set_xlabel("t (s)")
for ax in axes[:, 0]:
    ax.set_ylabel("deflection (mm)")
axes[0, 0].legend(fontsize=8)
fig.suptitle("front (tip_v, tip_w) and tail (tail_tip_v, tail_tip_w) deflections")
fig.tight_layout()

# %%
# The coordinates of the model
# ----------------------------
# Every joint coordinate is prescribed; the free coordinates are the modal ones of the front
# (``v1``, ``w1`` …) and of the tail (``tail_v1`` …).

print("free coordinates:", model.q_names)
print("prescribed:", model.prescribed_names)
