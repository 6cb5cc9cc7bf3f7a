"""Geometric stiffening against geometrically exact references (rung 6 of the ladder, independent and exact).

The references are Exudyn ANCF-cable histories stored next to the script that
produced them (``benchmarks/reference/``): hub-clamped spin-ups of the
Kane–Ryan–Banerjee beam to tip deflections of 1, 5 and 10 % of its length and
the original KRB spin-up (6.7 %), each converged in mesh and step to < 0.2 %
of its peak, and a beam sliding through a turning sleeve. appell runs each case
with 2, 4 and 6 modes (``benchmarks/stiffening.py``, the same comparison with a
figure):

* ``stiffening = "consistent"`` (the default, ``true``): with 6 modes within 0.5 % of
  the reference's peak over the whole history, and no worse (beyond 0.02 %)
  with each step from 2 to 4 to 6 modes (``slow``: two more compiled models); the
  sliding beam within 1.5 %;
* ``stiffening = "second-order"`` keeps its validated accuracy on these prescribed motions (6 modes
  within 0.5 %);
* ``stiffening = "exact-map"`` (the foreshortening inside the exact Gibbs
  function, linear curvature): converges away from the reference at 10 %.

The free motions where the second-order form fails (free hubs, free chains) are
``tests/test_free_motion.py``; its positive definiteness is ``tests/test_positive_definite.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/ is not installed
from benchmarks import stiffening  # noqa: E402

CASES = stiffening.SPINUPS


class Deviations(dict):
    """``deviations[case, form, modes]``: max |tip_v - reference| in % of the reference's peak, simulated on
    first use; one compiled model per form and mode count (the hub's cycloid is runtime data), so a run
    that leaves out the slow mode-convergence check compiles neither the 2- nor the 4-mode model."""

    def __init__(self, build_model):
        super().__init__()
        self.build_model = build_model

    def __missing__(self, key):
        case, form, n = key
        ref = stiffening.reference(case)
        model = self.build_model(stiffening.spinup_spec(ref["meta"]["case"], n, form))
        self[key] = stiffening.run_spinup(model, ref)["dev"]["tip_v"]
        return self[key]


@pytest.fixture(scope="module")
def deviations(build_model):
    return Deviations(build_model)


def test_references_are_converged():
    for case in CASES:
        conv = stiffening.reference(case)["convergence"]
        assert conv["converged"], case
        assert conv["mesh_pct"] < 0.2 and conv["step_pct"] < 0.2, (case, conv)


@pytest.mark.parametrize("case", CASES)
def test_consistent_stiffening_converges_to_the_exact_beam(deviations, case):
    """Measured at 6 modes: 0.001 / 0.012 / 0.045 / 0.23 % (spin1 / spin5 / spin10 / krb)."""
    assert deviations[case, "consistent", 6] < 0.5, deviations


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_consistent_stiffening_is_no_worse_with_more_modes(deviations, case):
    """2, 4 and 6 modes of the same check (two more compiled models): more modes never worse, beyond
    0.02 % of the peak, where 4 and 6 modes have converged."""
    dev = {n: deviations[case, "consistent", n] for n in stiffening.MODES}
    assert dev[4] <= dev[2] + 0.02 and dev[6] <= dev[4] + 0.02, dev


@pytest.mark.parametrize("case", CASES)
def test_second_order_stiffening_keeps_its_accuracy_on_prescribed_spin_ups(deviations, case):
    """Measured at 6 modes: 0.01 / 0.12 / 0.35 / 0.29 %; the consistent form is closer at 5 and 10 %."""
    assert deviations[case, "second-order", 6] < 0.5
    if case in ("spin5", "spin10"):
        assert deviations[case, "consistent", 6] < 0.5 * deviations[case, "second-order", 6]


def test_the_exact_map_converges_elsewhere_at_ten_percent(deviations):
    """The form kept as ``"exact-map"``: 6 modes several times further off than the consistent form."""
    assert deviations["spin10", "exact-map", 6] > 2.0
    assert deviations["spin10", "exact-map", 6] > 5 * deviations["spin10", "consistent", 6]


@pytest.mark.parametrize("case", stiffening.SLIDING)
def test_sliding_beam_agrees_with_the_reference_within_its_error(build_model, case):
    """A beam sliding through a turning sleeve, front and tail flexible, sliding prescribed or free
    (centrifugal pull-out): appell with 4 modes within 1.5 % of the peak of the front end, tail end and
    sliding coordinate, widened by the reference's own error estimate (extrapolated in mesh, step and,
    for the free case, the sleeve's length: 0.14-0.6 % and 2.3-3.6 % for the short tail's vibration).
    Measured: 0.27 / 0.85 % (prescribed), 0.12 / 1.23 / 0.07 % (free): inside 1.5 % already."""
    ref = stiffening.reference(case)
    model = build_model(stiffening.sliding_spec(ref["meta"]["parameters"], 4, "consistent"))
    dev = stiffening.run_sliding(model, ref)["dev"]
    err = ref["meta"]["error_estimate_pct_of_peak"]
    for key in ("y_front", "y_tail", "eta"):
        assert dev[key] <= 1.5 + err.get(key, 0.0), (key, dev, err)


def test_a_lost_positive_definiteness_names_the_second_order_form(build_model):
    """Korayem's arm (near-massless joint-side hub) with second-order stiffening, started 2 cm deflected:
    the error names the beams that carry it, the deflection their tips reached and what to use; the
    default (consistent) form runs the same start."""
    import appell

    spec = appell.Spec.from_toml(Path(__file__).resolve().parents[1] / "examples" / "korayem2017_two_link.toml")
    default = build_model(spec)
    x0 = default.x0.copy()
    x0[default.x_names.index("upper.v1")] = 0.02
    run = appell.simulate(default, (0.0, 0.1), x0=x0, method="dopri5")
    assert run.t[-1] == pytest.approx(0.1)
    for link in spec.links:
        link.stiffening = "second-order"
    spec.name += "_second_order"
    model = build_model(spec)
    with pytest.raises(appell.IntegrationError,
                       match=r'second-order" \(upper, forearm\).*tip deflections at t = .* upper [0-9.e-]+ %, '
                             r'forearm [0-9.e-]+ %.*"consistent"'):
        appell.simulate(model, (0.0, 0.1), x0=x0, method="dopri5")


#: the first two flapwise frequencies of a uniform cantilever spinning about its root, omega sqrt(rho A L^4 / E I),
#: at the speeds lambda = Omega sqrt(rho A L^4 / E I) (Wright, Smith, Thompson & Green 1982, J. Appl. Mech. 49)
WRIGHT_1982 = {1: (3.6816, 22.1810), 2: (4.1373, 22.6149), 3: (4.7973, 23.3203), 4: (5.5850, 24.2733),
               5: (6.4495, 25.4461), 10: (11.2023, None)}


@pytest.mark.parametrize("speed", sorted(WRIGHT_1982))
def test_spinning_cantilever_frequencies_equal_wright_1982(build_model, speed):
    """Linearised about the steady spin (rotating frame): the flapwise (``w``) frequencies are the published
    ones to 2e-4 with 6 modes, and the chordwise (``v``) ones ``sqrt(omega_flap^2 - Omega^2)``, as for a
    beam with no hub radius."""
    import math

    import appell
    import numpy as np

    case = dict(stiffening.reference("krb")["meta"]["case"])
    scale = math.sqrt(case["youngs_modulus"] * case["second_moment"]
                      / (case["density"] * case["area"] * case["length"] ** 4))
    omega = speed * scale
    spec = stiffening.spinup_spec(case, 6, "second-order").to_dict()
    spec["link"][0]["revolute"] = {"mode": "prescribed", "profile": "table", "t": [0.0, 10.0],
                                   "values": [0.0, 10.0 * omega]}  # turning at omega
    model = build_model(appell.Spec.from_dict(spec))
    ss = model.linearize(1.0, model.x0)
    w = ss.A.shape[0] // 2
    names = ss.x_names[:w]
    # one frequency per coordinate pair: split the modes by the coordinate their eigenvector lives on
    values, vectors = np.linalg.eig(ss.A)
    flap, chord = [], []
    for lam, vec in zip(values, vectors.T):
        if lam.imag <= 0:
            continue
        on = names[int(np.argmax(np.abs(vec[:w])))]
        (flap if on.startswith("beam.w") else chord).append(lam.imag / scale)
    flap, chord = np.sort(flap), np.sort(chord)
    assert len(flap) == len(chord) == 6  # every mode oscillates: none went unstable or overdamped
    for k, ref in enumerate(WRIGHT_1982[speed]):
        if ref is not None:
            assert abs(flap[k] / ref - 1.0) < 2e-4, (speed, flap[:2])
    np.testing.assert_allclose(chord[:2], np.sqrt(flap[:2] ** 2 - speed**2), rtol=1e-9)
