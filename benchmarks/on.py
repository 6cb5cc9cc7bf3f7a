"""The O(N) forward dynamics (``gibbs-appell-on``) against the default (``gibbs-appell``, M and f then
Cholesky), Pinocchio's ``aba`` and MuJoCo's ``mj_forward``: op counts, build times, per-call times.

    PYTHONPATH=. python -m benchmarks.on [--rigid 4 8 ...] [--flexible 2 3 ...] [--compile-flexible N]

Rigid: the spatial revolute chains of :mod:`benchmarks.chains`; each formulation derived, emitted and
compiled into a fresh cache (derive / emit / compile seconds), its rhs compared with ``pin.aba`` at
random states, then ``model.rhs(t, x)``, ``pin.aba`` and ``mujoco.mj_forward`` (on an MJCF twin whose
``qacc`` is first compared with ``aba``) timed interleaved in this process (timeit, best of 5 repeats of
at least 0.1 s). Flexible: the EB chains on RP joints of :func:`benchmarks.chains.flexible_chain`, op
counts and derive + emit seconds of both formulations (compiled and timed up to ``--compile-flexible``
links), and the log-log slope of rhs ops over N. Results: ``benchmarks/results/on.json`` and ``on.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from .chains import flexible_chain, pinocchio_model, random_flexible_state, revolute_chain

FORMS = ("gibbs-appell", "gibbs-appell-on")
RESULTS = Path(__file__).resolve().parent / "results"


def best_us(fn, repeats=5, min_time=0.1):
    """Best per-call time (µs) of ``fn`` over ``repeats`` timeit runs of at least ``min_time`` s."""
    timer = timeit.Timer(fn)
    n, _ = timer.autorange()
    n = max(n, 1)
    while timer.timeit(n) < min_time:
        n *= 2
    return min(timer.repeat(repeats, n)) / n * 1e6


def built(spec, formulation):
    """``(model, derive s, emit s, compile s, rhs ops)`` in a fresh cache."""
    from appell.extensions import compile_module
    from appell.models import Model, generate_sources, module_name

    old = os.environ.get("APPELL_CACHE")
    with tempfile.TemporaryDirectory(prefix="appell_on_bench") as cache:
        os.environ["APPELL_CACHE"] = cache
        try:
            files, info = generate_sources(spec, formulation)
            t = time.perf_counter()
            compiled = compile_module(module_name(spec, formulation), files)
            seconds = time.perf_counter() - t
            model = Model(compiled, spec, formulation)
        finally:
            if old is None:
                os.environ.pop("APPELL_CACHE", None)
            else:
                os.environ["APPELL_CACHE"] = old
    return model, info["derive_seconds"], info["emit_seconds"], seconds, sum(info["ops"]["rhs"].values())


def mjcf(spec) -> str:
    """The MJCF twin of a rigid revolute chain: body ``i`` at the collar frame of link ``i`` (q = 0) in the
    collar frame of link ``i - 1``, a hinge about its z axis, the link's mass, centre of mass and inertia;
    no geoms, contacts, damping or armature."""
    import mujoco

    def quat(R):
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).reshape(9))
        return " ".join(f"{v:.17g}" for v in q)

    body, close, prev = [], [], 0.0
    for link in spec.links:
        if link.joint != "R" or link.payload is not None:
            raise ValueError("the MJCF twin is written for revolute chains without payloads")
        pos = np.array(link.offset.xyz, dtype=float) + [prev, 0.0, 0.0]
        b = link.rigid_body()
        Ixx, Iyy, Izz, Ixy, Ixz, Iyz = b.inertia
        body.append(f'<body name="{link.name}" pos="{" ".join(f"{v:.17g}" for v in pos)}" '
                    f'quat="{quat(link.offset.rotation())}">'
                    f'<joint name="{link.name}_q" type="hinge" axis="0 0 1"/>'
                    f'<inertial pos="{" ".join(f"{v:.17g}" for v in b.com)}" mass="{b.mass:.17g}" '
                    f'fullinertia="{Ixx:.17g} {Iyy:.17g} {Izz:.17g} {Ixy:.17g} {Ixz:.17g} {Iyz:.17g}"/>')
        close.append("</body>")
        prev = link.front_length
    g = " ".join(f"{v:.17g}" for v in spec.gravity)
    return (f'<mujoco><option gravity="{g}"/><worldbody>' + "".join(body) + "".join(reversed(close))
            + "</worldbody></mujoco>")


def rigid_row(n, rng):
    import pinocchio as pin

    spec = revolute_chain(n)
    row = {"N": n}
    models = {}
    for f in FORMS:
        model, d, e, c, ops = built(spec, f)
        models[f] = model
        row[f] = {"derive_s": d, "emit_s": e, "compile_s": c, "build_s": d + e + c, "rhs_ops": ops}
    pm = pinocchio_model(spec)
    data = pm.createData()
    tau0 = np.zeros(n)
    worst = dict.fromkeys(FORMS, 0.0)
    for _ in range(3):
        q, qd = rng.uniform(-math.pi, math.pi, n), rng.uniform(-1, 1, n)
        ref = pin.aba(pm, data, q, qd, tau0)
        for f in FORMS:
            a = models[f].rhs(0.0, np.concatenate([q, qd]))[n:]
            worst[f] = max(worst[f], float(np.abs(a - ref).max() / np.abs(ref).max()))
    q, qd = rng.uniform(-math.pi, math.pi, n), rng.uniform(-1, 1, n)
    x = np.concatenate([q, qd])
    calls = {f: (lambda m=models[f]: m.rhs(0.0, x)) for f in FORMS}
    calls["aba"] = lambda: pin.aba(pm, data, q, qd, tau0)
    try:
        import mujoco
    except ImportError:
        mujoco = None
    if mujoco is not None:
        mm = mujoco.MjModel.from_xml_string(mjcf(spec))
        md = mujoco.MjData(mm)
        mj_err = 0.0
        for _ in range(3):
            q2, qd2 = rng.uniform(-math.pi, math.pi, n), rng.uniform(-1, 1, n)
            md.qpos[:], md.qvel[:] = q2, qd2
            mujoco.mj_forward(mm, md)
            ref = pin.aba(pm, data, q2, qd2, tau0)
            mj_err = max(mj_err, float(np.abs(md.qacc - ref).max() / np.abs(ref).max()))
        row["mujoco_vs_aba"] = mj_err
        md.qpos[:], md.qvel[:] = q, qd
        calls["mj_forward"] = lambda: mujoco.mj_forward(mm, md)
    times = {k: [] for k in calls}
    for _ in range(3):  # interleaved
        for k, fn in calls.items():
            times[k].append(best_us(fn))
    for f in FORMS:
        row[f]["vs_aba"] = worst[f]
        row[f]["rhs_us"] = min(times[f])
    row["aba_us"] = min(times["aba"])
    if "mj_forward" in times:
        row["mj_forward_us"] = min(times["mj_forward"])
    return row


def flexible_row(n, compile_up_to, rng):
    from appell.models import generate_sources

    spec = flexible_chain(n)
    row = {"N": n}
    models = {}
    for f in FORMS:
        if n <= compile_up_to:
            model, d, e, c, ops = built(spec, f)
            models[f] = model
            row[f] = {"derive_s": d, "emit_s": e, "compile_s": c, "build_s": d + e + c, "rhs_ops": ops}
        else:
            _, info = generate_sources(spec, f)
            row[f] = {"derive_s": info["derive_seconds"], "emit_s": info["emit_seconds"],
                      "rhs_ops": sum(info["ops"]["rhs"].values())}
    if models:
        x = random_flexible_state(models[FORMS[0]].layout, rng)
        a, b = (models[f].rhs(0.0, x) for f in FORMS)
        row["on_vs_default"] = float(np.linalg.norm(b - a) / np.linalg.norm(a))
        for f in FORMS:
            row[f]["rhs_us"] = min(best_us(lambda m=models[f]: m.rhs(0.0, x)) for _ in range(3))
    return row


def slope(rows, f, key="rhs_ops"):
    N = np.log([r["N"] for r in rows])
    y = np.log([r[f][key] for r in rows])
    return float(np.polyfit(N, y, 1)[0])


def markdown(res) -> str:
    out = ["# O(N) forward dynamics: `gibbs-appell-on` against the default, Pinocchio and MuJoCo", "",
           res["meta"], ""]
    if res["rigid"]:
        out += ["## Rigid spatial revolute chains (per call from Python, µs)", "",
                "| N | rhs ops GA | rhs ops GA-on | build s GA | build s GA-on | rhs µs GA | rhs µs GA-on | aba µs | "
                "mj_forward µs | GA-on/aba | GA-on/mj | GA-on vs aba | MJCF vs aba |",
                "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["rigid"]:
            ga, on = r["gibbs-appell"], r["gibbs-appell-on"]
            mj = r.get("mj_forward_us")
            mj_text = "—" if mj is None else f"{mj:.2f}"
            mj_ratio = "—" if mj is None else f"{on['rhs_us'] / mj:.2f}"
            out.append(f"| {r['N']} | {ga['rhs_ops']} | {on['rhs_ops']} | {ga['build_s']:.1f} | {on['build_s']:.1f} | "
                       f"{ga['rhs_us']:.2f} | {on['rhs_us']:.2f} | {r['aba_us']:.2f} | "
                       f"{mj_text} | {on['rhs_us'] / r['aba_us']:.2f} | {mj_ratio} | {on['vs_aba']:.0e} | "
                       f"{r.get('mujoco_vs_aba', float('nan')):.0e} |")
        if "rigid" in res["slopes"]:
            out += ["", f"Log-log slopes over N: rhs ops GA {res['slopes']['rigid']['gibbs-appell']:.2f}, "
                        f"GA-on {res['slopes']['rigid']['gibbs-appell-on']:.2f}; crossover (GA-on fewer rhs ops "
                        f"from) N = {res['crossover']['rigid']}.", ""]
    if res["flexible"]:
        out += ["## Flexible chains (EB, 2 modes per direction, rigid tails, RP joints)", "",
                "| N | nq | rhs ops GA | rhs ops GA-on | derive+emit s GA | derive+emit s GA-on | compile s GA | "
                "compile s GA-on | rhs µs GA | rhs µs GA-on |",
                "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["flexible"]:
            ga, on = r["gibbs-appell"], r["gibbs-appell-on"]

            def g(d, k, fmt):
                return "—" if k not in d else format(d[k], fmt)
            out.append(f"| {r['N']} | {6 * r['N']} | {ga['rhs_ops']} | {on['rhs_ops']} | "
                       f"{ga['derive_s'] + ga['emit_s']:.1f} | {on['derive_s'] + on['emit_s']:.1f} | "
                       f"{g(ga, 'compile_s', '.1f')} | {g(on, 'compile_s', '.1f')} | {g(ga, 'rhs_us', '.2f')} | "
                       f"{g(on, 'rhs_us', '.2f')} |")
        if "flexible" in res["slopes"]:
            out += ["", f"Log-log slopes of rhs ops over N: GA {res['slopes']['flexible']['gibbs-appell']:.2f}, "
                        f"GA-on {res['slopes']['flexible']['gibbs-appell-on']:.2f}; crossover (GA-on fewer rhs "
                        f"ops from) N = {res['crossover']['flexible']}.", ""]
    return "\n".join(out)


def crossover(rows):
    for r in rows:
        if r["gibbs-appell-on"]["rhs_ops"] < r["gibbs-appell"]["rhs_ops"]:
            return r["N"]
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigid", type=int, nargs="*", default=[4, 8, 12, 16, 24, 32, 50])
    ap.add_argument("--flexible", type=int, nargs="*", default=[2, 3, 4, 5, 6, 8])
    ap.add_argument("--compile-flexible", type=int, default=2)
    ap.add_argument("--out", default=str(RESULTS / "on"))
    args = ap.parse_args(argv)
    import platform

    import appell
    rng = np.random.default_rng(20240611)
    res = {"meta": (f"{time.strftime('%Y-%m-%dT%H:%M:%S+00:00', time.gmtime())}; {platform.platform()}, "
                    f"{os.cpu_count()} cpus shared with other jobs; appell {appell.__version__}. Ops: emitted C "
                    "after CSE (rhs of GA includes the Cholesky solve). Build: derive + emit + compile into a "
                    "fresh cache."), "rigid": [], "flexible": []}
    for n in args.rigid:
        res["rigid"].append(rigid_row(n, rng))
        print(json.dumps(res["rigid"][-1]), flush=True)
    for n in args.flexible:
        res["flexible"].append(flexible_row(n, args.compile_flexible, rng))
        print(json.dumps(res["flexible"][-1]), flush=True)
    res["slopes"] = {k: {f: slope(res[k], f) for f in FORMS} for k in ("rigid", "flexible") if len(res[k]) > 1}
    res["crossover"] = {k: crossover(res[k]) for k in ("rigid", "flexible") if res[k]}
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps(res, indent=1))
    out.with_suffix(".md").write_text(markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
