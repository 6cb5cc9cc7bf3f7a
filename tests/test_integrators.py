"""The integrators in C (appell._drive: ``rk4``, ``dopri5``, ``radau5``) against scipy and known solutions."""

import math
from pathlib import Path

import numpy as np
import pytest

import appell
from appell.errors import AppellError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def presets():
    # shipped compiled: a rigid arm with a prescribed slide and inputs, a flexible boom with a
    # prescribed extension and a torque, and the Korayem arm (flexible links, backlash, friction, PID)
    return {name: appell.build(EXAMPLES / f"{name}.toml")
            for name in ("two_link_rp", "rotating_extending_link", "korayem2017_two_link")}


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("name, t_end", [("two_link_rp", 1.0), ("rotating_extending_link", 0.5),
                                         ("korayem2017_two_link", 0.3)])
def test_dopri5_is_scipys_rk45_in_c(presets, name, t_end):
    model = presets[name]
    kw = dict(rtol=1e-10, atol=1e-12, samples=61)
    ours = appell.simulate(model, (0.0, t_end), method="dopri5", **kw)
    ref = appell.simulate(model, (0.0, t_end), method="RK45", **kw)
    assert _rel(ours.x, ref.x) < 1e-8
    if ref.z.size:  # the PID integrals too
        assert _rel(ours.z, ref.z) < 1e-8
    # the same algorithm: the same steps, up to a decision flipped by round-off
    assert abs(ours.stats["nfev"] - ref.stats["nfev"]) <= 0.01 * ref.stats["nfev"] + 12
    assert ours.stats["steps"] > 0 and ours.stats["rejected"] >= 0


def test_rk4_in_c_takes_the_steps_of_the_python_rk4(presets):
    from appell.simulate import rk4

    model = presets["rotating_extending_link"]
    drive = model.drive()
    x0 = model.x0
    t_eval = np.linspace(0.0, 0.4, 23)
    t_c, x_c = drive.rk4(0.0, 0.4, x0, 3e-3, t_eval)
    t_py, x_py = rk4(drive, (0.0, 0.4), x0, 3e-3, t_eval)
    assert _rel(x_c, x_py) < 1e-12
    t_c, x_c = drive.rk4(0.0, 0.4, x0, 3e-3)  # every step, the last one shortened to end at 0.4
    t_py, x_py = rk4(drive, (0.0, 0.4), x0, 3e-3)
    np.testing.assert_array_equal(t_c, t_py)
    assert t_c[-1] == 0.4 and _rel(x_c, x_py) < 1e-12


def test_rk4_is_of_order_four(presets):
    model = presets["two_link_rp"]
    ref = appell.simulate(model, (0.0, 0.5), method="dopri5", rtol=1e-13, atol=1e-14, samples=2).x[-1]
    errors = [np.max(np.abs(appell.simulate(model, (0.0, 0.5), method="rk4", dt=dt, samples=2).x[-1] - ref))
              for dt in (0.02, 0.01, 0.005)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(12 < r < 20 for r in ratios), (errors, ratios)  # 2^4 = 16


@pytest.fixture(scope="module")
def two_inertia(tmp_path_factory):
    """A slide (mass m) driven through a spring K by a motor (reflected inertia n^2 J): the twist
    delta = eta_motor - eta oscillates as delta0 cos(omega t), omega^2 = K (1/(n^2 J) + 1/m)."""
    m, J, n, K, delta0 = 2.0, 1e-5, 100.0, 400.0, 0.01
    spec = {
        "name": "two_inertia_dopri5", "gravity": [0.0, 0.0, 0.0],
        "link": [{"name": "slide", "joint": "P", "prismatic": {"mode": "free"}, "front_length": 0.1,
                  "body": {"mass": m},
                  "transmission": {"prismatic": {"rotor_inertia": J, "gear_ratio": n, "stiffness": K,
                                                 "motor_initial": delta0}}}],
    }
    omega = math.sqrt(K * (1 / (n * n * J) + 1 / m))
    return appell.build(spec), omega, delta0


def test_dopri5_meets_its_tolerance_on_a_known_solution(two_inertia):
    model, omega, delta0 = two_inertia
    t_end = 5 * 2 * math.pi / omega
    i_m, i_l = model.q_names.index("slide.eta_motor"), model.q_names.index("slide.eta")
    for rtol, bound in ((1e-6, 1e-4), (1e-10, 1e-8)):
        r = appell.simulate(model, (0.0, t_end), method="dopri5", rtol=rtol, atol=1e-14, samples=400)
        delta = r.x[:, i_m] - r.x[:, i_l]
        exact = delta0 * np.cos(omega * r.t)
        assert np.max(np.abs(delta - exact)) < bound * delta0, rtol


def test_bad_integration_arguments_are_refused(presets):
    model = presets["two_link_rp"]
    for kw, what in ((dict(t_span=(0.0, math.inf)), "t_span"), (dict(t_span=(1.0, 0.5)), "t_span"),
                     (dict(t_span=(0.0, 1.0), method="rk4", dt=-0.1), "dt"),
                     (dict(t_span=(0.0, 1.0), method="rk4", dt=0.0), "dt"),
                     (dict(t_span=(0.0, 1.0), method="rk4", dt=5.0), "dt"),
                     (dict(t_span=(0.0, 1.0), samples=1), "samples"),
                     (dict(t_span=(0.0, 1.0), samples=0), "samples"),
                     (dict(t_span=(0.0, 1.0), t_eval=[0.5, 0.2]), "t_eval"),
                     (dict(t_span=(0.0, 1.0), t_eval=[0.0, 2.0]), "t_eval"),
                     (dict(t_span=(0.0, 1.0), method="dopri5", inputs=lambda t, x: np.zeros(2)), "dopri5"),
                     (dict(t_span=(0.0, 1.0), method="dopri5", dense_output=True), "dopri5"),
                     (dict(t_span=(0.0, 1.0), method="euler"), "rk4"),
                     (dict(t_span=(0.0, 1.0), x0=[np.nan, 0.0, 0.0, 0.0]), "x0"),
                     (dict(t_span=(0.0, 1.0), x0=[1j, 0.0, 0.0, 0.0]), "x0"),
                     (dict(t_span=(0.0, 1.0), rtol=-1.0), "rtol"),
                     (dict(t_span=(0.0, 1.0), atol=np.inf), "atol"),
                     (dict(t_span=(0.0, 1.0), p={"arm.payload_mass": -1.0}), "arm.payload_mass"),
                     (dict(t_span=(0.0, 1.0), p={"gravity_z": -np.inf}), "gravity_z")):
        span = kw.pop("t_span")
        with pytest.raises(AppellError, match=what):
            appell.simulate(model, span, **kw)


@pytest.mark.parametrize("method", ["dopri5", "RK45", "rk4"])
def test_a_failing_rhs_says_why(presets, method):
    model = presets["rotating_extending_link"]
    massless = {"boom.density": 0.0, "boom.payload_mass": 0.0, "boom.payload_Ixx": 0.0, "boom.payload_Iyy": 0.0,
                "boom.payload_Izz": 0.0}
    kw = {"dt": 1e-3} if method == "rk4" else {}
    with pytest.raises(FloatingPointError, match=r"singular at t=0, the first evaluation \(at boom.q\): that coordinate moves no"):
        appell.simulate(model, (0.0, 0.1), method=method, p=massless, **kw)
    nan_torque = {"boom.q": appell.FromCallable(lambda t: (math.nan if t > 0.05 else 0.0, 0.0, 0.0))}
    with pytest.raises(FloatingPointError, match=r"the input on boom.q is nan at t=0.05"):
        appell.simulate(model, (0.0, 0.1), method=method, inputs=nan_torque, **kw)


def test_rk4_ends_exactly_at_the_end_of_the_span(presets):
    model = presets["two_link_rp"]
    dt = 0.1 / (10 + 5e-10)  # ten steps and a sliver: the last step must still end at t1
    for t_eval in (None, np.linspace(0.0, 0.1, 5)):
        t, x = model.drive().rk4(0.0, 0.1, np.concatenate([model.x0]), dt, t_eval)
        assert t[-1] == 0.1 and np.all(np.isfinite(x)) and np.max(np.abs(x)) < 100


def test_dt_is_only_read_by_rk4_and_a_fully_prescribed_model_takes_the_rk4_grid(presets):
    model = presets["two_link_rp"]
    r = appell.simulate(model, (0.0, 0.0005), method="RK45", dt=1e-3, samples=3)  # dt unused: no complaint
    assert r.t[-1] == 0.0005
    arm = appell.build(EXAMPLES / "cylindrical_arm.toml")  # every coordinate prescribed
    r = appell.simulate(arm, (0.0, 0.1), method="rk4", dt=0.01)
    assert len(r.t) == 11 and r.t[-1] == 0.1


def test_dopri5_refuses_what_scipy_refuses(presets):
    model = presets["two_link_rp"]
    with pytest.raises(AppellError, match="max_step"):
        appell.simulate(model, (0.0, 0.1), method="dopri5", max_step=0.0)
    with pytest.raises(AppellError, match="first_step"):
        appell.simulate(model, (0.0, 0.1), method="dopri5", first_step=-1e-3)
    with pytest.warns(UserWarning, match="below 100 \\* machine epsilon"):
        ours = appell.simulate(model, (0.0, 0.05), method="dopri5", rtol=1e-16, atol=1e-14, samples=3)
    ref = appell.simulate(model, (0.0, 0.05), method="RK45", rtol=1e-16, atol=1e-14, samples=3)
    assert ours.stats["nfev"] == ref.stats["nfev"]


def test_a_run_past_max_steps_stops_with_a_message(presets):
    model = presets["two_link_rp"]
    for method, kw, fragment in (("dopri5", {}, "after 10 steps"), ("RK45", {}, "rhs evaluations"),
                                 ("rk4", {"dt": 1e-3}, "takes 2000 RK4 steps")):
        with pytest.raises(AppellError, match=fragment):
            appell.simulate(model, (0.0, 2.0), method=method, max_steps=10, **kw)
    assert appell.simulate(model, (0.0, 0.2), method="dopri5", max_steps=None, samples=3).t[-1] == 0.2
    with pytest.raises(AppellError, match="max_steps"):
        appell.simulate(model, (0.0, 0.2), max_steps=0)


# -- radau5 and the analytic Jacobian in scipy's implicit methods ------------------------------------------


@pytest.mark.parametrize("name, t_end", [("two_link_rp", 1.0), ("rotating_extending_link", 0.3),
                                         ("korayem2017_two_link", 0.3)])
def test_radau5_is_scipys_radau_in_c(presets, name, t_end):
    """The same algorithm with the same analytic Jacobian: the same trajectory and nearly the same steps
    (LU round-off may flip a step decision)."""
    model = presets[name]
    kw = dict(rtol=1e-9, atol=1e-12, samples=61)
    ours = appell.simulate(model, (0.0, t_end), method="radau5", **kw)
    ref = appell.simulate(model, (0.0, t_end), method="Radau", **kw)
    assert _rel(ours.x, ref.x) < 1e-7
    if ref.z.size:
        assert _rel(ours.z, ref.z) < 1e-7
    assert abs(ours.stats["nfev"] - ref.stats["nfev"]) <= 0.03 * ref.stats["nfev"] + 20
    assert ours.stats["njev"] >= 1 and ours.stats["nlu"] >= 2 and ours.stats["steps"] > 0
    assert set(ours.stats) >= {"nfev", "njev", "nlu", "steps", "rejected", "seconds"}


def test_radau5_on_flexible_links_behind_flexible_joints_matches_lsoda(presets):
    """The Korayem arm (Timoshenko links, flexible transmissions with backlash, friction, PID): stiff."""
    model = presets["korayem2017_two_link"]
    ours = appell.simulate(model, (0.0, 0.5), method="radau5", rtol=1e-10, atol=1e-13, samples=51)
    ref = appell.simulate(model, (0.0, 0.5), method="LSODA", rtol=1e-10, atol=1e-13, samples=51)
    assert _rel(ours.x, ref.x) < 1e-6


def test_radau5_meets_its_tolerance_on_a_known_solution(two_inertia):
    model, omega, delta0 = two_inertia
    t_end = 5 * 2 * math.pi / omega
    i_m, i_l = model.q_names.index("slide.eta_motor"), model.q_names.index("slide.eta")
    for rtol, bound in ((1e-6, 1e-4), (1e-10, 1e-8)):
        r = appell.simulate(model, (0.0, t_end), method="radau5", rtol=rtol, atol=1e-14, samples=400)
        delta = r.x[:, i_m] - r.x[:, i_l]
        assert np.max(np.abs(delta - delta0 * np.cos(omega * r.t))) < bound * delta0, rtol


def test_scipys_implicit_methods_get_the_analytic_jacobian(presets, monkeypatch):
    """Radau, BDF and LSODA are handed the compiled Jacobian (and call it: once per ``njev``); ``jac=None``
    gives scipy's finite differences, to the same solution."""
    import scipy.integrate

    real, seen = scipy.integrate.solve_ivp, {}  # appell.simulate imports it from there at the call

    def spy(f, t_span, x0, **kw):
        jac = kw.get("jac")
        seen.update(jac=jac, calls=0)
        if callable(jac):
            def counted(t, x):
                seen["calls"] += 1
                return jac(t, x)

            kw["jac"] = counted
        return real(f, t_span, x0, **kw)

    monkeypatch.setattr(scipy.integrate, "solve_ivp", spy)
    model = presets["rotating_extending_link"]
    kw = dict(rtol=1e-8, atol=1e-11, samples=21)
    analytic = appell.simulate(model, (0.0, 0.2), method="Radau", **kw)
    assert callable(seen["jac"]) and seen["calls"] == analytic.stats["njev"] >= 1
    numeric = appell.simulate(model, (0.0, 0.2), method="Radau", jac=None, **kw)
    assert seen["jac"] is None and numeric.stats["njev"] >= 1
    assert _rel(analytic.x, numeric.x) < 1e-6
    for method in ("BDF", "LSODA"):
        r = appell.simulate(model, (0.0, 0.2), method=method, **kw)
        assert callable(seen["jac"]) and seen["calls"] >= 1, method
        assert r.stats["njev"] >= 1 and _rel(r.x, analytic.x) < 1e-5, method


def test_progress_reports_the_simulated_time(presets, monkeypatch):
    import importlib

    monkeypatch.setattr(importlib.import_module("appell.simulate"), "PROGRESS_SECONDS", 0.0)  # every step
    model = presets["two_link_rp"]
    for method in ("rk4", "dopri5", "radau5"):
        lines = []
        appell.simulate(model, (0.0, 0.2), method=method, dt=0.01, samples=3, progress=lines.append)
        steps = [ln for ln in lines if ln.startswith("t = ")]
        assert len(steps) >= 5 and steps[-1] == "t = 0.2 of 0.2 s", (method, lines[-3:])
        assert lines[-1].startswith("integrated 0.2 s in"), method


@pytest.mark.parametrize("method", ["rk4", "dopri5", "radau5"])
def test_a_run_that_cannot_go_on_carries_its_result_so_far(presets, method):
    model = presets["rotating_extending_link"]
    nan_torque = {"boom.q": appell.FromCallable(lambda t: (math.nan if t > 0.05 else 0.0, 0.0, 0.0))}
    kw = {"dt": 1e-3} if method == "rk4" else {}
    with pytest.raises(appell.IntegrationError, match=r"the input on boom.q is nan at t=0.05") as info:
        appell.simulate(model, (0.0, 0.1), method=method, inputs=nan_torque, samples=101, **kw)
    r = info.value.result
    assert r is not None and 0.03 <= r.t[-1] <= 0.05 and np.all(np.isfinite(r.x))
    assert info.value.t == r.t[-1]


@pytest.mark.parametrize("method", ["dopri5", "radau5"])
def test_adaptive_methods_meet_the_period_of_a_large_swing_pendulum(method):
    """A point mass on a massless rod released 2 rad from hanging: after one period
    T = 4 K(sin^2(theta0 / 2)) / omega0 it is back where it started, at rest."""
    from scipy.special import ellipk

    g, length, theta0 = 9.81, 0.7, 2.0
    spec = {"name": "pendulum", "gravity": [0.0, 0.0, -g],
            "link": [{"name": "rod", "joint": "R", "offset": {"rpy": [math.pi / 2, 0.0, 0.0]},
                      "revolute": {"initial": -math.pi / 2 + theta0},
                      "body": {"mass": 1.3, "com": [length, 0.0, 0.0], "inertia": [0.0] * 6}}]}
    model = appell.build(spec)
    period = 4 * ellipk(math.sin(theta0 / 2) ** 2) / math.sqrt(g / length)
    r = appell.simulate(model, (0.0, period), method=method, rtol=1e-11, atol=1e-12, samples=2)
    assert abs(r.x[-1, 0] - r.x[0, 0]) < 1e-7 and abs(r.x[-1, 1]) < 1e-6, r.x[-1]
    half = appell.simulate(model, (0.0, period / 2), method=method, rtol=1e-11, atol=1e-12, samples=2)
    assert abs(half.x[-1, 0] - (-math.pi / 2 - theta0)) < 1e-7  # the other extreme


# -- the default method ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, t_end", [("two_link_rp", 0.5), ("rotating_extending_link", 0.3),
                                         ("korayem2017_two_link", 0.1)])
def test_a_run_naming_no_method_is_dopri5_in_c(presets, name, t_end):
    """No method: the C dopri5, step for step (its counts, its trajectory), which is scipy's RK45's."""
    model = presets[name]
    kw = dict(rtol=1e-10, atol=1e-12, samples=21)
    default = appell.simulate(model, (0.0, t_end), **kw)
    named = appell.simulate(model, (0.0, t_end), method="dopri5", **kw)
    assert "steps" in default.stats and default.stats["nfev"] == named.stats["nfev"]
    assert np.array_equal(default.x, named.x)
    scipy_twin = appell.simulate(model, (0.0, t_end), method="RK45", **kw)
    assert _rel(default.x, scipy_twin.x) < 1e-7


def test_without_a_method_a_python_input_or_a_scipy_option_runs_rk45(presets):
    """What C cannot run (a Python u(t, x), a solve_ivp option) takes scipy's twin of dopri5."""
    model = presets["two_link_rp"]
    kw = dict(rtol=1e-10, atol=1e-12, samples=11)
    law = lambda t, x: -0.5 * x[2:]  # noqa: E731 - damping on both joints, in Python
    ours = appell.simulate(model, (0.0, 0.3), inputs=law, **kw)
    assert "nlu" in ours.stats  # scipy's stats
    assert np.array_equal(ours.x, appell.simulate(model, (0.0, 0.3), inputs=law, method="RK45", **kw).x)
    dense = appell.simulate(model, (0.0, 0.3), dense_output=True, **kw)
    assert dense.stats["message"] and _rel(dense.x, appell.simulate(model, (0.0, 0.3), method="dopri5", **kw).x) < 1e-7


def test_the_spec_default_method_is_dopri5_and_a_spec_may_name_a_c_method():
    data = {"name": "pendulum", "link": [{"name": "a", "joint": "R", "body": {"mass": 1.0, "com": [0.2, 0, 0]},
                                          "revolute": {"initial": 0.3}}]}
    assert appell.Spec.from_dict(data).simulate.method == "dopri5"
    for method in ("radau5", "rk4", "dopri5", "DOP853"):
        spec = appell.Spec.from_dict(dict(data, simulate={"method": method}))
        assert spec.simulate.method == method
        assert appell.Spec.from_dict(spec.to_dict()).simulate.method == method


@pytest.mark.parametrize("method, kw", [("RK45", {"max_steps": 50}), ("DOP853", {"max_steps": 50}),
                                        ("dopri5", {"max_steps": 50})])
def test_an_explicit_method_failing_on_a_stiff_model_suggests_radau5(presets, method, kw):
    """The Korayem arm (stiff transmissions, flexible links): an explicit method that diverges or gives up
    says to use radau5."""
    model = presets["korayem2017_two_link"]
    with pytest.raises(AppellError, match="radau5"):
        appell.simulate(model, (0.0, 0.5), method=method, **kw)


def test_a_python_rk4_diverging_suggests_radau5(presets):
    model = presets["korayem2017_two_link"]
    with pytest.raises((AppellError, FloatingPointError), match="radau5"):
        appell.simulate(model, (0.0, 0.5), method="rk4", dt=2e-3, inputs=lambda t, x: np.zeros(len(model.q_names)))


def test_the_cli_runs_dopri5_unless_the_spec_names_a_method(tmp_path):
    """``appell simulate``: the spec's method where it names one (the two-link arm, its method set to
    scipy's DOP853 here: the shipped examples name C methods), else dopri5."""
    import subprocess
    import sys

    text = (EXAMPLES / "two_link_rp.toml").read_text()
    named = text.replace('method = "dopri5"', 'method = "DOP853"', 1)
    assert named != text
    (tmp_path / "two_link_rp_dop853.toml").write_text(named)
    for spec, method in ((EXAMPLES / "cylindrical_arm.toml", "dopri5"), (tmp_path / "two_link_rp_dop853.toml", "DOP853")):
        example = spec.stem
        r = subprocess.run([sys.executable, "-m", "appell.cli", "simulate", spec,
                            "--out", tmp_path / example, "--t-end", "0.05"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert f"with {method} ..." in r.stderr, r.stderr
