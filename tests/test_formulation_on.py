"""The O(N) forward dynamics (``formulation="gibbs-appell-on"``) against the default's ``M^-1 f``.

The new formulation emits ``q_ddot`` by the articulated recursion of
:mod:`appell.codegen.gibbs_appell_on`; the default solves ``M q_ddot = f``.
Both are lambdified (no compilation) at random states, prescribed motions,
inputs and physical parameters: the O(N) accelerations must equal
``solve(M, f)`` of the default formulation's mass matrix and forcing (derived
separately by ``derive(spec, "gibbs-appell")``) to 1e-12 relative, or, where ``M`` is ill-conditioned (flexible
links: stiff, light modes), to the accuracy any solve can reach, ``100 eps
cond(M)``; and both must be backward stable (residual ``|M a - f|`` at
round-off). Every pivot of the condensations is positive (``M`` is positive
definite). Topologies: rigid chains R, P, RP, fixed joints, payloads, massless
links, prescribed and locked coordinates, tip loads and constant offsets,
flexible transmissions and every joint law; Euler–Bernoulli and Timoshenko
links with rigid, flexible and no tails, sliding, rotary inertia, stiffening
(``consistent`` and ``exact-map``), a rigid link on a deformed tip. One rigid
and (slow) one flexible model are compiled: compiled rhs == default's,
analytic Jacobian == central differences of the O(N) rhs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import central, chain_spec, random_params, random_state, rel_err
from test_formulations import (FLEXIBLE, PRESCRIBED, RIGID, flexible_spec, motor_spec, random_motion,
                               random_param_vector)

import appell
from appell.errors import AppellError

TOL = 1e-12
EPS = np.finfo(float).eps
WORST = {}  # name -> (worst relative difference, worst allowed, worst backward residual)


def compare_on(spec, seed, draws=3):
    """Largest relative difference of the O(N) accelerations from ``solve(M, f)`` over random draws."""
    from appell.codegen import derive

    spec = spec.validate()
    eom, default = derive(spec, "gibbs-appell-on"), derive(spec, "gibbs-appell")
    assert eom.formulation == "gibbs-appell-on" and eom.accelerations is not None and eom.mass_matrix is None
    assert eom.param_names == default.param_names and eom.layout.q_names == default.layout.q_names
    fn, ref_fn = eom.lambdify(), default.lambdify()
    assert fn["mass_matrix"] is None and fn["forcing"] is None
    rng = np.random.default_rng(seed)
    nq = len(eom.layout.q_names)
    worst = (0.0, 0.0, 0.0)
    for _ in range(draws):
        p = random_param_vector(rng, spec, eom)
        q, qd, _, pr = random_motion(rng, eom.layout)
        u = list(rng.normal(size=nq))
        M = np.array(ref_fn["mass_matrix"](q, pr, p), dtype=float).reshape(nq, nq)
        f = np.array(ref_fn["forcing"](q, qd, pr, p, u), dtype=float)
        a = np.array(fn["accelerations"](q, qd, pr, p, u), dtype=float)
        pivots = np.array(fn["pivots"](q, qd, pr, p, u), dtype=float)
        assert np.all(np.isfinite(a)) and np.all(pivots > 0), (spec.name, a, pivots)
        ref = np.linalg.solve(M, f)
        err = rel_err(a, ref)
        allowed = max(TOL, 100 * EPS * np.linalg.cond(M))
        residual = np.linalg.norm(M @ a - f) / (np.linalg.norm(M) * np.linalg.norm(a) + np.linalg.norm(f))
        assert err < allowed, (spec.name, err, allowed)
        assert residual < 1e-14, (spec.name, residual)
        worst = tuple(max(w, v) for w, v in zip(worst, (err, allowed, residual)))
    WORST[spec.name] = worst
    return worst


# -- rigid ------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", sorted(RIGID))
def test_rigid_chains_agree(which):
    err, _, _ = compare_on(chain_spec(RIGID[which], name=f"on_{which}"), seed=sum(map(ord, which)))
    assert err < TOL  # well conditioned: the plain bound


def test_fixed_joints_and_massless_links_agree():
    links = []
    for i, joint in enumerate(("RP", "fixed", "R", "fixed", "P")):
        link = {"name": f"l{i}", "joint": joint, "front_length": 0.3}
        if i in (1, 2):
            link["body"] = {"mass": 1.0, "com": [0.1, 0.0, 0.0], "inertia": [0.02, 0.02, 0.02, 0.0, 0.0, 0.0]}
        if i == 4:
            link["payload"] = {"mass": 0.2, "inertia": [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]}
        links.append(link)
    err, _, _ = compare_on(appell.Spec.from_dict({"name": "on_fixed", "link": links}), seed=5)
    assert err < TOL


@pytest.mark.parametrize("which", sorted(k for k in PRESCRIBED if k != "all_prescribed"))
def test_prescribed_and_locked_coordinates_agree(which):
    case = PRESCRIBED[which]
    err, _, _ = compare_on(chain_spec(case["joints"], name=f"on_{which}", coordinates=case["coordinates"]), seed=11)
    assert err < TOL


def test_tip_load_and_constant_offsets_agree():
    spec = chain_spec(["RP", "R", "P"], name="on_loaded")
    spec.links[2].tip_load = appell.TipLoad(force=(1.0, -2.0, 0.5), moment=(0.3, 0.0, -0.4))
    spec.links[1].offset = appell.Offset(xyz=(0.1, 0.0, 0.2), rpy=(math.pi / 2, 0.0, 0.0), constant=True)
    assert compare_on(spec, seed=7)[0] < TOL


def test_flexible_transmission_and_every_joint_law_agree():
    """Rotor inertias on the coordinate's diagonal, transmission and friction forces in its block; the
    motor coordinate carries its rotor inertia alone."""
    from test_joints import every_law_spec

    assert compare_on(motor_spec(), seed=29)[0] < TOL
    assert compare_on(every_law_spec(), seed=21)[0] < TOL


# -- flexible ---------------------------------------------------------------------------------


@pytest.mark.parametrize("which", sorted(FLEXIBLE))
def test_flexible_link_agrees(which):
    compare_on(flexible_spec(f"on_{which}", **FLEXIBLE[which]), seed=sum(map(ord, which)), draws=2)


@pytest.mark.parametrize("beam", ["euler-bernoulli", "timoshenko"])
def test_rigid_link_on_a_flexible_tip_agrees(beam):
    compare_on(flexible_spec(f"on_hand_{beam[:3]}", beam=beam, hand=True, modes=1), seed=17, draws=2)


def test_exact_map_stiffening_and_a_sliding_flexible_link_with_a_hand_agree():
    compare_on(flexible_spec("on_exact_map", stiffening="exact-map", hand=True), seed=1, draws=2)


def test_second_order_stiffening_is_refused_with_the_way_out():
    from appell.codegen import derive

    spec = flexible_spec("on_second", stiffening="second-order").validate()
    with pytest.raises(AppellError, match=r"second-order.*formulation='gibbs-appell'"):
        derive(spec, "gibbs-appell-on")


# -- compiled -----------------------------------------------------------------------------------

_BUILT = {}


def build_on(spec, jacobian=True):
    key = (appell.models.module_name(spec, "gibbs-appell-on", jacobian))
    if key not in _BUILT:
        _BUILT[key] = appell.build(spec, formulation="gibbs-appell-on", jacobian=jacobian)
    return _BUILT[key]


def test_compiled_rigid_rhs_equals_the_default_and_its_jacobian_central_differences(build_model):
    spec = chain_spec(("RP", "R", "P", "R"), name="on_compiled",
                      coordinates={2: {"prismatic": {"mode": "prescribed", "profile": "sine", "amplitude": 0.2,
                                                     "frequency": 0.5}}}).validate()
    on, ga = build_on(spec), build_model(spec, jacobian=True)
    assert on.formulation == "gibbs-appell-on" and on.q_names == ga.q_names and on.param_names == ga.param_names
    rng = np.random.default_rng(3)
    n = len(on.q_names)
    for _ in range(4):
        p, x, u, t = random_params(rng, ga), random_state(rng, ga), rng.normal(size=n), float(rng.uniform(0, 2))
        assert rel_err(on.rhs(t, x, p, u=u), ga.rhs(t, x, p, u=u)) < TOL
        assert rel_err(on.mass_matrix(t, x, p), ga.mass_matrix(t, x, p)) < 1e-12
        assert rel_err(on.forcing(t, x, p, u=u), ga.forcing(t, x, p, u=u)) < 1e-12
        J = on.jacobian(t, x, p, u=u)
        Jc = central(lambda y: on.rhs(t, y, p, u=u), x)
        assert np.max(np.abs(J - Jc)) / np.max(np.abs(Jc)) < 1e-6
    ops_on, ops_ga = sum(on.ops["rhs"].values()), sum(ga.ops["rhs"].values())
    assert ops_on > 0 and ops_ga > 0


def flexible_state(rng, model, modal=0.01):
    q = [rng.uniform(-math.pi, math.pi) if n.endswith(".q") else rng.uniform(-0.1, 0.1) if n.endswith(".eta")
         else modal * rng.normal() for n in model.q_names]
    return np.concatenate([q, rng.normal(size=len(q))])


@pytest.mark.slow
def test_compiled_flexible_rhs_equals_the_default_and_its_jacobian_central_differences(build_model):
    spec = flexible_spec("on_compiled_flex", hand=True, modes=1).validate()
    on, ga = build_on(spec), build_model(spec, jacobian=True)
    rng = np.random.default_rng(4)
    for _ in range(3):
        x, t = flexible_state(rng, ga), float(rng.uniform(0, 2))
        a, b = on.rhs(t, x), ga.rhs(t, x)
        M = ga.mass_matrix(t, x)
        assert rel_err(a, b) < max(TOL, 100 * EPS * np.linalg.cond(M))
        J = on.jacobian(t, x)
        Jc = central(lambda y: on.rhs(t, y), x, step=1e-7)
        assert np.max(np.abs(J - Jc)) / np.max(np.abs(Jc)) < 1e-6


def test_report_agreement():
    """Prints the worst differences seen above (run with ``-s``)."""
    for name, (err, allowed, residual) in sorted(WORST.items()):
        print(f"O(N) vs M^-1 f {name:>28}: {err:.1e} (allowed {allowed:.0e}), backward residual {residual:.0e}")


# -- the choice ---------------------------------------------------------------------------------


def test_auto_builds_the_formulation_with_fewer_rhs_operations():
    from appell.models import AUTO, choose_formulation, rhs_op_counts

    spec = chain_spec(("RP", "R", "P", "R"), name="on_compiled",
                      coordinates={2: {"prismatic": {"mode": "prescribed", "profile": "sine", "amplitude": 0.2,
                                                     "frequency": 0.5}}}).validate()
    counts = rhs_op_counts(spec)
    assert set(counts) == set(AUTO) and all(isinstance(n, int) and n > 0 for n in counts.values())
    for f in AUTO:  # the counts are those of the compiled models
        model = build_on(spec) if f == "gibbs-appell-on" else appell.build(spec, jacobian=True)
        assert sum(model.ops["rhs"].values()) == counts[f], f
    model = appell.build(spec, formulation="auto")
    assert model.formulation == choose_formulation(spec) == min(AUTO, key=counts.get)


def test_auto_falls_back_to_the_default_where_the_on_formulation_does_not_cover_the_spec():
    from appell.models import choose_formulation, rhs_op_counts

    spec = flexible_spec("on_auto_second", stiffening="second-order", tail="none", joint="R", modes=1,
                         payload=False).validate()
    counts = rhs_op_counts(spec)
    assert counts["gibbs-appell-on"] is None and counts["gibbs-appell"] > 0
    assert choose_formulation(spec) == "gibbs-appell"


def test_info_reports_the_rhs_ops_of_both_formulations(tmp_path):
    import subprocess
    import sys

    link = ('[[link]]\nname = "{}"\njoint = "R"\nfront_length = 0.3\n'
            'body = {{ mass = 1.0, com = [0.1, 0.0, 0.0], inertia = [0.02, 0.02, 0.02, 0.0, 0.0, 0.0] }}\n')
    path = tmp_path / "on_info.toml"
    path.write_text('name = "on_info"\n' + link.format("a") + link.format("b"))
    r = subprocess.run([sys.executable, "-m", "appell.cli", "info", str(path), "--formulation", "auto"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("rhs ops"))
    assert "gibbs-appell " in line and "gibbs-appell-on " in line and "builds" in line


def test_the_benchmarks_mjcf_twin_has_the_accelerations_of_pinocchio():
    """benchmarks.on times mujoco.mj_forward on an MJCF twin of the rigid chains: it must be the same chain."""
    mujoco = pytest.importorskip("mujoco")
    pin = pytest.importorskip("pinocchio")
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks.chains import pinocchio_model, revolute_chain
    from benchmarks.on import mjcf

    spec = revolute_chain(5)
    mm = mujoco.MjModel.from_xml_string(mjcf(spec))
    md = mujoco.MjData(mm)
    pm = pinocchio_model(spec)
    data = pm.createData()
    rng = np.random.default_rng(2)
    for _ in range(3):
        q, qd = rng.uniform(-math.pi, math.pi, 5), rng.uniform(-1, 1, 5)
        md.qpos[:], md.qvel[:] = q, qd
        mujoco.mj_forward(mm, md)
        assert rel_err(md.qacc, pin.aba(pm, data, q, qd, np.zeros(5))) < 1e-10
