"""
Export: a standalone C program and an FMU
=========================================

``appell.export.export_c`` writes the model of ``examples/two_link_rp.toml`` as a C99 library and
program with no Python in it; ``make`` builds it and the program prints the spec's run as CSV.
``appell.fmu.export_fmu`` writes an FMI 2.0 FMU of the same model, which FMPy (the ``fmu`` extra)
simulates. Both are compared with ``appell.simulate`` here.
"""

import subprocess
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import appell

HERE = Path(__file__).resolve().parent
model = appell.build(HERE / "two_link_rp.toml")
work = Path(tempfile.mkdtemp(prefix="appell-export-"))

written = appell.export.export_c(model, work / "c")
print("wrote", ", ".join(sorted(p.name for p in written)))
subprocess.run(["make", "-s", "-C", str(work / "c")], check=True, capture_output=True, text=True)
out = subprocess.run([str(work / "c" / model.name)], check=True, capture_output=True, text=True).stdout
lines = out.splitlines()
header = lines[0].split(",")
rows = np.array([line.split(",") for line in lines[1:]], dtype=float)
print("the program's columns:", header[:5], "...")

sim = model.spec.simulate
ref = appell.simulate(model, (0.0, sim.t_end), method="dopri5", rtol=sim.rtol, atol=sim.atol, samples=sim.samples)
c_x = rows[:, 1: 1 + len(model.x_names)]
print(f"C program against appell.simulate: largest difference {np.max(np.abs(c_x - ref.x)):.2e}")

# %%
# The FMU, in co-simulation
# -------------------------
import fmpy  # noqa: E402

fmu = appell.fmu.export_fmu(model, work / "two_link_rp.fmu")
cs = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=sim.t_end, output_interval=0.01,
                       output=model.x_names)
fmu_ref = appell.simulate(model, (0.0, sim.t_end), method="dopri5", rtol=1e-12, atol=1e-14, t_eval=cs["time"])
fmu_x = np.column_stack([cs[name] for name in model.x_names])
print(f"FMU against appell.simulate: largest difference {np.max(np.abs(fmu_x - fmu_ref.x)):.2e}")

fig, ax = plt.subplots(figsize=(7, 3.4))
for k, name in enumerate(model.q_names):
    ax.plot(ref.t, ref.x[:, k], lw=3, alpha=0.4, label=f"{name} (appell.simulate)")
    ax.plot(rows[:, 0], c_x[:, k], "--", label=f"{name} (C program)")
    ax.plot(cs["time"][::10], fmu_x[::10, k], "o", ms=3, label=f"{name} (FMU)")
ax.set(xlabel="t (s)", ylabel="rad", title="one model, three runtimes")
ax.legend(fontsize=7, ncol=3)
fig.tight_layout()
