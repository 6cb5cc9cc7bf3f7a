"""Multiple shooting with appell's own integrator (``appell.design.shooting_step``) and the input
sensitivities it stands on (``simulate(..., sensitivities=["u:<coordinate>"])``).

The sensitivities to a constant extra generalised force must equal central differences of whole
runs; the shooting step ``F(x0, u)`` must equal ``simulate`` with the inputs held, and the Jacobian
CasADi takes of it (as IPOPT's interface does) must equal central differences of ``F`` itself.
"""

from __future__ import annotations

import numpy as np
import pytest

import appell
from appell.errors import AppellError
from test_sensitivities import sens_model  # noqa: F401  (the session's compiled models)

OPTS = dict(method="dopri5", rtol=1e-10, atol=1e-12, controllers=[])


def _held(model, u):
    return {n: float(u[i]) for i, n in enumerate(model.q_names)}


@pytest.mark.parametrize("method", ["dopri5", "radau5"])
def test_input_sensitivities_equal_central_differences_of_runs(sens_model, method):  # noqa: F811
    model = sens_model("rigid")
    nq = len(model.q_names)
    u0 = np.linspace(-1.0, 2.0, nq)
    t_eval = np.linspace(0.0, 0.6, 5)
    opts = dict(OPTS, method=method, t_eval=t_eval)
    names = [f"u:{n}" for n in model.q_names]
    res = appell.simulate(model, (0.0, 0.6), inputs=_held(model, u0), sensitivities=names + ["x0"], **opts)
    ref_opts = dict(opts, rtol=1e-12, atol=1e-14)
    for i, name in enumerate(names):
        def run(h):
            u = u0.copy()
            u[i] += h
            return appell.simulate(model, (0.0, 0.6), inputs=_held(model, u), **ref_opts).x

        h = 1e-3
        ref = (4 * (run(h / 2) - run(-h / 2)) / h - (run(h) - run(-h)) / (2 * h)) / 3
        S = res.sensitivity(name)
        err = np.max(np.abs(S - ref)) / np.max(np.abs(ref))
        print(f"{method} {name}: {err:.2e}")
        assert err < 1e-6, (method, name, err)
    # the input columns leave the x0 columns as they are without them
    alone = appell.simulate(model, (0.0, 0.6), inputs=_held(model, u0), sensitivities=["x0"], **opts)
    np.testing.assert_allclose(res.sensitivity("x0"), alone.sensitivity("x0"), rtol=1e-6, atol=1e-9)


def test_input_sensitivity_names_are_checked(sens_model):  # noqa: F811
    model = sens_model("rigid")
    with pytest.raises(AppellError, match=r"u:nowhere.*model.q_names"):
        appell.simulate(model, (0.0, 0.1), sensitivities=["u:nowhere"], **OPTS)


def test_shooting_step_and_its_jacobian(sens_model):  # noqa: F811
    ca = pytest.importorskip("casadi")
    from appell.design import shooting_step

    model = sens_model("rigid")
    nx, nq = len(model.x_names), len(model.q_names)
    h = 0.2
    F = shooting_step(model, h, rtol=1e-11, atol=1e-13)
    rng = np.random.default_rng(7)
    x0 = model.x0 + 0.05 * rng.standard_normal(nx)
    u0 = rng.standard_normal(nq)
    x1 = np.asarray(F(x0, u0)).ravel()
    ref = appell.simulate(model, (0.0, h), x0=x0, inputs=_held(model, u0), t_eval=[0.0, h],
                          **dict(OPTS, rtol=1e-11, atol=1e-13)).x[-1]
    np.testing.assert_array_equal(x1, ref)
    X, U = ca.MX.sym("x", nx), ca.MX.sym("u", nq)
    Y = F(X, U)
    jac = ca.Function("step_jacobians", [X, U], [ca.jacobian(Y, X), ca.jacobian(Y, U)])
    jx, ju = (np.asarray(m) for m in jac(x0, u0))
    assert F.stats["sensitivity_runs"] == 1

    def column(dx, du, step):
        return (np.asarray(F(x0 + step * dx, u0 + step * du)).ravel()
                - np.asarray(F(x0 - step * dx, u0 - step * du)).ravel()) / (2 * step)

    for j in range(nx):
        e = np.zeros(nx)
        e[j] = 1.0
        ref = column(e, np.zeros(nq), 1e-4)
        assert np.max(np.abs(jx[:, j] - ref)) <= 1e-6 * max(np.max(np.abs(ref)), 1.0), (model.x_names[j])
    for j in range(nq):
        e = np.zeros(nq)
        e[j] = 1.0
        ref = column(np.zeros(nx), e, 1e-3)
        assert np.max(np.abs(ju[:, j] - ref)) <= 1e-6 * max(np.max(np.abs(ref)), 1.0), (model.q_names[j])


def test_piecewise_constant_inputs_hold_each_interval(sens_model):  # noqa: F811
    from appell.design import piecewise_constant

    model = sens_model("rigid")
    nq = len(model.q_names)
    grid = np.array([0.0, 0.1, 0.3])
    U = np.arange(2 * nq, dtype=float).reshape(nq, 2)
    inputs = piecewise_constant(model, grid, U)
    first = inputs[model.q_names[0]]
    assert [first(t) for t in (0.0, 0.05, 0.1, 0.2, 0.3, 0.5)] == [U[0, 0], U[0, 0], U[0, 1], U[0, 1], U[0, 1], U[0, 1]]
    with pytest.raises(AppellError, match=r"U: expected shape"):
        piecewise_constant(model, grid, U[:, :1])


def test_shooting_step_takes_the_actuated_coordinates(sens_model):  # noqa: F811
    pytest.importorskip("casadi")
    from appell.design import shooting_step

    model = sens_model("rigid")
    nq = len(model.q_names)
    first = model.q_names[0]
    F = shooting_step(model, 0.1, inputs=[first])
    assert F.size1_in(1) == 1
    x1 = np.asarray(F(model.x0, [1.5])).ravel()
    u = np.zeros(nq)
    u[0] = 1.5
    ref = appell.simulate(model, (0.0, 0.1), inputs=_held(model, u), t_eval=[0.0, 0.1], **OPTS).x[-1]
    np.testing.assert_array_equal(x1, ref)
    with pytest.raises(AppellError, match=r"inputs: expected distinct free coordinates.*nowhere"):
        shooting_step(model, 0.1, inputs=["nowhere"])


def test_shooting_step_parameter_columns_equal_central_differences_of_runs(sens_model):  # noqa: F811
    ca = pytest.importorskip("casadi")
    from appell.design import shooting_step

    model = sens_model("rigid")
    nx, nq = len(model.x_names), len(model.q_names)
    names = ["l1.payload_mass", "l2.front_length"]
    h, tight = 0.2, dict(OPTS, rtol=1e-11, atol=1e-13)
    F = shooting_step(model, h, parameters=names, rtol=1e-11, atol=1e-13)
    plain = shooting_step(model, h, rtol=1e-11, atol=1e-13)
    assert F.n_in() == 3 and F.size1_in(2) == 2 and plain.n_in() == 2
    rng = np.random.default_rng(11)
    x0 = model.x0 + 0.05 * rng.standard_normal(nx)
    u0 = rng.standard_normal(nq)
    base = model.params()[[model.param_names.index(n) for n in names]]
    p0 = base * np.array([1.7, 0.9])  # away from the spec's values: F's p must be the one run
    x1 = np.asarray(F(x0, u0, p0)).ravel()
    ref = appell.simulate(model, (0.0, h), x0=x0, p=dict(zip(names, p0)), inputs=_held(model, u0),
                          t_eval=[0.0, h], **tight).x[-1]
    np.testing.assert_array_equal(x1, ref)
    X, U, P = ca.MX.sym("x", nx), ca.MX.sym("u", nq), ca.MX.sym("p", 2)
    Y = F(X, U, P)
    jac = ca.Function("j", [X, U, P], [ca.jacobian(Y, X), ca.jacobian(Y, U), ca.jacobian(Y, P)])
    jx, ju, jp = (np.asarray(m) for m in jac(x0, u0, p0))
    assert F.stats["sensitivity_runs"] == 1
    # at the model's own values the state and input columns are those of the step without parameters
    Xp, Up = ca.MX.sym("x", nx), ca.MX.sym("u", nq)
    jac2 = ca.Function("j2", [Xp, Up], [ca.jacobian(plain(Xp, Up), Xp), ca.jacobian(plain(Xp, Up), Up)])
    jx2, ju2 = (np.asarray(m) for m in jac2(x0, u0))
    jxb, jub, _ = (np.asarray(m) for m in jac(x0, u0, base))
    np.testing.assert_allclose(jxb, jx2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(jub, ju2, rtol=1e-9, atol=1e-12)
    for k, name in enumerate(names):
        def run(step):
            p = dict(zip(names, p0))
            p[name] += step
            return appell.simulate(model, (0.0, h), x0=x0, p=p, inputs=_held(model, u0), t_eval=[0.0, h],
                                   **dict(OPTS, rtol=1e-12, atol=1e-14)).x[-1]

        d = 1e-3 * p0[k]
        ref = (4 * (run(d / 2) - run(-d / 2)) / d - (run(d) - run(-d)) / (2 * d)) / 3
        err = np.max(np.abs(jp[:, k] - ref)) / np.max(np.abs(ref))
        print(f"{name}: {err:.2e}")
        assert err < 1e-6, (name, err)


def test_shooting_step_parameters_are_checked(sens_model):  # noqa: F811
    pytest.importorskip("casadi")
    from appell.design import shooting_step

    model = sens_model("rigid")
    with pytest.raises(AppellError, match=r"parameters: \['nowhere'\] are not runtime parameters"):
        shooting_step(model, 0.1, parameters=["nowhere"])
    with pytest.raises(AppellError, match=r"parameters: expected distinct names"):
        shooting_step(model, 0.1, parameters=["l1.payload_mass", "l1.payload_mass"])
    with pytest.raises(AppellError, match=r"parameters: expected distinct names"):
        shooting_step(model, 0.1, parameters=[])
    F = shooting_step(model, 0.1, parameters="l1.payload_mass")  # one name alone
    assert F.n_in() == 3 and F.parameters == ("l1.payload_mass",)
