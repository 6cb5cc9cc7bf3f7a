"""Payload x stiffness sweep of the Yuksel & Gurgoze (1997) Fig. 2 beam: the peak front-tip deflection.

The beam slides through a joint that turns and rises (``yuksel1997_fig2.toml``).
This script runs one simulation per combination of 11 payload masses and 9
Young's moduli (99 runs of 0.5 s, in C threads, ``appell.sweep``) and draws the
peak front-tip deflection ``max_t sqrt(v_tip^2 + w_tip^2)`` as a heat map:

* ``docs/sweep_fig2.png``: the heat map;
* ``docs/sweep_fig2.md``: the table behind it, and the sweep's time.

    python examples/sweep_fig2.py        # from the repository root; pip install "appell[sweep]"
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import appell

HERE = Path(__file__).resolve().parent
# where the figure and table go: docs/ of the checkout, or APPELL_EXAMPLES_OUT (the docs build
# sets it, so that running the gallery leaves the committed copies alone)
DOCS = Path(os.environ.get("APPELL_EXAMPLES_OUT", HERE.parent / "docs"))
PAYLOADS = np.linspace(0.0, 0.5, 11)  # kg
MODULI = np.linspace(5e10, 9e10, 9)  # Pa


def main() -> None:
    model = appell.build(HERE / "yuksel1997_fig2.toml")
    table = appell.grid({"arm.payload_mass": PAYLOADS, "arm.youngs_modulus": MODULI})
    start = time.perf_counter()
    ds = appell.sweep(model, table, (0.0, 0.5), outputs=["arm.tip_v", "arm.tip_w"], samples=501,
                      rtol=1e-8, atol=1e-11)
    seconds = time.perf_counter() - start
    peak = np.sqrt(ds["arm.tip_v"] ** 2 + ds["arm.tip_w"] ** 2).max("time").values * 1e3  # mm
    grid_mm = peak.reshape(len(PAYLOADS), len(MODULI))
    failed = int(np.sum(ds["status"].values != "ok"))

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    im = ax.pcolormesh(MODULI / 1e9, PAYLOADS, grid_mm, shading="nearest", cmap="viridis")
    fig.colorbar(im, ax=ax, label="peak front-tip deflection (mm)")
    ax.set_xlabel("Young's modulus (GPa)")
    ax.set_ylabel("payload mass (kg)")
    ax.set_title(f"Yuksel & Gurgoze 1997 Fig. 2: {len(peak)} runs in {seconds:.1f} s")
    fig.tight_layout()
    DOCS.mkdir(exist_ok=True)
    fig.savefig(DOCS / "sweep_fig2.png", dpi=120)

    rows = ["| payload (kg) \\ E (GPa) | " + " | ".join(f"{e / 1e9:g}" for e in MODULI) + " |",
            "|---" * (len(MODULI) + 1) + "|"]
    rows += [f"| {m:g} | " + " | ".join(f"{v:.3f}" for v in grid_mm[i]) + " |" for i, m in enumerate(PAYLOADS)]
    text = (f"# Peak front-tip deflection (mm) of the Fig. 2 beam over payload and stiffness\n\n"
            f"{len(peak)} runs of 0.5 s (dopri5, rtol 1e-8) by `appell.sweep` in {seconds:.1f} s "
            f"({failed} failed); `python examples/sweep_fig2.py`.\n\n" + "\n".join(rows) + "\n")
    (DOCS / "sweep_fig2.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
