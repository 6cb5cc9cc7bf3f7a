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


def markdown(results) -> str:
    out = ["# Simulation in C: Jacobians, integrator overhead, stiff models", "",
           f"{results['meta']['date']}, {results['meta']['machine']}, one run (side by side).", ""]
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
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", nargs="+", default=["jacobian", "explicit", "stiff"],
                    choices=["jacobian", "explicit", "stiff"])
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
