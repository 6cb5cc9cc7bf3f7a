"""Profiles: values, exact derivatives, holding outside their span, spec tables."""

import dataclasses
import math

import numpy as np
import pytest

from appell.errors import SpecError
from appell.profiles import (
    Constant,
    Cycloidal,
    FromCallable,
    Profile,
    Quintic,
    Sine,
    Table,
    as_profile,
    profile_from_dict,
)

SAMPLE_PROFILES = [
    Constant(1.25),
    Cycloidal(start=-0.35, travel=0.7, duration=0.5),
    Quintic(start=0.2, travel=-1.5, duration=2.0),
    Sine(amplitude=0.3, frequency=1.7, phase=0.4, offset=-0.1),
    Table(t=[0.0, 0.3, 0.7, 1.0, 1.6], values=[0.0, 0.5, 0.2, -0.4, 1.0]),
    Table(t=[0.0, 0.5, 1.0], values=[1.0, 2.0, 0.0]),
]


def _central_differences(p, t, h=1e-5):
    f_plus, f0, f_minus = p(t + h)[0], p(t)[0], p(t - h)[0]
    fd_plus, fd_minus = p(t + h)[1], p(t - h)[1]
    return (f_plus - f_minus) / (2 * h), (fd_plus - fd_minus) / (2 * h), f0


@pytest.mark.parametrize("profile", SAMPLE_PROFILES, ids=lambda p: type(p).__name__)
@pytest.mark.parametrize("t", [0.07, 0.21, 0.33, 0.45, 0.91])
def test_derivatives_match_finite_differences(profile, t):
    f, fd, fdd = profile(t)
    fd_num, fdd_num, _ = _central_differences(profile, t)
    assert fd == pytest.approx(fd_num, rel=1e-6, abs=1e-7)
    assert fdd == pytest.approx(fdd_num, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("profile", SAMPLE_PROFILES, ids=lambda p: type(p).__name__)
def test_returns_python_floats(profile):
    out = profile(0.2)
    assert len(out) == 3 and all(type(v) is float for v in out)


def test_cycloidal_is_seed_000_eq_28():
    u0, ut, T = -0.35, 0.7, 0.5
    p = Cycloidal(u0, ut, T)
    for t in np.linspace(0.0, T, 11):
        expected = u0 + (ut / T) * (t - (T / (2 * math.pi)) * math.sin(2 * math.pi * t / T))
        assert p(t)[0] == pytest.approx(expected, abs=1e-14)


def test_cycloidal_derivatives_closed_form():
    u0, ut, T = 0.0, math.pi, 0.5
    p = Cycloidal(u0, ut, T)
    t = 0.13
    assert p(t)[1] == pytest.approx(ut / T * (1 - math.cos(2 * math.pi * t / T)))
    assert p(t)[2] == pytest.approx(ut / T * (2 * math.pi / T) * math.sin(2 * math.pi * t / T))


@pytest.mark.parametrize("cls", [Cycloidal, Quintic])
def test_motion_profiles_rest_at_both_ends_and_hold_outside(cls):
    p = cls(start=0.2, travel=0.5, duration=0.8)
    assert p(-1.0) == (0.2, 0.0, 0.0)
    assert p(0.0) == pytest.approx((0.2, 0.0, 0.0), abs=1e-15)
    assert p(0.8) == pytest.approx((0.7, 0.0, 0.0), abs=1e-12)
    assert p(5.0) == (pytest.approx(0.7), 0.0, 0.0)
    # continuous at the ends: just inside, the velocity and value are close to the held ones
    assert p(1e-6)[0] == pytest.approx(0.2, abs=1e-9)
    assert p(0.8 - 1e-6)[0] == pytest.approx(0.7, abs=1e-9)


def test_quintic_midpoint_is_half_travel_at_peak_velocity():
    p = Quintic(start=1.0, travel=2.0, duration=4.0)
    f, fd, fdd = p(2.0)
    assert f == pytest.approx(2.0)
    assert fd == pytest.approx(2.0 * 30 / 16 / 4.0)  # travel * 30 tau^2 (1-tau)^2 / T at tau = 1/2
    assert fdd == pytest.approx(0.0, abs=1e-14)


def test_sine_value_uses_frequency_in_hz():
    p = Sine(amplitude=2.0, frequency=0.5, phase=0.0, offset=1.0)
    assert p(0.5) == pytest.approx((3.0, 0.0, -2.0 * math.pi**2), abs=1e-12)
    assert Sine(1.0, 1.0)(0.0) == pytest.approx((0.0, 2 * math.pi, 0.0))


def test_constant_has_zero_derivatives():
    assert Constant(3)(12.0) == (3.0, 0.0, 0.0)
    assert type(Constant(3).value) is float


def test_table_passes_through_its_points_and_holds_outside():
    t, v = [0.0, 0.3, 0.7, 1.0, 1.6], [0.0, 0.5, 0.2, -0.4, 1.0]
    p = Table(t, v)
    for ti, vi in zip(t, v):
        assert p(ti)[0] == pytest.approx(vi, abs=1e-14)
    assert p(-0.1) == (0.0, 0.0, 0.0)
    assert p(2.0) == (1.0, 0.0, 0.0)


def test_table_with_four_points_reproduces_a_cubic_exactly():
    # not-a-knot end conditions: a cubic is reproduced; natural ones would bend it at the ends
    def cubic(x):
        return 1.0 - 2.0 * x + 0.5 * x**2 + 3.0 * x**3

    t = [0.0, 0.4, 1.1, 2.0]
    p = Table(t, [cubic(x) for x in t])
    assert p(1.7)[0] == pytest.approx(cubic(1.7), abs=1e-12)
    assert p(0.0)[2] == pytest.approx(1.0, abs=1e-10)  # 2 * 0.5


def test_table_with_three_points_uses_natural_ends():
    p = Table([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    assert p(0.0)[2] == pytest.approx(0.0, abs=1e-14)
    assert p(2.0)[2] == pytest.approx(0.0, abs=1e-14)


def test_table_with_two_points_is_a_line():
    p = Table([1.0, 3.0], [0.0, 4.0])
    assert p(2.0) == pytest.approx((2.0, 2.0, 0.0), abs=1e-14)


@pytest.mark.parametrize(
    "t, values, path",
    [
        ([0.0, 0.5, 0.5, 1.0], [0, 1, 2, 3], "Table.t"),
        ([0.0, 1.0, 0.5], [0, 1, 2], "Table.t"),
        ([0.0], [1.0], "Table.t"),
        ([0.0, 1.0], [1.0, 2.0, 3.0], "Table.values"),
        ([0.0, float("nan")], [1.0, 2.0], "Table.t[1]"),
    ],
)
def test_bad_tables_are_rejected_with_path(t, values, path):
    with pytest.raises(SpecError) as info:
        Table(t, values)
    assert path in [p for p, _ in info.value.problems]


def test_callable_returning_triple_is_used_as_is():
    p = FromCallable(lambda t: (t * t, 2 * t, 2.0))
    assert p(3.0) == (9.0, 6.0, 2.0)


def test_callable_returning_float_gets_numerical_derivatives():
    p = FromCallable(math.sin)
    f, fd, fdd = p(0.7)
    assert f == math.sin(0.7)
    assert fd == pytest.approx(math.cos(0.7), abs=1e-8)
    assert fdd == pytest.approx(-math.sin(0.7), abs=1e-6)


def test_callable_returning_garbage_raises():
    with pytest.raises(TypeError):
        FromCallable(lambda t: (1.0, 2.0))(0.0)


def test_profiles_are_immutable():
    p = Cycloidal(0.0, 1.0, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.travel = 2.0


def test_constructor_checks_duration():
    with pytest.raises(SpecError, match="duration"):
        Cycloidal(0.0, 1.0, 0.0)
    with pytest.raises(SpecError, match="duration"):
        Quintic(0.0, 1.0, -1.0)


def test_constructor_rejects_bool_as_number():
    with pytest.raises(SpecError, match="expected a number"):
        Constant(True)


# ---- spec tables ---------------------------------------------------------


@pytest.mark.parametrize("profile", SAMPLE_PROFILES, ids=lambda p: type(p).__name__)
def test_to_dict_round_trips(profile):
    d = profile.to_dict()
    again = profile_from_dict(d)
    assert again == profile
    assert again(0.3) == profile(0.3)


def test_from_dict_builds_each_kind():
    p = profile_from_dict({"profile": "cycloidal", "start": 0, "travel": 1, "duration": 2})
    assert p == Cycloidal(0.0, 1.0, 2.0) and type(p.start) is float
    assert profile_from_dict({"profile": "sine", "amplitude": 1, "frequency": 2}) == Sine(1.0, 2.0, 0.0, 0.0)
    assert profile_from_dict({"profile": "constant", "value": -4}) == Constant(-4.0)
    assert profile_from_dict({"profile": "quintic", "start": 0, "travel": 1, "duration": 1}) == Quintic(0, 1, 1)
    assert profile_from_dict({"profile": "table", "t": [0, 1], "values": [2, 3]}) == Table((0.0, 1.0), (2.0, 3.0))


def test_unknown_key_names_path_and_allowed_keys():
    with pytest.raises(SpecError) as info:
        profile_from_dict({"profile": "cycloidal", "start": 0, "travel": 1, "duraton": 1},
                          "link[0].revolute")
    paths = [p for p, _ in info.value.problems]
    assert "link[0].revolute.duraton" in paths
    assert "link[0].revolute.duration" in paths  # and the real one is missing
    message = str(info.value)
    assert "start, travel, duration" in message
    assert 'did you mean "duration"' in message


def test_unknown_kind_lists_the_kinds():
    with pytest.raises(SpecError) as info:
        profile_from_dict({"profile": "cycloid"}, "link[2].prismatic")
    assert info.value.problems[0][0] == "link[2].prismatic.profile"
    assert '"constant", "cycloidal", "quintic", "sine", "table"' in str(info.value)


def test_missing_kind_is_reported():
    with pytest.raises(SpecError) as info:
        profile_from_dict({"value": 1.0}, "x")
    assert info.value.problems[0][0] == "x.profile"


def test_zero_duration_is_reported_at_its_path():
    with pytest.raises(SpecError) as info:
        profile_from_dict({"profile": "quintic", "start": 0, "travel": 1, "duration": 0}, "link[1].prismatic")
    assert [p for p, _ in info.value.problems] == ["link[1].prismatic.duration"]
    assert "fix:" in str(info.value)


def test_bool_and_string_are_not_numbers_in_tables():
    with pytest.raises(SpecError) as info:
        profile_from_dict({"profile": "sine", "amplitude": True, "frequency": "fast"}, "p")
    assert sorted(p for p, _ in info.value.problems) == ["p.amplitude", "p.frequency"]


def test_callable_kind_cannot_be_loaded():
    with pytest.raises(SpecError, match="callable"):
        profile_from_dict(FromCallable(math.sin).to_dict())


def test_as_profile_accepts_profiles_numbers_tables_and_callables():
    c = Cycloidal(0, 1, 1)
    assert as_profile(c) is c
    assert as_profile(2) == Constant(2.0)
    assert as_profile({"profile": "constant", "value": 1}) == Constant(1.0)
    p = as_profile(math.cos)
    assert isinstance(p, FromCallable) and isinstance(p, Profile)


@pytest.mark.parametrize("bad", ["fast", [1.0, 2.0], None, True, float("inf")])
def test_as_profile_rejects_other_values_with_path(bad):
    with pytest.raises(SpecError) as info:
        as_profile(bad, "link[0].revolute.torque")
    assert info.value.problems[0][0] == "link[0].revolute.torque"
