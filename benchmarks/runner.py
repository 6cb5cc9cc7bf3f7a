"""Plan the jobs of a run, run them two at a time, and write JSON, markdown and PNG plots.

A run is a list of jobs (:mod:`benchmarks.jobs`), each one model built, checked
and timed in a worker process; :func:`plan` makes the list from the suites
asked for:

``rigid``
    spatial revolute chains, N = 1 to 8 (and 12 for Gibbs–Appell), every
    formulation: build stages, op counts, rhs and inverse dynamics per call
    beside Pinocchio's ``aba`` and ``rnea`` (and sympy lambdify for
    Gibbs–Appell).
``pydy``
    PyDy's Kane derivation and Cython rhs of the same chains, N up to
    :data:`PYDY_MAX_N`, timed beside appell's rhs after comparing values.
``flexible``
    chains of Euler–Bernoulli RP links (2 modes per direction): derivation,
    emission and op counts for every formulation at the sizes of
    :data:`FLEX_OPS_SIZES`; compiled and timed at :data:`FLEX_COMPILE_SIZES`
    only (gcc takes minutes on the big ones); and the Fig. 2 model.
``rx90``
    the Stäubli RX-90's inverse dynamics for every formulation, offsets
    runtime and constant, against OpenSYMORO's 378 multiplications and 329
    additions.
``korayem``
    the six variants of ``examples/korayem2017_two_link.toml`` (rigid,
    Euler–Bernoulli, Timoshenko links x rigid, flexible joints), when the
    example exists.

Jobs run in a pool of ``jobs`` worker processes (default 2, the cores of the
project's machine), longest first; each job times its statements right after
its own build, so the other worker may be compiling meanwhile: per-call times
are the best of interleaved repeats, which the disturbance hits alike. A
formulation whose module is missing gives "not available" rows, never a crash.
The issue's targets are reported, never asserted.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime
import json
import multiprocessing
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .bench_core import OP_KINDS
from .chains import FIG2_TOML, FLEX_LINK, FLEX_MODES, FLEX_OFFSET, FRONT_LENGTH, SEED
from .jobs import label, run_job

FORMULATIONS = ("gibbs-appell", "newton-euler", "gibbs-appell-4x4")
SHORT = {"gibbs-appell": "GA-3x3", "newton-euler": "NE", "gibbs-appell-4x4": "GA-4x4"}
SUITES = ("rigid", "pydy", "flexible", "rx90", "korayem")

#: timeit settings: (seconds of one repeat at least, number of repeats)
FULL_TIMING = (0.1, 5)
QUICK_TIMING = (0.01, 3)

RIGID_SIZES = (1, 2, 3, 4, 5, 6, 7, 8)
#: the old core table's longest chain, kept for Gibbs-Appell (and its 60 s build target)
RIGID_EXTRA = {"gibbs-appell": (12,)}
#: PyDy's Kane derivation doubles with every link (11 s at N = 6 on this machine, 190 s at N = 8 with
#: the machine loaded three times over); PyDy runs N = 1 to PYDY_MAX_N
PYDY_MAX_N = 8
PYDY_CAP_REASON = "the Kane derivation time doubles with every link"
FLEX_THEORY = "euler-bernoulli"
#: flexible chains derived and emitted (op counts) per formulation
FLEX_OPS_SIZES = {f: (1, 2, 3, 4, 5, 6, 7, 8) for f in ("gibbs-appell", "newton-euler", "gibbs-appell-4x4")}
#: flexible chains also compiled and timed, per formulation: all of them, since long functions are cut into
#: parts compiled in parallel (before, one straight-line function took gcc 81 s at N = 4)
FLEX_COMPILE_SIZES = {f: (1, 2, 3, 4, 5, 6, 7, 8) for f in ("gibbs-appell", "newton-euler", "gibbs-appell-4x4")}
FLEX_COMPILE_CAP_REASON = "every chain length is compiled"
KORAYEM_BEAMS = ("rigid", "euler-bernoulli", "timoshenko")

QUICK = {
    "rigid": {"gibbs-appell": (1, 2), "newton-euler": (1,), "gibbs-appell-4x4": (1,)},
    "rigid_compile": {"gibbs-appell": (1, 2)},
    "pydy": (1,),
    "flex_ops": {"gibbs-appell": (1,)},
    "flex_compile": {"gibbs-appell": (1,)},
    "fig2": False,
    "rx90": (("gibbs-appell", True),),
    "korayem": (("rigid", False),),
}

#: issue targets
OPENSYMORO_FACTOR = 1.5
FULL_RUN_LIMIT_S = 20 * 60
ABA_RATIO_MAX, ABA_RATIO_UP_TO_N = 1.0, 8
LAMBDIFY_SPEEDUP_MIN = 100.0
BUILD_LIMITS = {6: 1.5, 12: 3.0}  # N -> seconds for derive + emit + compile (Gibbs-Appell), build-speed issue
#: "Linear" growth of inverse-dynamics ops: the linear least-squares fit leaves at most this
#: relative RMS residual, and adding an N^2 term does not cut it by more than LINEAR_FIT_GAIN.
LINEAR_FIT_TOL = 0.05
LINEAR_FIT_GAIN = 2.0
#: a linear fit this close is linear whatever the quadratic fit gains (both residuals are round-off then)
LINEAR_FIT_EXACT = 0.005
FLEX_TARGET_N = 3
FLEX_RHS_US_LIMIT = 10.0
#: N -> seconds for derive + emit + compile of the flexible chain (Gibbs-Appell), build-speed issue
FLEX_BUILD_LIMITS = {4: 15.0, 8: 60.0}


def _say(msg: str) -> None:
    print(f"[benchmarks] {msg}", file=sys.stderr, flush=True)


# -- plan ------------------------------------------------------------------------------------------


def _cost(job) -> float:
    """Rough seconds of a job on this machine, to start the longest first."""
    k, n = job["kind"], job.get("N") or 1
    slow = {"newton-euler": 2.5, "gibbs-appell-4x4": 3.0}.get(job.get("formulation"), 1.0)
    if k == "rigid":
        if not job.get("compile", True):
            return n * slow
        return 6 + n * slow + (n * 2 if job.get("lambdify") else 0)
    if k == "pydy":
        return 12 + 0.4 * 2**n
    if k == "flexible":
        if job["model"] != "chain":
            return 15
        emit = 4 * n**1.3 * slow
        return emit + ({1: 7, 2: 17, 3: 38, 4: 70}.get(n, 40 * n) * (1.2 if slow > 1 else 1) if job["compile"] else 0)
    if k == "rx90":
        return 12 * slow
    return 60 if job["beam"] != "rigid" else 8


def plan(suites=SUITES, quick=False, formulations=FORMULATIONS, sizes=None, timing=None) -> list[dict]:
    """The jobs of a run, longest first. ``sizes`` replaces the chain lengths of every suite."""
    timing = timing or (QUICK_TIMING if quick else FULL_TIMING)
    jobs = []
    formulations = [f for f in FORMULATIONS if f in formulations]
    if "rigid" in suites:
        for f in formulations:
            ns = QUICK["rigid"].get(f, ()) if quick else RIGID_SIZES + RIGID_EXTRA.get(f, ())
            comp = QUICK["rigid_compile"].get(f, ()) if quick else None
            for n in (sizes or ns):
                jobs.append({"kind": "rigid", "formulation": f, "N": n, "lambdify": f == "gibbs-appell",
                             "compile": comp is None or n in comp})
    if "pydy" in suites:
        for n in (sizes or (QUICK["pydy"] if quick else range(1, PYDY_MAX_N + 1))):
            if n <= PYDY_MAX_N:
                jobs.append({"kind": "pydy", "N": n})
    if "flexible" in suites:
        for f in formulations:
            ops = QUICK["flex_ops"].get(f, ()) if quick else FLEX_OPS_SIZES[f]
            comp = QUICK["flex_compile"].get(f, ()) if quick else FLEX_COMPILE_SIZES[f]
            for n in (sizes or ops):
                jobs.append({"kind": "flexible", "model": "chain", "formulation": f, "theory": FLEX_THEORY, "N": n,
                             "compile": n in comp})
        if not quick and "gibbs-appell" in formulations:
            jobs.append({"kind": "flexible", "model": "yuksel1997_fig2", "formulation": "gibbs-appell",
                         "theory": "euler-bernoulli", "N": None, "compile": True})
    if "rx90" in suites:
        cases = QUICK["rx90"] if quick else [(f, c) for f in formulations for c in (True, False)]
        for f, c in cases:
            if f in formulations:
                jobs.append({"kind": "rx90", "formulation": f, "constant_offsets": c})
    if "korayem" in suites:
        cases = QUICK["korayem"] if quick else [(b, fj) for b in KORAYEM_BEAMS for fj in (False, True)]
        for b, fj in cases:
            jobs.append({"kind": "korayem", "formulation": "gibbs-appell", "beam": b, "flexible_joints": fj})
    for job in jobs:
        job["timing"] = list(timing)
        job["cost"] = _cost(job)
    jobs.sort(key=lambda j: -j["cost"])
    return jobs


# -- run -------------------------------------------------------------------------------------------


def execute(jobs: list[dict], workers: int = 2) -> list[dict]:
    """Run ``jobs`` in ``workers`` processes (spawned; 1 runs them in this process); rows in plan order."""
    scratch = tempfile.mkdtemp(prefix="appell-bench-")
    rows = [None] * len(jobs)
    try:
        if workers <= 1:
            for k, job in enumerate(jobs):
                rows[k] = run_job(job, scratch)
        else:
            ctx = multiprocessing.get_context("spawn")
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = {pool.submit(run_job, job, scratch): k for k, job in enumerate(jobs)}
                for done, fut in enumerate(cf.as_completed(futures), 1):
                    k = futures[fut]
                    try:
                        rows[k] = fut.result()
                    except Exception as exc:  # noqa: BLE001 - a worker died (memory, signal): keep the run going
                        rows[k] = {**jobs[k], "status": "error", "error": f"worker failed: {exc!r}"}
                    _say(f"{done}/{len(jobs)} jobs done ({label(jobs[k])}: {rows[k]['status']})")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return rows


def growth_fit(ns, ops) -> dict | None:
    """Least-squares fits ``a + b N`` and ``a + b N + c N^2`` of op counts.

    Residuals are relative RMS (RMS residual over the mean count);
    ``quadratic_share`` is ``|c| N_max^2 / ops(N_max)``. None with fewer than
    four sizes, where the quadratic fit's residual means nothing.
    """
    n = np.asarray(ns, dtype=float)
    y = np.asarray(ops, dtype=float)
    if n.size < 4:
        return None
    out = {"N": [int(v) for v in n], "ops": [int(v) for v in y]}
    for name, deg in (("linear", 1), ("quadratic", 2)):
        A = np.vander(n, deg + 1, increasing=True)
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        res = y - A @ coef
        out[name] = {"coefficients": [float(c) for c in coef],
                     "rel_rms_residual": float(np.sqrt(np.mean(res**2)) / np.mean(y))}
    order = np.argsort(n)
    out["ops_per_added_link"] = [float(v) for v in np.diff(y[order]) / np.diff(n[order])]
    k = int(np.argmax(n))
    out["quadratic_share"] = float(abs(out["quadratic"]["coefficients"][2]) * n[k] ** 2 / y[k])
    return out


def _ok(rows):
    return [r for r in rows if r.get("status") == "ok"]


def fits(results: dict) -> dict:
    """Growth fits of the op counts per suite (rigid, flexible), formulation and function."""
    out = {}
    for suite in ("rigid", "flexible"):
        rows = [r for r in _ok(results.get(suite, {}).get("rows", [])) if r.get("model", "chain") == "chain"]
        for f in FORMULATIONS:
            fr = sorted((r for r in rows if r["formulation"] == f and r["N"] <= max(RIGID_SIZES)), key=lambda r: r["N"])
            if not fr:
                continue
            out.setdefault(suite, {})[f] = {
                fn: growth_fit([r["N"] for r in fr], [r["ops"][fn]["total"] for r in fr])
                for fn in ("inverse_dynamics", "mass_matrix", "rhs")}
    return out


def _versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for dist in ("appell", "numpy", "sympy", "pin", "Cython", "pydy", "matplotlib"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def run(suites=SUITES, quick=False, formulations=FORMULATIONS, sizes=None, workers=2) -> dict:
    """Plan, execute and assemble a run: the dict written to ``results.json``."""
    start = time.perf_counter()
    suites = tuple(s for s in SUITES if s in suites)
    jobs = plan(suites, quick, formulations, sizes)
    _say(f"{len(jobs)} jobs on {workers} worker(s): " + ", ".join(label(j) for j in jobs))
    rows = execute(jobs, workers)
    results = {"meta": {}}
    for suite, kind in (("rigid", "rigid"), ("pydy", "pydy"), ("flexible", "flexible"), ("rx90", "rx90"),
                        ("korayem", "korayem")):
        if suite in suites:
            results[suite] = {"rows": sorted((r for r in rows if r["kind"] == kind), key=_row_order)}
    if "pydy" in suites:
        results["pydy"]["max_N"] = PYDY_MAX_N
        results["pydy"]["cap_reason"] = PYDY_CAP_REASON
    if "flexible" in suites:
        results["flexible"].update(
            theory=FLEX_THEORY, modes=FLEX_MODES, link=FLEX_LINK, offset=FLEX_OFFSET, fig2_spec=FIG2_TOML,
            ops_sizes=FLEX_OPS_SIZES if not quick else QUICK["flex_ops"],
            compile_sizes=FLEX_COMPILE_SIZES if not quick else QUICK["flex_compile"],
            compile_cap_reason=FLEX_COMPILE_CAP_REASON)
    if "rx90" in suites:
        from .rx90 import MDH, OPENSYMORO_OPS, TIP_FORCE, TIP_MOMENT
        results["rx90"].update(opensymoro=OPENSYMORO_OPS, mdh=MDH, tip_force=TIP_FORCE, tip_moment=TIP_MOMENT)
    results["fits"] = fits(results)
    wall = time.perf_counter() - start
    results["meta"] = {
        "suites": list(suites),
        "formulations": [f for f in FORMULATIONS if f in formulations],
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "quick": quick,
        "sizes": list(sizes) if sizes else None,
        "seed": SEED,
        "front_length": FRONT_LENGTH,
        "workers": workers,
        "timing": {"min_seconds_per_repeat": jobs[0]["timing"][0] if jobs else None,
                   "repeats": jobs[0]["timing"][1] if jobs else None, "statistic": "best repeat"},
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
        "versions": _versions(),
        "job_seconds": sum(r.get("job_seconds", 0.0) for r in rows),
        "wall_seconds": wall,
    }
    results["targets"] = evaluate_targets(results)
    return results


def _row_order(r):
    f = FORMULATIONS.index(r["formulation"]) if r.get("formulation") in FORMULATIONS else -1
    if r["kind"] == "rx90":
        return (f, not r["constant_offsets"])
    if r["kind"] == "korayem":
        return (KORAYEM_BEAMS.index(r["beam"]), r["flexible_joints"])
    return (r.get("model", "") != "chain", f, r.get("N") or 0)


# -- targets ---------------------------------------------------------------------------------------


def _status(ok):
    return "not evaluated" if ok is None else ("met" if ok else "not met")


def _target(suite, name, criterion, detail, ok):
    return {"suite": suite, "name": name, "criterion": criterion, "detail": detail, "status": _status(ok)}


def evaluate_targets(results: dict) -> list[dict]:
    """The issues' targets with the measured numbers: met / not met / not evaluated."""
    out = []
    limit = OPENSYMORO_FACTOR * 707
    if "rx90" in results:
        from .rx90 import OPENSYMORO_OPS
        os_mul, os_add = OPENSYMORO_OPS["mul"], OPENSYMORO_OPS["add"]
        for f in results["meta"]["formulations"]:
            r = next((r for r in _ok(results["rx90"]["rows"]) if r["formulation"] == f and r["constant_offsets"]), None)
            ok = detail = None
            if r is not None:
                o = r["ops"]["inverse_dynamics"]
                ok = (o["mul"] <= OPENSYMORO_FACTOR * os_mul and o["add"] <= OPENSYMORO_FACTOR * os_add
                      and r["reference_rel_error"] < 1e-9)
                detail = (f"{o['mul']} mul ({r['mul_over_opensymoro']:.2f}x), {o['add']} add "
                          f"({r['add_over_opensymoro']:.2f}x), {o['div']} div, {o['call']} calls; "
                          f"vs Pinocchio + joint models {r['reference_rel_error']:.0e}")
            out.append(_target("rx90", f"RX-90 inverse dynamics ({SHORT[f]}, constant offsets) within "
                               f"{OPENSYMORO_FACTOR:g}x of OpenSYMORO",
                               f"mul <= {OPENSYMORO_FACTOR * os_mul:.0f} and add <= {OPENSYMORO_FACTOR * os_add:.0f} "
                               f"(378 and 329 x {OPENSYMORO_FACTOR:g}; mul + add <= {limit:.0f}); values checked",
                               detail, ok))
    for suite in ("rigid", "flexible"):
        for f in results["meta"]["formulations"]:
            fit = results["fits"].get(suite, {}).get(f, {}).get("inverse_dynamics")
            ok, detail = None, "needs at least 4 chain lengths"
            if fit is not None:
                lin, quad = fit["linear"], fit["quadratic"]
                ok = (lin["rel_rms_residual"] <= LINEAR_FIT_TOL
                      and (lin["rel_rms_residual"] <= LINEAR_FIT_EXACT
                           or lin["rel_rms_residual"] <= LINEAR_FIT_GAIN * quad["rel_rms_residual"]))
                detail = (f"{lin['coefficients'][0]:.0f} + {lin['coefficients'][1]:.1f} N, residual "
                          f"{lin['rel_rms_residual']:.2%} (quadratic fit {quad['rel_rms_residual']:.2%}); per added link "
                          + ", ".join(f"{v:.0f}" for v in fit["ops_per_added_link"]))
            out.append(_target(suite, f"{suite} inverse-dynamics ops linear in N ({SHORT[f]})",
                               f"linear-fit relative RMS residual <= {LINEAR_FIT_TOL:.0%}, and <= {LINEAR_FIT_GAIN:g}x "
                               f"the quadratic fit's unless under {LINEAR_FIT_EXACT:.1%}", detail, ok))
    if "rigid" in results:
        ga = sorted((r for r in _ok(results["rigid"]["rows"]) if r["formulation"] == "gibbs-appell" and "rhs_us" in r),
                    key=lambda r: r["N"])
        small = [r for r in ga if r["N"] <= ABA_RATIO_UP_TO_N]
        out.append(_target("rigid", f"GA-3x3 rhs no slower than Pinocchio aba for N <= {ABA_RATIO_UP_TO_N}",
                           f"rhs/aba <= {ABA_RATIO_MAX}",
                           ", ".join(f"{r['rhs_over_aba']:.2f} (N = {r['N']})" for r in small) or None,
                           all(r["rhs_over_aba"] <= ABA_RATIO_MAX for r in small) if small else None))
        lam = [r for r in ga if "lambdify_over_rhs" in r]
        out.append(_target("rigid", f"GA-3x3 rhs at least {LAMBDIFY_SPEEDUP_MIN:.0f}x faster than sympy lambdify",
                           f"lambdify/rhs >= {LAMBDIFY_SPEEDUP_MIN:.0f}",
                           ", ".join(f"{r['lambdify_over_rhs']:.0f} (N = {r['N']})" for r in lam) or None,
                           all(r["lambdify_over_rhs"] >= LAMBDIFY_SPEEDUP_MIN for r in lam) if lam else None))
        for n, lim in BUILD_LIMITS.items():
            r = next((r for r in ga if r["N"] == n), None)
            out.append(_target("rigid", f"GA-3x3 derive + emit + compile under {lim:.0f} s at N = {n}", f"build_s < {lim}",
                               None if r is None else f"{r['build_s']:.1f} s (derive {r['derive_s']:.1f} + emit "
                               f"{r['emit_s']:.1f} + compile {r['compile_s']:.1f})",
                               None if r is None else r["build_s"] < lim))
    if "flexible" in results:
        def chain(n):
            return next((r for r in _ok(results["flexible"]["rows"]) if r.get("model") == "chain"
                         and r["formulation"] == "gibbs-appell" and r["N"] == n and r.get("compile")), None)

        for n, lim in FLEX_BUILD_LIMITS.items():
            r = chain(n)
            out.append(_target("flexible", f"{n}-link RP Euler-Bernoulli chain (GA-3x3): derive + emit + compile "
                               f"under {lim:.0f} s", f"build_s < {lim}",
                               None if r is None else f"{r['build_s']:.1f} s (derive {r['derive_s']:.1f} + emit "
                               f"{r['emit_s']:.1f} + compile {r['compile_s']:.1f})",
                               None if r is None else r["build_s"] < lim))
        r = chain(FLEX_TARGET_N)
        what = f"{FLEX_TARGET_N}-link RP Euler-Bernoulli chain (GA-3x3)"
        out.append(_target("flexible", f"{what}: rhs under {FLEX_RHS_US_LIMIT:.0f} µs from Python",
                           f"rhs_us < {FLEX_RHS_US_LIMIT}", None if r is None else f"{r['rhs_us']:.2f} µs",
                           None if r is None else r["rhs_us"] < FLEX_RHS_US_LIMIT))
    meta = results["meta"]
    full = not meta["quick"] and not meta["sizes"] and set(meta["suites"]) == set(SUITES)
    out.append(_target("all", "full benchmark under 20 minutes on this machine", f"wall < {FULL_RUN_LIMIT_S} s",
                       f"{meta['wall_seconds'] / 60:.1f} min wall ({meta['workers']} workers; "
                       f"{meta['job_seconds'] / 60:.1f} min of job time)",
                       meta["wall_seconds"] < FULL_RUN_LIMIT_S if full else None))
    return out


# -- markdown --------------------------------------------------------------------------------------


def _f(v, fmt="{:.2f}"):
    return "—" if v is None else fmt.format(v)


def _ops(o):
    return "—" if o is None else f"{o['total']} ({o['add']}/{o['mul']}/{o['div']}/{o['call']})"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---:" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _unavailable(rows):
    bad = [r for r in rows if r.get("status") != "ok"]
    return [f"* {label(r)}: **{r['status']}** ({r.get('error', '')[:300]})" for r in bad] + ([""] if bad else [])


def _rigid_section(results):
    rows = results["rigid"]["rows"]
    ok = _ok(rows)
    lines = ["## Rigid: spatial revolute chains, per formulation", "",
             ("Chain: N rigid links on revolute joints, collar frames rolled by ±π/2 in turn (spatial), front "
              f"length {FRONT_LENGTH} m, seeded random masses, centres of mass and valid inertias, gravity on. "
              "Formulations: GA-3x3 (recursive Gibbs–Appell with 3×3 rotations, the default), NE (recursive "
              "Newton–Euler), GA-4x4 (Gibbs–Appell with 4×4 transforms). Derive and emit as `generate_sources` "
              "times them; compile into a fresh empty cache. Ops are the emitted C after CSE, counted as "
              "symbolic-robotics papers do (`x**2` one mul, unary minus free): total (add/mul/div/call); M alone "
              "is counted with its own CSE (the C computes M and f together), rhs includes the Cholesky solve. "
              "`vs pin`: largest relative difference of rhs against `pin.aba` and of inverse dynamics against "
              "`pin.rnea`."), ""]
    lines += _table(
        ["formulation", "N", "derive s", "emit s", "compile s", "ID ops", "M ops", "rhs ops", "ID ops/N",
         "rhs µs", "ID µs", "vs pin"],
        [[SHORT[r["formulation"]], r["N"], _f(r["derive_s"]), _f(r["emit_s"]), _f(r["compile_s"]),
          _ops(r["ops"]["inverse_dynamics"]), _ops(r["ops"]["mass_matrix"]), _ops(r["ops"]["rhs"]),
          _f(r["inverse_dynamics_ops_per_N"], "{:.0f}"), _f(r.get("rhs_us")), _f(r.get("id_us")),
          _f(max(r["pinocchio_rel_error"], r["rnea_rel_error"]) if "rnea_rel_error" in r else None, "{:.0e}")]
         for r in ok])
    lines += _unavailable(rows)
    # speed side by side
    pyd = {r["N"]: r for r in _ok(results.get("pydy", {}).get("rows", []))}
    by = {(r["formulation"], r["N"]): r for r in ok if "rhs_us" in r}
    ns = sorted({n for _, n in by})
    fs = [f for f in FORMULATIONS if any(k[0] == f for k in by)]
    lines += [("Per call, µs, from Python (`model.rhs(t, x)`, `model.inverse_dynamics(t, q, qd, qdd)`, `pin.aba`, "
               "`pin.rnea`, PyDy's generated `rhs(x, t, p)`; `ID ext` is the compiled inverse dynamics called "
               "directly, without the wrapper's argument handling), best of interleaved repeats at one random "
               "state; Pinocchio columns from the GA-3x3 job; PyDy's from its own job (see below), where appell's "
               "rhs was timed beside it. `lambdify` is the GA-3x3 equations through sympy's lambdify and "
               "`np.linalg.solve`. Jobs run two at a time on a shared machine, so absolute µs of different rows "
               "can differ by 2-3x from the load of the moment; the ratios (one process, interleaved) hold."), ""]
    head = (["N"] + [f"rhs {SHORT[f]}" for f in fs] + ["aba", "PyDy rhs", "lambdify"]
            + [f"ID {SHORT[f]}" for f in fs]
            + ["GA ID ext", "rnea", "GA rhs/aba", "GA ID/rnea", "GA ID ext/rnea", "PyDy/GA rhs"])
    body = []
    for n in ns:
        ga = by.get(("gibbs-appell", n)) or next(r for (f, m), r in by.items() if m == n)
        p = pyd.get(n)
        body.append([n] + [_f(by.get((f, n), {}).get("rhs_us")) for f in fs]
                    + [_f(ga["aba_us"]), _f(p and p["pydy_rhs_us"]), _f(ga.get("lambdify_rhs_us"), "{:.1f}")]
                    + [_f(by.get((f, n), {}).get("id_us")) for f in fs]
                    + [_f(ga["id_ext_us"]), _f(ga["rnea_us"]), _f(ga["rhs_us"] / ga["aba_us"]),
                       _f(ga["id_us"] / ga["rnea_us"]), _f(ga["id_ext_us"] / ga["rnea_us"]),
                       _f(p and p["pydy_over_rhs"], "{:.0f}")])
    lines += _table(head, body)
    return lines


def _pydy_section(results):
    pd = results["pydy"]
    rows = pd["rows"]
    lines = ["## PyDy: Kane's method and PyDy's Cython rhs of the same rigid chains", "",
             ("`sympy.physics.mechanics.KanesMethod` on the same chain (generalised speeds u = q̇; masses, centres "
              "of mass, inertias, offsets and gravity symbolic constants, the ±π/2 rolls numbers), then "
              "`pydy.codegen.ode_function_generators.generate_ode_function(..., generator=\"cython\")` (code "
              "generation, Cython and gcc together: `compile s`). Ops: appell's counter on `sympy.cse` of M and f "
              "together (PyDy's generator does its own CSE; indicative). Before timing, PyDy's rhs is compared "
              "with appell's GA-3x3 rhs at 3 random states (`vs appell`); both are then timed interleaved in the "
              f"same process. N = 1 to {pd['max_N']}" + (f" ({pd['cap_reason']})." if pd.get("cap_reason") else ".")),
             ""]
    lines += _table(["N", "Kane derive s", "generate + compile s", "ops M+f", "PyDy rhs µs", "appell rhs µs",
                     "PyDy/appell", "vs appell"],
                    [[r["N"], _f(r["derive_s"]), _f(r["compile_s"]), _ops(r["ops"]["mass_matrix+forcing"]),
                      _f(r["pydy_rhs_us"]), _f(r["rhs_us"]), _f(r["pydy_over_rhs"], "{:.0f}"),
                      f"{r['appell_rel_error']:.0e}"] for r in _ok(rows)])
    return lines + _unavailable(rows)


def _flexible_section(results):
    fl = results["flexible"]
    rows = fl["rows"]
    link = fl["link"]
    mat, sec = link["material"], link["section"]
    sizes = "; ".join(f"{SHORT[f]} N = {', '.join(map(str, ns))}" for f, ns in fl["ops_sizes"].items()
                      if f in results["meta"]["formulations"])
    comp = "; ".join(f"{SHORT[f]} N = {', '.join(map(str, ns))}" for f, ns in fl["compile_sizes"].items()
                     if f in results["meta"]["formulations"])
    lines = ["## Flexible: chains of Euler–Bernoulli RP links, per formulation; Fig. 2", "",
             (f"Chain: N links, every joint `RP` (revolute and prismatic free), collars at {fl['offset']} m in the "
              f"previous deformed tip frame, rolled by ±π/2 in turn, gravity on; each link an aluminium beam, "
              f"length {link['length']} m, front {link['front_length']} m, {fl['modes']} modes per bending direction, "
              f"rigid tail, rotary inertia and stiffening on (density {mat['density']:g}, E {mat['youngs_modulus']:g}, "
              f"A {sec['area']:g}, Iy {sec['Iy']:g}, Iz {sec['Iz']:g}), payload {link['payload']['mass']:g} kg. "
              f"Derived, emitted and counted: {sizes}. Compiled and timed: {comp} and "
              f"Fig. 2 (`{fl['fig2_spec']}`, GA-3x3) ({fl['compile_cap_reason']}); `—` where not compiled. "
              "`ID vs rhs`: largest free-coordinate force of inverse dynamics fed the rhs accelerations, relative "
              "to the forcing (zero in exact arithmetic). No external tool models these links."), ""]
    lines += _table(
        ["model", "formulation", "N", "nq", "derive s", "emit s", "compile s", "Model() s", "ID ops", "M ops",
         "rhs ops", "rhs µs", "rhs ext µs", "ID ext µs", "ID vs rhs"],
        [["RP chain" if r["model"] == "chain" else "Fig. 2", SHORT[r["formulation"]], _f(r["N"], "{}"), r["nq"],
          _f(r["derive_s"]), _f(r["emit_s"]), _f(r.get("compile_s")), _f(r.get("model_s")),
          _ops(r["ops"]["inverse_dynamics"]), _ops(r["ops"]["mass_matrix"]), _ops(r["ops"]["rhs"]),
          _f(r.get("rhs_us")), _f(r.get("rhs_ext_us")), _f(r.get("id_ext_us")),
          _f(r.get("inverse_dynamics_rel_error"), "{:.0e}")] for r in _ok(rows)])
    return lines + _unavailable(rows)


def _rx90_section(results):
    rx = results["rx90"]
    rows = rx["rows"]
    lines = ["## Stäubli RX-90 inverse dynamics vs OpenSYMORO", "",
             ("Six rigid R links of length 0 on modified Denavit–Hartenberg offsets (α = 0, π/2, 0, −π/2, π/2, −π/2; "
              "d3 = D3, r4 = RL4; each row `Rx(α) Tx(d) Rz(θ) Tz(r)` as the offset xyz = (d, −r sin α, r cos α), "
              "rpy = (α, 0, 0)), full inertia per link (mass, centre of mass, 6 entries), rotor inertia through a "
              "gear ratio, Coulomb (exact sign) and viscous friction on every joint, a constant wrench on link 6, "
              "gravity along base z (`benchmarks/rx90.py`). OpenSYMORO's published model: "
              f"{rx['opensymoro']['mul']} multiplications and {rx['opensymoro']['add']} additions. Counted as "
              "OpenSYMORO does (`x**2` one mul, unary minus free); calls are sin, cos and sign. Offsets `runtime`: "
              "every offset entry (3 + 9 rotation entries per joint) a parameter; `constant`: compiled in as numbers, "
              "so the zeros and ones of the MDH placement fold. `vs reference`: appell's torques against "
              "Pinocchio's `rnea` plus rotor inertia, friction and the wrench through the link-6 Jacobian."), ""]
    lines += _table(["formulation", "offsets", "ID mul", "ID add", "div", "calls", "mul / 378", "add / 329",
                     "(mul+add) / 707", "M ops", "build s", "ID µs", "ID ext µs", "vs reference"],
                    [[SHORT[r["formulation"]], "constant" if r["constant_offsets"] else "runtime",
                      r["ops"]["inverse_dynamics"]["mul"], r["ops"]["inverse_dynamics"]["add"],
                      r["ops"]["inverse_dynamics"]["div"], r["ops"]["inverse_dynamics"]["call"],
                      _f(r["mul_over_opensymoro"]), _f(r["add_over_opensymoro"]), _f(r["mul_add_over_opensymoro"]),
                      _ops(r["ops"]["mass_matrix"]), _f(r["build_s"]), _f(r["id_us"]), _f(r["id_ext_us"]),
                      f"{r['reference_rel_error']:.0e}"] for r in _ok(rows)])
    return lines + _unavailable(rows)


def _korayem_section(results):
    rows = results["korayem"]["rows"]
    lines = ["## Korayem & Dehkordi (2017) two-link arm: the variants of issue 4", "",
             ("`examples/korayem2017_two_link.toml` made into each variant by the example's own `variant()` "
              "(`examples/korayem2017_compare.py`): links rigid, Euler–Bernoulli or Timoshenko; joints with the "
              "file's flexible transmissions (motor coordinates, backlash, motor-side friction) or made rigid (same "
              "rotor inertia, friction on the joint). GA-3x3. `rhs µs` is `model.rhs(t, x)`, which evaluates the "
              "spec's inputs through the C drive; `rhs ext µs` the compiled rhs alone; at a small random state."), ""]
    lines += _table(["links", "joints", "nq", "derive s", "emit s", "compile s", "ID ops", "M ops", "rhs ops",
                     "rhs µs", "rhs ext µs", "ID vs rhs"],
                    [[r["beam"], "flexible" if r["flexible_joints"] else "rigid", r["nq"], _f(r["derive_s"]),
                      _f(r["emit_s"]), _f(r["compile_s"]), _ops(r["ops"]["inverse_dynamics"]),
                      _ops(r["ops"]["mass_matrix"]), _ops(r["ops"]["rhs"]), _f(r["rhs_us"]), _f(r["rhs_ext_us"]),
                      f"{r['inverse_dynamics_rel_error']:.0e}"] for r in _ok(rows)])
    return lines + _unavailable(rows)


def _fits_section(results):
    lines = ["## Growth of the op counts", ""]
    body = []
    for suite, per in results["fits"].items():
        for f, fn_fits in per.items():
            for fn, fit in fn_fits.items():
                if fit is None:
                    continue
                lin, quad = fit["linear"], fit["quadratic"]
                a, b, c = quad["coefficients"]
                body.append([suite, SHORT[f], fn, f"{min(fit['N'])}–{max(fit['N'])}",
                             f"{lin['coefficients'][0]:.0f} + {lin['coefficients'][1]:.1f} N",
                             f"{lin['rel_rms_residual']:.2%}", f"{a:.0f} + {b:.1f} N + {c:.2f} N²",
                             f"{quad['rel_rms_residual']:.2%}",
                             ", ".join(f"{v:.0f}" for v in fit["ops_per_added_link"])])
    if not body:
        return lines + ["Not fitted (fewer than 4 chain lengths).", ""]
    return lines + _table(["suite", "formulation", "function", "N", "linear fit", "residual", "quadratic fit",
                           "residual", "ops per added link"], body)


def markdown(results: dict) -> str:
    meta = results["meta"]
    v = meta["versions"]
    lines = [
        "# appell benchmarks", "",
        (f"{meta['date']}; {'quick run' if meta['quick'] else 'full run'} of {', '.join(meta['suites'])}: "
         f"**{meta['wall_seconds']:.0f} s wall** ({meta['wall_seconds'] / 60:.1f} min; {meta['workers']} worker "
         f"processes, {meta['job_seconds']:.0f} s of job time), seed {meta['seed']}; {meta['machine']['platform']}, "
         f"{meta['machine']['cpus']} cpus; Python {v['python']}, appell {v['appell']}, sympy {v['sympy']}, numpy "
         f"{v['numpy']}, pin {v['pin']}, pydy {v['pydy']}, Cython {v['Cython']}. Per-call times: timeit, best of "
         f"{meta['timing']['repeats']} interleaved repeats of at least {meta['timing']['min_seconds_per_repeat']} s; "
         "each job times right after its own build, while the other worker may be building."), "",
        ("Plots: `ops_vs_N.png` (op counts per formulation), `us_vs_N.png` (per-call µs with Pinocchio and PyDy), "
         "`build_time.png` (derive / emit / compile)."), "",
    ]
    for key, section in (("rigid", _rigid_section), ("pydy", _pydy_section), ("flexible", _flexible_section),
                         ("rx90", _rx90_section), ("korayem", _korayem_section)):
        if key in results:
            lines += section(results)
    if results.get("fits"):
        lines += _fits_section(results)
    lines += ["## Targets", "", "| suite | target | criterion | measured | status |", "|---|---|---|---|---|"]
    for t in results["targets"]:
        lines.append(f"| {t['suite']} | {t['name']} | {t['criterion']} | {t['detail'] or '—'} | **{t['status']}** |")
    lines.append("")
    return "\n".join(lines)


def write(results: dict, out: Path) -> dict:
    """``results.json``, ``benchmark.md`` and the plots into ``out``; returns their paths."""
    from .plots import plot_all

    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "results.json", "markdown": out / "benchmark.md"}
    paths.update(plot_all(results, out))
    paths["json"].write_text(json.dumps(results, indent=1, ensure_ascii=False, default=_jsonable) + "\n",
                             encoding="utf-8")
    paths["markdown"].write_text(markdown(results), encoding="utf-8")
    return paths


def _jsonable(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


__all__ = ["FORMULATIONS", "OP_KINDS", "SUITES", "evaluate_targets", "execute", "growth_fit", "markdown", "plan", "run",
           "write"]
