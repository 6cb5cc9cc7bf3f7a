"""Identification with appell.design.fit: parameters of a flexible arm from a noisy synthetic tip path.

The arm is the rotating, extending Euler-Bernoulli boom of ``examples/rotating_extending_link.toml``
(motor torque, prescribed slide, rigid tail, stiffening, payload) with Coulomb and viscous friction
at its joint. Its tip path is simulated at known parameters, noise is added, and the fit must
recover Young's modulus, the Kelvin-Voigt damping, the payload and the Coulomb friction within two
standard errors of the covariance it reports. The CLI runs the same from a CSV.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import appell
from appell.cli import main
from appell.design import fit, read_data
from appell.errors import AppellError, NameNotFound

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NAMES = ["boom.youngs_modulus", "boom.kelvin_voigt", "boom.payload_mass", "boom.q_coulomb"]
OUTPUTS = ["boom.tip.x", "boom.tip.y", "boom.tip.z"]
SIGMA = 2e-5  # m, the noise of the measured tip
START = {"boom.youngs_modulus": 6.0e10, "boom.kelvin_voigt": 2e-4, "boom.payload_mass": 0.25,
         "boom.q_coulomb": 0.03}


def boom_toml() -> str:
    """The example with another name and friction at the joint (its one link's table comes last)."""
    text = (EXAMPLES / "rotating_extending_link.toml").read_text()
    text = text.replace('name = "rotating_extending_link"', 'name = "fit_boom"', 1)
    return text + 'friction = { revolute = { coulomb = 0.05, viscous = 0.02, regularization = 0.01 } }\n'


def boom_spec():
    return appell.Spec.from_dict(__import__("tomllib").loads(boom_toml()))


@pytest.fixture(scope="session")
def boom(appell_cache):
    return appell.build(boom_spec(), parameters=NAMES)


@pytest.fixture(scope="session")
def measured(boom):
    t = np.linspace(0.0, 1.5, 151)
    tip = appell.simulate(boom, (0.0, 1.5), t_eval=t, rtol=1e-10, atol=1e-13).points()["boom.tip"]
    rng = np.random.default_rng(2026)
    return {"t": t, **{o: tip[:, k] + SIGMA * rng.standard_normal(len(t)) for k, o in enumerate(OUTPUTS)}}


def test_fit_recovers_every_parameter_within_two_sigma(boom, measured):
    truth = {n: boom.params()[boom.param_names.index(n)] for n in NAMES}
    f = fit(boom, measured, START, outputs=OUTPUTS, weights=1 / SIGMA)
    assert f.success, f.message
    for n in NAMES:
        assert abs(f.estimates[n] - truth[n]) < 2 * f.stderr[n], (n, f.estimates[n], truth[n], f.stderr[n])
        assert f.stderr[n] < 0.05 * abs(truth[n])  # identified, not merely within a huge interval
        lo, hi = f.confidence[n]
        assert lo < f.estimates[n] < hi
    assert np.all(np.linalg.eigvalsh(f.covariance) > 0)
    assert 0.7 < f.sigma2 < 1.3  # weights 1 / sigma: the residuals are the noise
    assert set(f.residuals) == set(OUTPUTS) and all(len(r) == 151 for r in f.residuals.values())
    assert isinstance(f.result, appell.Result)
    # the finite-difference Jacobian reaches the same optimum
    fd = fit(boom, measured, START, outputs=OUTPUTS, weights=1 / SIGMA, jac="2-point")
    for n in NAMES:
        assert abs(fd.estimates[n] - f.estimates[n]) < 0.1 * f.stderr[n], n


def test_fit_in_log_space_reaches_the_same_optimum_and_covariance(boom, measured):
    """log=True fits the logarithms: the same optimum, and the covariance of the parameters themselves."""
    lin = fit(boom, measured, START, outputs=OUTPUTS, weights=1 / SIGMA)
    lg = fit(boom, measured, START, outputs=OUTPUTS, weights=1 / SIGMA, log=True)
    assert lg.success, lg.message
    for n in NAMES:
        assert abs(lg.estimates[n] - lin.estimates[n]) < 0.05 * lin.stderr[n], n
        assert lg.stderr[n] == pytest.approx(lin.stderr[n], rel=1e-3), n
    with pytest.raises(AppellError, match=r"log: 'boom.q_coulomb' starts at 0"):
        fit(boom, measured, {"boom.q_coulomb": 0.0}, outputs=OUTPUTS, log=True)
    with pytest.raises(NameNotFound, match=r"log: \['boom.mass'\]"):
        fit(boom, measured, START, outputs=OUTPUTS, log=["boom.mass"])


def test_fit_refuses_bad_input_naming_the_field(boom, measured):
    with pytest.raises(NameNotFound, match="boom.tip_w"):
        fit(boom, measured, ["boom.payload_mass"], outputs=["boom.tip_w"])
    with pytest.raises(NameNotFound, match="no_such"):
        fit(boom, measured, ["no_such"], outputs=OUTPUTS)
    with pytest.raises(NameNotFound, match=r"boom.tip.x, boom.tip.y or boom.tip.z"):
        fit(boom, measured, ["boom.payload_mass"], outputs=["boom.tip"])
    with pytest.raises(AppellError, match="time column"):
        fit(boom, {"boom.tip.x": measured["boom.tip.x"]}, ["boom.payload_mass"], outputs=["boom.tip.x"])


def test_cli_fit_from_a_csv(boom, measured, tmp_path, capsys):
    path = tmp_path / "tip.csv"
    cols = ["t"] + OUTPUTS
    rows = np.column_stack([measured[c] for c in cols])
    np.savetxt(path, rows, delimiter=",", header=",".join(cols), comments="")
    t, data = read_data(path, OUTPUTS)
    np.testing.assert_array_equal(t, measured["t"])
    spec_path = tmp_path / "boom.toml"
    spec_path.write_text(boom_toml())
    out = tmp_path / "fit.json"
    code = main(["fit", str(spec_path), str(path), "--param", "boom.payload_mass=0.3", "--param", "boom.q_coulomb",
                 *sum((["--output", o] for o in OUTPUTS), []), *sum((["--weight", f"{o}={1 / SIGMA}"]
                                                                    for o in OUTPUTS), []), "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "boom.payload_mass" in text and "95 % interval" in text
    import json

    saved = json.loads(out.read_text())
    assert abs(saved["estimates"]["boom.payload_mass"] - 0.2) < 2 * saved["stderr"]["boom.payload_mass"]
    assert main(["fit", str(spec_path), str(path), "--param", "boom.payload_mass", "--output", "boom.tip_v"]) == 2
    assert "boom.tip_v" in capsys.readouterr().err


def test_gallery_example_identifies_the_boom(boom):
    """examples/identify_boom.py, as a user runs it: every estimate within 2 sigma of its truth."""
    import runpy

    ns = runpy.run_path(str(EXAMPLES / "identify_boom.py"))
    model, truth, result = ns["identify"](samples=101)
    for n in ns["NAMES"]:
        assert abs(result.estimates[n] - truth[n]) < 2 * result.stderr[n], n
