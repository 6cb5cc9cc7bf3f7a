"""Energy: conservation along free motion, and agreement with Pinocchio's energies.

Rigid R/P/RP spatial chains of 1 to 4 links with random parameters, gravity
on, no damping, friction or input, every coordinate free: ``T + V`` must stay
constant along a tight DOP853 integration of ``model.rhs``. The energies
themselves are checked against Pinocchio, so a conserved but wrong energy
cannot pass.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import PinChain, chain_spec, full_params, random_params, random_state, rel_err

# the 1..4-link topologies of test_pinocchio: compiled once for both
CHAINS = [("RP",), ("RP", "RP"), ("R", "P", "RP"), ("R", "RP", "P", "R")]
IDS = ["-".join(j) for j in CHAINS]


def energy_drift(model, p, x0, t_end=2.0):
    """``max |E(t) - E(0)| / max(|T| + |V|)`` along the integrated motion, and the solution."""
    pv = model.params(p)
    u = np.zeros(len(model.q_names))
    sol = solve_ivp(model.rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12,
                    args=(pv, u), dense_output=False)
    assert sol.success, sol.message
    TV = np.array([model.energy(t, x, pv) for t, x in zip(sol.t, sol.y.T)])
    E = TV.sum(axis=1)
    scale = np.abs(TV).sum(axis=1).max()
    return np.abs(E - E[0]).max() / scale, sol, TV


@pytest.mark.parametrize("joints", CHAINS, ids=IDS)
def test_total_energy_is_conserved_in_free_motion(build_model, joints):
    model = build_model(chain_spec(joints))
    rng = np.random.default_rng(100 + len(joints))
    p = random_params(rng, model)
    x0 = random_state(rng, model)
    x0[len(model.q_names):] *= 2.0  # brisk rotations, not only sliding under gravity
    drift, sol, TV = energy_drift(model, p, x0)
    # the run must exchange kinetic and potential energy, else conservation says little
    assert np.ptp(TV[:, 0]) > 1e-2 * np.abs(TV).sum(axis=1).max()
    assert len(sol.t) > 20
    assert drift < 1e-8, f"relative energy drift {drift:.3e} over 2 s"


@pytest.mark.parametrize("joints", CHAINS, ids=IDS)
def test_kinetic_and_potential_energy_equal_pinocchio(build_model, joints):
    pytest.importorskip("pinocchio")
    model = build_model(chain_spec(joints))
    rng = np.random.default_rng(200 + len(joints))
    n = len(model.q_names)
    for _ in range(3):
        p = random_params(rng, model)
        chain = PinChain(model.spec, full_params(model, p))
        for _ in range(3):
            x = random_state(rng, model)
            q = chain.vector(dict(zip(model.q_names, x[:n])))
            v = chain.vector(dict(zip(model.q_names, x[n:])))
            T_ref, V_ref = chain.energy(q, v)
            T, V = model.energy(0.0, x, p)
            assert rel_err(T, T_ref) < 1e-12
            # V is zero at the base origin in both; compare on the scale of T + |V|
            assert abs(V - V_ref) < 1e-12 * (abs(V_ref) + T_ref)


def test_kinetic_energy_is_half_qd_M_qd(build_model):
    model = build_model(chain_spec(CHAINS[3]))
    rng = np.random.default_rng(7)
    n = len(model.q_names)
    for _ in range(5):
        p = random_params(rng, model)
        x = random_state(rng, model)
        T, _ = model.energy(0.0, x, p)
        qd = x[n:]
        assert rel_err(T, 0.5 * qd @ model.mass_matrix(0.0, x, p) @ qd) < 1e-12


def test_energy_drift_detects_a_non_conservative_force(build_model):
    """Guards the drift measure: a small constant torque makes it fail clearly."""
    model = build_model(chain_spec(CHAINS[1]))
    rng = np.random.default_rng(101)
    p = random_params(rng, model)
    x0 = random_state(rng, model)
    pushed = model.with_inputs({"l0.q": 0.05})
    pv = pushed.params(p)
    sol = solve_ivp(lambda t, x: pushed.rhs(t, x, pv), (0.0, 2.0), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    TV = np.array([pushed.energy(t, x, pv) for t, x in zip(sol.t, sol.y.T)])
    E = TV.sum(axis=1)
    assert np.abs(E - E[0]).max() / np.abs(TV).sum(axis=1).max() > 1e-6
