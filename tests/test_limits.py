"""A beam stays in its collar: prescribed slides are checked before a run, free ones watched during it."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

import appell
from appell.errors import AppellError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _example(name, **prismatic):
    d = tomllib.loads((EXAMPLES / f"{name}.toml").read_text())
    d.pop("simulate", None)
    link = next(link for link in d["link"] if "prismatic" in link)
    link["prismatic"].update(prismatic)
    return d


@pytest.mark.parametrize("name, travel, coordinate, bound", [
    ("rotating_extending_link", -0.6, "boom.eta", "(0, 1.2] m"),   # retracts the flexible front to nothing
    ("two_link_rp", 3.0, "arm.eta", "[0, 0.8] m"),                  # slides a 0.8 m rigid beam 3 m out
])
def test_a_prescribed_slide_out_of_the_collar_is_refused_before_the_run(name, travel, coordinate, bound):
    model = appell.build(_example(name, travel=travel))  # the shipped preset: same topology
    with pytest.raises(AppellError, match=r"prescribed motion leaves the collar at t = [0-9.]+ s") as info:
        appell.simulate(model, (0.0, 2.0))
    assert coordinate in str(info.value) and bound in str(info.value)
    # within the travel the spec gives, the same model runs
    appell.simulate(appell.build(EXAMPLES / f"{name}.toml"), (0.0, 0.2), samples=5)


def test_the_bounds_follow_parameter_overrides():
    model = appell.build(EXAMPLES / "rotating_extending_link.toml")  # extends 0.4 m of a 1.2 m boom, front 0.5
    appell.simulate(model, (0.0, 0.1), samples=3)
    with pytest.raises(AppellError, match=r"boom\.eta = .*\(length = 0\.85 m\)"):
        appell.simulate(model, (0.0, 2.0), p={"boom.length": 0.85})


@pytest.fixture(scope="module")
def pushed_out():
    """The boom with a free slide pushed outwards by a constant 20 N: it leaves the collar at about 0.24 s."""
    d = _example("rotating_extending_link")
    d["name"] = "limits_free_slide"
    d["link"][0]["prismatic"] = {"mode": "free", "initial": 0.0, "force": {"profile": "constant", "value": 20.0}}
    return appell.build(d)


def test_a_free_slide_leaving_its_collar_stops_the_run_and_keeps_it(pushed_out):
    model = pushed_out
    hits = {}
    for method, kw in (("RK45", {}), ("dopri5", {}), ("rk4", {"dt": 1e-3})):
        with pytest.raises(appell.MotionLimitError, match=r"boom.eta = .* front length must stay in \(0, 1.2\]") as e:
            appell.simulate(model, (0.0, 3.0), method=method, samples=301, **kw)
        err = e.value
        assert err.name == "boom.eta" and 0.2 < err.t < 0.3
        r = err.result
        assert r is not None and len(r.t) > 10 and r.t[-1] <= err.t
        assert np.all(r["boom.eta"] <= 0.7) and np.all(np.diff(r.t) > 0)
        hits[method] = err.t
    # scipy's event locates the crossing; the C integrators stop at the end of the step past it
    assert hits["RK45"] <= hits["dopri5"] < hits["RK45"] + 0.01
    assert hits["RK45"] <= hits["rk4"] <= hits["RK45"] + 1e-3 + 1e-9


def test_a_free_slide_must_start_inside(pushed_out):
    x0 = pushed_out.x0.copy()
    x0[pushed_out.q_names.index("boom.eta")] = 0.75
    for controllers in (None, []):  # [] takes the model's cached drive: a refusal must not leave it watched
        with pytest.raises(AppellError, match=r"x0: boom.eta = 0.75 m .* start inside the collar"):
            appell.simulate(pushed_out, (0.0, 1.0), x0=x0, controllers=controllers)
    try:
        pushed_out.rhs(0.0, x0)
    except FloatingPointError:  # an indefinite mass matrix out of the collar is all that may happen
        pass


def test_a_users_terminal_event_ends_a_watched_run_normally(pushed_out):
    def early(t, s):
        return t - 0.1

    early.terminal = True
    r = appell.simulate(pushed_out, (0.0, 3.0), method="RK45", events=early, samples=301)
    assert 0.09 < r.t[-1] <= 0.1


def test_the_models_own_drive_is_left_unwatched(pushed_out):
    model = pushed_out
    with pytest.raises(appell.MotionLimitError):
        appell.simulate(model, (0.0, 3.0), method="dopri5", controllers=[])  # the cached open-loop drive
    x = model.x0.copy()
    x[model.q_names.index("boom.eta")] = 0.75  # outside: model.rhs is the plain rhs again, no watch left over
    try:
        model.rhs(0.0, x)
    except FloatingPointError:  # the mass matrix of a beam out of its collar may be indefinite: that is all
        pass
