"""
Animation: the deformed arm over time
=====================================

``model.shape`` gives points along every section of every link, drawn from the compiled collar
frames and the same deflection fields the derivation integrates. Here the Fig. 2 beam of
Yüksel & Gürgöze (1997) slides out through its turning, rising joint; a few instants are drawn with
the deflection exaggerated 20 times, and ``result.animate`` writes the same motion as a GIF (and
as MP4 where ffmpeg is, or as an interactive HTML page with the ``viz`` extra).
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import appell

HERE = Path(__file__).resolve().parent
model = appell.build(HERE / "yuksel1997_fig2.toml")
result = appell.simulate(model, (0.0, 0.5))

fig = plt.figure(figsize=(7, 5))
ax = fig.add_subplot(projection="3d")
colours = plt.cm.viridis(np.linspace(0.0, 1.0, 6))
for colour, k in zip(colours, np.linspace(0, len(result.t) - 1, 6).astype(int)):
    shape = model.shape(result.t[k], result.x[k], n=30, exaggerate=20.0)
    for name, xyz in shape.items():
        ax.plot(*np.asarray(xyz).T, color=colour, lw=2 if name.endswith("front") else 1,
                label=f"t = {result.t[k]:.2f} s" if name == "arm.front" else None)
ax.plot(*result.points()["arm.tip"].T, "k:", lw=1, label="tip path")
ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="front and tail sections, deflection x 20")
ax.legend(fontsize=7)
fig.tight_layout()

# %%
# The same motion as a GIF
# ------------------------
gif = Path(tempfile.mkdtemp(prefix="appell-anim-")) / "fig2.gif"
result.animate(gif, exaggerate=20.0, frames=24)
print(f"{gif.name}: {gif.stat().st_size / 1024:.0f} kB, 24 frames")
