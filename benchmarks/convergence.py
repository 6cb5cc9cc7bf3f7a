"""Convergence of the mode bases with the number of modes, where a link's tip carries something.

    python -m benchmarks.convergence            # every case: about 15 min from an empty cache (Korayem's 6 modes dominate)
    python -m benchmarks.convergence --quick    # the chain and the tip mass only: 2 min; prints, writes nothing
    python -m benchmarks.convergence --cases korayem --korayem-reference 4   # one case; the others stay stored

For each mode basis (:data:`BASES`: ``"clamped-loaded"``, the default, ``"clamped-free"`` and
``"static-correction"``) and 1–6 modes per bending direction (:data:`MODES`), the deviation from a
reference of

* **the free two-link chain** of issue 25 (``benchmarks/reference/free_chain_linear.json``: Exudyn ANCF,
  converged; :func:`benchmarks.free_motion.free_chain_spec`, ``stiffening = false``, the linear regime
  where no stiffening choice matters): the largest deviation over time of the hub and elbow angles and
  the two tip deflections, in % of the reference's peak;
* **a clamped Euler–Bernoulli beam with a tip mass** ``mu`` times its own (0.2, 1, 5): the relative error of
  its first two in-plane frequencies (``model.modes``) against the frequency equation
  ``1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0``;
* **the Korayem arm** (``examples/korayem2017_two_link.toml``: two Timoshenko links, link 2 sliding, both
  loaded at the tip, controllers, flexible joints) over its 3 s manoeuvre: the largest deviation over
  time of the four tip deflections (``upper.tip_v/w``, ``forearm.tip_v/w``) in % of their peaks, against
  the same arm with 6 modes per direction in the default basis (appell allows at most 6; the 6-mode
  clamped–free solution's distance from it is reported as the reference's own uncertainty).

Every basis of one mode count shares one compiled model (the basis only changes the shape integrals,
which are runtime parameters). Writes ``benchmarks/results/convergence.json`` and ``.md``;
``tests/test_bases.py`` checks the stored results' claims and re-measures the chain at 4 modes.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
KORAYEM = ROOT / "examples" / "korayem2017_two_link.toml"

#: mode bases compared (the first is the default)
BASES = ("clamped-loaded", "clamped-free", "static-correction")
#: modes per bending direction
MODES = (1, 2, 3, 4, 5, 6)
#: Korayem's mode counts (its 5-mode model would only repeat the trend) and the reference's
KORAYEM_MODES, KORAYEM_REFERENCE = (1, 2, 3, 4), 6
#: tip-mass ratios of the clamped beam
TIP_MASSES = (0.2, 1.0, 5.0)
KORAYEM_OUTPUTS = ("upper.tip_v", "upper.tip_w", "forearm.tip_v", "forearm.tip_w")


def _with_basis(spec, basis, modes=None):
    """A copy of ``spec`` with every flexible link in ``basis`` (and ``modes`` per direction if given)."""
    import appell

    data = spec.to_dict()
    for link in data["link"]:
        if link.get("beam", "rigid") != "rigid":
            link["basis"] = basis
            if modes is not None:
                link["modes"] = modes
    return appell.Spec.from_dict(data)


def _progress(msg):
    print(msg, flush=True)


# --------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------


def chain(modes_list=MODES, bases=BASES) -> list[dict]:
    """The free two-link chain, linear regime: deviations in % of the reference's peaks."""
    import appell
    from benchmarks import free_motion

    ref = free_motion.free_chain_reference("linear")
    rows = []
    for modes in modes_list:
        base = free_motion.free_chain_spec(ref["meta"]["case"], modes, False)
        for basis in bases:
            spec = _with_basis(base, basis)
            t0 = time.perf_counter()
            model = appell.build(spec)
            out = free_motion.run_free_chain(model, ref)
            rows.append({"case": "chain", "basis": basis, "modes": modes, "dev": out["dev"],
                         "seconds": time.perf_counter() - t0})
            _progress(f"chain {basis} {modes}: " + ", ".join(f"{k} {v:.3g} %" for k, v in out["dev"].items()))
    return rows


def tip_mass_betas(mu: float, n: int) -> list[float]:
    """First ``n`` roots of the clamped–free Euler–Bernoulli beam with a tip mass ``mu`` times its own."""
    f = lambda b: 1.0 + math.cos(b) * math.cosh(b) + mu * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))  # noqa: E731
    grid = np.linspace(0.05, (n + 1) * math.pi, 4000)
    values = [f(b) for b in grid]
    return [brentq(f, a, b, xtol=1e-15) for a, b, fa, fb in zip(grid, grid[1:], values, values[1:])
            if np.sign(fa) != np.sign(fb)][:n]


def tip_mass_spec(mu: float, modes: int, basis: str):
    """A 1 m aluminium strip clamped on a locked joint with a tip mass ``mu`` times its own."""
    import appell

    rho, E, A, Iz = 2700.0, 7.0e10, 7.5e-4, 1.563e-10
    return appell.Spec.from_dict({
        "name": f"tipmass_{modes}", "gravity": [0.0, 0.0, 0.0],
        "link": [{"name": "arm", "joint": "R", "revolute": {"mode": "locked"}, "length": 1.0, "front_length": 1.0,
                  "beam": "euler-bernoulli", "modes": modes, "basis": basis,
                  "material": {"density": rho, "youngs_modulus": E}, "section": {"area": A, "Iy": 1.406e-9, "Iz": Iz},
                  "payload": {"mass": mu * rho * A * 1.0}}],
    }), math.sqrt(E * Iz / (rho * A))


def tip_mass(modes_list=MODES, bases=BASES, masses=TIP_MASSES) -> list[dict]:
    """The first two in-plane frequencies' relative errors (one frequency at 1 mode)."""
    import appell

    rows = []
    for mu in masses:
        exact = np.array(tip_mass_betas(mu, 2)) ** 2
        for modes in modes_list:
            for basis in bases:
                spec, scale = tip_mass_spec(mu, modes, basis)
                model = appell.build(spec)
                found = model.modes(0.0, model.x0)
                iv = [k for k, n in enumerate(found.names) if ".v" in n]
                plane = sorted(w for k, w in enumerate(found.omega)
                               if np.linalg.norm(found.vectors[iv, k]) > 0.5 * np.linalg.norm(found.vectors[:, k]))
                m = min(2, modes)
                err = (np.array(plane[:m]) / scale / exact[:m] - 1.0).tolist()
                rows.append({"case": "tip_mass", "mu": mu, "basis": basis, "modes": modes, "error": err})
            _progress(f"tip mass {mu} {modes}: " + ", ".join(
                f"{r['basis']} {max(map(abs, r['error'])):.2e}" for r in rows[-len(bases):]))
    return rows


def korayem(modes_list=KORAYEM_MODES, bases=BASES, reference=KORAYEM_REFERENCE) -> list[dict]:
    """Korayem's four tip deflections against its own ``reference``-mode solution in the default basis."""
    import appell

    example = appell.Spec.from_toml(KORAYEM)
    sim = example.simulate
    t = np.linspace(0.0, sim.t_end, sim.samples)

    def run(modes, basis):
        spec = _with_basis(example, basis, modes)
        t0 = time.perf_counter()
        model = appell.build(spec)
        built = time.perf_counter() - t0
        res = appell.simulate(model, (0.0, sim.t_end), t_eval=t, method="radau5", rtol=1e-9, atol=1e-12)
        pts = res.points()
        return {k: np.asarray(pts[k]) for k in KORAYEM_OUTPUTS}, built, time.perf_counter() - t0 - built

    ref, built, ran = run(reference, BASES[0])
    _progress(f"korayem reference ({reference} modes, {BASES[0]}): built {built:.0f} s, ran {ran:.1f} s")
    peaks = {k: float(np.max(np.abs(v))) for k, v in ref.items()}
    rows = []
    for modes in list(modes_list) + [reference]:
        for basis in bases:
            if modes == reference and basis == BASES[0]:
                continue
            out, built, ran = run(modes, basis)
            dev = {k: float(100.0 * np.max(np.abs(out[k] - ref[k])) / peaks[k]) for k in KORAYEM_OUTPUTS}
            rows.append({"case": "korayem", "basis": basis, "modes": modes, "dev": dev, "build_seconds": built,
                         "run_seconds": ran})
            _progress(f"korayem {basis} {modes}: " + ", ".join(f"{k} {v:.3g} %" for k, v in dev.items()))
    return rows, peaks


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------


def markdown(results: dict) -> str:
    out = ["# Mode-basis convergence (`python -m benchmarks.convergence`)", ""]
    rows = results.get("chain", [])
    if rows:
        out += ["## Free two-link chain, linear regime (largest deviation, % of the reference's peak)", "",
                "| modes | basis | hub angle | elbow angle | tip of link 1 | tip of link 2 |",
                "|---:|---|---:|---:|---:|---:|"]
        for r in rows:
            d = r["dev"]
            out.append(f"| {r['modes']} | {r['basis']} | {d['theta1']:.3g} | {d['theta2']:.3g} | {d['tip1_v']:.3g} "
                       f"| {d['tip2_v']:.3g} |")
        out.append("")
    rows = results.get("tip_mass", [])
    if rows:
        out += ["## Clamped beam with a tip mass (largest relative error of the first two frequencies)", "",
                "| mu | modes | " + " | ".join(BASES) + " |", "|---:|---:|" + "---:|" * len(BASES)]
        keyed = {(r["mu"], r["modes"], r["basis"]): max(map(abs, r["error"])) for r in rows}
        for mu in sorted({r["mu"] for r in rows}):
            for modes in sorted({r["modes"] for r in rows}):
                cells = [f"{keyed[(mu, modes, b)]:.1e}" if (mu, modes, b) in keyed else "" for b in BASES]
                out.append(f"| {mu:g} | {modes} | " + " | ".join(cells) + " |")
        out.append("")
    rows = results.get("korayem", [])
    if rows:
        ref = results["meta"].get("korayem_reference_modes", KORAYEM_REFERENCE)
        out += [f"## Korayem arm, 3 s manoeuvre (largest deviation from its {ref}-mode "
                f"{BASES[0]} solution, % of each peak)", "",
                "| modes | basis | upper tip v | upper tip w | forearm tip v | forearm tip w | build (s) |",
                "|---:|---|---:|---:|---:|---:|---:|"]
        for r in rows:
            d = r["dev"]
            out.append(f"| {r['modes']} | {r['basis']} | " + " | ".join(f"{d[k]:.3g}" for k in KORAYEM_OUTPUTS)
                       + f" | {r['build_seconds']:.0f} |")
        out.append("")
    return "\n".join(out)


CASES = ("chain", "tip_mass", "korayem")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES),
                        help="which cases to run (default: all); the others keep their stored results")
    parser.add_argument("--quick", action="store_true", help="the chain and the tip mass only; write nothing")
    parser.add_argument("--korayem-reference", type=int, default=KORAYEM_REFERENCE, metavar="N",
                        help=f"modes of Korayem's reference solution (default {KORAYEM_REFERENCE})")
    args = parser.parse_args(argv)
    cases = ["chain", "tip_mass"] if args.quick else args.cases
    t0 = time.perf_counter()
    stored = RESULTS / "convergence.json"
    results = json.loads(stored.read_text()) if stored.exists() and not args.quick else {}
    results.setdefault("meta", {}).update(bases=BASES, modes=MODES)
    if "chain" in cases:
        results["chain"] = chain()
    if "tip_mass" in cases:
        results["tip_mass"] = tip_mass()
    if "korayem" in cases:
        ref = args.korayem_reference
        results["korayem"], results["meta"]["korayem_peaks"] = korayem(
            tuple(m for m in KORAYEM_MODES if m < ref), reference=ref)
        results["meta"]["korayem_reference_modes"] = ref
    results["meta"]["wall_seconds"] = time.perf_counter() - t0
    text = markdown(results)
    print(text)
    if not args.quick:
        RESULTS.mkdir(parents=True, exist_ok=True)
        stored.write_text(json.dumps(results, indent=1))
        (RESULTS / "convergence.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
