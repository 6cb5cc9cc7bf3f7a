"""The Kane–Ryan–Banerjee spin-up beam in Exudyn: the reference a flexible-body user would pick.

    python -m benchmarks.exudyn_krb        # convergence study, about a minute on one core

The case (Kane, Ryan & Banerjee 1987, SI units): a cantilever of length
``L = 10`` m, density 2766.67 kg/m^3, area 4e-4 m^2, second moment 2e-7 m^4,
Young's modulus 7e10 Pa, no gravity, bending in the plane of rotation only. It
is clamped at the origin to a hub whose angle about z is prescribed as the
cycloid ``theta(t) = 150 (t/T - sin(2 pi t/T) / (2 pi))`` for ``t <= T = 30`` s
and ``theta = 150`` after: the rate peaks at 10 rad/s at 15 s and is back to
zero at 30 s.

Model: ``n`` geometrically nonlinear ANCF cable elements
(``ObjectANCFCable2D``: axial strain and curvature of the exact position
field, cubic Hermite interpolation of position and slope) along the x axis.
The clamp is a ``GenericJoint`` between a ground marker and the rigid marker of
the first node (``MarkerNodeRigid``, whose orientation is the direction of the
slope): position and rotation about z are constrained, the rotation offset is
``theta(t)`` through the joint's ``offsetUserFunction`` (a Python callback, as
a user would write it). The slope's length stays free, so the root can
stretch as a real clamp lets it. Exudyn's default implicit solver
(generalised-alpha, spectral radius 0.9, index 3) runs with a fixed step
(``adaptiveStep`` off), full Newton and the sparse linear solver: with these
it needs 2 to 2.6 Newton iterations a step, against ~8.5 for its default
modified Newton, which makes it 1.4 to 1.5 times faster at 8 to 32 elements
(and the sparse solver 3.5 times faster than the dense one at 32). At a step
of 0.02 s Newton diverges near the peak rate (0.2 rad of hub turn a step),
whatever the mesh; the study keeps that step to show it. Newton's default relative
tolerance alone cannot be met (the first residuals are tiny, as the load
starts from zero, and round-off of the stiff axial terms sits above 1e-8 of
them), so an absolute tolerance of 1e-6 on the residual is what ends Newton.

Output: the tip position turned back by ``-theta`` into the hub frame; ``tip_v``
is its component perpendicular to the undeformed beam (negative = lagging
behind the rotation, the sign of a spin-up), ``tip_u`` its axial displacement
(tip position along the hub x axis minus ``L``).

Convergence (:func:`convergence`): every mesh of ``MESHES`` with every step of
``STEPS``. The finest run (most elements, smallest step) is the reference; its
peak ``|tip_v|`` counts as converged when the last refinement of the step and
the last refinement of the mesh each change the peak by less than
``PEAK_TOL`` (0.2 %) of it. A run is within 1 % when the largest difference of
its ``tip_v`` from the reference's over the comparison grid (every
``t_end / (COMPARE_SAMPLES - 1)`` s, a point of every step) is at most
``HISTORY_TOL`` (1 %) of the reference peak. The coarsest run is the one with
the fewest coordinates x steps that is within 1 % and stays so under every
refinement of the grid (more elements, smaller step): mesh and step errors
can cancel by chance in one coarse run (4 elements at 0.01 s is within 0.7 %,
while 4 elements at every smaller step are 2 to 2.5 % off), and that is no
setting to trust.

Sanity check (:func:`slow_spin_check`): a spin-up ten times slower in angle
(peak rate 1 rad/s, where stiffening is ~1 % of the bending stiffness) lags,
then leads, like the linear quasi-static cantilever under the hub's inertia
load (:func:`linear_quasi_static_v`), to within the free vibration that the
onset of the load starts (its relative size is ``(2 pi / T) / omega_1`` ~ 5 %).
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np

#: beam length (m)
LENGTH = 10.0
#: density (kg/m^3)
DENSITY = 2766.67
#: cross-section area (m^2)
AREA = 4.0e-4
#: second moment of area for in-plane bending (m^4)
SECOND_MOMENT = 2.0e-7
#: Young's modulus (Pa)
YOUNGS_MODULUS = 7.0e10
#: the KRB beam: keyword arguments of :func:`simulate_krb` (SI units)
KRB_BEAM = {"length": LENGTH, "density": DENSITY, "area": AREA, "second_moment": SECOND_MOMENT,
            "youngs_modulus": YOUNGS_MODULUS}

#: hub angle reached at the end of the spin-up (rad)
TRAVEL = 150.0
#: spin-up duration (s)
RAMP = 30.0
#: simulated time (s)
T_END = 30.0

#: element counts of the study
MESHES = (1, 2, 4, 8, 16, 32)
#: fixed steps of the study (s); each divides the comparison spacing
STEPS = (2e-2, 1e-2, 5e-3, 2.5e-3, 1.25e-3)
#: converged: the last refinements change the peak by less than this fraction of it
PEAK_TOL = 2e-3
#: within 1 %: max |tip_v - tip_v_reference| over time at most this fraction of the reference peak
HISTORY_TOL = 1e-2
#: points of the comparison grid (0.02 s apart over 30 s)
COMPARE_SAMPLES = 1501
#: points of the histories written to the JSON file (0.1 s apart over 30 s)
OUTPUT_SAMPLES = 301
#: Newton's absolute tolerance on the residual
NEWTON_ABS_TOL = 1e-6
#: generalised-alpha's spectral radius at infinite frequency (Exudyn's default; 1 is undamped)
SPECTRAL_RADIUS = 0.9
#: slow spin-up of the linear check: a tenth of the travel, rate peaks at 1 rad/s
SLOW_TRAVEL = 15.0

RESULTS = Path(__file__).resolve().parent / "results" / "exudyn_krb.json"


def hub_angle(t, travel: float = TRAVEL, ramp: float = RAMP):
    """Hub angle (rad) at ``t`` (scalar or array): the cycloid to ``travel`` over ``ramp`` s, then held."""
    s = np.clip(np.asarray(t, dtype=float) / ramp, 0.0, 1.0)
    return travel * (s - np.sin(2.0 * np.pi * s) / (2.0 * np.pi))


def hub_acceleration(t, travel: float = TRAVEL, ramp: float = RAMP):
    """Hub angular acceleration (rad/s^2) at ``t``: ``theta''`` of :func:`hub_angle`."""
    t = np.asarray(t, dtype=float)
    return np.where(t < ramp, 2.0 * np.pi * travel / ramp**2 * np.sin(2.0 * np.pi * t / ramp), 0.0)


class SolveFailed(RuntimeError):
    """Exudyn's Newton did not converge within a step; ``time`` is where it stopped."""

    def __init__(self, n_elements: int, step: float, time: float):
        super().__init__(f"Exudyn's Newton failed at t = {time:g} s ({n_elements} elements, step {step:g} s)")
        self.time = time


def _exudyn():
    """The ``exudyn`` module, or an ImportError that says how to get it."""
    try:
        import exudyn
    except ImportError as err:
        raise ImportError("benchmarks.exudyn_krb needs Exudyn: pip install exudyn") from err
    return exudyn


def _build(exu, n_elements: int, travel: float, ramp: float, beam: dict, axial_factor: float):
    """The assembled system and the sensor of the tip position: ANCF cable clamped to the turning hub.

    ``beam`` holds the keys of :data:`KRB_BEAM`; ``axial_factor`` scales the axial stiffness ``E A``.
    """
    from exudyn.beams import GenerateBeamElementsAlongLine
    from exudyn.itemInterface import (MarkerBodyRigid, MarkerNodeRigid, ObjectANCFCable2D, ObjectGround,
                                      ObjectJointGeneric, SensorNode)

    mbs = exu.SystemContainer().AddSystem()
    cable = ObjectANCFCable2D(physicsMassPerLength=beam["density"] * beam["area"],
                              physicsBendingStiffness=beam["youngs_modulus"] * beam["second_moment"],
                              physicsAxialStiffness=axial_factor * beam["youngs_modulus"] * beam["area"])
    nodes = GenerateBeamElementsAlongLine(mbs, [0.0, 0.0, 0.0], [beam["length"], 0.0, 0.0], n_elements,
                                          cable)["nodes"]
    ground = mbs.AddMarker(MarkerBodyRigid(bodyNumber=mbs.AddObject(ObjectGround()), localPosition=[0.0, 0.0, 0.0]))
    root = mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[0]))

    def clamp_offset(mbs, t, item, parameters):  # hub_angle in math, not numpy: called every Newton iteration
        s = min(t / ramp, 1.0)
        return [0.0, 0.0, 0.0, 0.0, 0.0, travel * (s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi))]

    mbs.AddObject(ObjectJointGeneric(markerNumbers=[ground, root], constrainedAxes=[1, 1, 0, 0, 0, 1],
                                     offsetUserFunction=clamp_offset))
    tip = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], outputVariableType=exu.OutputVariableType.Position,
                                   storeInternal=True, writeToFile=False))
    mbs.Assemble()
    return mbs, tip


def _settings(exu, step: float, t_end: float, spectral_radius: float, newton_abs_tol: float):
    """Fixed-step generalised-alpha with full Newton, sparse solver, a sensor record every step, no files."""
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = t_end
    ti.numberOfSteps = int(round(t_end / step))
    ti.adaptiveStep = False
    ti.generalizedAlpha.spectralRadius = spectral_radius
    ti.verboseMode = 0
    ti.newton.useModifiedNewton = False
    ti.newton.absoluteTolerance = newton_abs_tol
    settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = step
    return settings


def simulate_krb(n_elements: int, step: float, t_end: float = T_END, samples: int = OUTPUT_SAMPLES, *,
                 travel: float = TRAVEL, ramp: float = RAMP, axial_factor: float = 1.0,
                 spectral_radius: float = SPECTRAL_RADIUS, newton_abs_tol: float = NEWTON_ABS_TOL,
                 **beam) -> dict:
    """Simulate the spin-up with ``n_elements`` ANCF cables and a fixed ``step`` (s) over ``[0, t_end]``.

    Returns ``t`` (``samples`` points from 0 to ``t_end``), ``tip_v`` (in-plane
    tip deflection in the hub frame, m, negative = lagging) and ``tip_u``
    (axial tip displacement in the hub frame, m) at those times, interpolated
    from the record of every step; ``peak_v`` and ``t_peak``, the signed value
    of largest ``|tip_v|`` over every step and its time; ``setup_s`` (model
    construction and assembly), ``solve_s`` (``SolveDynamic`` alone) and
    ``wall_s`` (their sum), in seconds; ``newton_per_step``, Newton
    iterations per step. ``travel`` and ``ramp`` change the hub cycloid;
    ``beam`` (keys of :data:`KRB_BEAM`) overrides the KRB beam's properties,
    ``axial_factor`` scales its axial stiffness ``E A``, ``spectral_radius``
    sets generalised-alpha's numerical damping (1: none) and ``newton_abs_tol``
    Newton's absolute tolerance on the residual (whose round-off grows with ``E A``).
    """
    unknown = set(beam) - set(KRB_BEAM)
    if unknown:
        raise TypeError(f"simulate_krb got unknown beam properties {sorted(unknown)}")
    beam = {**KRB_BEAM, **beam}
    exu = _exudyn()
    start = time.perf_counter()
    mbs, tip = _build(exu, n_elements, travel, ramp, beam, axial_factor)
    settings = _settings(exu, step, t_end, spectral_radius, newton_abs_tol)
    built = time.perf_counter()
    try:
        exu.SolveDynamic(mbs, settings)
    except exu.SolverError as err:
        raise SolveFailed(n_elements, step, mbs.sys["dynamicSolver"].it.currentTime) from err
    solved = time.perf_counter()

    record = mbs.GetSensorStoredData(tip)
    steps = settings.timeIntegration.numberOfSteps
    if len(record) != steps + 1:
        raise RuntimeError(f"exudyn recorded {len(record)} tip positions for {steps} steps")
    t_rec, x, y = record[:, 0], record[:, 1], record[:, 2]
    theta = hub_angle(t_rec, travel, ramp)
    v = -np.sin(theta) * x + np.cos(theta) * y
    u = np.cos(theta) * x + np.sin(theta) * y - beam["length"]
    peak = int(np.argmax(np.abs(v)))
    t = np.linspace(0.0, t_end, samples)
    return {"t": t, "tip_v": np.interp(t, t_rec, v), "tip_u": np.interp(t, t_rec, u),
            "peak_v": float(v[peak]), "t_peak": float(t_rec[peak]),
            "setup_s": built - start, "solve_s": solved - built, "wall_s": solved - start,
            "newton_per_step": mbs.sys["dynamicSolver"].it.newtonStepsCount / steps}


def linear_quasi_static_v(t, travel: float = TRAVEL, ramp: float = RAMP):
    """Linear, quasi-static tip deflection (m) of the non-rotating cantilever under the hub's inertia load.

    The hub acceleration ``alpha`` loads the beam with ``-rho A alpha x``; the
    Euler–Bernoulli cantilever under that triangular load deflects at the tip by
    ``-11 rho A alpha L^5 / (120 E I)``. Centrifugal stiffening, Coriolis and
    dynamics are left out, so it holds for a slow spin-up only.
    """
    alpha = hub_acceleration(t, travel, ramp)
    return -11.0 * DENSITY * AREA * alpha * LENGTH**5 / (120.0 * YOUNGS_MODULUS * SECOND_MOMENT)


def slow_spin_check(n_elements: int = 8, step: float = 5e-3) -> dict:
    """A slow spin-up (``SLOW_TRAVEL``) against :func:`linear_quasi_static_v`: the lag and the lead.

    ``lag_v``/``lead_v`` (m) are the most negative and most positive ``tip_v``
    and ``t_lag``/``t_lead`` their times; ``linear_*`` the same of the linear
    estimate; ``max_diff_pct`` the largest difference over time in % of the
    linear peak.
    """
    run = simulate_krb(n_elements, step, travel=SLOW_TRAVEL)
    t, v = run["t"], run["tip_v"]
    linear = linear_quasi_static_v(t, SLOW_TRAVEL)
    return {"travel": SLOW_TRAVEL, "elements": n_elements, "step": step,
            "lag_v": float(v.min()), "t_lag": float(t[v.argmin()]),
            "lead_v": float(v.max()), "t_lead": float(t[v.argmax()]),
            "linear_lag_v": float(linear.min()), "linear_t_lag": float(t[linear.argmin()]),
            "linear_lead_v": float(linear.max()), "linear_t_lead": float(t[linear.argmax()]),
            "max_diff_pct": float(100.0 * np.max(np.abs(v - linear)) / np.max(np.abs(linear)))}


def _relative_change(a: dict, b: dict) -> float:
    """``|peak_a - peak_b|`` as a fraction of ``|peak_b|``."""
    return abs(a["peak_v"] - b["peak_v"]) / abs(b["peak_v"])


def convergence(meshes=MESHES, steps=STEPS, t_end: float = T_END, peak_tol: float = PEAK_TOL,
                history_tol: float = HISTORY_TOL, progress=print) -> dict:
    """Run every mesh with every step; find the converged peak and the coarsest run within ``history_tol``.

    Returns ``rows`` (one per run: elements, step, and peak_v, t_peak,
    max_dev_pct, setup_s, solve_s, newton_per_step, or ``failed_at`` where
    Exudyn's Newton gave up), ``reference`` (the finest run's settings and
    peak, ``step_change_pct`` and ``mesh_change_pct`` of its last refinements,
    ``converged``), ``coarsest`` (the row with the fewest coordinates x steps
    that is within ``history_tol``, and so is every run of the grid with at
    least its elements and at most its step) and the ``runs`` that finished,
    keyed by ``(elements, step)``. ``progress`` gets one line per run (``None``: silent).
    """
    meshes, steps = sorted(meshes), sorted(steps, reverse=True)
    runs, failed = {}, {}
    for n in meshes:
        for h in steps:
            try:
                runs[n, h] = simulate_krb(n, h, t_end, COMPARE_SAMPLES)
                line = f"peak {runs[n, h]['peak_v']:+.5f} m, {runs[n, h]['solve_s']:.2f} s"
            except SolveFailed as err:
                failed[n, h] = err.time
                line = str(err)
            if progress:
                progress(f"  {n:3d} elements, step {h:g} s: {line}")
    fine_n, fine_h = meshes[-1], steps[-1]
    ref = runs[fine_n, fine_h]
    peak = abs(ref["peak_v"])
    step_change = _relative_change(runs[fine_n, steps[-2]], ref)
    mesh_change = _relative_change(runs[meshes[-2], fine_h], ref)
    rows = []
    for n in meshes:
        for h in steps:
            row = {"elements": n, "step": h}
            if (n, h) in failed:
                row["failed_at"] = failed[n, h]
            else:
                run = runs[n, h]
                row.update(peak_v=run["peak_v"], t_peak=run["t_peak"],
                           max_dev_pct=float(100.0 * np.max(np.abs(run["tip_v"] - ref["tip_v"])) / peak),
                           setup_s=run["setup_s"], solve_s=run["solve_s"], newton_per_step=run["newton_per_step"])
            rows.append(row)
    dev = {(r["elements"], r["step"]): r.get("max_dev_pct", np.inf) for r in rows}
    stays = [r for r in rows if all(d <= 100.0 * history_tol for (n, h), d in dev.items()
                                    if n >= r["elements"] and h <= r["step"])]
    coarsest = min(stays, key=lambda r: 4 * (r["elements"] + 1) * round(t_end / r["step"]))
    return {"rows": rows, "coarsest": coarsest, "runs": runs,
            "reference": {"elements": fine_n, "step": fine_h, "peak_v": ref["peak_v"], "t_peak": ref["t_peak"],
                          "step_change_pct": 100.0 * step_change, "mesh_change_pct": 100.0 * mesh_change,
                          "converged": bool(step_change < peak_tol and mesh_change < peak_tol)}}


def markdown_table(rows: list[dict], coarsest: dict | None = None) -> str:
    """Markdown table of the study's rows; the coarsest run within 1 % is marked with ``*``."""
    lines = ["| elements | step s | peak tip_v m | t peak s | max dev % of peak | Newton/step | solve s |",
             "|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        head = f"| {r['elements']}{' *' if r is coarsest else ''} | {r['step']:g} |"
        if "failed_at" in r:
            lines.append(f"{head} Newton failed at t = {r['failed_at']:g} s | | | | |")
        else:
            lines.append(f"{head} {r['peak_v']:+.5f} | {r['t_peak']:.2f} | {r['max_dev_pct']:.3f} | "
                         f"{r['newton_per_step']:.2f} | {r['solve_s']:.2f} |")
    return "\n".join(lines)


def _history(run: dict, samples: int = OUTPUT_SAMPLES) -> dict:
    """``t``, ``tip_v`` and ``tip_u`` of a run, subsampled to about ``samples`` points, as lists."""
    every = max(1, (len(run["t"]) - 1) // (samples - 1))
    return {key: run[key][::every].tolist() for key in ("t", "tip_v", "tip_u")}


def main() -> None:
    exu = _exudyn()
    print(f"Exudyn {exu.__version__}: KRB spin-up, {len(MESHES)} meshes x {len(STEPS)} steps")
    study = convergence()
    ref, coarse = study["reference"], study["coarsest"]
    slow = slow_spin_check()
    print()
    print(markdown_table(study["rows"], coarse))
    print()
    print(f"reference ({ref['elements']} elements, step {ref['step']:g} s): peak tip_v {ref['peak_v']:+.5f} m "
          f"at {ref['t_peak']:.2f} s; last step refinement changes it {ref['step_change_pct']:.3f} %, "
          f"last mesh refinement {ref['mesh_change_pct']:.3f} % "
          f"({'converged' if ref['converged'] else 'NOT converged'} at {100 * PEAK_TOL:g} %)")
    print(f"coarsest within {100 * HISTORY_TOL:g} % under refinement (*): {coarse['elements']} elements, "
          f"step {coarse['step']:g} s, max deviation {coarse['max_dev_pct']:.3f} %, solve {coarse['solve_s']:.2f} s")
    print(f"slow spin-up ({slow['travel']:g} rad, {slow['elements']} elements, step {slow['step']:g} s): "
          f"lag {slow['lag_v']:+.5f} m at {slow['t_lag']:.2f} s, lead {slow['lead_v']:+.5f} m at "
          f"{slow['t_lead']:.2f} s; linear quasi-static {slow['linear_lag_v']:+.5f} m at {slow['linear_t_lag']:.2f} s "
          f"and {slow['linear_lead_v']:+.5f} m at {slow['linear_t_lead']:.2f} s; "
          f"max difference {slow['max_diff_pct']:.1f} % of the linear peak")
    runs = study["runs"]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "meta": {"exudyn": exu.__version__, "python": platform.python_version(), "machine": platform.machine(),
                 "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                 "case": {"length": LENGTH, "density": DENSITY, "area": AREA, "second_moment": SECOND_MOMENT,
                          "youngs_modulus": YOUNGS_MODULUS, "travel": TRAVEL, "ramp": RAMP, "t_end": T_END},
                 "solver": f"generalised-alpha (spectral radius {SPECTRAL_RADIUS:g}), fixed step, full Newton, "
                           f"EigenSparse, Newton absolute tolerance {NEWTON_ABS_TOL:g}",
                 "sign": "tip_v < 0: the tip lags behind the rotation", "peak_tol": PEAK_TOL,
                 "history_tol": HISTORY_TOL},
        "table": study["rows"], "reference": ref, "coarsest": coarse, "slow_spin_check": slow,
        "histories": {"reference": _history(runs[ref["elements"], ref["step"]]),
                      "coarsest": _history(runs[coarse["elements"], coarse["step"]])},
    }, indent=1))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
