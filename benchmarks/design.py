"""Design tools: what forward sensitivities and the sensitivity fit cost.

    python -m benchmarks.design              # writes benchmarks/results/design.{json,md}
    python -m benchmarks.design --quick      # fewer repeats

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
START = {"boom.youngs_modulus": 6.0e10, "boom.kelvin_voigt": 2e-4, "boom.payload_mass": 0.25, "boom.q_coulomb": 0.03}


def boom_spec():
    import appell

    text = (ROOT / "examples" / "rotating_extending_link.toml").read_text()
    text = text.replace('name = "rotating_extending_link"', 'name = "fit_boom"', 1)
    text += 'friction = { revolute = { coulomb = 0.05, viscous = 0.02, regularization = 0.01 } }\n'
    return appell.Spec.from_dict(tomllib.loads(text))


def _best(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def sensitivity_cost(model, repeat):
    import appell

    t = np.linspace(0.0, 2.0, 201)
    rows = []
    for method in ("dopri5", "radau5"):
        opts = dict(method=method, rtol=1e-9, atol=1e-12, t_eval=t)
        plain, rp = _best(lambda: appell.simulate(model, (0.0, 2.0), **opts), repeat)
        for errcon in ((True, False) if method == "dopri5" else (False, True)):
            for n in (1, 2, 4):
                sec, rs = _best(lambda: appell.simulate(model, (0.0, 2.0), sensitivities=NAMES[:n],
                                                        sensitivity_errcon=errcon, **opts), repeat)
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
        f = fit(model, data, START, outputs=OUTPUTS, weights=1 / SIGMA, jac=jac)
        out[jac] = {"seconds": f.seconds, "runs": f.runs, "nfev": f.nfev, "njev": f.njev, "cost": f.cost,
                    "estimates": f.estimates, "stderr": f.stderr,
                    "z": {n: (f.estimates[n] - truth[n]) / f.stderr[n] for n in NAMES}}
        print(f"  fit ({jac}): {f.seconds:.2f} s, {f.runs} runs; "
              + ", ".join(f"{n.split('.')[-1]} {out[jac]['z'][n]:+.2f} sigma" for n in NAMES), flush=True)
    out["truth"] = truth
    out["speedup"] = out["2-point"]["seconds"] / out["sensitivities"]["seconds"]
    return out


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
              "| Jacobian | time (s) | runs | scipy nfev / njev | estimate - truth (in standard errors) |",
              "|---|---|---|---|---|"]
    for jac in ("sensitivities", "2-point"):
        g = f[jac]
        lines.append(f"| {jac} | {g['seconds']:.2f} | {g['runs']} | {g['nfev']} / {g['njev']} | "
                     + ", ".join(f"{n.split('.', 1)[1]} {g['z'][n]:+.2f}" for n in NAMES) + " |")
    lines += ["", f"Finite-difference fit time over the sensitivity fit: {f['speedup']:.2f}x."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    import appell

    model = appell.build(boom_spec(), parameters=NAMES)
    repeat = 1 if args.quick else args.repeat
    print("sensitivity cost:", flush=True)
    res = {"machine": f"{platform.machine()} {platform.processor() or ''} {platform.python_version()}".strip(),
           "nx": len(model.x_names), "sensitivity_cost": sensitivity_cost(model, repeat)}
    print("fit:", flush=True)
    res["fit"] = fit_comparison(model)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "design.json").write_text(json.dumps(res, indent=2))
    (out / "design.md").write_text(markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
