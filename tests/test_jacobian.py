"""Analytic Jacobians (emitted C) against central finite differences, and the linearisation built on them.

Every model family gets ``d(rhs)/dx`` checked at random states: rigid R/P/RP
chains with random parameters, flexible Euler-Bernoulli and Timoshenko links
with tails and stiffening, every joint law (flexible transmissions with and
without backlash, regularised and exact friction on either side), and the C
drive's controllers (PD, PID with its integral states, computed torque through
flexible transmissions), whose Jacobian includes the controllers' dependence
on the state. Then the linearisation: the two-inertia frequency, clamped-free
beam frequencies, and ``model.modes`` against a finite-difference stiffness.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import appell
from conftest import central, chain_spec, random_params, random_state, rel_err
from test_joints import drum_spec, every_law_spec, rigid_arm

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def matrix_err(a, b):
    """Largest entry of ``a - b`` relative to the largest of ``b``."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("joints", [["R", "R", "R"], ["P", "R", "P"], ["RP", "RP"], ["R", "RP", "P", "R"]])
def test_rigid_chain_jacobian_equals_central_differences(build_model, joints):
    model = build_model(chain_spec(joints, name="jac_" + "".join(joints).lower()), jacobian=True)
    rng = np.random.default_rng(7)
    for _ in range(3):
        p = random_params(rng, model)
        x = random_state(rng, model)
        J = model.jacobian(0.0, x, p)
        assert J.shape == (len(x), len(x))
        assert matrix_err(J, central(lambda y: model.rhs(0.0, y, p), x)) < 1e-6


def _flexible_state(model, rng, scale=0.05, modal=0.01):
    """Joint states ``scale`` and modal ones ``scale * modal`` around the start (Korayem's tips deflect
    0.3-2 mm here, a few times what its run reaches)."""
    x = model.x0.copy()
    x += scale * rng.standard_normal(len(x)) * np.where([("." in n and n.split(".")[1][0] in "vwt")
                                                        for n in model.x_names], modal, 1.0)
    return x


@pytest.mark.parametrize("example", ["yuksel1997_fig2", "rotating_extending_link", "korayem2017_two_link",
                                     "two_link_rp"])
def test_flexible_and_preset_jacobians_equal_central_differences(build_model, example):
    """Sliding EB beams with flexible tails and stiffening (Yuksel), a rotating extending boom, the
    Korayem TBT arm with flexible transmissions, backlash and friction: open loop, spec inputs at t."""
    model = build_model(appell.Spec.from_toml(EXAMPLES / f"{example}.toml"), jacobian=True)
    rng = np.random.default_rng(3)
    for t in (0.05, 0.3):
        x = _flexible_state(model, rng)
        J = model.jacobian(t, x)
        # step 1e-7: Korayem's near-massless joint-side hub makes the rhs curve fast (the error of
        # differences at 1e-5 / 1e-6 / 1e-7 is 3.5e-4 / 3.5e-6 / 2.9e-8: their own h^2)
        assert matrix_err(J, central(lambda y: model.rhs(t, y), x, step=1e-7)) < 1e-6, (example, t)


def test_timoshenko_link_with_flexible_tail_and_stiffening(build_model):
    d = appell.Spec.from_toml(EXAMPLES / "yuksel1997_fig2.toml").to_dict()
    d["name"] = "jac_tbt"
    for link in d["link"]:
        if link.get("beam", "rigid") != "rigid":
            link["beam"] = "timoshenko"
            link["material"]["shear_modulus"] = 2.6e10
            link["material"]["shear_coefficient"] = 0.85
    model = build_model(appell.Spec.from_dict(d), jacobian=True)
    rng = np.random.default_rng(5)
    x = _flexible_state(model, rng)
    assert matrix_err(model.jacobian(0.2, x), central(lambda y: model.rhs(0.2, y), x)) < 1e-6


def test_every_joint_law(build_model):
    """Flexible transmissions (one with backlash and inner stiffness), a rigid one, Stribeck friction on
    the motor, exact-sign friction on a prismatic joint: away from the kinks the derivative is that of
    the active side."""
    model = build_model(every_law_spec(), jacobian=True)
    rng = np.random.default_rng(11)
    for _ in range(4):
        x = model.x0 + 0.3 * rng.standard_normal(len(model.x0))
        J = model.jacobian(0.4, x)
        assert matrix_err(J, central(lambda y: model.rhs(0.4, y), x, 1e-7)) < 1e-6


def test_backlash_jacobian_on_each_side_of_the_gap(build_model):
    """Inside the gap the transmission passes only the inner stiffness, outside the full one."""
    model = build_model(every_law_spec(), jacobian=True)
    x = model.x0.copy()
    iq, im = model.q_names.index("a.q"), model.q_names.index("a.q_motor")
    nq = len(model.q_names)
    for delta, k in ((0.001, 40.0), (0.02, 800.0)):  # half-width 0.004
        x[im] = x[iq] + delta
        J = model.jacobian(0.0, x)
        M = model.mass_matrix(0.0, x)
        # d f_joint / d q_motor = K_effective (the transmission torque on the joint), so M dqdd = ... e
        df = M @ J[nq:, im]
        assert rel_err(df[iq], k) < 1e-9, (delta, df[iq])


def _drive_check(model, t, s, step=1e-6):
    model.build_jacobian()
    drive = model.drive()
    J = drive.jacobian(t, s)
    assert J.shape == (len(s), len(s))
    return matrix_err(J, central(lambda y: drive(t, y), s, step))


def test_pd_pid_controllers_and_pid_integrals(build_model):
    """The Korayem arm's drive: PD on the yaw motor, PID on the elevation motor and the extension, their
    integral states among the state."""
    model = build_model(appell.Spec.from_toml(EXAMPLES / "korayem2017_two_link.toml"), jacobian=True)
    drive = model.drive()
    assert drive.nz == 2
    rng = np.random.default_rng(2)
    s = np.concatenate([_flexible_state(model, rng), rng.standard_normal(drive.nz) * 1e-3])
    assert _drive_check(model, 0.7, s) < 1e-6


@pytest.mark.parametrize("flexible", [False, True])
def test_computed_torque_through_rigid_and_flexible_transmissions(build_model, flexible):
    refs = {"a.q": (0.0, 1.0), "b.q": (0.0, -0.5), "b.eta": (0.0, 0.2)}
    controllers = [{"coordinate": n, "law": "computed-torque", "kp": 100.0, "kd": 20.0,
                    "reference": {"profile": "quintic", "start": s, "travel": d, "duration": 1.0}}
                   for n, (s, d) in refs.items()]
    spec = rigid_arm(controllers)
    if flexible:
        d = spec.to_dict()
        d["name"] = "ct_flex"
        d["link"][0]["transmission"]["revolute"].update(stiffness=2e5, damping=5.0)
        d["link"][0]["friction"]["revolute"]["side"] = "motor"
        spec = appell.Spec.from_dict(d)
    model = build_model(spec, jacobian=True)
    rng = np.random.default_rng(4)
    s = model.x0 + 0.2 * rng.standard_normal(len(model.x0))
    assert _drive_check(model, 0.4, s) < 1e-6


def test_newton_euler_and_4x4_formulations_give_the_same_jacobian():
    spec = chain_spec(["R", "RP", "P"], name="jac_formulations")
    models = [appell.build(spec, f, jacobian=True) for f in ("gibbs-appell", "newton-euler", "gibbs-appell-4x4")]
    rng = np.random.default_rng(9)
    p = random_params(rng, models[0])
    x = random_state(rng, models[0])
    J = [m.jacobian(0.0, x, p) for m in models]
    assert matrix_err(J[1], J[0]) < 1e-12 and matrix_err(J[2], J[0]) < 1e-12


def test_a_model_built_without_derivatives_builds_them_on_first_use(build_model, capsys):
    spec = chain_spec(["R", "P"], name="jac_lazy")
    model = appell.build(spec)
    x = np.array([0.3, 0.1, 0.5, -0.2])
    before = model.rhs(0.0, x)
    capsys.readouterr()
    J = model.jacobian(0.0, x)
    assert model.has_jacobian and J.shape == (4, 4)
    # the wait is not silent: a line when the build begins, one when it ends
    err = capsys.readouterr().err
    assert "building the analytic Jacobian (first use" in err and "built the analytic Jacobian in" in err
    assert np.array_equal(model.rhs(0.0, x), before)
    assert appell.build(spec).has_jacobian  # the library with derivatives serves later builds
    capsys.readouterr()
    model.jacobian(0.0, x)
    assert capsys.readouterr().err == ""  # built: nothing more to say


def test_the_derivatives_build_compiles_only_their_own_units(appell_cache, monkeypatch):
    """The library with the derivatives has the plain library's part files, text for text, and
    takes their objects from the plain build; its derivative units are compiled at -O1."""
    import json

    import appell.codegen.emit as emitter
    from appell.extensions import COMPILE_ARGS, DERIVATIVE_ARGS

    monkeypatch.setattr(emitter, "PART_OPS", 150)  # parts and units even in a small model
    monkeypatch.setattr(emitter, "UNIT_OPS", 600)
    spec = chain_spec(["RP", "R"], name="jac_units")
    plain = appell.build(spec)
    full = appell.build(spec, jacobian=True)
    plain_dir, full_dir = Path(plain.module_file).parent, Path(full.module_file).parent
    plain_units = {p.name.split("_part")[1]: p.read_text() for p in plain_dir.glob("*_part*.c")}
    full_units = {p.name.split("_part")[1]: p.read_text() for p in full_dir.glob("*_part*.c")}
    assert len(plain_units) >= 2 and plain_units == full_units
    deriv = sorted(full_dir.glob("*_deriv*.c"))
    assert deriv and not list(plain_dir.glob("*_deriv*.c"))
    info = json.loads((full_dir / "build.json").read_text())
    assert info["units_reused"] == len(plain_units)
    log = (full_dir / "build.log").read_text().splitlines()
    for unit in deriv:
        line = next(ln for ln in log if f"-c {unit.name}" in ln)
        assert f" {' '.join(DERIVATIVE_ARGS)} -fPIC " in line and COMPILE_ARGS[0] not in line.split(" -c ")[0]
    line = next(ln for ln in log if f"-c {full_dir.name.split('-')[0]}.c" in ln)
    assert f" {' '.join(COMPILE_ARGS)} -fPIC " in line
    x = np.array([0.3, 0.1, -0.4, 0.2, -0.1, 0.3])
    assert np.array_equal(full.rhs(0.0, x), plain.rhs(0.0, x))
    assert matrix_err(full.jacobian(0.0, x), central(lambda y: full.rhs(0.0, y), x)) < 1e-6


# -- linearisation --------------------------------------------------------------------------------------


def test_linearize_two_inertia_frequency(build_model):
    K, J_r, n, I_l = 500.0, 3e-4, 10.0, 0.2
    I_m = n * n * J_r
    model = build_model(drum_spec({"stiffness": K, "rotor_inertia": J_r, "gear_ratio": n}), jacobian=True)
    ss = model.linearize(0.0, np.zeros(4))
    assert ss.u_names == ["drum.q"]
    assert rel_err(ss.frequencies()[0] * 2 * math.pi, math.sqrt(K * (1 / I_m + 1 / I_l))) < 1e-9
    # the input acts on the motor: B is M^-1 on the motor's row
    assert ss.B[2, 0] == 0.0 and rel_err(ss.B[3, 0], 1 / I_m) < 1e-12


def test_frequencies_leave_out_rigid_body_modes_whatever_the_round_off():
    """A free drum's rotation is a double zero of A; round-off (BLAS-dependent) splits it into a pair of order
    sqrt(eps)|A| (5.5e-8 Hz on one machine), which came first. The rule: eigenvalues below 1e-6 of the largest
    |eigenvalue| are rigid-body modes, not frequencies, for any split up to that size."""
    from appell.linear import StateSpace

    omega = 2 * math.pi * 22.0
    for split in (0.0, 1e-16, (2 * math.pi * 5.5e-8) ** 2, (1e-7 * omega) ** 2):
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        A[2, 0] = -split  # the rigid mode's double zero, perturbed
        A[3, 1] = -omega**2  # the elastic mode
        ss = StateSpace(A, np.zeros((4, 0)), np.zeros((0, 4)), np.zeros((0, 0)), ["a", "b", "a_dot", "b_dot"], [],
                        [], 0.0, np.zeros(4))
        assert ss.frequencies() == pytest.approx([22.0], rel=1e-12), split


def test_linearize_clamped_free_beam_frequencies(build_model):
    """A clamped EB link at rest: the eigenvalues of A are the clamped-free frequencies, both planes."""
    from test_flexible import ALU, BETA_L, STRIP, clamped_eb_spec

    model = build_model(clamped_eb_spec(), jacobian=True)
    rhoA, E = ALU["density"] * STRIP["area"], ALU["youngs_modulus"]
    for length in (1.0, 0.63):
        p = {"arm.front_length": length, "arm.length": length}
        got = np.sort(model.linearize(0.0, model.x0, p=p).frequencies() * 2 * math.pi)
        want = np.sort([b**2 * math.sqrt(E * I / (rhoA * length**4)) for I in (STRIP["Iz"], STRIP["Iy"])
                        for b in BETA_L])
        assert got.shape == want.shape
        assert np.abs(got / want - 1.0).max() < 1e-6, (got, want)
        modes = model.modes(0.0, model.x0, p)  # the undamped eigenproblem gives the same
        assert np.abs(np.sort(modes.omega) / got - 1.0).max() < 1e-9


def test_modes_equal_a_finite_difference_stiffness(build_model):
    model = build_model(appell.Spec.from_toml(EXAMPLES / "yuksel1997_fig2.toml"), jacobian=True)
    x = model.x0.copy()
    nq = len(model.q_names)
    u0 = np.zeros(nq)
    K = -central(lambda y: model.forcing(0.0, np.concatenate([y, np.zeros(nq)]), None, u0), x[:nq], 1e-7)
    modes = model.modes(0.0, x)
    assert matrix_err(modes.K, K) < 1e-6
    assert np.allclose(modes.frequency, np.sort(modes.frequency))


def test_linearize_outputs_points_and_deflections(build_model):
    model = build_model(appell.Spec.from_toml(EXAMPLES / "two_link_rp.toml"), jacobian=True)
    rng = np.random.default_rng(1)
    x = model.x0 + 0.2 * rng.standard_normal(len(model.x0))
    tip = model.point_names[-1]
    ss = model.linearize(0.0, x, outputs=[tip, model.x_names[0], f"{tip}.z"])
    assert ss.y_names == [f"{tip}.x", f"{tip}.y", f"{tip}.z", model.x_names[0], f"{tip}.z"]
    nq = len(model.q_names)

    def y(v):
        pts = model.points(0.0, v)
        return np.concatenate([pts[tip], [v[0]], [pts[tip][2]]])

    assert matrix_err(ss.C, central(y, x)) < 1e-7
    assert not ss.C[:, nq:].any()  # positions do not depend on the rates
    assert ss.D.shape == (5, len(ss.u_names)) and not ss.D.any()
    with pytest.raises(appell.AppellError, match="outputs"):
        model.linearize(0.0, x, outputs=["arm.nothing"])


def test_state_space_saves_json_and_npz(build_model, tmp_path):
    model = build_model(appell.Spec.from_toml(EXAMPLES / "two_link_rp.toml"), jacobian=True)
    ss = model.linearize(0.0, model.x0)
    ss.save(tmp_path / "a.npz")
    ss.save(tmp_path / "a.json")
    data = np.load(tmp_path / "a.npz")
    assert np.array_equal(data["A"], ss.A) and list(data["x_names"]) == ss.x_names
    with pytest.raises(appell.AppellError, match="npz"):
        ss.save(tmp_path / "a.txt")


def test_consistent_stiffening_jacobian_at_large_deflections(build_model):
    """The default (consistent) stiffening on the free two-link chain of ``test_positive_definite``
    (sliding Euler–Bernoulli beam with a flexible tail, Timoshenko link on its tip), at random states
    whose tips deflect by 2.5, 5 and 10 % of their sections: the analytic Jacobian equals central
    differences."""
    from test_positive_definite import deflection, free_chain_spec, is_modal

    model = build_model(free_chain_spec(), jacobian=True)
    rng = np.random.default_rng(23)
    n = len(model.q_names)
    modal = [k for k, name in enumerate(model.q_names) if is_modal(name)]
    for fraction in (0.025, 0.05, 0.10):
        x = np.concatenate([rng.uniform(-1.0, 1.0, n), rng.normal(size=n)])
        x[model.q_names.index("boom.eta")] = rng.uniform(-0.2, 0.2)
        d = np.zeros(2 * n)
        d[modal] = rng.normal(size=len(modal))
        x[modal] = 0.0
        x = x + d * fraction / deflection(model, x + d)
        assert deflection(model, x) == pytest.approx(fraction, rel=1e-9)
        J = model.jacobian(0.1, x)
        assert matrix_err(J, central(lambda y: model.rhs(0.1, y), x, step=1e-7)) < 1e-6, fraction
