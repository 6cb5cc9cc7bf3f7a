"""Design tools: what forward sensitivities and the sensitivity fit cost.

    python -m benchmarks.design              # writes benchmarks/results/design.{json,md}
    python -m benchmarks.design --quick      # fewer repeats
    python -m benchmarks.design --only ocp   # one section; the others keep their stored results

Times are CPU seconds of this process (the machine is shared).

Two measurements on the rotating, extending Euler-Bernoulli boom of
``examples/rotating_extending_link.toml`` with Coulomb and viscous friction at its joint (16
states: 2 x 2 modes, rigid tail, stiffening, a payload, a prescribed slide):

``sensitivity cost``
    a 2 s run with ``sensitivities=`` 1, 2 and 4 parameters over the plain run (best of
    ``--repeat``), in ``dopri5`` with the sensitivities in the error control and without
    (``sensitivity_errcon``) and in ``radau5``; the issue's target is ``1 + 0.6 n_p``, forward
    differences cost ``1 + n_p`` runs and central ones ``1 + 2 n_p``.
``fit``
    :func:`appell.design.fit` of Young's modulus, Kelvin-Voigt damping, payload and Coulomb friction
    from a noisy synthetic tip path (151 samples of x, y, z, noise 20 um) with the sensitivity
    Jacobian and with ``least_squares``' forward differences (``jac="2-point"``), same start, same
    runs' tolerances: time, runs, and the estimates against the truth in standard errors.
``fit_korayem``
    ``examples/identify_korayem.py``: the same four kinds of parameter (the forearm's E, Kelvin-Voigt
    damping and payload, the slide's Coulomb friction) of the Korayem arm driven open loop, from a
    noisy tip path (201 samples, 20 um), radau5 runs; the sensitivity fit and ``least_squares`` with
    forward differences side by side in one process, CPU time.
``casadi``
    ``to_casadi`` (a Python callback) against ``to_casadi_external`` (CasADi's external C interface) on
    the boom with its 4 parameters: CPU time per evaluation of ``x_dot`` and of ``x_dot`` with its three
    Jacobians (an MX function of each, called from Python), and their largest difference.
``ocp``
    ``examples/design_rest_to_rest.py``: the seed-000 sliding arm, 1 rad and 0.2 m rest to rest in
    0.5 s, by multiple shooting (20 intervals of appell's dopri5 with x0 and input sensitivities) in
    IPOPT: its status and iterations, CPU time, the residual vibration energy (IPOPT's, replayed, the
    cycloidal profile's) and the replay's gap to IPOPT's state at T; and the cost of one shooting run
    with its 14 sensitivity columns over the plain run.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NAMES = ["boom.youngs_modulus", "boom.kelvin_voigt", "boom.payload_mass", "boom.q_coulomb"]
OUTPUTS = ["boom.tip.x", "boom.tip.y", "boom.tip.z"]
SIGMA = 2e-5
SECTIONS = ["sensitivity_cost", "fit", "fit_korayem", "casadi", "ocp"]
START = {"boom.youngs_modulus": 6.0e10, "boom.kelvin_voigt": 2e-4, "boom.payload_mass": 0.25, "boom.q_coulomb": 0.03}


def boom_spec():
    import appell

    text = (ROOT / "examples" / "rotating_extending_link.toml").read_text()
    text = text.replace('name = "rotating_extending_link"', 'name = "fit_boom"', 1)
    text += 'friction = { revolute = { coulomb = 0.05, viscous = 0.02, regularization = 0.01 } }\n'
    return appell.Spec.from_dict(tomllib.loads(text))


def _best(fn, repeat):
    """The least CPU time of ``repeat`` calls (the machine is shared: CPU time, not wall time) and the
    last result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def sensitivity_cost(model, repeat):
    """The runs of one method in turn, ``repeat`` rounds, the least CPU time of each: a slow spell of
    the shared machine then falls on every run of a round alike, not on one figure."""
    import appell

    t = np.linspace(0.0, 2.0, 201)
    rows = []
    for method in ("dopri5", "radau5"):
        opts = dict(method=method, rtol=1e-9, atol=1e-12, t_eval=t)
        cases = [(None, 0)] + [(errcon, n) for errcon in ((True, False) if method == "dopri5" else (False, True))
                               for n in (1, 2, 4)]
        runs = {c: (lambda: appell.simulate(model, (0.0, 2.0), **opts)) if c[0] is None else
                (lambda c=c: appell.simulate(model, (0.0, 2.0), sensitivities=NAMES[:c[1]],
                                             sensitivity_errcon=c[0], **opts)) for c in cases}
        best, last = {c: np.inf for c in cases}, {}
        for _ in range(repeat):
            for c in cases:
                sec, last[c] = _best(runs[c], 1)
                best[c] = min(best[c], sec)
        plain, rp = best[(None, 0)], last[(None, 0)]
        for c in cases[1:]:
            (errcon, n), sec, rs = c, best[c], last[c]
            rows.append({"method": method, "errcon": errcon, "n_p": n, "plain_s": plain, "sens_s": sec,
                         "ratio": sec / plain, "target": 1 + 0.6 * n, "forward_fd": 1 + n, "central_fd": 1 + 2 * n,
                         "plain_steps": int(rp.stats["steps"]), "sens_steps": int(rs.stats["steps"]),
                         "per_evaluation": (sec / rs.stats["nfev"]) / (plain / rp.stats["nfev"])})
            print(f"  {method} errcon={errcon} n_p={n}: {sec / plain:.2f}x the plain run "
                  f"({rs.stats['steps']} steps vs {rp.stats['steps']})", flush=True)
    return rows


def fit_comparison(model):
    import appell
    from appell.design import fit

    t = np.linspace(0.0, 1.5, 151)
    tip = appell.simulate(model, (0.0, 1.5), t_eval=t, rtol=1e-10, atol=1e-13).points()["boom.tip"]
    rng = np.random.default_rng(2026)
    data = {"t": t, **{o: tip[:, k] + SIGMA * rng.standard_normal(len(t)) for k, o in enumerate(OUTPUTS)}}
    truth = {n: float(model.params()[model.param_names.index(n)]) for n in NAMES}
    out = {}
    for jac in ("sensitivities", "2-point"):
        t0 = time.process_time()
        f = fit(model, data, START, outputs=OUTPUTS, weights=1 / SIGMA, jac=jac)
        out[jac] = {"seconds": time.process_time() - t0, "runs": f.runs, "nfev": f.nfev, "njev": f.njev, "cost": f.cost,
                    "estimates": f.estimates, "stderr": f.stderr,
                    "z": {n: (f.estimates[n] - truth[n]) / f.stderr[n] for n in NAMES}}
        print(f"  fit ({jac}): {f.seconds:.2f} s, {f.runs} runs; "
              + ", ".join(f"{n.split('.')[-1]} {out[jac]['z'][n]:+.2f} sigma" for n in NAMES), flush=True)
    out["truth"] = truth
    out["speedup"] = out["2-point"]["seconds"] / out["sensitivities"]["seconds"]
    return out


def fit_korayem():
    import sys

    sys.path.insert(0, str(ROOT / "examples"))
    import identify_korayem as example

    import appell

    model = appell.build(example.korayem_open_loop(), parameters=example.NAMES)
    data, truth = example.measurement(model)
    out = {"truth": truth, "samples": example.SAMPLES, "t_end": example.T_END}
    for jac in ("sensitivities", "2-point"):
        t0 = time.process_time()
        _, _, f = example.identify(jac, model=model, data=data)
        cpu = time.process_time() - t0
        out[jac] = {"cpu_s": cpu, "seconds": f.seconds, "runs": f.runs, "nfev": f.nfev, "njev": f.njev, "cost": f.cost,
                    "estimates": f.estimates, "stderr": f.stderr,
                    "z": {n: (f.estimates[n] - truth[n]) / f.stderr[n] for n in example.NAMES}}
        print(f"  Korayem fit ({jac}): {cpu:.1f} s CPU, {f.runs} runs; "
              + ", ".join(f"{n.split('.')[-1]} {out[jac]['z'][n]:+.2f} sigma" for n in example.NAMES), flush=True)
    t = np.linspace(0.0, example.T_END, example.SAMPLES)
    plain, rp = _best(lambda: appell.simulate(model, (0.0, example.T_END), t_eval=t, **example.RUN), 1)
    sens, rs = _best(lambda: appell.simulate(model, (0.0, example.T_END), t_eval=t, sensitivities=example.NAMES,
                                             sensitivity_errcon=False, **example.RUN), 1)
    out["run_cost"] = {"plain_s": plain, "sens_s": sens, "ratio": sens / plain, "steps": int(rp.stats["steps"])}
    out["speedup"] = out["2-point"]["cpu_s"] / out["sensitivities"]["cpu_s"]
    return out


def casadi_bridges(model):
    import casadi as ca

    from appell.design import to_casadi, to_casadi_external

    nx, nq = len(model.x_names), len(model.q_names)
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", nq), ca.MX.sym("p", len(NAMES))
    rng = np.random.default_rng(5)
    xv, uv = model.x0 + 0.01 * rng.standard_normal(nx), rng.standard_normal(nq)
    pv = np.array([model.params()[model.param_names.index(n)] for n in NAMES])
    out, values = {}, {}
    for kind, make in (("callback", to_casadi), ("external", to_casadi_external)):
        f = make(model, NAMES)
        y = f(x, u, p)
        value = ca.Function("value", [x, u, p], [y])
        jacs = ca.Function("jacobians", [x, u, p], [y, ca.jacobian(y, x), ca.jacobian(y, u), ca.jacobian(y, p)])
        n = 2000
        t0 = time.process_time()
        for _ in range(n):
            value(xv, uv, pv)
        t_value = (time.process_time() - t0) / n
        t0 = time.process_time()
        for _ in range(n):
            got = jacs(xv, uv, pv)
        t_jac = (time.process_time() - t0) / n
        values[kind] = [np.asarray(g) for g in got]
        # inside one CasADi call, as in an NLP's constraint Jacobian: the Jacobians at 100 points at once
        m = 100
        mapped = jacs.map(m)
        X, U, P = np.tile(xv[:, None], m), np.tile(uv[:, None], m), np.tile(pv[:, None], m)
        reps = 20
        t0 = time.process_time()
        for _ in range(reps):
            mapped(X, U, P)
        t_map = (time.process_time() - t0) / (reps * m)
        out[kind] = {"value_us": 1e6 * t_value, "jacobians_us": 1e6 * t_jac, "mapped_jacobians_us": 1e6 * t_map}
    out["difference"] = max(float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
                            for a, b in zip(values["external"], values["callback"]))
    out["speedup_value"] = out["callback"]["value_us"] / out["external"]["value_us"]
    out["speedup_jacobians"] = out["callback"]["jacobians_us"] / out["external"]["jacobians_us"]
    out["speedup_mapped"] = out["callback"]["mapped_jacobians_us"] / out["external"]["mapped_jacobians_us"]
    print(f"  casadi: external {out['speedup_value']:.1f}x faster per value, {out['speedup_jacobians']:.1f}x per "
          f"value + Jacobians, {out['speedup_mapped']:.1f}x mapped over 100 points; largest difference "
          f"{out['difference']:.1e}", flush=True)
    return out


def ocp():
    import sys

    sys.path.insert(0, str(ROOT / "examples"))
    import design_rest_to_rest as example

    import appell

    t0 = time.process_time()
    out = example.run()
    cpu = time.process_time() - t0
    s = dict(out["summary"], cpu_s=cpu)
    model = out["optimal"]["model"]
    h = example.T / example.N
    opts = dict(inputs={"arm.q": 10.0, "arm.eta": 5.0}, controllers=[], method="dopri5", rtol=example.RTOL,
                atol=example.ATOL, t_eval=[0.0, h])
    names = ["x0", "u:arm.q", "u:arm.eta"]  # the columns of the OCP's shooting runs
    plain, rp = _best(lambda: appell.simulate(model, (0.0, h), **opts), 5)
    sens, rs = _best(lambda: appell.simulate(model, (0.0, h), sensitivities=names, sensitivity_errcon=False, **opts), 5)
    s["shooting_run"] = {"plain_s": plain, "sens_s": sens, "ratio": sens / plain, "columns": len(model.x_names) + 2,
                         "steps": int(rp.stats["steps"])}
    print(f"  OCP: {s['status']} in {s['iterations']} iterations, {cpu:.1f} s CPU; residual {s['replay_energy']:.3e} J "
          f"replayed vs cycloidal {s['cycloidal_energy']:.3e} J; one shooting run with {s['shooting_run']['columns']} "
          f"sensitivity columns: {sens / plain:.2f}x the plain run", flush=True)
    return s


def markdown(res) -> str:
    lines = ["# Design tools: sensitivities and identification", "",
             f"Machine: {res['machine']}. Model: the rotating, extending EB boom with joint friction "
             f"({res['nx']} states), 2 s run, rtol 1e-9. Regenerate with `python -m benchmarks.design`.", "",
             "## Cost of a run with forward sensitivities, over the plain run", "",
             "| method | error control counts S | n_p | cost (x plain) | target 1+0.6 n_p | forward FD | central FD "
             "| steps (sens / plain) | cost per evaluation |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in res["sensitivity_cost"]:
        lines.append(f"| {r['method']} | {'yes' if r['errcon'] else 'no'} | {r['n_p']} | {r['ratio']:.2f} | "
                     f"{r['target']:.1f} | {r['forward_fd']} | {r['central_fd']} | {r['sens_steps']} / "
                     f"{r['plain_steps']} | {r['per_evaluation']:.2f} |")
    f = res["fit"]
    lines += ["", "## Fit of E, Kelvin-Voigt damping, payload and Coulomb friction (151 x 3 noisy tip samples)", "",
              "| Jacobian | CPU (s) | runs | scipy nfev / njev | estimate - truth (in standard errors) |",
              "|---|---|---|---|---|"]
    for jac in ("sensitivities", "2-point"):
        g = f[jac]
        lines.append(f"| {jac} | {g['seconds']:.2f} | {g['runs']} | {g['nfev']} / {g['njev']} | "
                     + ", ".join(f"{n.split('.', 1)[1]} {g['z'][n]:+.2f}" for n in NAMES) + " |")
    lines += ["", f"Finite-difference fit time over the sensitivity fit: {f['speedup']:.2f}x."]
    k = res.get("fit_korayem")
    if k:
        lines += ["", "## Fit of the Korayem arm (`examples/identify_korayem.py`: forearm E, Kelvin-Voigt damping, "
                  f"payload, slide Coulomb friction; open loop, radau5, {k.get('t_end', 1.5):g} s, {k.get('samples', 151)} x 3 "
                  "noisy tip samples)", "",
                  "| Jacobian | CPU (s) | runs | scipy nfev / njev | estimate - truth (in standard errors) |",
                  "|---|---|---|---|---|"]
        for jac in ("sensitivities", "2-point"):
            g = k[jac]
            lines.append(f"| {jac} | {g['cpu_s']:.1f} | {g['runs']} | {g['nfev']} / {g['njev']} | "
                         + ", ".join(f"{n.split('.', 1)[1]} {g['z'][n]:+.2f}" for n in g["z"]) + " |")
        r = k["run_cost"]
        lines += ["", f"Finite-difference fit CPU time over the sensitivity fit: {k['speedup']:.2f}x (target >= 5). "
                  f"One run with the 4 sensitivities costs {r['ratio']:.2f}x the plain run ({r['steps']} radau5 steps)."]
    c = res.get("casadi")
    if c:
        lines += ["", "## CasADi: Python callback against the external C interface (boom, 4 parameters)", "",
                  "| bridge | x_dot (us per call) | x_dot and its 3 Jacobians (us per call) "
                  "| the same mapped over 100 points in one call (us per point) |", "|---|---|---|---|"]
        for kind in ("callback", "external"):
            lines.append(f"| {kind} | {c[kind]['value_us']:.1f} | {c[kind]['jacobians_us']:.1f} | "
                         f"{c[kind]['mapped_jacobians_us']:.1f} |")
        lines += ["", f"External over callback: {c['speedup_value']:.1f}x faster per value, "
                  f"{c['speedup_jacobians']:.1f}x per value and Jacobians, {c['speedup_mapped']:.1f}x mapped; "
                  f"largest relative difference {c['difference']:.1e}. Calls from Python carry CasADi's own "
                  "overhead of about 0.2 ms; the mapped column is the cost inside an NLP."]
    o = res.get("ocp")
    if o:
        r = o["shooting_run"]
        lines += ["", "## Rest-to-rest OCP of the seed-000 sliding arm (`examples/design_rest_to_rest.py`)", "",
                  "| IPOPT | iterations | CPU (s) | residual energy: cycloidal / IPOPT / replayed (J) "
                  "| replay's state gap at T | replay's energy gap (of the cycloidal) | inputs / limits |",
                  "|---|---|---|---|---|---|---|",
                  f"| {o['status']} | {o['iterations']} | {o['cpu_s']:.1f} | {o['cycloidal_energy']:.3e} / "
                  f"{o['ipopt_energy']:.2e} / {o['replay_energy']:.2e} | {o['replay_state_gap']:.1e} | "
                  f"{o['replay_energy_gap']:.1e} | {o['input_over_limit']:.3f} |", "",
                  f"One shooting run ({r['steps']} dopri5 steps) with its {r['columns']} sensitivity columns (x0 and "
                  f"the held inputs, through the analytic d f/dx): {r['ratio']:.2f}x the plain run "
                  f"({r['sens_s'] * 1e3:.1f} ms against {r['plain_s'] * 1e3:.2f} ms); "
                  f"{o['shooting_runs']['sensitivity_runs']} such runs and {o['shooting_runs']['runs']} plain ones in the solve."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", nargs="+", choices=SECTIONS, default=SECTIONS,
                    help="run these sections; the others keep their stored results")
    args = ap.parse_args(argv)
    import appell

    out = Path(args.out)
    stored = out / "design.json"
    res = json.loads(stored.read_text()) if set(args.only) != set(SECTIONS) and stored.exists() else {}
    model = appell.build(boom_spec(), parameters=NAMES)
    repeat = 1 if args.quick else args.repeat
    res.update(machine=f"{platform.machine()} {platform.processor() or ''} {platform.python_version()}".strip(),
               nx=len(model.x_names))
    if "sensitivity_cost" in args.only:
        print("sensitivity cost:", flush=True)
        res["sensitivity_cost"] = sensitivity_cost(model, repeat)
    if "fit" in args.only:
        print("fit:", flush=True)
        res["fit"] = fit_comparison(model)
    if "fit_korayem" in args.only:
        print("Korayem fit:", flush=True)
        res["fit_korayem"] = fit_korayem()
    if "casadi" in args.only:
        print("casadi:", flush=True)
        res["casadi"] = casadi_bridges(model)
    if "ocp" in args.only:
        print("ocp:", flush=True)
        res["ocp"] = ocp()
    out.mkdir(parents=True, exist_ok=True)
    (out / "design.json").write_text(json.dumps(res, indent=2))
    (out / "design.md").write_text(markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
