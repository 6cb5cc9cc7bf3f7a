"""Time profiles for joint inputs and prescribed coordinates.

A profile is an immutable object; calling it at a time ``t`` (s) returns the
value and its exact first and second time derivatives as Python floats::

    f, fd, fdd = Cycloidal(start=0.0, travel=0.5, duration=0.5)(0.1)

The kinds, with their keys in a spec file (``profile = "<kind>"``):

- ``constant``  (``value``)
- ``cycloidal`` (``start``, ``travel``, ``duration``): seed 000 eq. 28,
  ``u(t) = u0 + (ut/T) [t - (T/2 pi) sin(2 pi t/T)]``, held before 0 and after ``T``
- ``quintic``   (``start``, ``travel``, ``duration``): rest to rest,
  ``start + travel (10 tau^3 - 15 tau^4 + 6 tau^5)``, ``tau = t/T``, held outside ``[0, T]``
- ``sine``      (``amplitude``, ``frequency`` in Hz, ``phase`` in rad, ``offset``)
- ``table``     (``t``, ``values``): cubic spline, held at the end values outside the table

plus :class:`FromCallable` for a Python function (not expressible in a file).

Profile tables are read and checked with :mod:`appell._checks`, like every
other spec table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar

import numpy as np

from appell._checks import (
    INVALID,
    Number,
    NumberList,
    Problems,
    REQUIRED,
    _did_you_mean,
    _quoted,
    is_real,
    join,
    read_table,
    show,
)
from appell.errors import SpecError

__all__ = [
    "Profile",
    "Constant",
    "Cycloidal",
    "Quintic",
    "Sine",
    "Table",
    "FromCallable",
    "profile_from_dict",
    "as_profile",
]


# --------------------------------------------------------------------------
# Profiles
# --------------------------------------------------------------------------


class Profile:
    """Base class: ``profile(t) -> (value, first derivative, second derivative)``.

    Subclasses are frozen dataclasses that declare ``kind`` (the name in a spec
    file) and ``schema`` (their keys); their fields are checked on construction.
    """

    kind: ClassVar[str]
    schema: ClassVar[dict[str, Any]] = {}

    def __post_init__(self) -> None:
        problems = Problems()
        values = _read_fields(type(self), problems, {k: getattr(self, k) for k in self.schema},
                              type(self).__name__)
        problems.raise_if_any()
        for key, value in values.items():
            object.__setattr__(self, key, value)

    @classmethod
    def check(cls, problems: Problems, values: dict, path: str) -> None:
        """Rules between fields, after each field was read; override where needed."""

    def __call__(self, t: float) -> tuple[float, float, float]:
        raise NotImplementedError

    def to_dict(self) -> dict:
        """The spec-file table of this profile (inverse of :func:`profile_from_dict`)."""
        out: dict[str, Any] = {"profile": self.kind}
        for key in self.schema:
            value = getattr(self, key)
            out[key] = list(value) if isinstance(value, tuple) else value
        return out


def _read_fields(cls, problems: Problems, value: Any, path: str, also=()) -> dict | None:
    values = read_table(problems, value, path, cls.schema, also)
    if values is None:
        return None
    before = len(problems)
    cls.check(problems, values, path)
    return values if len(problems) == before else None


_DURATION = Number(lower=0.0, strict=True)


@dataclass(frozen=True)
class Constant(Profile):
    """``value`` at all times."""

    value: float

    kind: ClassVar[str] = "constant"
    schema: ClassVar[dict] = {"value": Number()}

    def __call__(self, t: float) -> tuple[float, float, float]:
        return (self.value, 0.0, 0.0)


@dataclass(frozen=True)
class Cycloidal(Profile):
    """Seed 000 eq. 28: ``start + travel (tau - sin(2 pi tau) / (2 pi))``, ``tau = t/duration``.

    Rest to rest with zero acceleration at both ends; held at ``start`` for
    ``t < 0`` and at ``start + travel`` for ``t > duration`` (s).
    """

    start: float
    travel: float
    duration: float

    kind: ClassVar[str] = "cycloidal"
    schema: ClassVar[dict] = {"start": Number(), "travel": Number(), "duration": _DURATION}

    def __call__(self, t: float) -> tuple[float, float, float]:
        T = self.duration
        if t <= 0.0:
            return (self.start, 0.0, 0.0)
        if t >= T:
            return (self.start + self.travel, 0.0, 0.0)
        w = 2.0 * math.pi / T
        s, c = math.sin(w * t), math.cos(w * t)
        rate = self.travel / T
        return (self.start + rate * (t - s / w), rate * (1.0 - c), rate * w * s)


@dataclass(frozen=True)
class Quintic(Profile):
    """Rest to rest: ``start + travel (10 tau^3 - 15 tau^4 + 6 tau^5)``, held outside ``[0, duration]``."""

    start: float
    travel: float
    duration: float

    kind: ClassVar[str] = "quintic"
    schema: ClassVar[dict] = {"start": Number(), "travel": Number(), "duration": _DURATION}

    def __call__(self, t: float) -> tuple[float, float, float]:
        T = self.duration
        if t <= 0.0:
            return (self.start, 0.0, 0.0)
        if t >= T:
            return (self.start + self.travel, 0.0, 0.0)
        x = t / T
        f = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
        fd = 30.0 * x * x * (1.0 - x) ** 2
        fdd = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
        return (self.start + self.travel * f, self.travel * fd / T, self.travel * fdd / (T * T))


@dataclass(frozen=True)
class Sine(Profile):
    """``offset + amplitude sin(2 pi frequency t + phase)``; frequency in Hz, phase in rad."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    offset: float = 0.0

    kind: ClassVar[str] = "sine"
    schema: ClassVar[dict] = {"amplitude": Number(), "frequency": Number(),
                              "phase": Number(0.0), "offset": Number(0.0)}

    def __call__(self, t: float) -> tuple[float, float, float]:
        w = 2.0 * math.pi * self.frequency
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        return (self.offset + self.amplitude * s, self.amplitude * w * c, -self.amplitude * w * w * s)


@dataclass(frozen=True)
class Table(Profile):
    """Cubic spline through ``(t[i], values[i])``; held at the end values outside ``[t[0], t[-1]]``.

    Not-a-knot end conditions from 4 points on, natural ones for 2 or 3
    points.  ``t`` must increase strictly and have at least 2 entries.
    """

    t: tuple[float, ...]
    values: tuple[float, ...]
    _spline: Any = field(init=False, repr=False, compare=False, default=None)

    kind: ClassVar[str] = "table"
    schema: ClassVar[dict] = {"t": NumberList(), "values": NumberList()}

    @classmethod
    def check(cls, problems: Problems, values: dict, path: str) -> None:
        t, v = values["t"], values["values"]
        if len(t) < 2:
            problems.add(join(path, "t"), f"has {len(t)} entries", "give at least 2 times")
        if len(v) != len(t):
            problems.add(join(path, "values"), f"has {len(v)} entries but t has {len(t)}",
                         "give one value per time")
        for i in range(1, len(t)):
            if not t[i] > t[i - 1]:
                problems.add(join(path, "t"), f"is not strictly increasing (t[{i - 1}] = {t[i - 1]:g}, "
                             f"t[{i}] = {t[i]:g})", "sort the times and remove repeated ones")
                break

    def __post_init__(self) -> None:
        super().__post_init__()
        from scipy.interpolate import CubicSpline  # scipy is slow to import; only tables need it

        bc = "not-a-knot" if len(self.t) >= 4 else "natural"
        object.__setattr__(self, "_spline", CubicSpline(self.t, self.values, bc_type=bc))

    def __call__(self, t: float) -> tuple[float, float, float]:
        if t < self.t[0]:
            return (self.values[0], 0.0, 0.0)
        if t > self.t[-1]:
            return (self.values[-1], 0.0, 0.0)
        s = self._spline
        return (float(s(t)), float(s(t, 1)), float(s(t, 2)))


_STEP_1 = 1e-6  # central difference step for the first derivative (s)
_STEP_2 = 1e-4  # and for the second: h = 1e-6 would lose ~1e-4 relative to round-off


@dataclass(frozen=True)
class FromCallable(Profile):
    """A Python function ``fn(t)`` returning a float or ``(f, fd, fdd)``.

    A plain float gets its derivatives from central differences; return the
    triple where the derivatives matter (prescribed coordinates).
    """

    fn: Callable[[float], Any]

    kind: ClassVar[str] = "callable"
    schema: ClassVar[dict] = {}

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise SpecError([("FromCallable.fn", f"expected a callable, got {show(self.fn)}; "
                              "fix: pass a function of time t")])

    def _eval(self, t: float):
        out = np.asarray(self.fn(t), dtype=float)
        if out.shape not in ((), (3,)):
            raise TypeError(f"profile function {self.fn!r} returned shape {out.shape}; return a float "
                            "or a (value, first derivative, second derivative) tuple")
        return out

    def __call__(self, t: float) -> tuple[float, float, float]:
        out = self._eval(t)
        if out.shape == (3,):
            return (float(out[0]), float(out[1]), float(out[2]))
        f = float(out)
        h1, h2 = _STEP_1, _STEP_2
        fd = (float(self._eval(t + h1)) - float(self._eval(t - h1))) / (2.0 * h1)
        fdd = (float(self._eval(t + h2)) - 2.0 * f + float(self._eval(t - h2))) / (h2 * h2)
        return (f, fd, fdd)

    def to_dict(self) -> dict:
        return {"profile": "callable"}


KINDS: dict[str, type[Profile]] = {cls.kind: cls for cls in (Constant, Cycloidal, Quintic, Sine, Table)}


def read_profile_table(problems: Problems, value: Any, path: str, also: tuple[str, ...] = ()) -> Any:
    """Read a profile table ``{profile = "<kind>", ...}``; INVALID if it has problems.

    ``also`` are keys the caller handles (``mode`` of an inline coordinate).
    """
    if not isinstance(value, Mapping):
        problems.add(path, f"expected a profile table, got {show(value)}",
                     'write e.g. { profile = "constant", value = 0.0 }')
        return INVALID
    kind = value.get("profile", REQUIRED)
    if kind is REQUIRED:
        problems.add(join(path, "profile"), "missing", f"add profile = one of {_quoted(KINDS)}")
        return INVALID
    if kind == "callable":
        problems.add(join(path, "profile"), "a callable profile cannot be written in a spec file",
                     "use a table profile, or set the Python function on the Coordinate")
        return INVALID
    cls = KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        problems.add(join(path, "profile"), f"unknown profile {show(kind)}{_did_you_mean(kind, KINDS)}",
                     f"use one of {_quoted(KINDS)}")
        return INVALID
    values = _read_fields(cls, problems, value, path, also=(*also, "profile"))
    return INVALID if values is None else cls(**values)


def read_profile(problems: Problems, value: Any, path: str) -> Any:
    """Read anything :func:`as_profile` accepts; INVALID if it has problems."""
    if isinstance(value, Profile):
        return value
    if is_real(value):
        x = Number().read(problems, value, path)
        return INVALID if x is INVALID else Constant(x)
    if isinstance(value, Mapping):
        return read_profile_table(problems, value, path)
    if callable(value):
        return FromCallable(value)
    problems.add(path, f"expected a profile, got {show(value)}",
                 'give a number, a table like { profile = "constant", value = 0.0 } or a function of t')
    return INVALID


def profile_from_dict(d: dict, path: str = "profile") -> Profile:
    """Build a profile from its spec table, e.g. ``{"profile": "cycloidal", "start": 0,
    "travel": 1, "duration": 0.5}``; raises :class:`SpecError` naming ``path``."""
    problems = Problems()
    result = read_profile_table(problems, d, path)
    problems.raise_if_any()
    return result


def as_profile(obj: Any, path: str = "profile") -> Profile:
    """A profile from a Profile (returned as is), a number (:class:`Constant`), a
    spec table (:func:`profile_from_dict`) or a callable (:class:`FromCallable`)."""
    problems = Problems()
    result = read_profile(problems, obj, path)
    problems.raise_if_any()
    return result
