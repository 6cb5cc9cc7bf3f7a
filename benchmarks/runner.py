"""Run the benchmarks without asv; write JSON and markdown.

Two suites: ``core`` (:class:`~benchmarks.bench_core.RevoluteChain`, rigid
revolute chains against Pinocchio and sympy lambdify) and ``flexible``
(:class:`~benchmarks.bench_flexible.FlexibleChain` and
:class:`~benchmarks.bench_flexible.YukselFig2`, flexible RP links, no external
reference). ``results.json`` keeps the core rows at the top level (``rows``,
``fits``) and the flexible ones under ``flexible``; ``targets`` lists the
targets of every suite that ran, each with its ``suite``.

Evaluation timings use :mod:`timeit` on the bare statements of
``RevoluteChain.STATEMENTS`` (garbage collector off, as timeit does): the loop
count of each statement is raised until one repeat takes at least
``min_time``, then the repeats of all statements are interleaved, so a
disturbance of the machine hits every column alike, and the best repeat
divided by its loop count is the per-call time.

The targets of the performance issue are reported, never asserted: a run
always writes its numbers, and ``benchmark.md`` says which targets are met.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import platform
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from . import bench_flexible
from .bench_core import OPS_FUNCTIONS, QUICK_SIZES, SIZES, RevoluteChain, cleanup
from .bench_flexible import FlexibleChain, FlexibleFixture, YukselFig2
from .chains import FIG2_TOML, FLEX_LINK, FLEX_MODES, FLEX_OFFSET, FRONT_LENGTH, SEED

#: timeit settings: (seconds of one repeat at least, number of repeats)
FULL_TIMING = (0.2, 5)
QUICK_TIMING = (0.01, 3)

#: issue targets
ABA_RATIO_MAX, ABA_RATIO_UP_TO_N = 1.0, 8
LAMBDIFY_SPEEDUP_MIN = 100.0
BUILD_LIMITS = {6: 15.0, 12: 60.0}  # N -> seconds for derive + emit + compile
#: "Linear" growth of inverse-dynamics ops: the linear least-squares fit leaves
#: at most this relative RMS residual, and adding an N^2 term does not cut that
#: residual by more than LINEAR_FIT_GAIN (a quadratic count, like the mass
#: matrix's, drops by an order of magnitude). The N^2 coefficient itself is
#: reported but not judged: the first link has no parent terms, so N = 1 sits
#: off the line of N >= 2 and bends a quadratic fit even when every further
#: link adds the same number of ops.
LINEAR_FIT_TOL = 0.05
LINEAR_FIT_GAIN = 2.0
#: flexible targets: (theory, N) of the chain judged, build seconds, rhs µs from Python
FLEX_TARGET_CASE = ("euler-bernoulli", 3)
FLEX_BUILD_LIMIT = 60.0
FLEX_RHS_US_LIMIT = 10.0

SUITES = ("core", "flexible")


def _say(msg: str) -> None:
    print(f"[benchmarks] {msg}", file=sys.stderr, flush=True)


def _loops(timer: timeit.Timer, min_time: float) -> int:
    number = 1
    while True:
        elapsed = timer.timeit(number)
        if elapsed >= min_time:
            return number
        # aim 20 % past min_time, but at least double, so this ends quickly
        number = max(2 * number, math.ceil(number * 1.2 * min_time / max(elapsed, 1e-9)))


def time_statements(namespace: dict, statements: dict, min_time: float, repeats: int) -> dict:
    """Per-call seconds of each statement: ``{name: {"best", "median", "loops"}}``."""
    timers = {k: timeit.Timer(stmt, globals=namespace) for k, stmt in statements.items()}
    loops = {k: _loops(t, min_time) for k, t in timers.items()}
    runs = {k: [] for k in timers}
    for _ in range(repeats):
        for k, timer in timers.items():
            runs[k].append(timer.timeit(loops[k]) / loops[k])
    return {k: {"best": min(v), "median": float(np.median(v)), "loops": loops[k]} for k, v in runs.items()}


def run_size(n: int, min_time: float, repeats: int) -> dict:
    """All numbers of one chain length, as one row of ``results.json``."""
    bench = RevoluteChain()
    bench.setup(n)
    fx = bench.fx
    timing = time_statements(fx.namespace(), RevoluteChain.STATEMENTS, min_time, repeats)
    us = {k: v["best"] * 1e6 for k, v in timing.items()}
    return {
        "N": n,
        "nq": fx.nq,
        "derive_s": bench.track_derive_seconds(n),
        "emit_s": bench.track_emit_seconds(n),
        "compile_s": bench.track_compile_seconds(n),
        "build_s": bench.track_build_seconds(n),
        "lambdify_setup_s": fx.lambdify_seconds,
        "ops": fx.ops,
        "inverse_dynamics_ops_per_N": fx.ops["inverse_dynamics"]["total"] / n,
        "rhs_us": us["rhs"],
        "rhs_ext_us": us["rhs_ext"],
        "aba_us": us["aba"],
        "lambdify_rhs_us": us["lambdify_rhs"],
        "rhs_over_aba": us["rhs"] / us["aba"],
        "lambdify_over_rhs": us["lambdify_rhs"] / us["rhs"],
        "timing": timing,
        "pinocchio_rel_error": fx.pin_rel_error,
        "lambdify_rel_error": fx.lambdify_rel_error,
    }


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


def _status(ok: bool | None) -> str:
    return "not evaluated" if ok is None else ("met" if ok else "not met")


def evaluate_targets(rows: list[dict], fits: dict) -> list[dict]:
    """The core issue's targets with the measured numbers and met / not met / not evaluated."""
    by_n = {r["N"]: r for r in rows}
    targets = []

    small = [r for r in rows if r["N"] <= ABA_RATIO_UP_TO_N]
    worst = max(small, key=lambda r: r["rhs_over_aba"]) if small else None
    targets.append({
        "name": f"rhs no slower than Pinocchio aba for N <= {ABA_RATIO_UP_TO_N}",
        "criterion": f"rhs/aba <= {ABA_RATIO_MAX} at every N <= {ABA_RATIO_UP_TO_N}",
        "values": {r["N"]: r["rhs_over_aba"] for r in small},
        "detail": None if worst is None else "rhs/aba " + ", ".join(
            f"{r['rhs_over_aba']:.2f} (N = {r['N']})" for r in small)
        + f"; worst {worst['rhs_us']:.2f} µs vs {worst['aba_us']:.2f} µs at N = {worst['N']}",
        "status": _status(None if not small else all(r["rhs_over_aba"] <= ABA_RATIO_MAX for r in small)),
    })

    worst = min(rows, key=lambda r: r["lambdify_over_rhs"]) if rows else None
    targets.append({
        "name": f"rhs at least {LAMBDIFY_SPEEDUP_MIN:.0f}x faster than sympy lambdify",
        "criterion": f"lambdify/rhs >= {LAMBDIFY_SPEEDUP_MIN:.0f} at every N",
        "values": {r["N"]: r["lambdify_over_rhs"] for r in rows},
        "detail": None if worst is None else "lambdify/rhs " + ", ".join(
            f"{r['lambdify_over_rhs']:.0f} (N = {r['N']})" for r in rows),
        "status": _status(None if not rows else all(r["lambdify_over_rhs"] >= LAMBDIFY_SPEEDUP_MIN for r in rows)),
    })

    for n, limit in BUILD_LIMITS.items():
        r = by_n.get(n)
        targets.append({
            "name": f"derive + emit + compile under {limit:.0f} s at N = {n}",
            "criterion": f"build_s < {limit}",
            "values": {} if r is None else {n: r["build_s"]},
            "detail": None if r is None else f"{r['build_s']:.1f} s = derive {r['derive_s']:.1f} + emit "
            f"{r['emit_s']:.1f} + compile {r['compile_s']:.1f}",
            "status": _status(None if r is None else r["build_s"] < limit),
        })

    fit = fits.get("inverse_dynamics")
    ok = None
    detail = "needs at least 4 chain lengths"
    if fit is not None:
        lin, quad = fit["linear"], fit["quadratic"]
        ok = (lin["rel_rms_residual"] <= LINEAR_FIT_TOL
              and lin["rel_rms_residual"] <= LINEAR_FIT_GAIN * quad["rel_rms_residual"])
        steps = ", ".join(f"{v:.0f}" for v in fit["ops_per_added_link"])
        detail = (f"linear fit {lin['coefficients'][0]:.0f} + {lin['coefficients'][1]:.1f} N, relative RMS residual "
                  f"{lin['rel_rms_residual']:.2%}; quadratic fit residual {quad['rel_rms_residual']:.2%} "
                  f"(N^2 term {fit['quadratic_share']:.1%} of the ops at N = {max(fit['N'])}); "
                  f"ops per added link between sizes: {steps}")
    targets.append({
        "name": "inverse-dynamics ops grow linearly with N",
        "criterion": f"linear-fit relative RMS residual <= {LINEAR_FIT_TOL:.0%}, and at most "
        f"{LINEAR_FIT_GAIN:g}x the quadratic fit's",
        "values": {r["N"]: r["inverse_dynamics_ops_per_N"] for r in rows},
        "detail": detail,
        "status": _status(ok),
    })
    for t in targets:
        t["suite"] = "core"
    return targets


def evaluate_flexible_targets(rows: list[dict]) -> list[dict]:
    """The flexible issue's targets (on the :data:`FLEX_TARGET_CASE` chain), reported, never asserted."""
    theory, n = FLEX_TARGET_CASE
    r = next((r for r in rows if r["model"] == "chain" and r["theory"] == theory and r["N"] == n), None)
    what = f"{n}-link RP {theory} chain, {FLEX_MODES} modes per direction"
    return [
        {
            "suite": "flexible",
            "name": f"{what}: derive + emit + compile under {FLEX_BUILD_LIMIT:.0f} s",
            "criterion": f"build_s < {FLEX_BUILD_LIMIT}",
            "values": {} if r is None else {n: r["build_s"]},
            "detail": None if r is None else f"{r['build_s']:.1f} s = derive {r['derive_s']:.1f} + emit "
            f"{r['emit_s']:.1f} + compile {r['compile_s']:.1f}",
            "status": _status(None if r is None else r["build_s"] < FLEX_BUILD_LIMIT),
        },
        {
            "suite": "flexible",
            "name": f"{what}: rhs under {FLEX_RHS_US_LIMIT:.0f} µs per call from Python",
            "criterion": f"rhs_us < {FLEX_RHS_US_LIMIT}",
            "values": {} if r is None else {n: r["rhs_us"]},
            "detail": None if r is None else f"model.rhs {r['rhs_us']:.2f} µs (extension alone {r['rhs_ext_us']:.2f} µs)",
            "status": _status(None if r is None else r["rhs_us"] < FLEX_RHS_US_LIMIT),
        },
    ]


def _versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for dist in ("appell", "numpy", "sympy", "pin", "Cython"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def run_flexible(fx, model: str, theory: str, n, min_time: float, repeats: int) -> dict:
    """All numbers of one flexible model (a built :class:`FlexibleFixture`), as one row of ``flexible.rows``."""
    timing = time_statements(fx.namespace(), FlexibleChain.STATEMENTS, min_time, repeats)
    us = {k: v["best"] * 1e6 for k, v in timing.items()}
    return {
        "model": model,
        "theory": theory,
        "N": n,
        "links": len(fx.spec.links),
        "nq": fx.nq,
        "npr": len(fx.model.prescribed_names),
        "derive_s": fx.derive_seconds,
        "emit_s": fx.emit_seconds,
        "compile_s": fx.compile_seconds,
        "build_s": fx.build_seconds,
        "model_s": fx.model_seconds,
        "count_ops_s": fx.count_seconds,
        "ops": fx.ops,
        "rhs_us": us["rhs"],
        "rhs_ext_us": us["rhs_ext"],
        "t": fx.t,
        "timing": timing,
        **fx.checks,
    }


def flexible_plan(quick: bool, only=None) -> tuple[list[tuple[str, int]], bool]:
    """``(cases, fig2)``: the ``(theory, N)`` chains to run and whether to run the Fig. 2 model.

    Quick: Euler–Bernoulli only (N = 1 unless ``only`` says otherwise), no Fig. 2.
    Full: both theories at every N of ``only`` (default 1 to 6), then Fig. 2.
    """
    if quick:
        sizes = tuple(only) if only else tuple(n for _, n in bench_flexible.QUICK_CASES)
        return [("euler-bernoulli", n) for n in sizes], False
    sizes = tuple(only) if only else bench_flexible.SIZES
    return [(theory, n) for theory in bench_flexible.THEORY_NAMES for n in sizes], True


def _run_core(sizes, min_time, repeats) -> list[dict]:
    rows = []
    for n in sizes:
        _say(f"core N = {n}: derive, emit, compile (fresh cache), lambdify ...")
        row = run_size(n, min_time, repeats)
        rows.append(row)
        _say(f"core N = {n}: build {row['build_s']:.1f} s, rhs {row['rhs_us']:.2f} µs, aba {row['aba_us']:.2f} µs, "
             f"lambdify {row['lambdify_rhs_us']:.0f} µs")
    return rows


def _run_flexible(cases, fig2: bool, min_time, repeats) -> list[dict]:
    rows = []
    jobs = [("chain", theory, n) for theory, n in cases] + ([("yuksel1997_fig2", "euler-bernoulli", None)] if fig2 else [])
    for k, (model, theory, n) in enumerate(jobs, 1):
        label = f"flexible {k}/{len(jobs)} " + (f"{theory} N = {n}" if model == "chain" else "Fig. 2")
        started = time.perf_counter()

        def say(msg, label=label, started=started):
            _say(f"{label} [{time.perf_counter() - started:.0f} s]: {msg}")

        if model == "chain":
            fx = FlexibleFixture.chain(theory, n, progress=say)
            bench = FlexibleChain()
            bench.setup(theory, n)
        else:
            fx = FlexibleFixture.fig2(progress=say)
            bench = YukselFig2()
            bench.setup()
        say("timing rhs ...")
        row = run_flexible(bench.fx, model, theory, n, min_time, repeats)
        rows.append(row)
        say(f"nq {row['nq']}, build {row['build_s']:.1f} s (derive {row['derive_s']:.1f}, emit {row['emit_s']:.1f}, "
            f"compile {row['compile_s']:.1f}), Model() {row['model_s']:.1f} s, ops rhs {row['ops']['rhs']['total']}, rhs {row['rhs_us']:.2f} µs")
        FlexibleFixture._cache.clear()  # the row has every number; free the model
        del fx, bench
    return rows


def run(sizes, quick: bool, suites=("core",), flexible_cases=(), fig2: bool = False) -> dict:
    """Run the ``suites`` (``"core"``, ``"flexible"``): core chains of ``sizes`` links, the flexible
    ``flexible_cases`` (``(theory, N)`` pairs, see :func:`flexible_plan`) and, if ``fig2``, the Fig. 2 model."""
    min_time, repeats = QUICK_TIMING if quick else FULL_TIMING
    start = time.perf_counter()
    suites = tuple(s for s in SUITES if s in suites)
    sizes = tuple(sizes) if "core" in suites else ()
    flexible_cases = list(flexible_cases) if "flexible" in suites else []
    fig2 = bool(fig2) and "flexible" in suites
    rows, flex_rows, seconds = [], [], {}
    try:
        if "core" in suites:
            t0 = time.perf_counter()
            rows = _run_core(sizes, min_time, repeats)
            seconds["core"] = time.perf_counter() - t0
        if "flexible" in suites:
            t0 = time.perf_counter()
            flex_rows = _run_flexible(flexible_cases, fig2, min_time, repeats)
            seconds["flexible"] = time.perf_counter() - t0
    finally:
        cleanup()
    fits = {name: growth_fit([r["N"] for r in rows], [r["ops"][name]["total"] for r in rows])
            for name in ("inverse_dynamics", "mass_matrix")} if "core" in suites else {}
    benchmarks = (["RevoluteChain"] if "core" in suites else []) + (
        ["FlexibleChain"] + (["YukselFig2"] if fig2 else []) if "flexible" in suites else [])
    meta = {
        "benchmark": benchmarks[0] if len(benchmarks) == 1 else benchmarks,
        "suites": list(suites),
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "quick": quick,
        "sizes": list(sizes),
        "seed": SEED,
        "front_length": FRONT_LENGTH,
        "timing": {"min_seconds_per_repeat": min_time, "repeats": repeats, "statistic": "best repeat",
                   "statements": RevoluteChain.STATEMENTS, "flexible_statements": FlexibleChain.STATEMENTS},
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
        "versions": _versions(),
        "openblas_env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")},
        "suite_seconds": seconds,
        "wall_seconds": time.perf_counter() - start,
    }
    results = {"meta": meta, "rows": rows, "fits": fits, "targets": []}
    if "core" in suites:
        results["targets"] += evaluate_targets(rows, fits)
    if "flexible" in suites:
        results["flexible"] = {
            "cases": [[theory, n] for theory, n in flexible_cases],
            "fig2": fig2,
            "fig2_spec": FIG2_TOML,
            "fig2_time": bench_flexible.FIG2_TIME,
            "modes": FLEX_MODES,
            "link": FLEX_LINK,
            "offset": FLEX_OFFSET,
            "rows": flex_rows,
        }
        results["targets"] += evaluate_flexible_targets(flex_rows)
    return results


COLUMNS = [
    ("N", "N", "{}"),
    ("nq", "nq", "{}"),
    ("derive s", "derive_s", "{:.2f}"),
    ("emit s", "emit_s", "{:.2f}"),
    ("compile s", "compile_s", "{:.2f}"),
    ("build s", "build_s", "{:.2f}"),
    ("ops M", ("ops", "mass_matrix"), "{}"),
    ("ops f", ("ops", "forcing"), "{}"),
    ("ops ID", ("ops", "inverse_dynamics"), "{}"),
    ("ops rhs", ("ops", "rhs"), "{}"),
    ("ID ops/N", "inverse_dynamics_ops_per_N", "{:.0f}"),
    ("rhs µs", "rhs_us", "{:.2f}"),
    ("rhs ext µs", "rhs_ext_us", "{:.2f}"),
    ("aba µs", "aba_us", "{:.2f}"),
    ("lambdify µs", "lambdify_rhs_us", "{:.1f}"),
    ("rhs/aba", "rhs_over_aba", "{:.2f}"),
    ("lambdify/rhs", "lambdify_over_rhs", "{:.0f}"),
    ("vs pin (rel)", "pinocchio_rel_error", "{:.0e}"),
]


FLEX_COLUMNS = [
    ("model", "model", "{}"),
    ("theory", "theory", "{}"),
    ("N", "N", "{}"),
    ("nq", "nq", "{}"),
    ("derive s", "derive_s", "{:.2f}"),
    ("emit s", "emit_s", "{:.2f}"),
    ("compile s", "compile_s", "{:.2f}"),
    ("build s", "build_s", "{:.2f}"),
    ("Model() s", "model_s", "{:.2f}"),
    ("ops M", ("ops", "mass_matrix"), "{}"),
    ("ops f", ("ops", "forcing"), "{}"),
    ("ops ID", ("ops", "inverse_dynamics"), "{}"),
    ("ops rhs", ("ops", "rhs"), "{}"),
    ("rhs µs", "rhs_us", "{:.2f}"),
    ("rhs ext µs", "rhs_ext_us", "{:.2f}"),
    ("ID vs rhs (rel)", "inverse_dynamics_rel_error", "{:.0e}"),
]
_MODEL_LABELS = {"chain": "RP chain", "yuksel1997_fig2": "Fig. 2"}


def _cell(row, key, fmt):
    if isinstance(key, tuple):
        return fmt.format(row[key[0]][key[1]]["total"])
    value = row[key]
    if key == "model":
        return _MODEL_LABELS.get(value, value)
    return "—" if value is None else fmt.format(value)


def _table(columns, rows) -> list[str]:
    lines = ["| " + " | ".join(c[0] for c in columns) + " |", "|" + "|".join("---:" for _ in columns) + "|"]
    lines += ["| " + " | ".join(_cell(row, key, fmt) for _, key, fmt in columns) + " |" for row in rows]
    return lines


def _core_section(results: dict) -> list[str]:
    meta = results["meta"]
    lines = [
        "## Core: spatial revolute chains",
        "",
        (f"N in {tuple(meta['sizes'])}. "
        "Chain: N rigid links on revolute joints, collar frames rolled by ±π/2 in turn (spatial), "
        f"front length {meta['front_length']} m, seeded random masses, centres of mass and valid inertias. "
        "Build times: derivation and emission from `generate_sources`, compile into a fresh empty cache. "
        "Ops are add + mul + div + call of the emitted C (rhs includes the Cholesky solve). "
        f"Per-call times: timeit, best of {meta['timing']['repeats']} interleaved repeats of at least "
        f"{meta['timing']['min_seconds_per_repeat']} s each, at one random state: `rhs` is `model.rhs(t, x)` "
        "from Python, `rhs ext` the compiled extension's `rhs` called directly, `aba` is `pin.aba` from Python, "
        "`lambdify` is `np.linalg.solve(M_lam(q, pr, p), f_lam(q, qd, pr, p, u))` from `eom.lambdify()`. "
        "`vs pin` is the largest relative difference of the rhs accelerations and `pin.aba`."),
        "",
    ]
    lines += _table(COLUMNS, results["rows"])
    lines.append("")
    for name, fit in results["fits"].items():
        if fit is None:
            lines += [f"Growth of {name} ops: not fitted (fewer than 4 chain lengths).", ""]
            continue
        lin, quad = fit["linear"], fit["quadratic"]
        a, b, c = quad["coefficients"]
        lines.append(
            f"Growth of {name} ops: linear fit {lin['coefficients'][0]:.0f} + {lin['coefficients'][1]:.1f} N "
            f"(relative RMS residual {lin['rel_rms_residual']:.2%}); quadratic fit {a:.0f} + {b:.1f} N + {c:.2f} N² "
            f"(residual {quad['rel_rms_residual']:.2%}; N² term {fit['quadratic_share']:.1%} of the ops at N = {max(fit['N'])}); "
            f"ops per added link between successive sizes: {', '.join(f'{v:.0f}' for v in fit['ops_per_added_link'])}."
        )
        lines.append("")
    return lines


def _flexible_section(results: dict) -> list[str]:
    meta, flex = results["meta"], results["flexible"]
    link = flex["link"]
    mat, sec = link["material"], link["section"]
    cases = ", ".join(f"{theory} N = {n}" for theory, n in flex["cases"]) or "none"
    lines = [
        "## Flexible: spatial chains of flexible RP links, and Fig. 2",
        "",
        (f"Chains run: {cases}{'; and Fig. 2' if flex['fig2'] else ''}. "
        "Chain: N links, every joint `RP` with the revolute and the prismatic coordinate free, collar frames at "
        f"{flex['offset']} m in the previous deformed tip frame, rolled by ±π/2 in turn (spatial), gravity on. "
        f"Each link an aluminium beam, length {link['length']} m, front length {link['front_length']} m at eta = 0, "
        f"{flex['modes']} assumed modes per bending direction in the front, rigid tail, rotary inertia and stiffening on, "
        f"density {mat['density']:g} kg/m³, E {mat['youngs_modulus']:g} Pa, G {mat['shear_modulus']:g} Pa, "
        f"shear coefficient {mat['shear_coefficient']:g}, A {sec['area']:g} m², Iy {sec['Iy']:g} m⁴, Iz {sec['Iz']:g} m⁴, "
        f"payload {link['payload']['mass']:g} kg. Fig. 2 is `{flex['fig2_spec']}` (all joint motions prescribed, "
        f"flexible front and tail; nq counts its modal coordinates), evaluated at t = {flex['fig2_time']} s. "
        "Build times (build = derive + emit + compile) and ops as in the core table; `Model() s` is the "
        "construction of `appell.models.Model` from the compiled module, which computes the default parameters, "
        "the shape integrals among them (timed with appell's shape caches emptied, as in a fresh process), and is "
        "paid again on every load of the model. "
        f"Per-call times as there (best of {meta['timing']['repeats']}), at a seeded random small state: joint angles "
        "in [-π, π], slides in ±0.05 m, joint rates in ±0.1, modal coordinates and rates in ±1e-3. "
        "`ID vs rhs` is the largest free-coordinate force of inverse dynamics fed the rhs accelerations, relative "
        "to the largest forcing (zero in exact arithmetic). No external tool models flexible sliding links, so "
        "there is no reference column."),
        "",
    ]
    lines += _table(FLEX_COLUMNS, flex["rows"])
    lines.append("")
    return lines


def markdown(results: dict) -> str:
    meta = results["meta"]
    v = meta["versions"]
    run_seconds = ", ".join(f"{k} {t:.0f} s" for k, t in meta.get("suite_seconds", {}).items())
    lines = [
        "# appell benchmarks",
        "",
        (f"{meta['date']}; {'quick run' if meta['quick'] else 'full run'} of {', '.join(meta['suites'])} "
        f"({run_seconds}), seed {meta['seed']}; "
        f"{meta['machine']['platform']}, {meta['machine']['cpus']} cpus; Python {v['python']}, appell {v['appell']}, "
        f"sympy {v['sympy']}, numpy {v['numpy']}, pin {v['pin']}, Cython {v['Cython']}."),
        "",
    ]
    if "core" in meta["suites"]:
        lines += _core_section(results)
    if "flexible" in results:
        lines += _flexible_section(results)
    lines += ["## Targets", "", "| suite | target | criterion | measured | status |", "|---|---|---|---|---|"]
    for t in results["targets"]:
        lines.append(f"| {t['suite']} | {t['name']} | {t['criterion']} | {t['detail'] or '—'} | **{t['status']}** |")
    lines.append("")
    return "\n".join(lines)


def write(results: dict, out: Path) -> tuple[Path, Path]:
    out.mkdir(parents=True, exist_ok=True)
    js, md = out / "results.json", out / "benchmark.md"
    js.write_text(json.dumps(results, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    md.write_text(markdown(results), encoding="utf-8")
    return js, md


def main_sizes(quick: bool, only=None):
    if only:
        return tuple(only)
    return QUICK_SIZES if quick else SIZES


__all__ = ["OPS_FUNCTIONS", "SUITES", "evaluate_flexible_targets", "evaluate_targets", "flexible_plan", "growth_fit",
           "markdown", "run", "time_statements", "write"]
