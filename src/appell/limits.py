"""How far a prismatic coordinate may slide: the beam must stay in its collar.

A link of total length ``L`` that slides has the front length
``l = front_length + eta`` in front of the collar and the tail ``L - l``
behind it. A flexible front section needs ``0 < l``; the material behind the
collar needs ``L - l >= 0`` (a flexible or rigid tail, or a rigid beam given
by material and section). A link whose mass is a ``body`` has no length to
leave. Both lengths are runtime parameters, so the bounds are taken from the
parameter vector a run uses.

:func:`check_prescribed` refuses, before a run, a prescribed motion that
leaves these bounds; :func:`free_limits` gives the bounds of the free
prismatic coordinates, which the integrators watch during a run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import AppellError

#: samples per second of a prescribed profile when its extremes are looked for (at least 2001, at most 100001)
_SAMPLES = 2001
_MAX_SAMPLES = 100001


@dataclass(frozen=True)
class SlideLimit:
    """``lower < eta <= upper`` (``lower <= eta`` where ``strict`` is false) for coordinate ``name``."""

    name: str
    link: str
    lower: float
    upper: float
    strict: bool
    length: float
    front_length: float

    def violated(self, eta: float) -> bool:
        return not (eta > self.lower if self.strict else eta >= self.lower) or not eta <= self.upper

    def describe(self, eta: float) -> str:
        front = self.front_length + eta
        bound = "(0, {:g}]" if self.strict else "[0, {:g}]"
        return (f"{self.name} = {eta:.6g} m puts {front:.6g} m of link {self.link!r} in front of its collar "
                f"and {self.length - front:.6g} m behind it; the front length must stay in "
                + bound.format(self.length) + f" m (length = {self.length:g} m)")


def slide_limits(model, pvec) -> dict[str, SlideLimit]:
    """The bounds of every prismatic coordinate whose link has a length, by coordinate name."""
    index = {n: k for k, n in enumerate(model.param_names)}
    out = {}
    for link in model.spec.links:
        if not link.has_prismatic or link.body is not None:
            continue
        flexible = link.beam != "rigid"
        if not flexible and (link.material is None or link.section is None):
            continue
        length = float(pvec[index[f"{link.name}.length"]]) if f"{link.name}.length" in index else link.length
        front = float(pvec[index[f"{link.name}.front_length"]]) \
            if f"{link.name}.front_length" in index else link.front_length
        if not length > 0.0:
            continue
        name = f"{link.name}.eta"
        out[name] = SlideLimit(name, link.name, -front, length - front, flexible, length, front)
    return out


def check_prescribed(model, pvec, t_span) -> None:
    """Refuse a prescribed slide that leaves its link's collar anywhere in ``t_span``."""
    limits = slide_limits(model, pvec)
    names = [n for n in model.prescribed_names if n in limits]
    if not names:
        return
    for name in names:
        profile = model._prescribed[model.prescribed_names.index(name)]
        t = _times_to_check(profile, *t_span)
        eta = np.array([profile(tk)[0] for tk in t])
        bad = np.array([limits[name].violated(e) for e in eta])
        if bad.any():
            k = int(np.argmax(bad))
            tk, ek = t[k], eta[k]
            if k > 0:  # the crossing lies between the last good sample and the first bad one: bisect
                lo, hi = t[k - 1], t[k]
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    if limits[name].violated(profile(mid)[0]):
                        hi = mid
                    else:
                        lo = mid
                tk, ek = hi, profile(hi)[0]
            raise AppellError(f"the prescribed motion leaves the collar at t = {tk:.6g} s: "
                              f"{limits[name].describe(ek)}; change its profile (start, travel) or the "
                              "link's length / front_length")


def _times_to_check(profile, t0: float, t1: float) -> np.ndarray:
    """Times at which ``profile`` takes its extremes over ``[t0, t1]``, or enough samples to find them."""
    from .profiles import Constant, Cycloidal, Quintic, Sine

    if isinstance(profile, Constant):
        return np.array([t0])
    if isinstance(profile, (Cycloidal, Quintic)):  # monotone from start to start + travel, then held
        return np.array([t0, t1])
    if isinstance(profile, Sine) and profile.frequency > 0 and t1 - t0 >= 1.0 / profile.frequency:
        # a whole period is in the span: both peaks are; sample one period finely
        return np.linspace(t0, t0 + 1.0 / profile.frequency, _SAMPLES)
    return np.linspace(t0, t1, int(min(max(_SAMPLES, _SAMPLES * (t1 - t0)), _MAX_SAMPLES)))


def free_limits(model, pvec):
    """``(state indices, lower, upper, strict)`` arrays of the free prismatic coordinates with bounds,
    and the :class:`SlideLimit` of each, for the integrators' watch."""
    limits = slide_limits(model, pvec)
    chosen = [(model.q_names.index(n), limits[n]) for n in model.q_names if n in limits]
    index = np.array([i for i, _ in chosen], dtype=np.intc)
    lower = np.array([lim.lower for _, lim in chosen], dtype=float)
    upper = np.array([lim.upper for _, lim in chosen], dtype=float)
    strict = np.array([lim.strict for _, lim in chosen], dtype=np.intc)
    return index, lower, upper, strict, [lim for _, lim in chosen]


class MotionLimitError(AppellError):
    """A free prismatic coordinate took its beam out of the collar during a run.

    ``result`` holds the run up to the last output time before it happened; ``t`` is the time of
    the step that left, ``name`` the coordinate."""

    def __init__(self, message: str, result=None, t: float | None = None, name: str | None = None):
        super().__init__(message)
        self.result, self.t, self.name = result, t, name
