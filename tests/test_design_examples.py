"""The design gallery's optimal-control example, run and held to the issue's targets.

``examples/design_rest_to_rest.py``: the seed-000 sliding arm turns by 1 rad and extends by 0.2 m in
0.5 s, rest to rest, with the least residual vibration, by multiple shooting with IPOPT on appell's
C integrator. IPOPT must converge; the optimal held inputs replayed in one ``simulate`` run must give
IPOPT's state at T and its residual energy; that residual must be at least 10x below the cycloidal
profile's, with the inputs inside the motors' limits. The residual energy's quadratic form is checked
against the model's own kinetic energy.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("casadi")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import design_rest_to_rest as example  # noqa: E402

import appell  # noqa: E402


def test_vibration_form_is_the_beams_energy():
    model = appell.build(example.arm_spec("free"))
    index, M, K = example.vibration_form(model)
    assert [model.q_names[i] for i in index] == [n for n in model.q_names if n not in ("arm.q", "arm.eta")]
    nq = len(model.q_names)
    assert np.all(np.linalg.eigvalsh(M) > 0) and np.all(np.linalg.eigvalsh(K) > 0)
    # the kinetic part: the model's kinetic energy of modal rates alone, at the goal
    rng = np.random.default_rng(3)
    x = np.zeros(2 * nq)
    x[model.q_names.index("arm.q")], x[model.q_names.index("arm.eta")] = example.TURN, example.EXTEND
    x[[nq + i for i in index]] = 1e-3 * rng.standard_normal(len(index))
    kinetic, _ = model.energy(example.T, x)
    assert example.residual_energy(x, index, M, K, nq) == pytest.approx(kinetic, rel=1e-12)
    # the strain part: K is the stiffness, - d(forcing)/da, against central differences of the forcing
    goal = x.copy()
    goal[nq:] = 0.0
    h = 1e-7
    for j, i in enumerate(index):
        a, b = goal.copy(), goal.copy()
        a[i] += h
        b[i] -= h
        df = (model.forcing(example.T, a, u=np.zeros(nq)) - model.forcing(example.T, b, u=np.zeros(nq))) / (2 * h)
        np.testing.assert_allclose(-df[index], K[:, j], rtol=1e-6, atol=1e-6 * np.max(np.abs(K)))


@pytest.mark.slow  # about 30 s of CPU (18 IPOPT iterations of 20 shooting runs with sensitivities)
def test_rest_to_rest_example_meets_its_targets():
    out = example.run()
    s = out["summary"]
    print(s)
    assert s["status"] == "Solve_Succeeded"
    assert s["replay_state_gap"] <= 1e-6
    assert s["replay_energy_gap"] <= 1e-6  # of the cycloidal residual: the optimum's is at round-off
    assert s["replay_energy"] * 10 <= s["cycloidal_energy"]
    assert s["input_over_limit"] <= 1 + 1e-9
    opt = out["optimal"]
    res, _ = out["replay"]
    q = opt["model"].q_names
    at_T = res.x[np.searchsorted(res.t, example.T)]
    assert at_T[q.index("arm.q")] == pytest.approx(example.TURN, abs=1e-6)
    assert at_T[q.index("arm.eta")] == pytest.approx(example.EXTEND, abs=1e-6)
    # left alone after T, the arm stays at the goal: no joint motion, no vibration
    assert np.max(np.abs(res.x[-1] - at_T)) <= 1e-5 * np.max(np.abs(at_T))


@pytest.mark.slow  # the Korayem arm's library with its parameter derivatives, and about 10 radau5 runs of 2 s
def test_korayem_identification_recovers_every_parameter_within_two_sigma():
    import identify_korayem

    model, truth, result = identify_korayem.identify()
    print(result.summary())
    assert result.success
    assert result.sigma2 == pytest.approx(1.0, rel=0.2)  # the weights are the noise's: the residual is noise
    for n in identify_korayem.NAMES:
        assert abs(result.estimates[n] - truth[n]) <= 2 * result.stderr[n], (n, result.estimates[n], truth[n])
        assert abs(result.start[n] - truth[n]) > 5 * result.stderr[n]  # a start the data had to correct


@pytest.mark.slow  # the Korayem arm's OCP and a bisection of fixed-payload OCPs: minutes of CPU
def test_load_capacity_example_meets_its_targets():
    import design_load_capacity

    out = design_load_capacity.run()
    s = out["summary"]
    print(design_load_capacity.table(out))
    assert s["status"] == "Solve_Succeeded"
    assert s["payload"] > s["nominal"]  # the drives carry more than the spec's payload, not less
    # the replay: at the goal at rest, and inside the envelope where IPOPT imposed it (the nodes)
    assert s["replay_goal_gap"] <= 1e-5
    assert s["load_nodes"] <= 1 + 1e-6
    assert s["load_nodes"] >= 1 - 1e-3  # the payload is the torque's limit: the envelope is reached
    # the bisection: a bracket that held the OCP's payload, halved to 1e-3 of it, agrees with it
    assert s["bracket_holds"]
    assert s["bisection_low"] <= s["payload"] * (1 + 1e-3) and s["bisection_high"] >= s["payload"] * (1 - 1e-3)
    assert (s["bisection_high"] - s["bisection_low"]) <= design_load_capacity.BISECTION_TOL * s["payload"]
    assert abs(s["ratio"] - 1) <= 1e-3
    for h in out["bisection"]["history"]:
        assert h["feasible"] == (h["m"] <= s["bisection_low"])
    # a restart (IPOPT's local maximum below a payload found feasible) ends above what it restarted from
    for r in s["restarts"]:
        assert r["feasible_above"] > r["m"] and r["s"] <= 1 and s["payload"] >= r["feasible_above"] * (1 - 1e-3)
