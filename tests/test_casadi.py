"""appell.design.to_casadi and to_casadi_external: the compiled rhs and its analytic Jacobians as a
casadi.Function (a Python callback, and CasADi's external-function C interface).

``f(x, u, p)`` must equal ``model.rhs`` with those inputs and parameters, and the Jacobians CasADi
takes of it (``casadi.jacobian`` of an MX graph, as IPOPT's interface does) must equal the
compiled ``model.jacobian``, ``model.input_jacobian`` and ``model.param_jacobian``, all to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from appell.design import to_casadi, to_casadi_external  # noqa: E402
from appell.errors import AppellError  # noqa: E402
from test_sensitivities import sens_model  # noqa: E402,F401  (the session's compiled models)


#: the two bridges: a Python callback around the compiled functions, and CasADi's external C interface
BRIDGES = {"callback": to_casadi, "external": to_casadi_external}


@pytest.mark.parametrize("bridge", list(BRIDGES))
@pytest.mark.parametrize("key", ["rigid", "smooth_joint_laws"])
def test_to_casadi_equals_rhs_and_its_jacobians(sens_model, key, bridge):  # noqa: F811
    model = sens_model(key)
    names = list(model.sensitivity_params)[:5]
    f = BRIDGES[bridge](model, names)
    nx, nq = len(model.x_names), len(model.q_names)
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", nq), ca.MX.sym("p", len(names))
    y = f(x, u, p)
    jac = ca.Function("jacobians", [x, u, p], [ca.jacobian(y, x), ca.jacobian(y, u), ca.jacobian(y, p)])
    rng = np.random.default_rng(4)
    base = model.params()
    for _ in range(3):
        xv = model.x0 + 0.1 * rng.standard_normal(nx)
        uv = rng.standard_normal(nq)
        pv = np.array([base[model.param_names.index(n)] for n in names]) * (1 + 0.1 * rng.random(len(names)))
        full = base.copy()
        for n, v in zip(names, pv):
            full[model.param_names.index(n)] = v
        ref = model.rhs(0.0, xv, full, uv)
        out = np.asarray(f(xv, uv, pv)).ravel()
        assert np.max(np.abs(out - ref)) <= 1e-12 * np.max(np.abs(ref))
        jx, ju, jp = (np.asarray(a) for a in jac(xv, uv, pv))
        for got, want in ((jx, model.jacobian(0.0, xv, full, uv)), (ju, model.input_jacobian(0.0, xv, full)),
                          (jp, model.param_jacobian(0.0, xv, full, uv, params=names))):
            assert got.shape == want.shape
            assert np.max(np.abs(got - want)) <= 1e-12 * max(np.max(np.abs(want)), 1e-300)


@pytest.mark.parametrize("bridge", list(BRIDGES))
def test_to_casadi_refuses_unknown_parameters(sens_model, bridge):  # noqa: F811
    with pytest.raises(AppellError, match="nope"):
        BRIDGES[bridge](sens_model("rigid"), ["nope"])


@pytest.mark.parametrize("bridge", list(BRIDGES))
def test_ipopt_solves_a_small_problem_through_the_bridge(sens_model, bridge):  # noqa: F811
    """IPOPT gets the exact Jacobian: find the torque that holds the chain's first link still at its
    initial state (x_dot[nq] = 0), a root problem with a known answer (the inverse dynamics)."""
    model = sens_model("rigid")
    f = BRIDGES[bridge](model)
    nq = len(model.q_names)
    x0 = model.x0.copy()
    x0[nq:] = 0.0
    u = ca.MX.sym("u", nq)
    xdot = f(x0, u, ca.DM.zeros(0, 1))
    nlp = {"x": u, "f": ca.sumsqr(u), "g": xdot[nq:]}
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                          "ipopt.hessian_approximation": "limited-memory"})
    sol = solver(x0=np.zeros(nq), lbg=0, ubg=0)
    assert solver.stats()["success"]
    tau = model.inverse_dynamics(0.0, x0[:nq], x0[nq:], np.zeros(nq))[:nq]
    np.testing.assert_allclose(np.asarray(sol["x"]).ravel(), tau, rtol=1e-7, atol=1e-9)
