"""Flexible beams in free motion against geometrically exact references (rung 3 of the ladder, external).

The references are Exudyn ANCF-cable runs stored next to the scripts that
produced them (``benchmarks/reference/``), converged in mesh and step:

* a 1 m strip clamped to a FREE hub (rotary inertia 10, 1, 0.1 % of the
  beam's) kicked by a sin^2 torque pulse to peak tip deflections of 0.5, 5 and
  7 % of its length (``free_hub_<case>.json``; every stored case is checked);
* a free two-link flexible chain with a point mass at the elbow, kicked by the
  same kind of pulse, linear and to 5 % deflection (``free_chain_*.json``);
* the backbone of a clamped-free strip's first mode: its frequency shift at
  tip amplitudes of 5 to 15 % (``backbone.json``).

appell runs each with 6 modes per plane and the default stiffening
(``"consistent"``), as :mod:`benchmarks.free_motion` does (which also has every
form at 2, 4 and 6 modes, a table and a figure). The targets:

* free hub: the hub angle within 0.5 % and the tip deflection within 1.0 % of
  the reference's peak over the whole history, on every case;
* chain: at 5 % deflection no further from the reference than in the linear
  case (the error of the clamped-free mode basis itself, 0.5 / 0.2 / 2.1 / 3.9 %
  for theta1 / theta2 / tip1_v / tip2_v at 6 modes: link 2's root is a hinge)
  plus 0.5 % (angles) and 1.0 % (tips);
* backbone: the shift within 10 % of Exudyn's at every amplitude (met at 5 and 7.5 %; missed at 10,
  12.5 and 15 %, which are strict expected failures: the curvature energy stops at fourth order).

And the second-order form is measurably worse on the free hub: from 5 %
deflection it misses the tip target by far (5.3-40 % of the peak, against
0.02-0.29 % for the consistent form).

Build cost: the 6-mode consistent models of the hub and of the clamped strip
(the spin-up topology of ``test_stiffening``) take about a minute each, the
second-order hub seconds; the chain (two 6-mode links) is marked slow.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/ is not installed
from benchmarks import free_motion  # noqa: E402

HUB_CASES = free_motion.free_hub_cases()
#: the default stiffening (``stiffening = true``) and the mode count of the targets
DEFAULT, MODES = "consistent", 6
#: targets, % of the reference's peak
ANGLE_TARGET, TIP_TARGET = 0.5, 1.0
#: backbone: appell's frequency shift within this fraction of Exudyn's
SHIFT_TARGET = 0.10


def _hub_runs(build_model, form):
    out = {}
    for case in HUB_CASES:
        ref = free_motion.free_hub_reference(case)
        model = build_model(free_motion.free_hub_spec(ref["meta"]["case"], MODES, form))
        out[case] = free_motion.run_free_hub(model, ref)["dev"]
    return out


@pytest.fixture(scope="module")
def hub(build_model):
    """``{case: {"theta": %, "tip_v": %}}`` of the consistent form at 6 modes (one compiled model: the hub
    inertia, the torque and its pulse are runtime data)."""
    return _hub_runs(build_model, DEFAULT)


@pytest.fixture(scope="module")
def backbone(build_model):
    """appell's backbone (consistent, 6 modes): ``omega_L`` and per stored amplitude the measured shift."""
    ref = free_motion.backbone_reference()
    model = build_model(free_motion.backbone_spec(ref["meta"]["case"], MODES, DEFAULT))
    return free_motion.run_backbone(model, ref)


def test_the_default_stiffening_is_the_consistent_form():
    import appell

    assert free_motion.FORMS[0] == DEFAULT
    assert appell.Link("beam", stiffening=True).stiffening == DEFAULT


def test_free_motion_references_are_converged():
    assert HUB_CASES, "no free_hub_<case>.json in benchmarks/reference"
    for case in HUB_CASES:
        ref = free_motion.free_hub_reference(case)
        assert ref["convergence"]["converged"], case
        for key in free_motion.HUB_OUTPUTS:
            assert ref["convergence"][key]["error_estimate_pct"] < 0.1, (case, key)
    for case in free_motion.CHAINS:
        ref = free_motion.free_chain_reference(case)
        assert ref["convergence"]["converged"], case
        assert max(ref["reference"]["error_estimate_pct"][k] for k in free_motion.CHAIN_OUTPUTS) < 0.1, case
    bb = free_motion.backbone_reference()
    assert bb["checks"]["linear_frequency"]["passed"]
    for p in bb["reference"]["points"]:
        if p["amplitude"] > 0.01:
            assert p["shift_uncertainty"] < 0.01 * p["shift"], p  # the reference's shift to 1 %


def test_the_linear_chain_reference_equals_finite_elements():
    """The linear chain by Euler–Bernoulli finite elements, without appell or Exudyn: the case definition (hub,
    hinge, elbow mass, pulse, outputs and signs) is the reference's to 0.03 % of the peaks."""
    fe = free_motion.chain_linear_fe()
    assert max(fe["dev"].values()) < 0.05, fe["dev"]


@pytest.mark.parametrize("case", HUB_CASES)
def test_free_hub_follows_the_exact_beam(hub, case):
    """Hub angle within 0.5 %, tip deflection within 1.0 % of the peak over the whole history (measured at 6
    modes: theta <= 0.032 %, tip_v <= 0.30 %, the lightest hub at 7 % the furthest)."""
    dev = hub[case]
    assert dev["theta"] < ANGLE_TARGET, dev
    assert dev["tip_v"] < TIP_TARGET, dev


def test_second_order_stiffening_is_worse_on_a_free_hub(build_model, hub):
    """The second-order form (Gibbs function and potential truncated at second order) on the same cases: alike
    at 0.5 % deflection, but from 5 % it misses the tip target everywhere (measured 5.3-40 % of the peak,
    theta 0.53-3.7 %) and is more than 10 times further off than the consistent form in both outputs (measured
    at least 65 times)."""
    second = _hub_runs(build_model, "second-order")
    large = [c for c in HUB_CASES if not c.startswith("d0p5")]
    assert large
    for case in large:
        assert second[case]["tip_v"] > 5 * TIP_TARGET, (case, second[case])
        for key in free_motion.HUB_OUTPUTS:
            assert second[case][key] > 10 * hub[case][key], (case, key, second[case], hub[case])


@pytest.mark.slow
def test_free_chain_at_large_deflection_is_as_close_as_the_linear_one(build_model):
    """At 5 % deflection (the chain swings to 0.2 / -0.54 rad) each output within its linear-case deviation
    (the mode basis's own error) plus 0.5 % (angles) or 1.0 % (tips), and in the default (clamped-loaded)
    basis within 0.05 % (angles) and 0.15 % (tips) in both cases. Measured at 6 modes: linear 0.003 / 0.002 /
    0.011 / 0.041 %, large 0.007 / 0.018 / 0.028 / 0.068 % (theta1, theta2, tip1_v, tip2_v; the clamped-free
    basis: linear 0.495 / 0.200 / 2.05 / 3.89 %, large 0.514 / 0.195 / 2.13 / 3.48 %)."""
    dev = {}
    for case in free_motion.CHAINS:
        ref = free_motion.free_chain_reference(case)
        model = build_model(free_motion.free_chain_spec(ref["meta"]["case"], MODES, DEFAULT))
        dev[case] = free_motion.run_free_chain(model, ref)["dev"]
    for key in free_motion.CHAIN_OUTPUTS:
        margin = ANGLE_TARGET if key.startswith("theta") else TIP_TARGET
        assert dev["large"][key] <= dev["linear"][key] + margin, (key, dev)
        for case in free_motion.CHAINS:
            assert dev[case][key] <= (0.05 if key.startswith("theta") else 0.15), (case, key, dev)


def test_backbone_measures_the_linear_frequency(backbone):
    """The measurement itself: appell's linear first frequency is the clamped-free ``beta_1^2 sqrt(EI / rho A
    L^4)`` and its free vibration at 0.1 % amplitude, timed like the reference's (zero crossings of the first
    modal coordinate, line fit), shifts by Exudyn's 1.94e-8 to 1e-9."""
    assert math.isclose(backbone["omega_L"], backbone["omega_L_reference"], rel_tol=1e-10)
    small = backbone["points"][0]
    assert small["amplitude"] < 0.01
    assert abs(small["shift"] - small["reference_shift"]) < 1e-9, small


#: amplitudes (of L) where the consistent form is known to miss the backbone target (measured 0.828, 0.733 and
#: 0.619 of Exudyn's shift): strict, so a model that meets it there turns these into failures to be promoted
BACKBONE_MISSED = {0.1, 0.125, 0.15}


def _backbone_amplitudes():
    out = []
    for p in free_motion.backbone_reference()["reference"]["points"]:
        if p["amplitude"] <= 0.01:
            continue
        missed = any(math.isclose(p["amplitude"], a) for a in BACKBONE_MISSED)
        marks = [pytest.mark.xfail(strict=True, reason="the curvature energy stops at fourth order: the shift "
                                   "needs its sixth-order part from 10 % on (README: Geometric stiffening)")] \
            if missed else []
        out.append(pytest.param(p["amplitude"], marks=marks))
    return out


@pytest.mark.parametrize("amplitude", _backbone_amplitudes())
def test_backbone_frequency_shift_follows_the_exact_beam(backbone, amplitude):
    """The first-mode frequency shift within 10 % of Exudyn's at tip amplitude ``amplitude`` of L.

    Measured at 6 modes (converged in modes: 2 and 4 give the same to 1e-3): 0.957, 0.903, 0.828, 0.733 and
    0.619 of Exudyn's shift at 5, 7.5, 10, 12.5 and 15 %, so the target is missed from 10 % on. The shortfall
    grows as A^2 (a sixth-order term of the Lagrangian): the consistent form keeps the foreshortening's
    fourth-order part in an exact kinetic energy (its product with the second-order part is of sixth order)
    but its curvature energy stops at fourth order; a one-mode model with that kinetic energy gives 0.963 ...
    0.670 with the curvature to fourth order and 1.007 ... 1.055 with it to sixth
    (:func:`benchmarks.free_motion.one_mode_shift`)."""
    point = next(p for p in backbone["points"] if p["amplitude"] == amplitude)
    assert abs(point["ratio"] - 1.0) < SHIFT_TARGET, point
