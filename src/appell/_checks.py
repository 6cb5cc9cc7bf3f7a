"""Reading and checking spec tables: every problem names its field path and the fix.

:class:`Problems` collects ``(path, message)`` pairs; the field kinds
(:class:`Number`, :class:`Vector`, :class:`Choice`, ...) read one value each and
report what is wrong with it; :func:`read_table` applies a schema (key -> kind)
to a table and rejects unknown keys. :mod:`appell.profiles` and
:mod:`appell.spec` both use it, so profile keys and link keys are checked alike.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Callable, ClassVar

import numpy as np

from appell.errors import SpecError

# --------------------------------------------------------------------------
# Reading and checking spec tables (shared with appell.spec)
# --------------------------------------------------------------------------


class _Marker:
    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return self.name


REQUIRED = _Marker("REQUIRED")  # a field default: the key must be given
INVALID = _Marker("INVALID")  # a read result: the value had a problem (already recorded)
OMIT = _Marker("OMIT")  # a read result: accepted but not stored


def join(path: str, key: str | int) -> str:
    """``join("link[1]", "body") == "link[1].body"``, ``join("link", 1) == "link[1]"``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def show(value: Any) -> str:
    """A short description of a wrong value for a message."""
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


def is_real(value: Any) -> bool:
    """True for int and float (and numpy scalars), False for bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_sequence(value: Any) -> bool:
    return isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1)


class Problems:
    """Collects ``(path, message)`` problems so they are raised together."""

    def __init__(self) -> None:
        self.items: list[tuple[str, str]] = []

    def add(self, path: str, what: str, fix: str) -> None:
        self.items.append((path, f"{what}; fix: {fix}"))

    def __len__(self) -> int:
        return len(self.items)

    def raise_if_any(self, source: str | None = None) -> None:
        if self.items:
            raise SpecError(self.items, source=source)


@dataclass(frozen=True)
class Number:
    """A finite real number, stored as float; optionally bounded below."""

    default: Any = REQUIRED
    lower: float | None = None
    strict: bool = False  # the value must exceed ``lower``, not just reach it
    hint: ClassVar[str] = "<number>"

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if not is_real(value):
            problems.add(path, f"expected a number, got {show(value)}", "write a number such as 1.0")
            return INVALID
        x = float(value)
        if not math.isfinite(x):
            problems.add(path, f"{x} is not a finite number", "give a finite number")
            return INVALID
        if self.lower is not None and (x < self.lower or (self.strict and x == self.lower)):
            if self.strict:
                problems.add(path, f"must be > {self.lower:g}, got {x:g}", f"give a value > {self.lower:g}")
            else:
                problems.add(path, f"must be >= {self.lower:g}, got {x:g}", f"give a value >= {self.lower:g}")
            return INVALID
        return x


@dataclass(frozen=True)
class Integer:
    """A whole number (not bool), bounded below."""

    default: Any = REQUIRED
    lower: int = 0

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
            problems.add(path, f"expected a whole number, got {show(value)}", "write an integer such as 2")
            return INVALID
        if value < self.lower:
            problems.add(path, f"must be >= {self.lower}, got {value}", f"give an integer >= {self.lower}")
            return INVALID
        return int(value)


@dataclass(frozen=True)
class Boolean:
    default: Any = REQUIRED

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if not isinstance(value, (bool, np.bool_)):
            problems.add(path, f"expected true or false, got {show(value)}", "write true or false")
            return INVALID
        return bool(value)


@dataclass(frozen=True)
class Switch:
    """``false``, ``true`` (which means the word ``on``) or one of ``choices``: read as ``False`` or a word."""

    choices: tuple[str, ...]
    on: str
    default: Any = REQUIRED

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if isinstance(value, (bool, np.bool_)):
            return self.on if value else False
        if isinstance(value, str) and value in self.choices:
            return value
        problems.add(path, f"{show(value)} is not allowed{_did_you_mean(value, self.choices)}",
                     f"write false, true (= {self.on!r}) or one of {_quoted(self.choices)}")
        return INVALID


@dataclass(frozen=True)
class Vector:
    """A fixed-length list of finite numbers, stored as a tuple of floats."""

    size: int
    default: Any = REQUIRED

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if not is_sequence(value) or len(value) != self.size:
            problems.add(path, f"expected a list of {self.size} numbers, got {show(value)}",
                         f"write {self.size} numbers, e.g. [{', '.join(['0.0'] * self.size)}]")
            return INVALID
        return _numbers(problems, value, path)


@dataclass(frozen=True)
class NumberList:
    """A list of finite numbers of any length, stored as a tuple of floats."""

    default: Any = REQUIRED

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if not is_sequence(value):
            problems.add(path, f"expected a list of numbers, got {show(value)}", "write a list such as [0.0, 1.0]")
            return INVALID
        return _numbers(problems, value, path)


def _numbers(problems: Problems, value: Any, path: str) -> Any:
    before = len(problems)
    items = tuple(Number().read(problems, v, join(path, i)) for i, v in enumerate(value))
    return items if len(problems) == before else INVALID


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of strings."""

    choices: tuple[str, ...]
    default: Any = REQUIRED

    @property
    def hint(self) -> str:
        return f"one of {_quoted(self.choices)}"

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if isinstance(value, str) and value in self.choices:
            return value
        problems.add(path, f"{show(value)} is not allowed{_did_you_mean(value, self.choices)}",
                     f"use one of {_quoted(self.choices)}")
        return INVALID


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Identifier:
    """A name usable in C and Python: ``[A-Za-z_][A-Za-z0-9_]*``."""

    default: Any = REQUIRED
    hint: ClassVar[str] = '"a_name"'

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if isinstance(value, str) and _IDENTIFIER.fullmatch(value):
            return value
        problems.add(path, f"{show(value)} is not a valid name",
                     "use letters, digits and _ only, not starting with a digit, e.g. \"arm_1\"")
        return INVALID


@dataclass(frozen=True)
class Using:
    """A field read by a function ``read(problems, value, path)``."""

    read: Callable[[Problems, Any, str], Any]
    default: Any = None
    missing_fix: str | None = None


def read_table(problems: Problems, value: Any, path: str, schema: Mapping[str, Any],
               also: tuple[str, ...] = ()) -> dict | None:
    """Read a table against ``schema`` (key -> field kind).

    Unknown keys, missing required keys and bad values are recorded in
    ``problems``.  ``also`` are further allowed keys that the caller reads
    itself.  Returns the values by key (defaults filled in), or None if any
    problem was found in this table.
    """
    if not isinstance(value, Mapping):
        problems.add(path, f"expected a table, got {show(value)}",
                     f"write a table {{ ... }} with keys {_listed(schema, also)}")
        return None
    before = len(problems)
    allowed = (*schema, *also)
    for key in value:
        if key not in allowed:
            problems.add(join(path, str(key)), f"unknown key{_did_you_mean(key, allowed)}",
                         f"remove it; allowed keys here are {_listed(schema, also)}")
    out = {}
    for key, kind in schema.items():
        if key in value:
            result = kind.read(problems, value[key], join(path, key))
        elif kind.default is REQUIRED:
            fix = getattr(kind, "missing_fix", None) or \
                f"add {key} = {getattr(kind, 'hint', '...')} to {path or 'the top level'}"
            problems.add(join(path, key), "missing", fix)
            result = INVALID
        else:
            result = kind.default
        if result is not OMIT:
            out[key] = result
    return out if len(problems) == before else None


def _quoted(choices) -> str:
    return ", ".join(f'"{c}"' for c in choices)


def _listed(schema, also=()) -> str:
    return ", ".join((*also, *schema))


def _did_you_mean(value: Any, choices) -> str:
    if not isinstance(value, str):
        return ""
    close = difflib.get_close_matches(value, list(choices), n=1)
    return f' (did you mean "{close[0]}"?)' if close else ""
