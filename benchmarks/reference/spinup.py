"""Converged Exudyn reference histories of the hub-clamped KRB beam spun up to tip deflections of 1, 5 and 10 %.

    python -m benchmarks.reference.spinup              # every case: about 10 min on one core (krb 4.5 min)
    python -m benchmarks.reference.spinup --case spin5 # one case

Cases (:data:`CASES`): the Kane–Ryan–Banerjee beam of
:mod:`benchmarks.exudyn_krb` (``L = 10`` m, density 2766.67 kg/m^3, area
4e-4 m^2, second moment 2e-7 m^4, Young's modulus 7e10 Pa, no gravity,
in-plane bending), clamped to a hub whose angle follows the cycloid
``theta(t) = travel (s - sin(2 pi s) / (2 pi))``, ``s = min(t / ramp, 1)``: the
rate rises from zero to ``2 travel / ramp`` at ``ramp / 2`` and is back to zero
at ``ramp``; every case ends at ``t_end = ramp``. ``spin1``, ``spin5`` and
``spin10`` share a 15 s ramp and differ in ``travel`` (4.5, 23, 49 rad: peak
rates 0.6, 3.07, 6.53 rad/s), chosen with 8-element runs at a 5 ms step so that
the largest ``|tip_v|`` is about 1, 5 and 10 % of ``L``; ``krb`` is the
original case (150 rad over 30 s, peak rate 10 rad/s, about 6.7 %).

Model: :func:`benchmarks.exudyn_krb.simulate_krb`, i.e. geometrically exact
(and axially extensible) ANCF ``Cable2D`` elements clamped by a
``GenericJoint`` whose rotation offset is ``theta(t)``; generalised-alpha
(spectral radius :data:`~benchmarks.exudyn_krb.SPECTRAL_RADIUS`) at a fixed
step, full Newton (absolute tolerance :data:`NEWTON_ABS_TOL` on the
residual: Exudyn fails to meet exudyn_krb's 1e-6 at 32 elements and more, as
round-off grows with the axial stiffness per element), sparse solver. Outputs are hub-frame: ``tip_v`` the tip's
in-plane deflection perpendicular to the undeformed beam (negative = lagging
behind the rotation), ``tip_u`` its axial displacement (hub-frame ``x`` minus ``L``).

Convergence (:func:`convergence`): every mesh of :data:`MESHES` with every step
of :data:`STEPS`, compared on a grid every :data:`COMPARE_SPACING` s (a point of
every step). The reference is the finest run (most elements, smallest step).
A history change is ``max_t |tip_v_a - tip_v_b|`` in % of the reference's peak
``|tip_v|``; the reference is converged when the last mesh refinement (at the
smallest step) and the last step refinement (at the finest mesh) each change
the history by less than :data:`HISTORY_TOL` (0.2 %). From the last two
refinements of each kind, :func:`richardson` gives the observed order and the
estimated remaining error of the reference (``change / (2^p - 1)``).

Checks at the reference mesh and step (:func:`checks`): axial stiffness
``E A`` x :data:`AXIAL_FACTOR` (towards appell's inextensible beam; Newton's
absolute tolerance scaled by the same factor, as the residual's round-off
grows with ``E A``, and the tolerance alone is checked with the original
``E A``), and generalised-alpha's spectral radius raised to each of
:data:`SPECTRAL_RADII` (less numerical damping); each as the history change in
% of the peak, or where Newton failed. The damping is negligible when each
change is below :data:`DAMPING_TOL` (0.05 %).

Output: ``benchmarks/reference/spinup_<case>.json`` with ``meta`` (Exudyn
version, date, case and solver parameters, sign convention, how the reference
was chosen), ``table`` (one row per run: elements, step, peak_v, t_peak,
max_dev_pct of tip_v and of tip_u from the reference, solve_s,
newton_per_step, or failed_at), ``convergence`` (the last refinements' history
changes and their Richardson estimates), ``checks`` and ``reference``: ``t``,
``tip_v``, ``tip_u`` every :data:`OUTPUT_SPACING` s, ``peak_v`` and ``t_peak``
(signed largest ``|tip_v|`` over every step and its time).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from benchmarks import exudyn_krb
from benchmarks.exudyn_krb import SolveFailed, simulate_krb

#: the spin-up cases: hub travel (rad), ramp (s) and simulated time (s)
CASES = {
    "spin1": {"travel": 4.5, "ramp": 15.0, "t_end": 15.0},
    "spin5": {"travel": 23.0, "ramp": 15.0, "t_end": 15.0},
    "spin10": {"travel": 49.0, "ramp": 15.0, "t_end": 15.0},
    "krb": {"travel": 150.0, "ramp": 30.0, "t_end": 30.0},
}
#: element counts of the study
MESHES = (8, 16, 32, 64)
#: fixed steps of the study (s), each half the one before
STEPS = (5e-3, 2.5e-3, 1.25e-3, 6.25e-4)
#: converged: the last mesh and the last step refinement change the history by less than this fraction of the peak
HISTORY_TOL = 2e-3
#: negligible numerical damping: a larger spectral radius changes the history by less than this fraction
DAMPING_TOL = 5e-4
#: factor on the axial stiffness E A of the extensibility check
AXIAL_FACTOR = 100.0
#: Newton's absolute tolerance on the residual: exudyn_krb's 1e-6 is below the round-off of 32 and 64 elements
NEWTON_ABS_TOL = 1e-5
#: spectral radii of the numerical-damping check
SPECTRAL_RADII = (0.95, 1.0)
#: spacing of the comparison grid (s); every step of STEPS divides it
COMPARE_SPACING = 5e-3
#: spacing of the stored reference history (s)
OUTPUT_SPACING = 2e-2

HERE = Path(__file__).resolve().parent


def output_path(name: str) -> Path:
    """The JSON file of case ``name``."""
    return HERE / f"spinup_{name}.json"


def run(case: dict, n_elements: int, step: float, **options) -> dict | float:
    """One Exudyn run of ``case`` on the comparison grid, or the time (s) where Newton failed.

    ``options`` go to :func:`~benchmarks.exudyn_krb.simulate_krb` (``axial_factor``, ``spectral_radius``, ...).
    """
    samples = int(round(case["t_end"] / COMPARE_SPACING)) + 1
    options = {"newton_abs_tol": NEWTON_ABS_TOL, **options}
    try:
        return simulate_krb(n_elements, step, case["t_end"], samples, travel=case["travel"], ramp=case["ramp"],
                            **options)
    except SolveFailed as err:
        return err.time


def history_change(a: dict, b: dict, peak: float, key: str = "tip_v") -> float:
    """``max_t |a[key] - b[key]|`` in % of ``peak``."""
    return float(100.0 * np.max(np.abs(a[key] - b[key])) / peak)


def richardson(coarse_change: float, fine_change: float) -> dict:
    """Observed order ``p`` of two successive halvings and the remaining error ``fine_change / (2^p - 1)`` (%).

    Both are ``None`` when the changes do not decrease (no asymptotic range, e.g. at round-off level).
    """
    if not 0.0 < fine_change < coarse_change:
        return {"order": None, "error_estimate_pct": None}
    order = math.log2(coarse_change / fine_change)
    return {"order": order, "error_estimate_pct": fine_change / (2.0**order - 1.0)}


def convergence(case: dict, progress=print) -> dict:
    """Every mesh with every step: the table, the reference run and its last refinements.

    Returns ``rows`` (see the module docstring), ``runs`` (finished runs by
    ``(elements, step)``), ``reference`` (its elements and step) and
    ``changes``: ``mesh_pct``/``step_pct``, the history changes of the last
    mesh and step refinement, the two before (``*_previous_pct``), their
    Richardson estimates and ``converged``.
    """
    runs, rows = {}, []
    for n in MESHES:
        for h in STEPS:
            result = run(case, n, h)
            if isinstance(result, float):
                rows.append({"elements": n, "step": h, "failed_at": result})
                line = f"Newton failed at t = {result:g} s"
            else:
                runs[n, h] = result
                rows.append({"elements": n, "step": h})
                line = f"peak {result['peak_v']:+.6f} m at {result['t_peak']:g} s, {result['solve_s']:.2f} s"
            if progress:
                progress(f"  {n:3d} elements, step {h:g} s: {line}")
    n_ref, h_ref = MESHES[-1], STEPS[-1]
    ref = runs[n_ref, h_ref]
    peak, peak_u = abs(ref["peak_v"]), float(np.max(np.abs(ref["tip_u"])))
    for row in rows:
        if "failed_at" not in row:
            r = runs[row["elements"], row["step"]]
            row.update(peak_v=r["peak_v"], t_peak=r["t_peak"], max_dev_pct=history_change(r, ref, peak),
                       max_dev_u_pct=history_change(r, ref, peak_u, "tip_u"), solve_s=r["solve_s"],
                       newton_per_step=r["newton_per_step"])
    mesh = [history_change(runs[MESHES[i], h_ref], runs[MESHES[i + 1], h_ref], peak) for i in (-3, -2)]
    step = [history_change(runs[n_ref, STEPS[i]], runs[n_ref, STEPS[i + 1]], peak) for i in (-3, -2)]
    changes = {"mesh_pct": mesh[1], "mesh_previous_pct": mesh[0], "mesh_richardson": richardson(*mesh),
               "step_pct": step[1], "step_previous_pct": step[0], "step_richardson": richardson(*step),
               "converged": bool(max(mesh[1], step[1]) < 100.0 * HISTORY_TOL)}
    return {"rows": rows, "runs": runs, "reference": {"elements": n_ref, "step": h_ref}, "changes": changes}


def _check(case: dict, ref: dict, n: int, h: float, **options) -> dict:
    """The history change of a rerun of the reference setting with ``options``, or where Newton failed."""
    result = run(case, n, h, **options)
    if isinstance(result, float):
        return {**options, "failed_at": result}
    return {**options, "peak_v": result["peak_v"], "max_change_pct": history_change(result, ref, abs(ref["peak_v"])),
            "max_change_u_pct": history_change(result, ref, float(np.max(np.abs(ref["tip_u"]))), "tip_u")}


def checks(case: dict, ref: dict, n: int, h: float) -> dict:
    """Extensibility (``E A`` x :data:`AXIAL_FACTOR`), its Newton tolerance alone, and numerical damping."""
    tol = NEWTON_ABS_TOL * AXIAL_FACTOR
    damping = [_check(case, ref, n, h, spectral_radius=rho) for rho in SPECTRAL_RADII]
    finished = [d["max_change_pct"] for d in damping if "max_change_pct" in d]
    return {"extensibility": _check(case, ref, n, h, axial_factor=AXIAL_FACTOR, newton_abs_tol=tol),
            "newton_tolerance": _check(case, ref, n, h, newton_abs_tol=tol),
            "damping": damping,
            "damping_negligible": bool(finished and max(finished) < 100.0 * DAMPING_TOL)}


def _sampled(run_: dict, spacing: float = OUTPUT_SPACING) -> dict:
    """``t``, ``tip_v`` and ``tip_u`` of a run on the comparison grid, every ``spacing`` s, as lists."""
    every = int(round(spacing / COMPARE_SPACING))
    return {key: run_[key][::every].tolist() for key in ("t", "tip_v", "tip_u")}


def _meta(exu, case: dict) -> dict:
    """Versions, date, case and solver parameters, conventions and the choice of the reference."""
    return {"exudyn": exu.__version__, "python": platform.python_version(), "machine": platform.machine(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "case": {**exudyn_krb.KRB_BEAM, **case},
            "hub_angle": "theta(t) = travel * (s - sin(2 pi s) / (2 pi)), s = min(t / ramp, 1)",
            "model": "Exudyn ObjectANCFCable2D (geometrically exact, axially extensible), clamped by "
                     "ObjectJointGeneric with offsetUserFunction theta(t)",
            "solver": f"generalised-alpha (spectral radius {exudyn_krb.SPECTRAL_RADIUS:g}), fixed step, full Newton, "
                      f"EigenSparse, Newton absolute tolerance {NEWTON_ABS_TOL:g}",
            "sign": "tip_v < 0: the tip lags behind the rotation; tip_u: hub-frame x of the tip minus length",
            "reference_choice": f"finest run of meshes {list(MESHES)} x steps {list(STEPS)}; converged when the "
                                f"last mesh and the last step refinement each change max_t |tip_v| difference "
                                f"by < {100 * HISTORY_TOL:g} % of the peak |tip_v|",
            "compare_spacing": COMPARE_SPACING, "output_spacing": OUTPUT_SPACING}


def study(name: str, progress=print) -> dict:
    """Convergence study and checks of case ``name``: the content of its JSON file (plus ``wall_s``)."""
    exu = exudyn_krb._exudyn()
    case = CASES[name]
    start = time.perf_counter()
    conv = convergence(case, progress)
    n, h = conv["reference"]["elements"], conv["reference"]["step"]
    ref = conv["runs"][n, h]
    extra = checks(case, ref, n, h)
    return {"meta": _meta(exu, case), "table": conv["rows"], "convergence": conv["changes"], "checks": extra,
            "reference": {"elements": n, "step": h, "peak_v": ref["peak_v"], "t_peak": ref["t_peak"],
                          **_sampled(ref)},
            "wall_s": time.perf_counter() - start}


def _richardson_text(estimate: dict) -> str:
    """``, order p, error estimate e %`` of a :func:`richardson` estimate, or a note that there is none."""
    if estimate["order"] is None:
        return ", no asymptotic range"
    return f", order {estimate['order']:.2f}, error estimate {estimate['error_estimate_pct']:.5f} %"


def summary(name: str, result: dict) -> str:
    """A few lines of the case's key figures."""
    case, ref, c, x = result["meta"]["case"], result["reference"], result["convergence"], result["checks"]
    lines = [f"{name}: travel {case['travel']:g} rad, ramp {case['ramp']:g} s, t_end {case['t_end']:g} s; "
             f"reference {ref['elements']} elements, step {ref['step']:g} s: peak tip_v {ref['peak_v']:+.6f} m "
             f"({100 * abs(ref['peak_v']) / case['length']:.4f} % of L) at {ref['t_peak']:g} s",
             *[f"  last {kind} refinement {c[kind + '_pct']:.5f} % of peak (before {c[kind + '_previous_pct']:.5f} %"
               f"{_richardson_text(c[kind + '_richardson'])})" for kind in ("mesh", "step")],
             f"  {'converged' if c['converged'] else 'NOT converged'} at {100 * HISTORY_TOL:g} %"]
    for label, check in [("E A x 100", x["extensibility"]), ("Newton tol alone", x["newton_tolerance"]),
                         *[(f"spectral radius {d['spectral_radius']:g}", d) for d in x["damping"]]]:
        value = (f"Newton failed at t = {check['failed_at']:g} s" if "failed_at" in check
                 else f"history change {check['max_change_pct']:.5f} % of peak")
        lines.append(f"  {label}: {value}")
    lines.append(f"  wall {result['wall_s']:.1f} s")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=sorted(CASES), action="append",
                        help="case to regenerate (repeatable; default: all)")
    names = parser.parse_args(argv).case or list(CASES)
    start = time.perf_counter()
    for name in names:
        print(f"{name}: {len(MESHES)} meshes x {len(STEPS)} steps", flush=True)
        result = study(name, lambda line: print(line, flush=True))
        output_path(name).write_text(json.dumps(result, indent=1))
        print(summary(name, result))
        print(f"wrote {output_path(name)}", flush=True)
    print(f"total wall time {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
