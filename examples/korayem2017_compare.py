"""Rigid, Euler-Bernoulli and Timoshenko links, with and without joint flexibility.

Seed 001 (Korayem & Dehkordi 2017) compares its Timoshenko model of a spatial
two-link revolute-prismatic manipulator with rigid links and with
Euler-Bernoulli links. This script builds those three link models, each with
the flexible transmissions of ``korayem2017_two_link.toml`` (backlash, motor
coordinates, PD/PID on the motor) and with the transmissions made rigid (same
rotor inertia, friction moved to the joint, the same controllers measuring the
joint), from that one file, simulates the six variants and writes

* ``docs/korayem2017.png``: the path of link 2's tip (two projections) and the
  tip deflections of both links over time, per variant;
* ``docs/korayem2017.md``: per variant the number of coordinates, build time,
  rhs and drive time per call, op counts, peak tip deflection and final
  tracking error (also printed).

Each variant starts at rest in its static equilibrium under gravity at t = 0
(least squares on the drive's accelerations), so what moves the arm is the
reference, not a sag from an undeflected start.

    python examples/korayem2017_compare.py        # from the repository root

Six topologies compile once each (flexible ones take about a minute); set
``APPELL_CACHE`` to keep them between runs.
"""

from __future__ import annotations

import copy
import os
import time
import timeit
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import least_squares

import appell

HERE = Path(__file__).resolve().parent
SPEC = HERE / "korayem2017_two_link.toml"
# where the figure and table go: docs/ of the checkout, or APPELL_EXAMPLES_OUT (the docs build
# sets it, so that running the gallery leaves the committed copies alone)
DOCS = Path(os.environ.get("APPELL_EXAMPLES_OUT", HERE.parent / "docs"))
BEAMS = ("rigid", "euler-bernoulli", "timoshenko")
FLEXIBLE_ONLY = ("modes", "tail", "rotary_inertia", "stiffening", "damping")


def variant(base: dict, beam: str, flexible_joints: bool) -> appell.Spec:
    """The file's spec with every link's ``beam`` set, and its transmissions made rigid if asked."""
    d = copy.deepcopy(base)
    d["name"] = (
        f"korayem2017_{beam.replace('-', '_')}_{'fj' if flexible_joints else 'rj'}"
    )
    for link in d["link"]:
        link["beam"] = beam
        if (
            beam == "rigid"
        ):  # a rigid beam of the same material and section: mass rho A L
            for key in FLEXIBLE_ONLY:
                link.pop(key, None)
        elif beam == "euler-bernoulli":
            link["rotary_inertia"] = True  # as the Timoshenko beam has
        if not flexible_joints:
            for tr in link.get("transmission", {}).values():
                for key in (
                    "stiffness",
                    "damping",
                    "backlash",
                    "motor_initial",
                    "motor_initial_rate",
                ):
                    tr.pop(key, None)
            for fr in link.get("friction", {}).values():
                fr["side"] = "joint"
    if not flexible_joints:
        for c in d.get("controller", []):
            c["measure"] = "joint"
    return appell.Spec.from_dict(d)


def equilibrium(model) -> np.ndarray:
    """Rest state at t = 0 with zero accelerations (PID integrals at zero)."""
    drive = model.drive()
    nq = len(model.q_names)
    x0 = model.x0.copy()
    nz = drive.nz

    def accel(q):
        s = np.concatenate([q, np.zeros(nq), np.zeros(nz)])
        return drive(0.0, s)[nq : 2 * nq]

    # scale: modal coordinates are metres of tip deflection, joints radians / metres
    sol = least_squares(accel, x0[:nq], xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
    x0[:nq] = sol.x
    return x0


def per_call_us(fn, *args, number=2000, repeat=7) -> float:
    times = timeit.repeat(lambda: fn(*args), number=number, repeat=repeat)
    return float(np.median(times)) / number * 1e6


def run(spec: appell.Spec) -> dict:
    start = time.perf_counter()
    model = appell.build(spec)
    build_s = time.perf_counter() - start
    x0 = equilibrium(model)
    drive = model.drive()
    s0 = np.concatenate([x0, np.zeros(drive.nz)])
    model.rhs(0.0, x0)
    rhs_us = per_call_us(model.rhs, 0.0, x0)
    drive_us = per_call_us(drive, 0.0, s0)
    sim = spec.simulate
    start = time.perf_counter()
    result = appell.simulate(
        model,
        (0.0, sim.t_end),
        x0=x0,
        method=sim.method,
        rtol=sim.rtol,
        atol=sim.atol,
        samples=sim.samples,
    )
    sim_s = time.perf_counter() - start
    return {
        "spec": spec,
        "model": model,
        "result": result,
        "build_s": build_s,
        "rhs_us": rhs_us,
        "drive_us": drive_us,
        "sim_s": sim_s,
        "x0": x0,
    }


def deflections(run_: dict) -> dict:
    """Tip deflection magnitudes (m) per link over time: sqrt(v^2 + w^2) at the front tip."""
    pts = run_["result"].points()
    out = {}
    for link in ("upper", "forearm"):
        v, w = pts.get(f"{link}.tip_v"), pts.get(f"{link}.tip_w")
        out[link] = np.zeros(len(run_["result"].t)) if v is None else np.hypot(v, w)
        out[link + "_vw"] = (v, w)
    return out


def tracking_error(run_: dict) -> dict:
    res, spec = run_["result"], run_["spec"]
    t_end = res.t[-1]
    return {
        c.coordinate: float(res[c.coordinate][-1] - c.reference(t_end)[0])
        for c in spec.controllers
    }


def main() -> None:
    base = appell.Spec.from_toml(SPEC).to_dict()
    runs = {}
    for beam in BEAMS:
        for fj in (True, False):
            label = f"{beam}, {'flexible' if fj else 'rigid'} joints"
            print(f"building and simulating {label} ...", flush=True)
            runs[label] = run(variant(base, beam, fj))
            r = runs[label]
            print(
                f"  {len(r['model'].q_names)} coordinates, build {r['build_s']:.1f} s, "
                f"simulate {r['sim_s']:.1f} s ({r['result'].stats.get('nfev')} rhs calls)",
                flush=True,
            )

    rigid_tip = runs["rigid, rigid joints"]["result"].points()["forearm.tip"]
    rows = [
        (
            "| variant | nq | build s | rhs µs | drive µs | ops rhs | ops ID | max tip defl. link 1 mm "
            "| max tip defl. link 2 mm | max tip 2 from rigid mm | final error yaw mrad | elevation mrad "
            "| extension mm |"
        ),
        "|---|" + "---:|" * 12,
    ]
    for label, r in runs.items():
        d = deflections(r)
        e = tracking_error(r)
        ops = {k: sum(v.values()) for k, v in r["model"].ops.items()}
        off = np.linalg.norm(
            r["result"].points()["forearm.tip"] - rigid_tip, axis=1
        ).max()
        rows.append(
            f"| {label} | {len(r['model'].q_names)} | {r['build_s']:.1f} | {r['rhs_us']:.2f} | {r['drive_us']:.2f} "
            f"| {ops['rhs']} | {ops['inverse_dynamics']} | {1e3 * d['upper'].max():.2f} "
            f"| {1e3 * d['forearm'].max():.2f} | {1e3 * off:.2f} | {1e3 * e['upper.q']:+.3f} "
            f"| {1e3 * e['forearm.q']:+.3f} | {1e3 * e['forearm.eta']:+.3f} |"
        )
    extra = []
    for fj in ("flexible", "rigid"):
        a = runs[f"euler-bernoulli, {fj} joints"]["result"].points()["forearm.tip"]
        b = runs[f"timoshenko, {fj} joints"]["result"].points()["forearm.tip"]
        extra.append(
            f"Euler-Bernoulli vs Timoshenko, {fj} joints: tip of link 2 apart by at most "
            f"{1e6 * np.linalg.norm(a - b, axis=1).max():.1f} µm."
        )
    for label, r in runs.items():
        extra.append(
            f"{label}: simulated 3 s in {r['sim_s']:.2f} s ({r['result'].stats.get('nfev')} drive calls, "
            f"{r['spec'].simulate.method})."
        )
    table = "\n".join(rows)
    note = (
        "Build seconds are those of this run (a cached model loads in well under a second). "
        "rhs µs: median of `timeit` on `model.rhs(0, x0)` (open loop); drive µs: the same for "
        "`model.drive()(0, [x0, z0])` (references, inputs and controllers in C). "
        "Tip deflections are sqrt(v^2 + w^2) at the front tips; final errors are joint minus "
        'reference at t = 3 s; "from rigid" is the distance of link 2\'s tip from the rigid-link, '
        "rigid-joint variant's at the same time."
    )
    print(table)
    print("\n".join(extra))
    DOCS.mkdir(exist_ok=True)
    (DOCS / "korayem2017.md").write_text(
        "# Korayem & Dehkordi (2017) two-link arm: six variants\n\n"
        "Generated by `python examples/korayem2017_compare.py` from "
        "`examples/korayem2017_two_link.toml`.\n\n"
        + table
        + "\n\n"
        + note
        + "\n\n"
        + "\n".join("* " + e for e in extra)
        + "\n"
    )

    plot(runs, DOCS / "korayem2017.png")
    print(f"wrote {DOCS / 'korayem2017.png'} and {DOCS / 'korayem2017.md'}")


STYLE = {
    "rigid": ("k", 2.2),
    "euler-bernoulli": ("tab:blue", 2.4),
    "timoshenko": ("tab:red", 0.9),
}


def plot(runs: dict, path: Path) -> None:
    fig = plt.figure(figsize=(13, 9.5))
    gs = fig.add_gridspec(3, 2, height_ratios=[1.25, 1.0, 1.0])
    ax_xy = fig.add_subplot(gs[0, 0])
    ax_rz = fig.add_subplot(gs[0, 1])
    ax_d1 = fig.add_subplot(gs[1, 0])
    ax_d2 = fig.add_subplot(gs[1, 1])
    ax_dev = fig.add_subplot(gs[2, 0])
    ax_err = fig.add_subplot(gs[2, 1])
    rigid_ref = runs["rigid, rigid joints"]["result"].points()["forearm.tip"]
    for label, r in runs.items():
        beam = label.split(",")[0]
        color, lw = STYLE[beam]
        ls = "-" if "flexible joints" in label else "--"
        res = r["result"]
        t = res.t
        tip = res.points()["forearm.tip"]
        ax_xy.plot(tip[:, 0], tip[:, 1], color=color, ls=ls, lw=lw, label=label)
        ax_rz.plot(np.hypot(tip[:, 0], tip[:, 1]), tip[:, 2], color=color, ls=ls, lw=lw)
        d = deflections(r)
        v1, w1 = d["upper_vw"]
        v2, w2 = d["forearm_vw"]
        if v1 is not None:
            ax_d1.plot(t, 1e3 * v1, color=color, ls=ls, lw=lw)
            ax_d1.plot(t, 1e3 * w1, color=color, ls=ls, lw=lw, alpha=0.45)
            ax_d2.plot(t, 1e3 * v2, color=color, ls=ls, lw=lw)
            ax_d2.plot(t, 1e3 * w2, color=color, ls=ls, lw=lw, alpha=0.45)
        ax_dev.plot(
            t, 1e3 * np.linalg.norm(tip - rigid_ref, axis=1), color=color, ls=ls, lw=lw
        )
        spec = r["spec"]
        c = next(c for c in spec.controllers if c.coordinate == "forearm.q")
        ref = np.array([c.reference(tk)[0] for tk in t])
        ax_err.plot(t, 1e3 * (res["forearm.q"] - ref), color=color, ls=ls, lw=lw)
    ax_xy.set(xlabel="x (m)", ylabel="y (m)", title="tip of link 2, top view")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_rz.set(
        xlabel="horizontal reach sqrt(x² + y²) (m)",
        ylabel="height z (m)",
        title="tip of link 2, side view (vertical plane of the arm)",
    )
    ax_rz.set_aspect("equal", adjustable="datalim")
    ax_d1.set(
        xlabel="t (s)",
        ylabel="deflection (mm)",
        title="link 1 tip deflection: v horizontal (dark), w vertical (light)",
    )
    ax_d2.set(
        xlabel="t (s)",
        ylabel="deflection (mm)",
        title="link 2 tip deflection: v in the arm's vertical plane (dark), w sideways (light)",
    )
    ax_dev.set(
        xlabel="t (s)",
        ylabel="distance (mm)",
        title="tip of link 2 from the rigid/rigid-joint tip",
    )
    ax_err.set(
        xlabel="t (s)",
        ylabel="q - reference (mrad)",
        title="elevation tracking error (joint side)",
    )
    for ax in (ax_d1, ax_d2, ax_dev, ax_err):
        ax.grid(alpha=0.3)
    ax_xy.legend(fontsize=8, loc="best")
    fig.suptitle(
        "Korayem & Dehkordi (2017)-style two-link RP arm: rigid / Euler-Bernoulli / Timoshenko links, "
        "flexible (solid) / rigid (dashed) joints",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)  # left open: the docs gallery shows it


if __name__ == "__main__":
    main()
