"""Rigid chains against Pinocchio: mass matrix, bias forces, inverse dynamics, points.

Random spatial chains of 1 to 8 links with R, P and RP joints (each length
has at least one prismatic part), random offsets, bodies, payloads and
gravity. Pinocchio builds the same chain (see ``conftest.PinChain``) and
computes ``M`` with CRBA and ``b(q, v) = rnea(q, v, 0)``, so appell's
``M qdd = f`` must give ``M == crba`` and ``f == -rnea(q, v, 0)``.
"""

import numpy as np
import pytest

from conftest import PinChain, chain_spec, full_params, random_params, random_state, rel_err

pytest.importorskip("pinocchio")

TOL = 1e-10
CHAINS = [
    ("RP",),
    ("RP", "RP"),
    ("R", "P", "RP"),
    ("R", "RP", "P", "R"),
    ("P", "R", "RP", "R", "P"),
    ("RP", "R", "P", "R", "RP", "R"),
    ("R", "P", "R", "RP", "R", "P", "R"),
    ("RP", "R", "P", "RP", "R", "P", "R", "RP"),
]
IDS = ["-".join(j) for j in CHAINS]
DRAWS, STATES = 3, 4


def cases(build_model, joints, seed):
    """``(model, p, pin chain, x, q, v)`` over random parameter draws and states."""
    model = build_model(chain_spec(joints))
    rng = np.random.default_rng(seed)
    for _ in range(DRAWS):
        p = random_params(rng, model)
        chain = PinChain(model.spec, full_params(model, p))
        for _ in range(STATES):
            x = random_state(rng, model)
            n = len(model.q_names)
            values = dict(zip(model.q_names, x[:n]))
            rates = dict(zip(model.q_names, x[n:]))
            yield model, p, chain, x, chain.vector(values), chain.vector(rates)


def to_pin_order(model, chain):
    """Permutation taking vectors over ``model.q_names`` to Pinocchio's order."""
    return np.array([model.q_names.index(n) for n in sorted(chain.index, key=chain.index.get)])


@pytest.mark.parametrize("joints", CHAINS, ids=IDS)
def test_mass_matrix_equals_pinocchio_crba(build_model, joints):
    for model, p, chain, x, q, v in cases(build_model, joints, seed=10 + len(joints)):
        perm = to_pin_order(model, chain)
        M = model.mass_matrix(0.0, x, p)[np.ix_(perm, perm)]
        assert rel_err(M, chain.crba(q)) < TOL


@pytest.mark.parametrize("joints", CHAINS, ids=IDS)
def test_forcing_equals_minus_pinocchio_bias_forces(build_model, joints):
    for model, p, chain, x, q, v in cases(build_model, joints, seed=20 + len(joints)):
        perm = to_pin_order(model, chain)
        f = model.forcing(0.0, x, p, u=np.zeros(len(model.q_names)))[perm]
        assert rel_err(f, -chain.rnea(q, v, np.zeros_like(v))) < TOL


@pytest.mark.parametrize("joints", CHAINS, ids=IDS)
def test_inverse_dynamics_equals_pinocchio_rnea(build_model, joints):
    rng = np.random.default_rng(5)
    for model, p, chain, x, q, v in cases(build_model, joints, seed=30 + len(joints)):
        perm = to_pin_order(model, chain)
        n = len(model.q_names)
        qdd = rng.normal(size=n)
        tau = model.inverse_dynamics(0.0, x[:n], x[n:], qdd, p)
        assert model.effort_names == model.q_names
        assert rel_err(tau[perm], chain.rnea(q, v, qdd[perm])) < TOL


@pytest.mark.parametrize("joints", [CHAINS[2], CHAINS[7]], ids=[IDS[2], IDS[7]])
def test_collar_and_tip_points_equal_pinocchio_kinematics(build_model, joints):
    for model, p, chain, x, q, v in cases(build_model, joints, seed=40 + len(joints)):
        points = model.points(0.0, x, p)
        reference = chain.points(q)
        assert sorted(points) == sorted(reference)
        for name, ref in reference.items():
            assert np.linalg.norm(points[name] - ref) <= 1e-12 * (1.0 + np.linalg.norm(ref)), name


def test_random_chain_parameters_change_the_dynamics(build_model):
    """Guards the comparison itself: the overrides reach the compiled model."""
    model = build_model(chain_spec(CHAINS[3]))
    rng = np.random.default_rng(3)
    x = random_state(rng, model)
    M1 = model.mass_matrix(0.0, x, random_params(rng, model))
    M2 = model.mass_matrix(0.0, x, random_params(rng, model))
    assert rel_err(M1, M2) > 1e-3
