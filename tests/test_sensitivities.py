"""Parameter derivatives in C and forward sensitivities in the C integrators, against central differences.

``d x_dot / d p`` (``model.param_jacobian``, from ``build(spec, parameters=[...])``) must equal central
differences of the compiled ``rhs`` in the runtime parameters on a rigid chain, sliding Euler-Bernoulli
beams with flexible tails and stiffening (Yuksel), the same as Timoshenko beams, and every joint law
(flexible transmissions with backlash, friction on either side). The sensitivities that ``simulate``
integrates with the state (dopri5 and radau5) must equal central differences of whole runs.
Each model is compiled once per session (``sens_model``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import appell
from appell.errors import AppellError, NameNotFound
from conftest import chain_spec
from test_joints import every_law_spec

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _tbt_spec():
    d = appell.Spec.from_toml(EXAMPLES / "yuksel1997_fig2.toml").to_dict()
    d["name"] = "sens_tbt"
    for link in d["link"]:
        if link.get("beam", "rigid") != "rigid":
            link["beam"] = "timoshenko"
            link["material"]["shear_modulus"] = 2.6e10
            link["material"]["shear_coefficient"] = 0.85
    return appell.Spec.from_dict(d)


def _rigid_spec():
    """An R-RP-P chain that moves: rates at the start and a torque on the first joint (under gravity)."""
    spec = chain_spec(["R", "RP", "P"], name="sens_rigid", coordinates={
        0: {"revolute": {"initial": 0.3, "initial_rate": 1.0,
                         "torque": {"profile": "sine", "amplitude": 2.0, "frequency": 1.0}}},
        1: {"revolute": {"initial": -0.2, "initial_rate": -0.5}, "prismatic": {"initial": 0.02, "initial_rate": 0.1}},
        2: {"prismatic": {"initial": 0.05, "initial_rate": -0.2}}})
    d = spec.to_dict()
    d["gravity"] = [0.0, -3.0, -9.81]
    return appell.Spec.from_dict(d)


def _smooth_joint_laws():
    """Every joint law but the two that are not smooth: the exact-sign friction regularised, and no
    backlash. At a jump of the rhs (an exact Coulomb sign when its velocity crosses zero) the variational
    equations miss the jump of the sensitivities that the shift of the crossing time makes; at a kink
    (the backlash dead zone) they are right, but the solution is not twice differentiable in the
    parameters and central differences of runs lose their h^2 (measured: 1e-6 at steps of 1e-4)."""
    d = every_law_spec().to_dict()
    d["name"] = "every_law_smooth"
    d["link"][1]["friction"]["prismatic"]["regularization"] = 0.02
    del d["link"][0]["transmission"]["revolute"]["backlash"]
    return appell.Spec.from_dict(d)


SPECS = {
    "rigid": _rigid_spec,
    "sliding_eb": lambda: appell.Spec.from_toml(EXAMPLES / "yuksel1997_fig2.toml"),
    "timoshenko": _tbt_spec,
    "joint_laws": every_law_spec,
    "smooth_joint_laws": _smooth_joint_laws,
}


def _physical(model):
    """Every runtime parameter of the spec (not the shape integrals, which the derivation adds), but the
    entries of the offsets' rotation matrices (refused: not free parameters)."""
    return [n for n in model.param_names if "[" not in n and ".offset_R" not in n]


@pytest.fixture(scope="session")
def sens_model(appell_cache):
    """``sens_model(key) -> Model`` with derivatives along every physical parameter and a few shape
    integrals, compiled once per session."""
    built = {}

    def get(key):
        if key not in built:
            spec = SPECS[key]()
            plain = appell.build(spec)
            names = _physical(plain) + [n for n in plain.param_names if "[" in n][:3]
            built[key] = appell.build(spec, parameters=names)
        return built[key]

    return get


def _central_p(model, t, x, k, u):
    """``(d rhs / d p_k, uncertainty)``: central differences of the compiled rhs in parameter ``k`` with
    one Richardson step (error h^4), at steps from 1e-2 down to 1e-6 of the parameter (of 1e-3 for a
    parameter at zero, which has no scale of its own), the estimate taken where two successive steps
    agree best, and their difference as its uncertainty. No single step serves every parameter: the
    h^4 error and the round-off meet at 1e-9 of a column for some, at 1e-6 for others (a friction
    law's Stribeck velocity, a zero payload inertia beside a beam section's 1e-9 kg m^2). Bounds are
    not checked: a zero damping is differenced on both sides."""
    p = model.params().copy()
    base = abs(p[k]) if p[k] else 1e-3
    pr = model.prescribed(t)

    def diff(step):
        pp, pm = p.copy(), p.copy()
        pp[k] += step
        pm[k] -= step
        return (model._c.rhs(t, x, pr, pp, u) - model._c.rhs(t, x, pr, pm, u)) / (2 * step)

    steps = base * np.logspace(-2, -6, 9)
    est = [(4 * diff(h / 2) - diff(h)) / 3 for h in steps]
    gaps = [np.max(np.abs(a - b)) for a, b in zip(est, est[1:])]
    i = int(np.argmin(gaps))
    # two estimates may agree by chance: never claim better than the round-off of rhs over the step
    floor = 10 * np.finfo(float).eps * np.max(np.abs(model._c.rhs(t, x, pr, p, u))) / steps[i + 1]
    return est[i + 1], max(gaps[i], floor)


def _state(model, rng):
    x = model.x0.copy()
    modal = np.array(["." in n and n.split(".")[1][0] in "vwt" for n in model.x_names])
    return x + 0.05 * rng.standard_normal(len(x)) * np.where(modal, 0.01, 1.0)


@pytest.mark.parametrize("key", ["rigid", "sliding_eb", "timoshenko", "joint_laws"])
def test_param_jacobian_equals_central_differences_of_rhs(sens_model, key):
    model = sens_model(key)
    names = list(model.sensitivity_params)
    assert len(names) > 5
    rng = np.random.default_rng(17)
    worst = 0.0
    for t in (0.05, 0.3):
        x = _state(model, rng)
        u = model.inputs(t)
        P = model.param_jacobian(t, x)
        assert P.shape == (len(model.x_names), len(names))
        for j, n in enumerate(names):
            if n.endswith("_regularization") and model.params()[model.param_names.index(n)] == 0:
                continue  # zero: the exact sign, a kink in the parameter itself (one-sided derivatives)
            ref, noise = _central_p(model, t, x, model.param_names.index(n), u)
            # 1e-7 of the column, beyond what the differences can resolve (twice their own uncertainty;
            # the modal accelerations of a stiff beam reach 1e7, and round-off on them hides small columns)
            err = np.max(np.abs(P[:, j] - ref))
            size, rhs_size = np.max(np.abs(ref)), np.max(np.abs(model.rhs(t, x)))
            assert err <= 1e-7 * size + 2 * noise + 1e-15 * rhs_size, (key, t, n, err, size, noise)
            if size > 1e-12 * rhs_size and noise < 1e-8 * size:
                worst = max(worst, err / size)
    print(f"{key}: {len(names)} parameters, worst relative error {worst:.2e}")
    assert worst < 1e-7


@pytest.mark.parametrize("key", ["sliding_eb", "timoshenko", "joint_laws"])
def test_one_tangent_function_equals_the_block_of_four(sens_model, key):
    """A last block of one or two tangents goes through ``id_tangent1``, the others through the block of
    four: the same directional derivatives, at random states with modal coordinates of 10 % deflection
    scale and random directions, to round-off."""
    model = sens_model(key)
    c = model._c
    nx, ns = len(model.x_names), len(model.sensitivity_params)
    rng = np.random.default_rng(23)
    modal = np.array(["." in n and n.split(".")[1][0] in "vwt" for n in model.x_names])
    for t in (0.05, 0.3):
        x = model.x0 + rng.standard_normal(nx) * np.where(modal, 0.1 * 0.2, 0.3)
        pr, p, u = model.prescribed(t), model.params(), model.inputs(t)
        dx, dp = rng.standard_normal((4, nx)), rng.standard_normal((4, ns))
        xdot4, block = c.sensitivity(t, x, pr, p, u, dx, dp)  # 4 columns: the block
        scale = np.max(np.abs(block), axis=0) + 1e-300
        for cols in ([0], [3], [1, 2]):  # 1 and 2 columns: one tangent at a time
            xdot, single = c.sensitivity(t, x, pr, p, u, dx[cols], dp[cols])
            np.testing.assert_array_equal(xdot, xdot4)
            assert np.max(np.abs(single - block[cols]) / scale) < 1e-10, (key, t, cols)
        six_x, six_p = np.vstack([dx, dx[:2]]), np.vstack([dp, dp[:2]])  # a block of 4, then 2 alone
        _, six = c.sensitivity(t, x, pr, p, u, six_x, six_p)
        np.testing.assert_array_equal(six[:4], block)
        assert np.max(np.abs(six[4:] - block[:2]) / scale) < 1e-10, (key, t)


def test_param_jacobian_columns_follow_the_names_asked(sens_model):
    model = sens_model("joint_laws")
    x = model.x0 + 0.1
    full = model.param_jacobian(0.2, x)
    names = list(model.sensitivity_params)
    pick = [names[3], names[0]]
    sub = model.param_jacobian(0.2, x, params=pick)
    np.testing.assert_array_equal(sub, full[:, [3, 0]])
    # the derivatives along the state through the same code equal the Jacobian
    _, d = model._c.sensitivity(0.2, x, model.prescribed(0.2), model.params(), model.inputs(0.2),
                                np.eye(len(x)), np.zeros((len(x), len(names))))
    np.testing.assert_allclose(d.T, model.jacobian(0.2, x), rtol=1e-12, atol=1e-12 * np.max(np.abs(d)))


def test_input_jacobian_is_the_inverse_mass_matrix(sens_model):
    model = sens_model("rigid")
    x = model.x0 + 0.2
    B = model.input_jacobian(0.0, x)
    nq = len(model.q_names)
    u0 = model.inputs(0.0)
    for j in range(nq):
        du = np.zeros(nq)
        du[j] = 1e-3
        ref = (model.rhs(0.0, x, u=u0 + du) - model.rhs(0.0, x, u=u0 - du)) / 2e-3
        np.testing.assert_allclose(B[:, j], ref, rtol=1e-8, atol=1e-10)


def test_unknown_parameter_names_are_refused_with_the_name(sens_model):
    spec = SPECS["rigid"]()
    with pytest.raises(NameNotFound, match="no_such"):
        appell.build(spec, parameters=["l0.mass", "no_such.mass"])
    model = sens_model("rigid")
    with pytest.raises(AppellError, match="nope"):
        appell.simulate(model, (0.0, 0.1), sensitivities=["nope"])
    with pytest.raises(AppellError, match="dopri5"):
        appell.simulate(model, (0.0, 0.1), method="rk4", sensitivities=["l0.mass"])


def test_parameter_set_is_part_of_the_cache_key():
    spec = SPECS["rigid"]()
    a = appell.models.module_name(spec, parameters=("l0.mass",))
    b = appell.models.module_name(spec, parameters=("l1.mass",))
    c = appell.models.module_name(spec, jacobian=True)
    assert len({a, b, c}) == 3
    assert appell.models.model_id(spec, parameters=("l0.mass",)) != appell.models.model_id(spec, jacobian=True)


# --------------------------------------------------------------------------------------------------
# Forward sensitivities of whole runs
# --------------------------------------------------------------------------------------------------

RUNS = {  # model, parameters, time span
    "rigid": (["l0.mass", "l1.payload_mass", "l2.front_length"], (0.0, 0.6)),
    "sliding_eb": (["arm.youngs_modulus", "arm.payload_mass", "arm.density"], (0.0, 0.1)),
    "smooth_joint_laws": (["a.q_stiffness", "b.mass", "a.q_viscous", "b.eta_coulomb"], (0.0, 0.4)),
}


def _run_names(model, names):
    """The names of RUNS that the model has (joint-law parameter names are checked, not assumed)."""
    missing = [n for n in names if n not in model.param_names]
    assert not missing, (missing, [n for n in model.param_names if "transmission" in n or "friction" in n][:20])
    return names


#: the reference runs: differences of adaptive runs carry their integration error over the step
#: (1e-10 / 1e-4 = 1e-6 of the result at rtol 1e-10 and a step of 1e-4), so they run at 1e-12
REFERENCE = dict(method="dopri5", rtol=1e-12, atol=1e-14)


def _run_difference(model, t_span, opts, k=None, x0_index=None, rel=1e-4):
    """Central differences of whole runs (``opts``), extrapolated once (Richardson, error h^4) in
    parameter ``k`` or initial state ``x0_index``, at steps ``rel`` of the value: small, because a
    beam's modulus moves its frequencies, and the phase of a fast mode over a run turns by
    ``omega t`` times the relative step."""
    p0, x0 = model.params().copy(), model.x0.copy()

    def diff(h):
        if k is not None:
            pp, pm = p0.copy(), p0.copy()
            pp[k] += h
            pm[k] -= h
            xp = appell.simulate(model, t_span, p=pp, **opts).x
            xm = appell.simulate(model, t_span, p=pm, **opts).x
        else:
            a, b = x0.copy(), x0.copy()
            a[x0_index] += h
            b[x0_index] -= h
            xp = appell.simulate(model, t_span, x0=a, **opts).x
            xm = appell.simulate(model, t_span, x0=b, **opts).x
        return (xp - xm) / (2 * h)

    value = p0[k] if k is not None else x0[x0_index]
    h = rel * (abs(value) if value else 1.0)
    return (4 * diff(h / 2) - diff(h)) / 3


# radau5 with the x0 sensitivities of the 16-state sliding beam steps 320 states (its Newton matrix is
# factored one 16 x 16 block at a time, but the run and its reference runs take about 3 min here): in the
# full suite only
_RUN_CASES = [pytest.param(k, m, marks=pytest.mark.slow) if (k, m) == ("sliding_eb", "radau5") else (k, m)
              for k in RUNS for m in ("dopri5", "radau5")]


@pytest.mark.parametrize("key, method", _RUN_CASES)
def test_sensitivities_equal_central_differences_of_runs(sens_model, key, method):
    model = sens_model(key)
    names, t_span = RUNS[key]
    names = _run_names(model, names)
    t_eval = np.linspace(*t_span, 7)
    opts = dict(method=method, rtol=1e-10, atol=1e-12, t_eval=t_eval)
    res = appell.simulate(model, t_span, sensitivities=names + ["x0"], **opts)
    assert res.sensitivity_names == names + ["x0"]
    reference = dict(REFERENCE, t_eval=t_eval)
    for n in names:
        ref = _run_difference(model, t_span, reference, k=model.param_names.index(n))
        S = res.sensitivity(n)
        assert S.shape == ref.shape
        err = np.max(np.abs(S - ref)) / np.max(np.abs(ref))
        print(f"{key} {method} {n}: {err:.2e}")
        assert err < 1e-6, (key, method, n, err)
    S0 = res.sensitivity("x0")
    for j in (0, len(model.q_names)):  # the first coordinate's initial value and rate
        ref = _run_difference(model, t_span, reference, x0_index=j)
        err = np.max(np.abs(S0[:, :, j] - ref)) / np.max(np.abs(ref))
        print(f"{key} {method} x0[{model.x_names[j]}]: {err:.2e}")
        assert err < 1e-6, (key, method, "x0", j, err)


def test_sensitivities_leave_the_state_as_the_plain_run_has_it_without_error_control(sens_model):
    """errcon off: the sensitivities are left out of the error norm, so the steps and the state are
    those of the plain run exactly; counted, the steps differ and the state agrees to tolerance."""
    model = sens_model("rigid")
    opts = dict(method="dopri5", rtol=1e-8, atol=1e-10, t_eval=np.linspace(0, 0.5, 11))
    plain = appell.simulate(model, (0.0, 0.5), **opts)
    off = appell.simulate(model, (0.0, 0.5), sensitivities=["l0.mass"], sensitivity_errcon=False, **opts)
    on = appell.simulate(model, (0.0, 0.5), sensitivities=["l0.mass"], **opts)
    np.testing.assert_array_equal(off.x, plain.x)
    assert off.stats["steps"] == plain.stats["steps"]
    assert on.stats["steps"] >= plain.stats["steps"]
    np.testing.assert_allclose(on.x, plain.x, rtol=1e-6, atol=1e-8)
    # the plain run after a sensitivity run on the same drive is still the plain run
    again = appell.simulate(model, (0.0, 0.5), **opts)
    np.testing.assert_array_equal(again.x, plain.x)


def test_output_sensitivities_of_points_and_deflections(sens_model):
    model = sens_model("sliding_eb")
    names = ["arm.payload_mass", "arm.front_length"]
    t_span, t_eval = (0.0, 0.2), np.linspace(0.0, 0.2, 5)
    opts = dict(method="dopri5", rtol=1e-10, atol=1e-12, t_eval=t_eval)
    res = appell.simulate(model, t_span, sensitivities=names, **opts)
    defl = model.deflection_names[0]
    p0 = model.params()
    for n in names:
        k = model.param_names.index(n)
        h = 1e-5 * abs(p0[k])
        rp = appell.simulate(model, t_span, p={n: p0[k] + h}, **opts)
        rm = appell.simulate(model, t_span, p={n: p0[k] - h}, **opts)
        ref_tip = (rp.points()["arm.tip"] - rm.points()["arm.tip"]) / (2 * h)
        tip = res.output_sensitivity(n, "arm.tip")
        assert tip.shape == (len(t_eval), 3)
        assert np.max(np.abs(tip - ref_tip)) / np.max(np.abs(ref_tip)) < 1e-6, n
        ref_d = (rp.points()[defl] - rm.points()[defl]) / (2 * h)
        d = res.output_sensitivity(n, defl)
        assert np.max(np.abs(d - ref_d)) / np.max(np.abs(ref_d)) < 1e-6, n
        np.testing.assert_array_equal(res.output_sensitivity(n, "arm.tip.z"), tip[:, 2])
    with pytest.raises(NameNotFound, match="arm.nowhere"):
        res.output_sensitivity(names[0], "arm.nowhere")
    with pytest.raises(NameNotFound, match="not integrated"):
        res.sensitivity("arm.density")


def test_sweep_stores_the_sensitivities_of_every_output(sens_model):
    pytest.importorskip("xarray")
    model = sens_model("rigid")
    table = {"l1.payload_mass": [0.15, 0.3]}
    t_eval = np.linspace(0.0, 0.3, 4)
    ds = appell.sweep(model, table, (0.0, 0.3), outputs=["l0.q", "l2.tip"], t_eval=t_eval, progress=False,
                      sensitivities=["l0.mass"], rtol=1e-10, atol=1e-12, n_jobs=2)
    assert ds["d(l2.tip)/d(l0.mass)"].dims == ("run", "time", "axis")
    for k, m in enumerate(table["l1.payload_mass"]):
        r = appell.simulate(model, (0.0, 0.3), p={"l1.payload_mass": m}, t_eval=t_eval, rtol=1e-10, atol=1e-12,
                            sensitivities=["l0.mass"])
        np.testing.assert_array_equal(ds["d(l0.q)/d(l0.mass)"].values[k], r.output_sensitivity("l0.mass", "l0.q"))
        np.testing.assert_array_equal(ds["d(l2.tip)/d(l0.mass)"].values[k],
                                      r.output_sensitivity("l0.mass", "l2.tip"))
    with pytest.raises(AppellError, match="x0"):
        appell.sweep(model, table, (0.0, 0.3), progress=False, sensitivities=["x0"])


@pytest.mark.parametrize("method", ["dopri5", "radau5"])
def test_sensitivities_outside_the_error_control_stay_accurate(sens_model, method):
    """Left out of the error control (and of radau5's Newton test), the sensitivities ride on the plain
    run's steps: at rtol 1e-10 they still agree with the counted ones to 1e-6."""
    model = sens_model("smooth_joint_laws")
    opts = dict(method=method, rtol=1e-10, atol=1e-12, t_eval=np.linspace(0.0, 0.4, 9))
    names = ["a.q_stiffness", "b.mass"]
    on = appell.simulate(model, (0.0, 0.4), sensitivities=names, **opts)
    off = appell.simulate(model, (0.0, 0.4), sensitivities=names, sensitivity_errcon=False, **opts)
    for n in names:
        a, b = on.sensitivity(n), off.sensitivity(n)
        assert np.max(np.abs(a - b)) < 1e-6 * np.max(np.abs(a)), (method, n)
