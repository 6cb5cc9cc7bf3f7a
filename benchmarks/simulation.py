"""What a simulation costs now that it runs in C: integrators, Jacobians, stiff models.

    python -m benchmarks.simulation                  # every part, ~10 minutes on 2 cores
    python -m benchmarks.simulation --parts jacobian explicit

Parts, each measured side by side in this one run (seeded states, best of
several repeats of each timed call):

``jacobian``
    Ops and per-call time of the analytic ``d(rhs)/dx`` (``model.jacobian``
    through the compiled wrapper) against the rhs, for rigid revolute chains
    N = 1..8 and the flexible benchmark chains N = 1..3; target: at most 6x the
    rhs ops at rigid N = 6.
``explicit``
    The C integrators' overhead: wall time over ``nfev`` times the time of one
    ``model.rhs(t, x)`` call from Python (target <= 1.3), for ``dopri5`` and
    ``rk4`` on the Fig. 2 model (0.5 s) and on a long run, the Kane-Ryan-Banerjee
    cantilever (10 m, hub cycloid of 150 rad over 30 s), with scipy's RK45 on
    the same runs for scale.
``stiff``
    ``radau5`` (C, analytic Jacobian) against scipy's Radau with finite
    differences (what a user had), scipy's Radau with the analytic Jacobian,
    and LSODA (finite differences and analytic), at the same tolerances, on
    the Korayem arm's stiff variants (flexible links behind flexible
    transmissions); target: radau5 at least 20x faster than Radau with finite
    differences, and faster than LSODA.
``exudyn``
    The 30 s KRB spin-up in appell with 2, 4 and 6 modes (build included and
    excluded) against Exudyn's nonlinear ANCF cable at the coarsest mesh and
    step within 1 % of its own converged history (``benchmarks/exudyn_krb.py``,
    whose stored converged history is the reference here).
``sweep``
    1000 Fig. 2 runs (0.5 s each, random payload and modulus) by
    ``appell.sweep``: runs per second on 1 and 2 threads and on a Dask
    LocalCluster of 2 workers (target: parallel efficiency >= 85 %), the
    per-run overhead against one run's integration (target <= 10 %), and the
    peak memory of streaming 200 and 2000 runs to Zarr (target: flat).

Writes ``benchmarks/results/simulation.json`` and ``simulation.md`` (or
``--out DIR``) and prints the Markdown.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PARTS = ("jacobian", "explicit", "stiff", "exudyn", "sweep")


def per_call_us(fn, *args, number=None, repeat=7) -> float:
    """Best of ``repeat`` timings of ``fn(*args)`` in microseconds per call."""
    fn(*args)
    if number is None:
        t = timeit.timeit(lambda: fn(*args), number=1)
        number = max(1, int(0.02 / max(t, 1e-9)))
    return min(timeit.repeat(lambda: fn(*args), number=number, repeat=repeat)) / number * 1e6


def krb_beam():
    """The Kane-Ryan-Banerjee spin-up cantilever: 10 m aluminium beam clamped to a hub whose angle is the
    cycloid of 150 rad over 30 s (peak 10 rad/s), no gravity, 4 modes per plane, stiffening on."""
    import appell

    return appell.Spec.from_dict({
        "name": "krb_spinup", "gravity": [0.0, 0.0, 0.0],
        "link": [{
            "name": "beam", "joint": "R",
            "revolute": {"mode": "prescribed", "profile": "cycloidal", "start": 0.0, "travel": 150.0,
                         "duration": 30.0},
            "length": 10.0, "front_length": 10.0, "beam": "euler-bernoulli", "modes": 4, "tail": "none",
            "rotary_inertia": False, "stiffening": True,
            "material": {"density": 2766.67, "youngs_modulus": 7.0e10},
            "section": {"area": 4.0e-4, "Iy": 2.0e-7, "Iz": 2.0e-7},
        }],
    })


def part_jacobian(rigid=range(1, 9), flexible=range(1, 4)):
    import appell
    from benchmarks.chains import flexible_chain, revolute_chain

    rows = []
    rng = np.random.default_rng(20261216)
    cases = [("rigid", n, revolute_chain(n)) for n in rigid] + [("flexible", n, flexible_chain(n)) for n in flexible]
    for kind, n, spec in cases:
        start = time.perf_counter()
        model = appell.build(spec, jacobian=True)
        build_s = time.perf_counter() - start
        nx = len(model.x_names)
        x = model.x0 + 0.1 * rng.standard_normal(nx)
        c, pr, p, u = model._c, model.prescribed(0.0), model.params(), model.inputs(0.0)
        rhs_us = per_call_us(c.rhs, 0.0, x, pr, p, u)
        jac_us = per_call_us(c.jacobian, 0.0, x, pr, p, u)
        rhs_ops, jac_ops = sum(model.ops["rhs"].values()), sum(model.ops["jacobian"].values())
        rows.append({"kind": kind, "N": n, "nx": nx, "rhs_ops": rhs_ops, "jacobian_ops": jac_ops,
                     "id_jacobian_ops": sum(model.ops["id_jacobian"].values()),
                     "ops_ratio": jac_ops / rhs_ops, "rhs_us": rhs_us, "jacobian_us": jac_us,
                     "us_ratio": jac_us / rhs_us, "build_with_jacobian_s": build_s,
                     "fd_jacobian_us": (2 * nx + 1) * rhs_us})
        print(f"  jacobian {kind} N={n}: ops x{jac_ops / rhs_ops:.2f}, time x{jac_us / rhs_us:.2f}", flush=True)
    return rows


def _overhead_row(label, model, t_span, method, **kw):
    import appell

    x0 = model.x0
    rhs_us = per_call_us(model.rhs, 0.5 * (t_span[0] + t_span[1]), x0)
    start = time.perf_counter()
    r = appell.simulate(model, t_span, method=method, **kw)
    wall = time.perf_counter() - start
    nfev = r.stats["nfev"]
    return {"case": label, "method": method, "wall_s": wall, "nfev": nfev, "rhs_us": rhs_us,
            "ratio": wall / (nfev * rhs_us * 1e-6), "steps": r.stats.get("steps")}


def part_explicit():
    import appell

    fig2 = appell.build(EXAMPLES / "yuksel1997_fig2.toml")
    krb = appell.build(krb_beam())
    rows = []
    for label, model, span, tol in (("Yuksel Fig. 2, 0.5 s", fig2, (0.0, 0.5), 1e-8),
                                    ("KRB spin-up, 30 s", krb, (0.0, 30.0), 1e-8)):
        for method, kw in (("dopri5", dict(rtol=tol, atol=tol * 1e-3)), ("RK45", dict(rtol=tol, atol=tol * 1e-3)),
                           ("rk4", dict(dt=2e-5 if model is fig2 else 1e-3))):
            rows.append(_overhead_row(label, model, span, method, samples=501, **kw))
            print(f"  explicit {label} {method}: {rows[-1]['wall_s']:.3f} s, ratio {rows[-1]['ratio']:.2f}",
                  flush=True)
    return rows


def korayem_variants():
    spec = importlib.util.spec_from_file_location("korayem2017_compare", EXAMPLES / "korayem2017_compare.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    import tomllib

    base = tomllib.loads((EXAMPLES / "korayem2017_two_link.toml").read_text())
    return mod, [mod.variant(base, beam, True) for beam in ("timoshenko", "euler-bernoulli", "rigid")]


def part_stiff(t_end=1.0):
    import appell

    mod, specs = korayem_variants()
    rows = []
    for spec in specs:
        model = appell.build(spec, jacobian=True)
        x0 = mod.equilibrium(model)
        kw = dict(rtol=spec.simulate.rtol, atol=spec.simulate.atol, samples=201, x0=x0)
        ref = None
        for method, extra in (("radau5", {}), ("Radau", {"jac": None}), ("Radau", {}), ("LSODA", {"jac": None}),
                              ("LSODA", {}), ("dopri5", {})):
            start = time.perf_counter()
            try:
                r = appell.simulate(model, (0.0, t_end), method=method, max_steps=2_000_000, **kw, **extra)
                status = "ok"
            except appell.AppellError as exc:
                r, status = None, f"failed: {str(exc)[:120]}"
            wall = time.perf_counter() - start
            label = method + (" (finite differences)" if "jac" in extra else (" (analytic)" if method in (
                "Radau", "LSODA") else ""))
            row = {"case": spec.name, "nx": len(model.x_names), "method": label, "wall_s": wall, "status": status}
            if r is not None:
                row.update(nfev=r.stats["nfev"], njev=r.stats.get("njev"))
                if ref is None:
                    ref = r
                else:
                    row["max_abs_diff_vs_radau5"] = float(np.max(np.abs(r.x - ref.x)))
            rows.append(row)
            print(f"  stiff {spec.name} {label}: {wall:.3f} s {status}", flush=True)
    return rows


def part_exudyn(modes=(2, 4, 6)):
    """The 30 s KRB spin-up: appell (build included and excluded) against Exudyn's ANCF cable at the coarsest
    mesh and step within 1 % of its own converged history (``benchmarks/exudyn_krb.py``), in this run."""
    import appell
    from benchmarks import exudyn_krb

    stored = json.loads(exudyn_krb.RESULTS.read_text())
    ref, coarse = stored["histories"]["reference"], stored["coarsest"]
    t_ref, v_ref = np.asarray(ref["t"]), np.asarray(ref["tip_v"])
    peak = float(np.max(np.abs(v_ref)))
    rows, histories = [], {}
    for n in modes:
        d = krb_beam().to_dict()
        d["name"] = f"krb_spinup_{n}"
        d["link"][0]["modes"] = n
        start = time.perf_counter()
        model = appell.build(appell.Spec.from_dict(d))
        build_s = time.perf_counter() - start
        start = time.perf_counter()
        r = appell.simulate(model, (0.0, 30.0), method="dopri5", rtol=1e-8, atol=1e-11, t_eval=t_ref)
        sim_s = time.perf_counter() - start
        v = r.points()["beam.tip_v"]
        histories[f"appell, {n} modes"] = v.tolist()
        rows.append({"tool": f"appell, {n} modes (dopri5 in C)", "build_s": build_s, "run_s": sim_s,
                     "total_s": build_s + sim_s, "peak_v": float(v[np.argmax(np.abs(v))]),
                     "max_dev_pct_of_peak": float(np.max(np.abs(v - v_ref)) / peak * 100)})
        print(f"  exudyn part: appell {n} modes build {build_s:.2f} s run {sim_s:.3f} s", flush=True)
    try:
        start = time.perf_counter()
        e = exudyn_krb.simulate_krb(coarse["elements"], coarse["step"], samples=len(t_ref))
        wall = time.perf_counter() - start
        rows.append({"tool": f"Exudyn ANCF cable, {coarse['elements']} elements, step {coarse['step']:g} s",
                     "build_s": e["setup_s"], "run_s": e["solve_s"], "total_s": wall, "peak_v": e["peak_v"],
                     "max_dev_pct_of_peak": float(np.max(np.abs(e["tip_v"] - v_ref)) / peak * 100)})
    except ImportError as exc:
        rows.append({"tool": "Exudyn", "status": f"not available: {exc}"})
    _plot_krb(t_ref, v_ref, histories, ROOT / "docs" / "krb_spinup.png")
    return {"reference": stored["reference"], "rows": rows}


def _plot_krb(t, reference, histories, path):
    """The spin-up's tip deflection: Exudyn's converged history and appell's, and their differences."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    top.plot(t, reference, "k", lw=2.5, label="Exudyn ANCF, converged (32 el., 1.25 ms)")
    peak = np.max(np.abs(reference))
    for label, v in histories.items():
        v = np.asarray(v)
        top.plot(t, v, lw=1.2, label=label)
        bottom.plot(t, (v - reference) / peak * 100, lw=1.2, label=label)
    top.set(ylabel="in-plane tip deflection (m)", title="Kane-Ryan-Banerjee spin-up: 10 m beam, 150 rad in 30 s")
    bottom.set(xlabel="t (s)", ylabel="appell - Exudyn (% of peak)")
    top.legend(fontsize=8)
    bottom.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def part_sweep(n_runs=1000, t_end=0.5):
    """1000 Fig. 2 runs over payload and modulus: runs per second on 1 thread, 2 threads and a Dask
    LocalCluster of 2 workers; the per-run overhead; peak memory of Zarr streaming against the run count."""
    import appell

    model = appell.build(EXAMPLES / "yuksel1997_fig2.toml")
    rng = np.random.default_rng(1000)
    table = {"arm.payload_mass": rng.uniform(0.0, 0.5, n_runs), "arm.youngs_modulus": rng.uniform(5e10, 9e10, n_runs)}
    kw = dict(outputs=["arm.tip_v", "arm.tip_w"], samples=101, rtol=1e-8, atol=1e-11, progress=False)
    rows = []
    for label, extra in (("1 thread", {"n_jobs": 1}), ("2 threads", {"n_jobs": 2}), ("Dask LocalCluster, 2 workers",
                                                                                     "dask")):
        if extra == "dask":
            from distributed import Client, LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                    Client(cl) as client:
                client.run(lambda: __import__("appell").build(EXAMPLES / "yuksel1997_fig2.toml") and None)  # warm
                start = time.perf_counter()
                ds = appell.sweep(model, table, (0.0, t_end), client=client, chunk=50, **kw)
                wall = time.perf_counter() - start
        else:
            start = time.perf_counter()
            ds = appell.sweep(model, table, (0.0, t_end), **extra, **kw)
            wall = time.perf_counter() - start
        integ = float(np.nansum(ds["seconds"].values))
        rows.append({"setting": label, "runs": n_runs, "wall_s": wall, "runs_per_s": n_runs / wall,
                     "integration_s_per_run": integ / n_runs, "failed": int(np.sum(ds["status"].values != "ok"))})
        print(f"  sweep {label}: {wall:.1f} s, {n_runs / wall:.2f} runs/s", flush=True)
    base = rows[0]
    for r in rows:
        r["parallel_efficiency"] = r["runs_per_s"] / base["runs_per_s"] / (1 if r is base else 2)
    base["overhead_per_run_pct"] = (base["wall_s"] / n_runs - base["integration_s_per_run"]) \
        / base["integration_s_per_run"] * 100
    memory = []
    for n in (200, 2000):
        code = ("import resource, sys, tempfile, numpy as np, appell\n"
                f"m = appell.build({str(EXAMPLES / 'two_link_rp.toml')!r})\n"
                f"t = {{'arm.payload_mass': np.linspace(0.1, 0.5, {n})}}\n"
                "out = tempfile.mkdtemp() + '/s.zarr'\n"
                "appell.sweep(m, t, (0.0, 0.05), samples=2001, out=out, chunk=50, progress=False,\n"
                "             outputs=m.q_names + ['arm.tip'])\n"
                "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
        import subprocess
        import sys

        mb = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                  check=True).stdout.split()[-1])
        memory.append({"runs": n, "peak_rss_MB": mb, "in_memory_MB_if_not_streamed": n * 2001 * 5 * 8 / 2**20})
        print(f"  sweep memory {n} runs to Zarr: {mb:.0f} MB", flush=True)
    return {"rows": rows, "memory": memory}


def markdown(results) -> str:
    meta = results["meta"]
    when = f"{meta['date']}, {meta['machine']}, side by side within each part"
    if "kept_from" in meta:
        when += f"; parts other than {', '.join(meta['parts'])} from the run of {meta['kept_from']}"
    out = ["# Simulation in C: Jacobians, integrator overhead, stiff models, Exudyn, sweeps", "", when + ".", ""]
    if "jacobian" in results:
        out += ["## Analytic Jacobian d(rhs)/dx against the rhs", "",
                "| model | N | nx | rhs ops | Jacobian ops | ops ratio | rhs µs | Jacobian µs | time ratio | "
                "finite differences µs (2 nx + 1 rhs) |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in results["jacobian"]:
            out.append(f"| {r['kind']} | {r['N']} | {r['nx']} | {r['rhs_ops']} | {r['jacobian_ops']} | "
                       f"{r['ops_ratio']:.2f} | {r['rhs_us']:.2f} | {r['jacobian_us']:.2f} | {r['us_ratio']:.2f} | "
                       f"{r['fd_jacobian_us']:.1f} |")
        out.append("")
    if "explicit" in results:
        out += ["## Explicit integrators: wall time / (nfev x one model.rhs call from Python)", "",
                "| run | method | wall s | nfev | rhs µs | ratio |", "|---|---|---:|---:|---:|---:|"]
        for r in results["explicit"]:
            out.append(f"| {r['case']} | {r['method']} | {r['wall_s']:.3f} | {r['nfev']} | {r['rhs_us']:.2f} | "
                       f"{r['ratio']:.2f} |")
        out.append("")
    if "stiff" in results:
        out += ["## Stiff models: the Korayem arm with flexible transmissions, 1 s", "",
                "| variant | nx | method | wall s | nfev | njev | max diff vs radau5 | status |",
                "|---|---:|---|---:|---:|---:|---:|---|"]
        for r in results["stiff"]:
            diff = r.get("max_abs_diff_vs_radau5")
            out.append(f"| {r['case']} | {r['nx']} | {r['method']} | {r['wall_s']:.3f} | {r.get('nfev', '')} | "
                       f"{r.get('njev', '')} | {'' if diff is None else f'{diff:.1e}'} | {r['status']} |")
        out.append("")
    if "exudyn" in results:
        ref = results["exudyn"]["reference"]
        out += ["## 30 s Kane-Ryan-Banerjee spin-up: appell against Exudyn", "",
                f"Reference: Exudyn ANCF cable, {ref['elements']} elements, step {ref['step']} s (converged: the "
                f"peak changes by {ref['step_change_pct']:.3f} % under step halving, {ref['mesh_change_pct']:.4f} % "
                f"under mesh doubling), peak tip deflection {ref['peak_v']:.4f} m.", "",
                "| tool | build / setup s | run s | total s | peak m | max deviation from the reference, % of peak |",
                "|---|---:|---:|---:|---:|---:|"]
        for r in results["exudyn"]["rows"]:
            if "status" in r:
                out.append(f"| {r['tool']} | | | | | {r['status']} |")
                continue
            out.append(f"| {r['tool']} | {r['build_s']:.2f} | {r['run_s']:.3f} | {r['total_s']:.2f} | "
                       f"{r['peak_v']:.4f} | {r['max_dev_pct_of_peak']:.2f} |")
        out.append("")
    if "sweep" in results:
        out += ["## Sweeps: 1000 Fig. 2 runs (0.5 s each) over payload and modulus", "",
                "| setting | wall s | runs/s | parallel efficiency | integration s/run | failed |",
                "|---|---:|---:|---:|---:|---:|"]
        for r in results["sweep"]["rows"]:
            out.append(f"| {r['setting']} | {r['wall_s']:.1f} | {r['runs_per_s']:.2f} | "
                       f"{r['parallel_efficiency']:.2f} | {r['integration_s_per_run']:.4f} | {r['failed']} |")
        base = results["sweep"]["rows"][0]
        out += ["", f"Per-run overhead of the sweep on 1 thread: {base['overhead_per_run_pct']:.1f} % of one run's "
                "integration.", "", "| runs streamed to Zarr | peak RSS MB | the outputs in memory would be MB |",
                "|---:|---:|---:|"]
        for r in results["sweep"]["memory"]:
            out.append(f"| {r['runs']} | {r['peak_rss_MB']:.0f} | {r['in_memory_MB_if_not_streamed']:.1f} |")
        out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", nargs="+", default=list(PARTS), choices=PARTS)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    ap.add_argument("--cache", help="build cache (default: a fresh temporary one, so build times are real)")
    args = ap.parse_args(argv)
    import os

    if args.cache:
        os.environ["APPELL_CACHE"] = args.cache
    else:
        os.environ.setdefault("APPELL_CACHE", tempfile.mkdtemp(prefix="appell-simbench-"))
    results = {"meta": {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
                        "parts": args.parts}}
    previous = args.out / "simulation.json"
    if previous.exists() and set(args.parts) != set(PARTS):  # a subset rerun keeps the other parts' rows
        kept = json.loads(previous.read_text())
        results.update((k, v) for k, v in kept.items() if k in PARTS and k not in args.parts)
        results["meta"]["kept_from"] = kept["meta"]["date"]
    for part in args.parts:
        results[part] = globals()[f"part_{part}"]()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "simulation.json").write_text(json.dumps(results, indent=1))
    md = markdown(results)
    (args.out / "simulation.md").write_text(md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
