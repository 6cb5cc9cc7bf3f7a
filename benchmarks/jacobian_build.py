"""What the analytic Jacobian costs to build after the plain model, and per call, side by side.

    PYTHONPATH=. python -m benchmarks.jacobian_build                       # this install
    PYTHONPATH=. python -m benchmarks.jacobian_build --python A/bin/python B/bin/python --repeat 2

A user builds the plain model (``appell.build(spec)``), and the first ``model.jacobian``,
``linearize`` or ``radau5`` builds the library with the derivatives. For every case
(:func:`benchmarks.build_levers.case_spec`: ``flexN``, ``slideM``, ``rigidN``) a fresh process with
an empty cache measures, in CPU seconds (this process: derive and emit; its children: the
compiler, one job), the plain build and then that first-use build, and the per-call time of
``rhs`` and ``jacobian`` from Python at a random state. CPU time is the work of a build whatever
else a shared machine runs; wall time is not. The interpreters (``--python``) run in turn per
case, ``--repeat`` times, and the best of each figure is kept.

Writes ``jacobian_build.json`` and ``jacobian_build.md`` into ``--out`` (default
``benchmarks/results``) and prints the Markdown.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = ("flex1", "flex2", "flex4", "slide4", "rigid8")

_CHILD = r"""
import json, os, resource, sys, time, timeit
import numpy as np

def cpu():
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

def per_call_us(*calls, rounds=25):
    # the calls timed in turn, round after round, the least of each: a slow spell of the shared machine
    # falls on every call of a round alike, not on one figure of the ratio
    fns = [lambda fn=fn, args=args: fn(*args) for fn, *args in calls]
    for f in fns:
        f()
    ns = [max(1, int(0.01 / max(timeit.timeit(f, number=1, timer=time.process_time), 1e-9))) for f in fns]
    best = [float("inf")] * len(fns)
    for _ in range(rounds):
        for k, (f, n) in enumerate(zip(fns, ns)):
            best[k] = min(best[k], timeit.timeit(f, number=n, timer=time.process_time) / n * 1e6)
    return best

import appell
from benchmarks.build_levers import case_spec
spec = case_spec(sys.argv[1])
c0 = cpu()
model = appell.build(spec, jobs=1)
c1 = cpu()
model.build_jacobian(progress=lambda message: None, jobs=1)
c2 = cpu()
rng = np.random.default_rng(20261217)
x = model.x0 + 0.05 * rng.standard_normal(len(model.x_names))
c, pr, p, u = model._c, model.prescribed(0.0), model.params(), model.inputs(0.0)
rhs_us, jac_us = per_call_us((c.rhs, 0.0, x, pr, p, u), (c.jacobian, 0.0, x, pr, p, u))
print(json.dumps({"plain_cpu_s": c1 - c0, "jacobian_cpu_s": c2 - c1, "rhs_us": rhs_us, "jacobian_us": jac_us,
                  "rhs_ops": sum(model.ops["rhs"].values()), "jacobian_ops": sum(model.ops["jacobian"].values())}))
"""


def measure(python: str, case: str) -> dict:
    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory(prefix="appell-jacobian-build-") as cache:
        env = dict(os.environ, APPELL_CACHE=cache, PYTHONPATH=os.pathsep.join(
            [str(root)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
        proc = subprocess.run([python, "-c", _CHILD, case], env=env, capture_output=True, text=True, cwd=root)
    if proc.returncode:
        raise SystemExit(f"{python} {case} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def markdown(results: dict) -> str:
    pythons = results["pythons"]
    out = [f"# The analytic Jacobian: its build after the plain model, and its cost per call",
           "", f"{results['date']}, {results['machine']}; CPU seconds, one compile job, an empty cache per case; "
           f"best of {results['repeat']}.", ""]
    head = "| case | rhs ops | Jacobian ops |"
    rule = "|---|---:|---:|"
    for k, _ in enumerate(pythons):
        tag = f" ({chr(65 + k)})" if len(pythons) > 1 else ""
        head += f" plain s{tag} | Jacobian s{tag} | Jacobian / plain{tag} | Jacobian / rhs per call{tag} |"
        rule += "---:|---:|---:|---:|"
    out += [head, rule]
    for case in results["cases"]:
        rows = [results["rows"][py][case] for py in pythons]
        line = f"| {case} | {rows[-1]['rhs_ops']} | {rows[-1]['jacobian_ops']} |"
        for r in rows:
            line += (f" {r['plain_cpu_s']:.1f} | {r['jacobian_cpu_s']:.1f} | {r['jacobian_cpu_s'] / r['plain_cpu_s']:.2f} |"
                     f" {r['jacobian_us'] / r['rhs_us']:.2f} |")
        out.append(line)
    if len(pythons) > 1:
        out += ["", *(f"* {chr(65 + k)}: `{py}`" for k, py in enumerate(pythons))]
        base, new = pythons[0], pythons[-1]
        out.append("")
        out.append("First-use Jacobian build, " + ", ".join(
            f"{case} {results['rows'][new][case]['jacobian_cpu_s'] / results['rows'][base][case]['jacobian_cpu_s']:.2f}x"
            for case in results["cases"]) + f" ({chr(64 + len(pythons))} over A).")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--python", nargs="+", default=[sys.executable])
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = ap.parse_args(argv)
    rows: dict = {py: {} for py in args.python}
    for case in args.cases:
        for _ in range(args.repeat):
            for py in args.python:
                r = measure(py, case)
                print(f"  {case} {py}: plain {r['plain_cpu_s']:.1f} s, Jacobian {r['jacobian_cpu_s']:.1f} s, per call "
                      f"x{r['jacobian_us'] / r['rhs_us']:.2f}", flush=True)
                best = rows[py].get(case)
                rows[py][case] = r if best is None else {k: min(v, r[k]) for k, v in best.items()}
    results = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
               "repeat": args.repeat, "pythons": args.python, "cases": args.cases, "rows": rows}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "jacobian_build.json").write_text(json.dumps(results, indent=2) + "\n")
    text = markdown(results)
    (out / "jacobian_build.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
