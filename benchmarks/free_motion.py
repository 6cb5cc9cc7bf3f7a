"""appell's flexible beams in free motion against geometrically exact references: a free hub, a free
two-link chain and the backbone of a cantilever's first mode.

    python -m benchmarks.free_motion            # every family, form and mode count: 11 min from an empty cache
    python -m benchmarks.free_motion --quick    # consistent, 6 modes: 5 min; prints the tables, writes nothing

(Wall times on this project's 2-core machine, shared with other jobs: load
about 4. The 6-mode consistent builds dominate: about a minute for the hub
and for the clamped strip, two for the chain.)

The references are stored next to the scripts that produced them
(:mod:`benchmarks.reference.free_hub`, :mod:`benchmarks.reference.free_chain`,
:mod:`benchmarks.reference.backbone`: Exudyn's ANCF cables, converged in mesh
and step), so this runs without Exudyn. For every stiffening form
(:data:`FORMS`: ``"consistent"``, the default, ``"second-order"``,
``"exact-map"`` and none) and number of modes per plane (:data:`MODES`),
appell simulates each case (dopri5 in C, rtol 1e-10) and reports

* the free hub (:func:`free_hub_spec`; every stored ``free_hub_<case>.json``,
  picked up by glob): the largest deviation over time of the hub angle
  ``theta`` and the in-plane tip deflection ``tip_v`` (hub frame), in % of the
  reference's peak;
* the free chain (:func:`free_chain_spec`; ``free_chain_linear.json`` and
  ``free_chain_large.json``): the same for ``theta1``, ``theta2``,
  ``tip1_v`` and ``tip2_v``;
* the backbone (:func:`backbone_spec`; ``backbone.json``): appell's
  first-mode frequency shift ``(omega(A) - omega_L) / omega_L`` in free
  vibration from the first mode at tip amplitude ``A``, its frequency measured
  as the reference measures it (zero crossings of the first modal coordinate
  over five periods, cubic interpolation, a line fit), ``omega_L`` from
  appell's own linearisation; as a ratio to Exudyn's shift.

Models (exactly the references' cases):

* free hub: one Euler–Bernoulli link on a free revolute joint whose rigid
  transmission (gear ratio 1) carries the hub's rotary inertia ``J_h`` (the
  hub is a pure rotary inertia on the joint, as in the reference), driven by
  the torque ``tau0 sin^2(pi t / T_p)`` (a cubic-spline ``table`` profile,
  :data:`PULSE_SAMPLES` points over the pulse: 2e-11 of ``tau0`` off sin^2,
  zero after);
* free chain: the same hub and pulse on link 1 (``L1 = 0.8`` m), the 0.05 kg
  elbow point mass as link 1's payload (no inertia), link 2 (``L2 = 0.6`` m) on
  a free revolute joint at link 1's deformed tip frame;
* backbone: the cantilever of :func:`benchmarks.stiffening.spinup_spec` (same
  name and topology, so the spin-up comparison's compiled model serves) with
  its hub held at 0 (a cycloid of zero travel: clamped exactly), started at
  rest from ``v1 = A / phi_1(1)``, every other modal coordinate zero (the
  reference's initial shape: the first mode laid onto the inextensible curve,
  which is what appell's map does with it).

(The hub as a rigid link with zero mass and body inertia ``Izz = J_h`` ahead of
the beam on a ``"fixed"`` joint gives the same histories to 1e-14; the
transmission keeps the model one link.)

No gravity; no rotary inertia of the sections (Exudyn's ``Cable2D`` has none);
both bending planes get the same modes (``Iy = Iz``): the out-of-plane ones
stay at rest. Sign conventions are the references' (counter-clockwise about
z positive, ``v`` on the counter-clockwise side of the link's axis); the
chain's ``theta2`` is the elbow angle relative to link 1's deformed tip
frame, which appell turns by the tip slope ``v'(L)`` where the reference
takes the tangent angle ``asin v'(L)``: compared as stored, the difference
(``v'^3 / 6``, 0.02 % of the peak at 5 % deflection) is reported as
``theta2_frame_pct``.

Independent checks without appell (:func:`independent_checks`): the linear
chain by finite elements (:func:`chain_linear_fe`: the case definition and the
reference agree to 0.03 %), and the one-mode backbone with the consistent
form's kinetic energy and its curvature energy to 4th or to 6th order
(:func:`one_mode_shift`).

Writes ``benchmarks/results/free_motion.json`` and ``.md`` and
``docs/free_motion_validation.png``. ``tests/test_free_motion.py`` checks the
same comparisons against the same stored references.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np


ROOT = Path(__file__).resolve().parents[1]
REFERENCES = ROOT / "benchmarks" / "reference"
RESULTS = ROOT / "benchmarks" / "results"
FIGURE = ROOT / "docs" / "free_motion_validation.png"

#: stiffening forms compared (the first is the default)
FORMS = ("consistent", "second-order", "exact-map", False)
#: modes per bending plane
MODES = (2, 4, 6)
RTOL, ATOL = 1e-10, 1e-12
#: points of the torque table over the pulse (spacing pulse / (PULSE_SAMPLES - 1))
PULSE_SAMPLES = 1001
#: chain cases
CHAINS = ("linear", "large")
#: outputs compared
HUB_OUTPUTS = ("theta", "tip_v")
CHAIN_OUTPUTS = ("theta1", "theta2", "tip1_v", "tip2_v")
#: output spacing of the backbone runs (s): the reference records every step of 5e-4 s
BACKBONE_SPACING = 5e-4


def form_name(form) -> str:
    """``"consistent"``, ..., ``"none"`` for ``False``."""
    return "none" if form is False else str(form)


def _tag(form, modes: int) -> str:
    return f"{form_name(form).replace('-', '_')}_{modes}"


# --------------------------------------------------------------------------
# References
# --------------------------------------------------------------------------


def free_hub_cases() -> list[str]:
    """The stored free-hub cases (``free_hub_<case>.json``), in the order of the reference script where known."""
    found = sorted(p.name[len("free_hub_"):-len(".json")] for p in REFERENCES.glob("free_hub_*.json"))
    order = ("d0p5_h10", "d0p5_h1", "d0p5_h0p1", "d5_h10", "d5_h1", "d5_h0p1", "d7_h10", "d7_h1", "d7_h0p1")
    return [c for c in order if c in found] + [c for c in found if c not in order]


def free_hub_reference(case: str) -> dict:
    return json.loads((REFERENCES / f"free_hub_{case}.json").read_text())


def free_chain_reference(case: str) -> dict:
    return json.loads((REFERENCES / f"free_chain_{case}.json").read_text())


def backbone_reference() -> dict:
    return json.loads((REFERENCES / "backbone.json").read_text())


# --------------------------------------------------------------------------
# Specs
# --------------------------------------------------------------------------


def pulse_table(tau0: float, pulse: float, samples: int = PULSE_SAMPLES) -> dict:
    """``tau0 sin^2(pi t / pulse)`` on ``[0, pulse]`` as a ``table`` profile (held at 0 after)."""
    t = np.linspace(0.0, pulse, samples)
    values = tau0 * np.sin(np.pi * t / pulse) ** 2
    values[0] = values[-1] = 0.0
    return {"profile": "table", "t": t.tolist(), "values": values.tolist()}


def _flexible(name, length, case, modes, form, joint="R", **extra):
    return {"name": name, "joint": joint, "length": length, "front_length": length, "beam": "euler-bernoulli",
            "modes": modes, "tail": "none", "rotary_inertia": False, "stiffening": form,
            "material": {"density": case["density"], "youngs_modulus": case["youngs_modulus"]},
            "section": {"area": case["area"], "Iy": case["second_moment"], "Iz": case["second_moment"]}, **extra}


def free_hub_spec(case: dict, modes: int, form):
    """The strip on a free hub of a free-hub reference (its ``meta.case``): the hub's rotary inertia on the
    joint (a rigid transmission of gear ratio 1), the torque pulse as the joint's input."""
    import appell

    return appell.Spec.from_dict({
        "name": f"free_hub_{_tag(form, modes)}", "gravity": [0.0, 0.0, 0.0],
        "link": [_flexible(
            "beam", case["length"], case, modes, form,
            revolute={"mode": "free", "initial": 0.0, "initial_rate": 0.0,
                      "torque": pulse_table(case["tau0"], case["pulse"])},
            transmission={"revolute": {"rotor_inertia": case["hub_inertia"], "gear_ratio": 1.0}})],
    })


def free_chain_spec(case: dict, modes: int, form):
    """The free two-link chain of a chain reference (its ``meta.case``): hub inertia on joint 1 (rigid
    transmission), the elbow point mass as link 1's payload, link 2 on a free revolute joint at link 1's tip."""
    import appell

    return appell.Spec.from_dict({
        "name": f"free_chain_{_tag(form, modes)}", "gravity": [0.0, 0.0, 0.0],
        "link": [
            _flexible("link1", case["length_1"], case, modes, form,
                      revolute={"mode": "free", "initial": 0.0, "initial_rate": 0.0,
                                "torque": pulse_table(case["tau0"], case["pulse"])},
                      transmission={"revolute": {"rotor_inertia": case["hub_inertia"], "gear_ratio": 1.0}},
                      payload={"mass": case["elbow_mass"], "inertia": [case["elbow_inertia"]] * 3}),
            _flexible("link2", case["length_2"], case, modes, form,
                      revolute={"mode": "free", "initial": 0.0, "initial_rate": 0.0}),
        ],
    })


def backbone_spec(case: dict, modes: int, form):
    """The clamped-free strip of the backbone reference (its ``meta.case``): the spin-up cantilever of
    :func:`benchmarks.stiffening.spinup_spec` with its hub held at 0 (a cycloid of zero travel)."""
    import appell

    return appell.Spec.from_dict({
        "name": f"spinup_{_tag(form, modes)}", "gravity": [0.0, 0.0, 0.0],  # spinup_spec's name and topology
        "link": [_flexible("beam", case["length"], case, modes, form,
                           revolute={"mode": "prescribed", "profile": "cycloidal", "start": 0.0, "travel": 0.0,
                                     "duration": 1.0})],
    })


# --------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------


def deviation(a, b, peak) -> float:
    """``max_t |a - b|`` in % of ``peak``."""
    return float(100.0 * np.max(np.abs(np.asarray(a) - np.asarray(b))) / peak)


def _simulate(model, t, x0=None):
    import appell

    return appell.simulate(model, (0.0, float(t[-1])), x0=x0, t_eval=t, method="dopri5", rtol=RTOL, atol=ATOL)


def run_free_hub(model, ref: dict) -> dict:
    """appell's hub angle and tip deflection on the reference's time grid, their deviations in % of the peaks."""
    r = ref["reference"]
    t = np.asarray(r["t"])
    res = _simulate(model, t)
    ours = {"theta": res["beam.q"], "tip_v": res.points()["beam.tip_v"]}
    out = {"t": t, "dev": {}, "peak": {}, "stats": dict(res.stats)}
    for key in HUB_OUTPUTS:
        y_ref = np.asarray(r[key])
        peak = float(np.max(np.abs(y_ref)))
        out[key] = np.asarray(ours[key])
        out["peak"][key] = peak
        out["dev"][key] = deviation(ours[key], y_ref, peak)
    return out


def run_free_chain(model, ref: dict) -> dict:
    """appell's joint angles and tip deflections on the reference's grid, their deviations in % of the peaks;
    ``theta2_frame_pct``: the largest ``asin v1'(L) - v1'(L)`` (the two tip-frame conventions) in % of the
    ``theta2`` peak."""
    r = ref["reference"]
    t = np.asarray(r["t"])
    res = _simulate(model, t)
    pts = res.points()
    ours = {"theta1": res["link1.q"], "theta2": res["link2.q"], "tip1_v": pts["link1.tip_v"],
            "tip2_v": pts["link2.tip_v"]}
    out = {"t": t, "dev": {}, "peak": {}, "stats": dict(res.stats)}
    for key in CHAIN_OUTPUTS:
        y_ref = np.asarray(r[key])
        peak = float(np.max(np.abs(y_ref)))
        out[key] = np.asarray(ours[key])
        out["peak"][key] = peak
        out["dev"][key] = deviation(ours[key], y_ref, peak)
    slope = tip_slope(model, res, "link1")
    out["theta2_frame_pct"] = float(100.0 * np.max(np.abs(np.arcsin(slope) - slope)) / out["peak"]["theta2"])
    return out


def tip_slope(model, res, link: str) -> np.ndarray:
    """``v'(L)`` of ``link`` along a run (the angle appell turns its tip frame by): the modal coordinates
    times the basis slopes ``phi_j'(1) / L`` (:func:`appell.shapes.section_shapes`)."""
    from appell.shapes import section_shapes

    spec = next(k for k in model.spec.links if k.name == link)
    shapes = section_shapes(model.spec, spec)
    return sum(res[f"{link}.v{j}"] * float(shapes("phi", j, 1, 1.0)) for j in range(1, spec.modes + 1)) / spec.front_length


def modal_tip_values(model, link: str, modes: int) -> np.ndarray:
    """``tip_v`` per unit modal coordinate ``<link>.v1 .. v<modes>`` (appell's mode scaling), at rest."""
    x = np.zeros(len(model.x_names))
    out = []
    for j in range(1, modes + 1):
        x[:] = 0.0
        x[model.x_names.index(f"{link}.v{j}")] = 1e-6
        out.append(model.points(0.0, x)[f"{link}.tip_v"] / 1e-6)
    return np.array(out)


def linear_frequencies(model, h: float = 1e-7, in_plane: bool = False) -> np.ndarray:
    """Natural frequencies (rad/s) of ``model`` at rest from central differences of its rhs (no derivative
    build): the square roots of the eigenvalues of ``-d qdd / dq`` at ``x = 0``, sorted (rigid modes 0);
    ``in_plane``: over the joint and ``v`` coordinates only (the planes decouple at rest)."""
    nq = len(model.q_names)
    keep = [k for k, name in enumerate(model.q_names) if not (in_plane and ".w" in name)]
    x0 = np.zeros(2 * nq)
    A = np.empty((len(keep), len(keep)))
    for col, k in enumerate(keep):
        dx = np.zeros(2 * nq)
        dx[k] = h
        A[:, col] = ((model.rhs(0.0, x0 + dx)[nq:] - model.rhs(0.0, x0 - dx)[nq:]) / (2 * h))[keep]
    return np.sort(np.sqrt(np.abs(np.linalg.eigvals(-A).real)))


def run_backbone(model, ref: dict) -> dict:
    """appell's first-mode frequency at every stored amplitude (free vibration from ``v1 = A / phi_1(1)``),
    measured from ``beam.v1`` as the reference measures its ``q1``; the shift against appell's linear
    frequency and its ratio to Exudyn's shift."""
    from benchmarks.reference.backbone import frequency

    case = ref["meta"]["case"]
    t = np.arange(0.0, case["t_end"] + 0.5 * BACKBONE_SPACING, BACKBONE_SPACING)
    omega_l = float(linear_frequencies(model)[0])
    tip1 = float(modal_tip_values(model, "beam", 1)[0])
    index = model.x_names.index("beam.v1")
    points = []
    for p in ref["reference"]["points"]:
        a = p["amplitude"]
        x0 = np.zeros(len(model.x_names))
        x0[index] = a * case["length"] / tip1
        res = _simulate(model, t, x0=x0)
        f = frequency(t, res["beam.v1"])
        shift = f["omega"] / omega_l - 1.0
        points.append({"amplitude": a, "omega": f["omega"], "shift": shift, "reference_shift": p["shift"],
                       "reference_uncertainty": p["shift_uncertainty"],
                       "ratio": shift / p["shift"] if a > 0.01 else None,
                       "crossings": f["crossings"], "stderr": f["stderr"], "nfev": res.stats.get("nfev")})
    return {"omega_L": omega_l, "omega_L_reference": case["omega_L"], "points": points,
            "dev": {f"A{p['amplitude']:g}": 100.0 * (p["ratio"] - 1.0) for p in points if p["ratio"] is not None}}


# --------------------------------------------------------------------------
# Independent checks (no appell): the linear chain, the one-mode backbone
# --------------------------------------------------------------------------


def chain_linear_fe(elements: int = 40) -> dict:
    """The linear free chain by Euler–Bernoulli finite elements (cubic Hermite, ``elements`` per link, consistent
    masses): hub inertia on link 1's root slope, the elbow a hinge carrying the point mass, modal superposition
    with the exact response to the sin^2 pulse. Returns its lowest in-plane frequencies (rad/s, the two rigid
    modes left out), its histories on the linear reference's grid and their deviations from that reference in %
    of its peaks: a check of the reference and of the case definition that does not go through appell."""
    from scipy.linalg import eigh

    from benchmarks.reference.free_hub import _pulse_response

    ref = free_chain_reference("linear")
    c, r = ref["meta"]["case"], ref["reference"]
    ei, rho_a = c["youngs_modulus"] * c["second_moment"], c["density"] * c["area"]
    count = [0]

    def new():
        count[0] += 1
        return count[0] - 1

    y1 = [None] + [new() for _ in range(elements)]  # link 1's root is on the hub axis
    s1 = [new() for _ in range(elements + 1)]
    y2 = [y1[-1]] + [new() for _ in range(elements)]  # the hinge: shared deflection, own slopes
    s2 = [new() for _ in range(elements + 1)]
    n = count[0]
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for ys, ss, length in ((y1, s1, c["length_1"]), (y2, s2, c["length_2"])):
        h = length / elements
        k = ei / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                  [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
        m = rho_a * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                        [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
        for e in range(elements):
            dofs = [ys[e], ss[e], ys[e + 1], ss[e + 1]]
            live = [i for i, d in enumerate(dofs) if d is not None]
            index = [dofs[i] for i in live]
            K[np.ix_(index, index)] += k[np.ix_(live, live)]
            M[np.ix_(index, index)] += m[np.ix_(live, live)]
    M[s1[0], s1[0]] += c["hub_inertia"]
    M[y1[-1], y1[-1]] += c["elbow_mass"]
    w2, V = eigh(K, M)
    t = np.asarray(r["t"])
    out = {key: np.zeros_like(t) for key in CHAIN_OUTPUTS}
    for j in range(n):
        omega = math.sqrt(w2[j]) if w2[j] > 1e-3 else 0.0  # the two rigid modes: 0 to round-off
        v = V[:, j]
        q = _pulse_response(t, omega, c["tau0"] * v[s1[0]] / (v @ M @ v), c["pulse"])
        theta1 = v[s1[0]]
        values = {"theta1": theta1, "theta2": v[s2[0]] - v[s1[-1]], "tip1_v": v[y1[-1]] - c["length_1"] * theta1,
                  "tip2_v": v[y2[-1]] - v[y1[-1]] - c["length_2"] * v[s2[0]]}
        for key in CHAIN_OUTPUTS:
            out[key] += q * values[key]
    dev = {key: deviation(out[key], r[key], float(np.max(np.abs(r[key])))) for key in CHAIN_OUTPUTS}
    return {"elements": elements, "omega": [float(math.sqrt(x)) for x in w2[2:6]], "dev": dev, **out}


def one_mode_shift(amplitude: float, curvature_order: int = 4, quadrature: int = 64) -> float:
    """Frequency shift of the one-mode inextensible cantilever (first clamped-free mode, tip amplitude
    ``amplitude`` of ``L``) whose kinetic energy keeps the foreshortening ``u = u2 + u4`` exactly
    (``u2 = -1/2 int v'^2``, ``u4 = -1/8 int v'^4``: the map of ``stiffening = "consistent"``) and whose
    curvature energy ``1/2 EI int v''^2 (1 + v'^2 + v'^4 + ...)`` stops at order ``curvature_order`` (4: the
    consistent form's; 6: consistent with that kinetic energy at sixth order). Exact period of the one-degree
    Lagrangian ``1/2 m(q) q'^2 - V(q)`` by quadrature. Explains the consistent form's backbone: with order 4 it
    falls off Exudyn's shift as appell's does; with order 6 it follows it."""
    from benchmarks.reference.backbone import mode_shape

    g, w = np.polynomial.legendre.leggauss(200)
    xi, w = 0.5 * (g + 1.0), 0.5 * w
    phi, slope, curv = mode_shape(xi), mode_shape(xi, 1), mode_shape(xi, 2)
    gs, ws = np.polynomial.legendre.leggauss(60)
    inner = [(x * 0.5 * (gs + 1.0), x * 0.5 * ws) for x in xi]
    q2 = np.array([np.sum(wx * mode_shape(xx, 1) ** 2) for xx, wx in inner])  # int_0^xi phi'^2
    q4 = np.array([np.sum(wx * mode_shape(xx, 1) ** 4) for xx, wx in inner])
    m0, k0 = float(np.sum(w * phi**2)), float(np.sum(w * curv**2))
    def potential(q):
        stretch = sum((q * q * slope**2) ** k for k in range(curvature_order // 2))  # 1 + v'^2 + v'^4 ...
        return 0.5 * q * q * float(np.sum(w * curv**2 * stretch))

    def mass(q):
        return m0 + float(np.sum(w * (q * q2 + 0.5 * q**3 * q4) ** 2))

    gp, wp = np.polynomial.legendre.leggauss(quadrature)
    angle, weight = 0.25 * math.pi * (gp + 1.0), 0.25 * math.pi * wp
    top = potential(amplitude)
    period = 4.0 * sum(wt * amplitude * math.cos(f) * math.sqrt(mass(amplitude * math.sin(f))
                                                                 / (2.0 * (top - potential(amplitude * math.sin(f)))))
                       for f, wt in zip(angle, weight))
    return 2.0 * math.pi / period / math.sqrt(k0 / m0) - 1.0


# --------------------------------------------------------------------------
# Every case, form and mode count
# --------------------------------------------------------------------------


def _failure(err) -> dict:
    """A run that could not go on (a second-order mass matrix that lost its positive definiteness)."""
    return {"failed": f"{type(err).__name__}: {str(err).splitlines()[0][:300]}", "failed_at": getattr(err, "t", None)}


def compare(forms=FORMS, modes=MODES, families=("free_hub", "free_chain", "backbone"), progress=print) -> dict:
    """Every family x case x form x modes: build (cached), simulate, deviations. Returns rows and histories."""
    import appell
    from appell.models import Model

    rows, runs = [], {}

    def record(family, case, form, n, out, build_s, run_s):
        row = {"family": family, "case": case, "stiffening": form_name(form), "modes": n,
               "build_s": build_s, "run_s": run_s}
        if "failed" in out:
            row.update(out)
        elif family == "backbone":
            row.update({"omega_L": out["omega_L"], "points": out["points"]})
        else:
            row["deviation_pct"] = out["dev"]
            row["peak"] = out["peak"]
            for key in ("theta2_frame_pct", "omega_in_plane"):
                if key in out:
                    row[key] = out[key]
        rows.append(row)
        if progress:
            if "failed" in out:
                text = out["failed"][:160]
            elif family == "backbone":
                text = ", ".join(f"{p['amplitude']:g}: {p['ratio']:.4f}" for p in out["points"] if p["ratio"])
                text = f"omega_L {out['omega_L']:.6f}; shift / Exudyn's {text}"
            else:
                text = ", ".join(f"{k} {v:.3f} %" for k, v in out["dev"].items())
            progress(f"  {family:10s} {case:9s} {form_name(form):12s} {n} modes: {text} (run {run_s:.2f} s)")

    for form in forms:
        for n in modes:
            if "free_hub" in families:
                model, build_s = None, 0.0
                for case in free_hub_cases():
                    ref = free_hub_reference(case)
                    spec = free_hub_spec(ref["meta"]["case"], n, form)
                    start = time.perf_counter()
                    model = appell.build(spec) if model is None else Model(model._c, spec, model.formulation)
                    built = time.perf_counter()
                    build_s += built - start
                    try:
                        out = run_free_hub(model, ref)
                    except (appell.AppellError, FloatingPointError) as err:
                        out = _failure(err)
                    runs["free_hub", case, form_name(form), n] = out
                    record("free_hub", case, form, n, out, built - start, time.perf_counter() - built)
            if "free_chain" in families:
                model = None
                for case in CHAINS:
                    ref = free_chain_reference(case)
                    spec = free_chain_spec(ref["meta"]["case"], n, form)
                    start = time.perf_counter()
                    model = appell.build(spec) if model is None else Model(model._c, spec, model.formulation)
                    built = time.perf_counter()
                    try:
                        out = run_free_chain(model, ref)
                    except (appell.AppellError, FloatingPointError) as err:
                        out = _failure(err)
                    out["omega_in_plane"] = [float(w) for w in linear_frequencies(model, in_plane=True)[2:6]]
                    runs["free_chain", case, form_name(form), n] = out
                    record("free_chain", case, form, n, out, built - start, time.perf_counter() - built)
            if "backbone" in families:
                ref = backbone_reference()
                start = time.perf_counter()
                model = appell.build(backbone_spec(ref["meta"]["case"], n, form))
                built = time.perf_counter()
                try:
                    out = run_backbone(model, ref)
                except (appell.AppellError, FloatingPointError) as err:
                    out = _failure(err)
                runs["backbone", "backbone", form_name(form), n] = out
                record("backbone", "backbone", form, n, out, built - start, time.perf_counter() - built)
    return {"rows": rows, "runs": runs}


def reference_errors() -> dict:
    """Each history reference's own error estimate (mesh + step, % of its peak), as its file states it."""
    out = {}
    for case in free_hub_cases():
        conv = free_hub_reference(case)["convergence"]
        out["free_hub", case] = {k: conv[k]["error_estimate_pct"] for k in HUB_OUTPUTS}
    for case in CHAINS:
        out["free_chain", case] = dict(free_chain_reference(case)["reference"]["error_estimate_pct"])
    return out


def _cell(value, fmt="{:.3f}") -> str:
    return "—" if value is None else fmt.format(value)


def markdown(rows: list[dict], errors: dict, forms=FORMS, modes=MODES) -> str:
    """Three tables: the free hub's and the chain's deviations, the backbone's shift ratios."""
    cols = [(form_name(f), n) for f in forms for n in modes]
    head = " | ".join(f"{f} {n}" for f, n in cols)
    by = {(r["family"], r["case"], r["stiffening"], r["modes"]): r for r in rows}

    def cell(family, case, form, n, key):
        r = by.get((family, case, form, n))
        if r is None:
            return ""
        if "failed" in r:
            at = r.get("failed_at")
            return "failed" + ("" if at is None else f" at {at:.3g} s")
        return _cell(r["deviation_pct"][key])

    out = []
    for family, cases, keys, title in (
            ("free_hub", free_hub_cases(), HUB_OUTPUTS,
             "Free hub (1 m strip, hub J_h = 10 / 1 / 0.1 % of the beam's; case d<peak tip_v % of L>_h<J_h %>)"),
            ("free_chain", CHAINS, CHAIN_OUTPUTS, "Free two-link chain (hub torque pulse; linear and 5 % deflection)")):
        out += [f"**{title}**: largest deviation over time, % of the reference's peak.", "",
                f"| case | output | reference error % | {head} |", "|---|---|---:|" + "---:|" * len(cols)]
        for case in cases:
            for key in keys:
                err = errors.get((family, case), {}).get(key)
                cells = " | ".join(cell(family, case, f, n, key) for f, n in cols)
                out.append(f"| {case} | {key} | {_cell(err, '{:.2g}')} | {cells} |")
        out.append("")
    ref = backbone_reference()["reference"]["points"]
    out += ["**Backbone** (clamped-free strip, free vibration from the first mode at tip amplitude A): appell's "
            "first-mode frequency shift (omega(A) - omega_L) / omega_L over Exudyn's (1 = agreement).", "",
            f"| A / L | Exudyn shift | uncertainty | {head} |", "|---:|---:|---:|" + "---:|" * len(cols)]
    for k, p in enumerate(ref):
        cells = []
        for f, n in cols:
            r = by.get(("backbone", "backbone", f, n))
            if r is None:
                cells.append("")
            elif "failed" in r:
                cells.append("failed")
            elif p["amplitude"] > 0.01:
                cells.append(_cell(r["points"][k]["ratio"], "{:.4f}"))
            else:  # the linear check: appell's shift itself, against Exudyn's 1.9e-8
                cells.append(_cell(r["points"][k]["shift"], "{:.1e}"))
        out.append(f"| {p['amplitude']:g} | {p['shift']:.4e} | {p['shift_uncertainty']:.1e} | "
                   + " | ".join(cells) + " |")
    return "\n".join(out)


def independent_checks() -> dict:
    """:func:`chain_linear_fe` (frequencies, deviations from the linear reference) and :func:`one_mode_shift`
    with the curvature energy to fourth and to sixth order at every stored backbone amplitude."""
    fe = chain_linear_fe()
    points = backbone_reference()["reference"]["points"]
    return {"chain_linear_fe": {k: fe[k] for k in ("elements", "omega", "dev")},
            "one_mode_backbone": [{"amplitude": p["amplitude"], "exudyn_shift": p["shift"],
                                   "curvature_4": one_mode_shift(p["amplitude"], 4),
                                   "curvature_6": one_mode_shift(p["amplitude"], 6)}
                                  for p in points if p["amplitude"] > 0.01]}


def checks_markdown(checks: dict, rows: list[dict]) -> str:
    """The independent checks, with appell's in-plane chain frequencies beside the finite elements'."""
    fe = checks["chain_linear_fe"]
    out = [f"**Linear chain without appell** ({fe['elements']} Euler–Bernoulli elements per link): deviation "
           "from the linear reference " + ", ".join(f"{k} {v:.3f} %" for k, v in fe["dev"].items())
           + ". Lowest in-plane frequencies (rad/s): finite elements "
           + ", ".join(f"{w:.3f}" for w in fe["omega"]) + "; appell (consistent) "
           + "; ".join(f"{r['modes']} modes " + ", ".join(f"{w:.3f}" for w in r["omega_in_plane"])
                       for r in rows if r["family"] == "free_chain" and r["case"] == "linear"
                       and r["stiffening"] == "consistent" and "omega_in_plane" in r) + ".", "",
           "**One-mode backbone** (kinetic energy exact in the foreshortening u2 + u4, as the consistent form "
           "has it), shift over Exudyn's: curvature energy to 4th order (the consistent form's) and to 6th.", "",
           "| A / L | curvature to 4th order | to 6th order |", "|---:|---:|---:|"]
    for p in checks["one_mode_backbone"]:
        out.append(f"| {p['amplitude']:g} | {p['curvature_4'] / p['exudyn_shift']:.4f} | "
                   f"{p['curvature_6'] / p['exudyn_shift']:.4f} |")
    return "\n".join(out)


def plot(runs: dict, path: Path = FIGURE, modes=MODES) -> None:
    """Columns: the free hub's theta and tip_v (the lightest hub at 7 %), the chain's tip1_v and tip2_v (5 %):
    the reference and appell (consistent, most modes) on top, deviations in % of the peak below; the
    backbone's shifts (top) and their ratios to Exudyn's (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hub_case = next((c for c in ("d7_h0p1", "d5_h0p1") if c in free_hub_cases()), free_hub_cases()[-1])
    panels = [("free_hub", hub_case, "theta"), ("free_hub", hub_case, "tip_v"),
              ("free_chain", "large", "tip1_v"), ("free_chain", "large", "tip2_v")]
    fig, axes = plt.subplots(2, len(panels) + 1, figsize=(3.3 * (len(panels) + 1), 5.8))
    top_n = modes[-1]
    styles = {("consistent", n): s for n, s in zip(modes, ("C0:", "C1-.", "C3-")) if n > 2 or len(modes) == 1}
    for col, (family, case, key) in enumerate(panels):
        ref = free_hub_reference(case) if family == "free_hub" else free_chain_reference(case)
        t, y_ref = np.asarray(ref["reference"]["t"]), np.asarray(ref["reference"][key])
        peak = float(np.max(np.abs(y_ref)))
        top, bottom = axes[0, col], axes[1, col]
        top.plot(t, y_ref, "k-", lw=2.2, label="Exudyn ANCF (reference)")
        best = runs.get((family, case, "consistent", top_n))
        if best and "failed" not in best:
            top.plot(t, best[key], "C3--", lw=1.2, label=f"appell, consistent, {top_n} modes")
        top.set_title(f"{family.replace('_', ' ')} {case}: {key}", fontsize=9)
        for (form, n), style in styles.items():
            r = runs.get((family, case, form, n))
            if r and "failed" not in r:
                bottom.plot(t, 100 * (r[key] - y_ref) / peak, style, lw=1, label=f"{form}, {n}")
        for form, color in (("second-order", "C2"), ("exact-map", "0.5")):
            r = runs.get((family, case, form, top_n))
            if r and "failed" not in r:
                bottom.plot(t, 100 * (r[key] - y_ref) / peak, color=color, lw=0.8, label=f"{form}, {top_n}")
        bottom.set_xlabel("t (s)")
        top.grid(alpha=0.3)
        bottom.grid(alpha=0.3)
    top, bottom = axes[0, -1], axes[1, -1]
    bb = backbone_reference()
    pts = [p for p in bb["reference"]["points"] if p["amplitude"] > 0.01]
    a = np.array([p["amplitude"] for p in pts])
    exudyn = np.array([p["shift"] for p in pts])
    top.plot(100 * a, 1e4 * exudyn, "ko-", lw=2, label="Exudyn ANCF")
    top.plot(100 * a, 1e4 * np.array([p["galerkin_c_a2"] for p in pts]), "k:", lw=1, label="c (A/L)^2 (Galerkin)")
    one = [one_mode_shift(x) for x in a]
    top.plot(100 * a, 1e4 * np.array(one), "C0:", lw=1, label="one mode, T exact in u2 + u4, V to 4th order")
    bottom.plot(100 * a, np.array(one) / exudyn, "C0:", lw=1, label="one mode (as above)")
    for n, marker in zip(modes, ("C3:", "C3-.", "C3s-")):
        r = runs.get(("backbone", "backbone", "consistent", n))
        if not r or "failed" in r:
            continue
        big = [p for p in r["points"] if p["amplitude"] > 0.01]
        if n == modes[-1]:
            top.plot(100 * a, 1e4 * np.array([p["shift"] for p in big]), marker, lw=1, ms=4, label=f"consistent, {n}")
        bottom.plot(100 * a, [p["ratio"] for p in big], marker, lw=1, ms=4, label=f"consistent, {n}")
    bottom.axhspan(0.9, 1.1, color="C2", alpha=0.15, lw=0, label="target: within 10 %")
    notes = []
    for form in ("second-order", "exact-map", "none"):
        r = runs.get(("backbone", "backbone", form, modes[-1]))
        if r and "failed" not in r:
            ratios = [p["ratio"] for p in r["points"] if p["ratio"] is not None]
            notes.append(f"{form}: {min(ratios):.3g} .. {max(ratios):.3g}")
    if notes:
        bottom.text(0.03, 0.04, "off scale (ratio, %d modes):\n" % modes[-1] + "\n".join(notes),
                    transform=bottom.transAxes, fontsize=6, va="bottom")
    bottom.set_ylim(0.5, 1.15)
    top.set_title("backbone: first-mode frequency shift", fontsize=9)
    top.set_ylabel("shift x 1e4")
    bottom.set_ylabel("appell shift / Exudyn shift")
    bottom.set_xlabel("tip amplitude (% of L)")
    top.grid(alpha=0.3)
    bottom.grid(alpha=0.3)
    top.legend(fontsize=6, loc="best")
    bottom.legend(fontsize=6, loc="lower left", bbox_to_anchor=(0.0, 0.25))
    axes[0, 0].set_ylabel("reference and appell")
    axes[1, 0].set_ylabel("appell - reference (% of peak)")
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[1, 0].legend(fontsize=6, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="the consistent form at 6 modes only; prints the tables, writes no file")
    args = parser.parse_args(argv)
    forms, modes = (("consistent",), (6,)) if args.quick else (FORMS, MODES)
    print("appell's flexible beams in free motion against the stored geometrically exact references")
    start = time.perf_counter()
    result = compare(forms, modes)
    errors = reference_errors()
    checks = independent_checks()
    table = markdown(result["rows"], errors, forms, modes) + "\n\n" + checks_markdown(checks, result["rows"])
    print()
    print(table)
    if args.quick:
        print(f"({time.perf_counter() - start:.0f} s; --quick writes no file)")
        return
    RESULTS.mkdir(parents=True, exist_ok=True)
    json_errors = {f"{family}/{case}": v for (family, case), v in errors.items()}
    (RESULTS / "free_motion.json").write_text(json.dumps(
        {"rows": result["rows"], "reference_errors": json_errors, "forms": [form_name(f) for f in forms],
         "modes": list(modes), "rtol": RTOL, "atol": ATOL, "independent_checks": checks,
         "wall_s": time.perf_counter() - start}, indent=1))
    (RESULTS / "free_motion.md").write_text(
        "appell against the stored geometrically exact references in free motion "
        "(`python -m benchmarks.free_motion`" + (" --quick" if args.quick else "") + ").\n\n" + table + "\n")
    plot(result["runs"], modes=modes)
    print(f"wrote {RESULTS / 'free_motion.md'} and {FIGURE} ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
