"""A spatial two-link RP chain against sympy's KanesMethod.

The same chain is written independently with ``sympy.physics.mechanics``:
each link's collar frame is its parent's frame turned by the constant offset
rotation (``orientnew(..., "DCM", ...)``) and then by ``q`` about the new z
axis (``"Axis"``); the material origin slides by ``eta`` along the collar x
axis; the body and the payload are rigid bodies with full inertia tensors, and
gravity is an arbitrary vector. Every physical number is a symbol, so one
derivation serves all random parameter draws.
"""

import numpy as np
import pytest
import sympy as sp
from sympy.physics.mechanics import KanesMethod, Point, ReferenceFrame, RigidBody, dynamicsymbols, inertia

from conftest import chain_spec, full_params, random_params, random_state, rel_err

JOINTS = ("RP", "RP")
TOL = 1e-10


def kane_chain(model):
    """Full mass matrix and forcing of the chain by Kane's method, as numeric functions.

    Returns ``(mass_matrix_full(q, u, p), forcing_full(q, u, p))`` with ``p`` the
    parameter vector in ``model.param_names`` order, ``u = q_dot``.
    """
    P = {n: sp.Symbol(n.replace(".", "__"), real=True) for n in model.param_names}
    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    g = P["gravity_x"] * N.x + P["gravity_y"] * N.y + P["gravity_z"] * N.z
    q, u, bodies, loads = [], [], [], []
    frame, origin, prev_l0 = N, O, 0
    for link in model.spec.links:
        n = link.name
        qi, ei = dynamicsymbols(f"{n}_q {n}_eta")
        ui, vi = dynamicsymbols(f"{n}_u {n}_v")
        q += [qi, ei]
        u += [ui, vi]
        R = sp.Matrix(3, 3, [P[f"{n}.offset_R{i}{j}"] for i in (1, 2, 3) for j in (1, 2, 3)])
        # sympy's "DCM" sets parent.dcm(child), the map of child components to parent ones: R
        F = frame.orientnew(f"{n}_F", "DCM", R)
        C = F.orientnew(f"{n}_C", "Axis", (qi, F.z))
        collar = origin.locatenew(
            f"{n}_collar", (prev_l0 + P[f"{n}.offset_x"]) * frame.x + P[f"{n}.offset_y"] * frame.y
            + P[f"{n}.offset_z"] * frame.z)
        mat = collar.locatenew(f"{n}_O", ei * C.x)
        com = mat.locatenew(f"{n}_G", P[f"{n}.com_x"] * C.x + P[f"{n}.com_y"] * C.y + P[f"{n}.com_z"] * C.z)
        tip = mat.locatenew(f"{n}_tip", P[f"{n}.front_length"] * C.x)
        for pt in (collar, mat, com, tip):
            pt.set_vel(N, pt.pos_from(O).dt(N))
        J = [P[f"{n}.{k}"] for k in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")]
        Jp = [P[f"{n}.payload_{k}"] for k in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")]
        body = RigidBody(f"{n}_body", com, C, P[f"{n}.mass"], (inertia(C, *J), com))
        payload = RigidBody(f"{n}_payload", tip, C, P[f"{n}.payload_mass"], (inertia(C, *Jp), tip))
        bodies += [body, payload]
        loads += [(com, body.mass * g), (tip, payload.mass * g)]
        frame, origin, prev_l0 = C, mat, P[f"{n}.front_length"]
    kd = [qq.diff() - uu for qq, uu in zip(q, u)]
    km = KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    qs = sp.symbols(f"q0:{len(q)}", real=True)
    us = sp.symbols(f"u0:{len(u)}", real=True)
    subs = dict(zip(u, us)) | dict(zip(q, qs))
    args = [qs, us, list(P.values())]
    MM = sp.lambdify(args, km.mass_matrix_full.xreplace(subs), modules="numpy")
    FF = sp.lambdify(args, km.forcing_full.xreplace(subs), modules="numpy")
    return MM, FF


@pytest.fixture(scope="module")
def system(build_model):
    model = build_model(chain_spec(JOINTS))
    assert model.q_names == ["l0.q", "l0.eta", "l1.q", "l1.eta"]
    return model, kane_chain(model)


def cases(model, seed, draws=3, states=4):
    rng = np.random.default_rng(seed)
    for _ in range(draws):
        p = random_params(rng, model)
        pv = np.array(list(full_params(model, p).values()))
        for _ in range(states):
            yield rng, p, pv, random_state(rng, model)


def test_full_mass_matrix_equals_kanes_method(system):
    model, (MM, _) = system
    n = len(model.q_names)
    for _, p, pv, x in cases(model, seed=1):
        full = np.eye(2 * n)
        full[n:, n:] = model.mass_matrix(0.0, x, p)
        assert rel_err(full, np.array(MM(x[:n], x[n:], pv), dtype=float)) < TOL


def test_full_forcing_equals_kanes_method(system):
    model, (_, FF) = system
    n = len(model.q_names)
    for _, p, pv, x in cases(model, seed=2):
        full = np.concatenate([x[n:], model.forcing(0.0, x, p, u=np.zeros(n))])
        assert rel_err(full, np.array(FF(x[:n], x[n:], pv), dtype=float).ravel()) < TOL


def test_accelerations_equal_kanes_method(system):
    """``rhs`` (the Cholesky solve in C) against Kane's full system solved by numpy."""
    model, (MM, FF) = system
    n = len(model.q_names)
    for _, p, pv, x in cases(model, seed=3, draws=2, states=3):
        ref = np.linalg.solve(np.array(MM(x[:n], x[n:], pv), dtype=float),
                              np.array(FF(x[:n], x[n:], pv), dtype=float).ravel())
        assert rel_err(model.rhs(0.0, x, p, u=np.zeros(n)), ref) < TOL
