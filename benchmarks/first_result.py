"""Time to first result: what a user waits for from ``python script.py`` to a simulated history.

    python -m benchmarks.first_result                       # warm: every example, KRB 6 modes, chain N = 8
    python -m benchmarks.first_result --cold                # and cold (empty cache: derive, emit, compile)
    python -m benchmarks.first_result --python A/bin/python B/bin/python   # two installs side by side

Each measurement is a fresh Python process (what a user's script is), run ``--repeat`` times
(best of them is reported; the machine may be shared), interleaved over the interpreters so a
disturbance hits them alike. In the child:

``import``
    ``import appell``;
``open``
    ``appell.build(spec)`` on a warm cache (a first, untimed process has built the model and left
    whatever it stores);
``run``
    ``appell.simulate(model, (0, t_end))`` naming no method (the default a user gets), ``t_end``
    from the spec's ``[simulate]`` table (30 s for the KRB spin-up);
``first result``
    the three together, from the start of the process's Python code;
``cold``
    (``--cold``) ``appell.build(spec)`` in an empty cache: a preset computes what it opens
    with; another model derives, emits and compiles.

With Exudyn installed (the ``validate`` extra), the KRB spin-up gets a row for Exudyn's ANCF
cable at the coarsest mesh and step within 1 % of its converged history
(:mod:`benchmarks.exudyn_krb`), timed in this run too.

Writes ``first_result.json`` and ``first_result.md`` into ``--out`` (default
``benchmarks/results``) and prints the Markdown; ratios are of the interpreters in this one run.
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

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
RESULTS = ROOT / "benchmarks" / "results"

#: the child: times import, open and a default run of one case, prints them as JSON
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import appell
t1 = time.perf_counter()
sys.path.insert(0, {root!r})
from benchmarks.first_result import case_spec
spec = case_spec({case!r})
t2 = time.perf_counter()
model = appell.build(spec)
t3 = time.perf_counter()
out = {{"import_s": t1 - t0, "open_s": t3 - t2}}
if {run!r}:
    r = appell.simulate(model, (0.0, float(spec.simulate.t_end)))
    t4 = time.perf_counter()
    out.update(run_s=t4 - t3, first_result_s=t4 - t0 - (t2 - t1), nfev=int(r.stats["nfev"]))
print("RESULT " + json.dumps(out))
"""


def krb_spec(modes: int = 6):
    """The Kane-Ryan-Banerjee spin-up beam (:func:`benchmarks.simulation.krb_beam`) with ``modes``
    modes per plane and its 30 s run as the spec's ``[simulate]`` time."""
    import appell
    from benchmarks.simulation import krb_beam

    d = krb_beam().to_dict()
    d["name"] = f"krb_spinup_{modes}"
    d["link"][0]["modes"] = modes
    d["simulate"] = {"t_end": 30.0}
    return appell.Spec.from_dict(d)


def case_spec(case: str):
    """The spec of a case: an example's file stem, ``"krb6"`` or ``"chain8"``."""
    import appell

    if case.startswith("krb"):
        return krb_spec(int(case[3:]))
    if case.startswith("chain"):
        from benchmarks.chains import flexible_chain

        spec = flexible_chain(int(case[5:]))
        spec.simulate.t_end = 0.2
        return spec
    return appell.Spec.from_toml(EXAMPLES / f"{case}.toml")


def default_cases() -> list[str]:
    return sorted(p.stem for p in EXAMPLES.glob("*.toml")) + ["krb6", "chain8"]


def _child(python: str, case: str, cache: str, run: bool, timeout: float) -> dict:
    env = dict(os.environ, APPELL_CACHE=cache, PYTHONUNBUFFERED="1")
    code = CHILD.format(root=str(ROOT), case=case, run=run)
    start = time.perf_counter()
    proc = subprocess.run([python, "-c", code], env=env, capture_output=True, text=True, timeout=timeout,
                          cwd=tempfile.gettempdir())
    wall = time.perf_counter() - start
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")), None)
    if proc.returncode or line is None:
        return {"status": "error", "error": (proc.stderr or proc.stdout).strip().splitlines()[-3:]}
    return {**json.loads(line[len("RESULT "):]), "process_s": wall, "status": "ok"}


def _best(runs: list[dict], key: str):
    values = [r[key] for r in runs if r.get("status") == "ok" and key in r]
    return min(values) if values else None


def measure(pythons, cases, repeat=3, cold=False, run=True, timeout=1800.0, say=print) -> dict:
    """Rows per case and interpreter (see the module docstring); every interpreter gets its own
    cache directories, warm and cold."""
    scratch = Path(tempfile.mkdtemp(prefix="appell-first-"))
    caches = {py: str(scratch / f"warm{k}") for k, py in enumerate(pythons)}
    rows = []
    for case in cases:
        row = {"case": case, "by_python": {}}
        for py in pythons:  # prime: build (or open) once, untimed, so the warm runs hit the cache
            row["by_python"][py] = {"prime": _child(py, case, caches[py], False, timeout)}
        for _ in range(repeat):
            for py in pythons:
                row["by_python"][py].setdefault("warm", []).append(_child(py, case, caches[py], run, timeout))
        if cold:
            for py in pythons:
                cache = str(scratch / f"cold-{case}-{pythons.index(py)}")
                row["by_python"][py]["cold"] = _child(py, case, cache, False, timeout)
        for py in pythons:
            entry = row["by_python"][py]
            warm = entry["warm"]
            entry["summary"] = {k: _best(warm, k) for k in ("import_s", "open_s", "run_s", "first_result_s")}
            entry["summary"]["cold_open_s"] = entry.get("cold", {}).get("open_s")
            entry["summary"]["nfev"] = next((r.get("nfev") for r in warm if r.get("status") == "ok"), None)
            entry["summary"]["status"] = "ok" if all(r.get("status") == "ok" for r in warm) else \
                next(r for r in warm if r.get("status") != "ok")["error"]
        say(f"  {case}: " + "; ".join(
            f"{_label(py, pythons)} open {_s(row['by_python'][py]['summary']['open_s'])}, first result "
            f"{_s(row['by_python'][py]['summary']['first_result_s'])}" for py in pythons))
        rows.append(row)
    return {"pythons": list(pythons), "cases": list(cases), "repeat": repeat, "rows": rows,
            "exudyn": _exudyn_row() if "krb6" in cases else None,
            "meta": {"date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "platform": platform.platform(),
                     "cpus": os.cpu_count(), "load": os.getloadavg() if hasattr(os, "getloadavg") else None}}


def _exudyn_row():
    """Exudyn's KRB spin-up at the coarsest mesh and step within 1 % of its converged history, timed here."""
    try:
        from benchmarks import exudyn_krb

        coarse = json.loads(exudyn_krb.RESULTS.read_text())["coarsest"]
        start = time.perf_counter()
        e = exudyn_krb.simulate_krb(coarse["elements"], coarse["step"])
        return {"tool": f"Exudyn ANCF cable, {coarse['elements']} elements, step {coarse['step']:g} s",
                "setup_s": e["setup_s"], "solve_s": e["solve_s"], "total_s": time.perf_counter() - start}
    except ImportError as exc:
        return {"tool": "Exudyn", "status": f"not available: {exc}"}


def _s(v):
    return "—" if v is None else (f"{v * 1e3:.0f} ms" if v < 1.0 else f"{v:.2f} s")


def _label(py, pythons):
    return f"[{pythons.index(py) + 1}]" if len(pythons) > 1 else ""


def markdown(results: dict) -> str:
    pythons = results["pythons"]
    meta = results["meta"]
    lines = ["# Time to first result", "",
             f"{meta['date']}, {meta['platform']}, {meta['cpus']} cpus, load {meta['load']}; best of "
             f"{results['repeat']} fresh processes per cell, interleaved over the installs.", ""]
    if len(pythons) > 1:
        lines += [f"[{k + 1}] `{py}`" for k, py in enumerate(pythons)] + [""]
    head = ["case"]
    for py in pythons:
        tag = _label(py, pythons)
        head += [f"import {tag}", f"open {tag}", f"run {tag}", f"first result {tag}", f"cold open {tag}"]
    if len(pythons) == 2:
        head += ["open [1]/[2]", "first result [1]/[2]"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in results["rows"]:
        cells = [row["case"]]
        sums = [row["by_python"][py]["summary"] for py in pythons]
        for s in sums:
            cells += [_s(s["import_s"]), _s(s["open_s"]), _s(s["run_s"]), _s(s["first_result_s"]),
                      _s(s["cold_open_s"])]
        if len(pythons) == 2:
            for key in ("open_s", "first_result_s"):
                a, b = sums[0][key], sums[1][key]
                cells.append(f"{a / b:.1f}×" if a and b else "—")
        lines.append("| " + " | ".join(cells) + " |")
    ex = results.get("exudyn")
    if ex:
        lines += ["", f"KRB spin-up in Exudyn (this run): {ex['tool']}: "
                  + (f"setup {_s(ex['setup_s'])}, solve {_s(ex['solve_s'])}, total {_s(ex['total_s'])}"
                     if "total_s" in ex else ex["status"])]
    lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.first_result", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--python", nargs="+", default=[sys.executable],
                        help="interpreters (installs of appell) to time side by side (default: this one)")
    parser.add_argument("--cases", nargs="+", default=None,
                        help="example file stems, krbN (KRB spin-up, N modes), chainN (flexible chain); "
                        "default: every example, krb6 and chain8")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cold", action="store_true", help="also time a build in an empty cache")
    parser.add_argument("--no-run", action="store_true", help="time import and open only")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    results = measure(args.python, args.cases or default_cases(), args.repeat, args.cold, not args.no_run,
                      say=lambda m: print(m, file=sys.stderr, flush=True))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "first_result.json").write_text(json.dumps(results, indent=1) + "\n")
    text = markdown(results)
    (args.out / "first_result.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
