"""The description of a manipulator: links, joints, coordinates, bodies.

A spec comes from a TOML file (:meth:`Spec.from_toml`, format in DESIGN.md,
"Spec file (TOML)"), from a dict of the same shape (:meth:`Spec.from_dict`)
or from these dataclasses built in Python.  Units are SI, angles radians.

Validation collects every problem before raising one :class:`SpecError`
whose message lists each as ``path: what is wrong; fix: ...``, with paths
such as ``link[1].prismatic.travel`` (links counted from 0).  One set of
rules serves files and Python objects: :meth:`Spec.validate` writes the
objects back as a dict and reads that, the way a file is read.

Each TOML table has a small schema below (``_BODY``, ``_LINK``, ...) naming
its allowed keys and their kinds; the rules that tie fields together follow
in ``_check_link`` and ``_check_chain``.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from typing import Any

import numpy as np

from appell.errors import SpecError
from appell._checks import (
    INVALID,
    OMIT,
    REQUIRED,
    Boolean,
    Choice,
    Identifier,
    Integer,
    Number,
    Problems,
    Switch,
    Using,
    Vector,
    is_sequence,
    join,
    read_table,
    show,
)
from appell.profiles import Profile, read_profile, read_profile_table

__all__ = [
    "Offset",
    "Body",
    "Material",
    "Section",
    "Payload",
    "Damping",
    "TipLoad",
    "Coordinate",
    "Transmission",
    "Backlash",
    "Friction",
    "Link",
    "Controller",
    "Spec",
    "JOINTS",
    "MODES",
    "BEAMS",
    "BASES",
    "TAILS",
]

JOINTS = ("R", "P", "RP", "fixed")
MODES = ("free", "prescribed", "locked")
BEAMS = ("rigid", "euler-bernoulli", "timoshenko")
TAILS = ("none", "rigid", "flexible")
#: geometric stiffening of a flexible link (``true`` is the first): the consistent inextensible beam
#: (the exact map in an untruncated Gibbs function, so M is a Gram matrix, with the curvature
#: nonlinearity and the tip's foreshortening to fourth order); the Gibbs function and potential truncated
#: at second order in the deformation (M indefinite at sub-percent deflection on light joints); or the
#: foreshortening map kept exact with the linear curvature (consistent at no order)
STIFFENING = ("consistent", "second-order", "exact-map")
#: mode basis of a flexible link's front section (the first is the default): the modes of the cantilever
#: carrying at its tip the mass and rotary inertia outboard (the clamped–free modes at a bare tip); the
#: clamped–free modes; clamped–free modes with the static shapes of a tip force and moment
#: (see :mod:`appell.shapes`)
BASES = ("clamped-loaded", "clamped-free", "static-correction")

_ZERO3 = (0.0, 0.0, 0.0)
_ZERO6 = (0.0,) * 6


# --------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------


@dataclass
class Offset:
    """Constant placement of a collar frame in the parent's tip frame.

    ``xyz`` (m) is the translation, ``rpy = (roll, pitch, yaw)`` (rad) the
    rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)``. Offsets are runtime parameters;
    ``constant = true`` compiles them in as numbers instead, so that the zeros and
    ones of a Denavit–Hartenberg-like placement fold away (changing it then rebuilds).
    """

    xyz: tuple[float, float, float] = _ZERO3
    rpy: tuple[float, float, float] = _ZERO3
    constant: bool = False

    def compiled(self) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
        """``(xyz, R rows)`` as compiled in: entries within 1e-12 of 0 or +-1 snapped to them."""
        def snap(x):
            x = float(x)
            for exact in (0.0, 1.0, -1.0):
                if abs(x - exact) < 1e-12:
                    return exact
            return x

        R = self.rotation()
        return tuple(snap(v) for v in self.xyz), tuple(tuple(snap(R[i, j]) for j in range(3)) for i in range(3))

    def rotation(self) -> np.ndarray:
        """The 3x3 rotation matrix ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
        roll, pitch, yaw = (float(a) for a in self.rpy)
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        return rz @ ry @ rx


@dataclass
class Body:
    """Rigid mass of a link: ``mass`` (kg), ``com`` (m, collar frame at eta = 0) and
    ``inertia = (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` (kg m^2), the entries of the
    inertia tensor about the com, ``[[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]]``.

    In a file, ``inertia`` may also be the three diagonal entries.
    """

    mass: float
    com: tuple[float, float, float] = _ZERO3
    inertia: tuple[float, ...] = _ZERO6


@dataclass
class Material:
    """``density`` (kg/m^3), ``youngs_modulus`` and ``shear_modulus`` (Pa),
    Timoshenko ``shear_coefficient`` (-)."""

    density: float
    youngs_modulus: float = 0.0
    shear_modulus: float = 0.0
    shear_coefficient: float = 5.0 / 6.0


@dataclass
class Section:
    """Cross-section: ``area`` (m^2), ``Iy = int z^2 dA`` and ``Iz = int y^2 dA`` (m^4).

    ``Iz`` resists bending in local y (v), ``Iy`` bending in local z (w).
    """

    area: float
    Iy: float
    Iz: float


@dataclass
class Payload:
    """Point body at the front tip: ``mass`` (kg), ``inertia`` entries as in
    :class:`Body` (kg m^2), in the tip frame."""

    mass: float
    inertia: tuple[float, ...] = _ZERO6


@dataclass
class TipLoad:
    """A constant external wrench on the link at its tip frame's origin, in the tip frame
    (it turns with the link): ``force`` (N) and ``moment`` (N m)."""

    force: tuple[float, float, float] = _ZERO3
    moment: tuple[float, float, float] = _ZERO3


@dataclass
class Damping:
    """Kelvin-Voigt internal damping ``kelvin_voigt`` (s) and air damping ``air`` (N s/m^2)."""

    kelvin_voigt: float = 0.0
    air: float = 0.0


@dataclass
class Backlash:
    """Dead zone of ``half_width`` (rad or m) in a flexible transmission, with an optional
    ``stiffness`` inside the gap (N m/rad or N/m; 0 passes no torque there)."""

    half_width: float
    stiffness: float = 0.0


@dataclass
class Transmission:
    """The drive of one joint coordinate, in joint-side (reflected) units.

    ``rotor_inertia`` J_r (kg m^2) turns ``gear_ratio`` n times faster than the joint
    (rad/rad, or rad/m for a prismatic joint), so it adds ``n^2 J_r`` (kg m^2 or kg).
    Without ``stiffness`` the transmission is rigid: the rotor moves with the joint and
    no coordinate is added. With ``stiffness`` K (N m/rad or N/m) the motor gets its own
    coordinate ``<link>.q_motor`` / ``<link>.eta_motor`` (the motor angle divided by n),
    the transmission passes ``K f(delta) + damping * delta_dot`` with
    ``delta = q_motor - q`` and ``f`` the ``backlash`` dead zone (identity without one),
    and the joint's input acts on the motor. The damper acts across the backlash gap
    too (the law of seed 001). ``motor_initial`` and ``motor_initial_rate``
    default to the joint's (an unloaded start).
    """

    rotor_inertia: float = 0.0
    gear_ratio: float = 1.0
    stiffness: float | None = None
    damping: float = 0.0
    backlash: Backlash | None = None
    motor_initial: float | None = None
    motor_initial_rate: float | None = None

    @property
    def flexible(self) -> bool:
        return self.stiffness is not None


@dataclass
class Friction:
    """Friction of one joint coordinate, in joint-side units (N or N m, against the velocity):

    ``F(v) = [coulomb + (static - coulomb) exp(-|v / stribeck_velocity|^exponent)] sgn(v) + viscous v``

    acting on the joint velocity (``side = "joint"``) or the motor coordinate's
    (``side = "motor"``, needs a flexible transmission to differ). ``sgn`` is
    ``tanh(v / regularization)``: a block pushed by less than ``static`` creeps at about
    ``regularization * atanh(force / static)``; ``regularization = 0`` compiles the exact
    sign (for implicit integrators that step over the discontinuity). Without ``static``
    the law is Coulomb and viscous only (``static = coulomb``; the Stribeck term is not
    compiled, and ``stribeck_velocity``, ``exponent`` are unused).
    """

    coulomb: float = 0.0
    static: float | None = None
    stribeck_velocity: float = 0.01
    exponent: float = 2.0
    viscous: float = 0.0
    side: str = "joint"
    regularization: float = 1e-3

    @property
    def exact(self) -> bool:
        return self.regularization == 0.0

    @property
    def stribeck(self) -> bool:
        return self.static is not None


@dataclass
class Coordinate:
    """How a joint coordinate moves.

    - ``"free"``: dynamic, from ``initial`` (rad or m) and ``initial_rate``, driven by
      ``input`` (a profile of joint torque N m or force N; None means zero).
      In a file the input is ``torque`` (revolute) or ``force`` (prismatic).
    - ``"prescribed"``: follows ``profile`` (a :class:`~appell.profiles.Profile`).
      In a file the profile keys sit inline: ``{ mode = "prescribed",
      profile = "cycloidal", start = 0.0, travel = 0.5, duration = 0.5 }``.
    - ``"locked"``: held at ``initial``.
    """

    mode: str = "free"
    profile: Profile | None = None
    initial: float = 0.0
    initial_rate: float = 0.0
    input: Profile | None = None


@dataclass
class Link:
    """One link of the chain and the joint that carries it.

    The collar frame is the parent's tip frame moved by ``offset`` and turned
    by the revolute coordinate about z; the beam axis is its x axis.
    ``length`` is the total beam length L (m), ``front_length`` the collar-to-tip
    distance l0 at eta = 0 (m).  A rigid link's mass is ``body``, or the beam
    made of ``material`` and ``section``; a link with neither is massless.
    ``modes``, ``basis``, ``tail``, ``rotary_inertia``, ``stiffening`` and ``damping`` are
    for flexible beams and are not used by rigid ones.

    A joint with a revolute (prismatic) part and no ``revolute`` (``prismatic``)
    coordinate gets a free one.
    """

    name: str
    joint: str = "R"
    offset: Offset = field(default_factory=Offset)
    revolute: Coordinate | None = None
    prismatic: Coordinate | None = None
    length: float = 0.0
    front_length: float = 0.0
    beam: str = "rigid"
    body: Body | None = None
    material: Material | None = None
    section: Section | None = None
    payload: Payload | None = None
    modes: int = 0
    basis: str = BASES[0]  # one of BASES
    tail: str = "none"
    rotary_inertia: bool = False
    stiffening: bool | str = False  # False, or one of STIFFENING (True means the first)
    damping: Damping = field(default_factory=Damping)
    tip_load: TipLoad | None = None
    transmission: dict = field(default_factory=dict)  # "revolute" / "prismatic" -> Transmission
    friction: dict = field(default_factory=dict)  # "revolute" / "prismatic" -> Friction
    points: dict = field(default_factory=dict)  # name -> (x, y, z) in the tip frame: named points of the link

    def __post_init__(self) -> None:
        if self.stiffening is True:
            self.stiffening = STIFFENING[0]
        if self.has_revolute and self.revolute is None:
            self.revolute = Coordinate("free")
        if self.has_prismatic and self.prismatic is None:
            self.prismatic = Coordinate("free")

    @property
    def has_revolute(self) -> bool:
        return self.joint in ("R", "RP")

    @property
    def has_prismatic(self) -> bool:
        return self.joint in ("P", "RP")

    def rigid_body(self) -> Body:
        """The link's rigid mass in the collar frame at eta = 0, payload excluded.

        ``body`` if given; else the uniform beam from ``material`` and
        ``section``, spanning x in ``[l0 - L, l0]``:
        ``m = rho A L``, ``com = (l0 - L/2, 0, 0)``, ``Ixx = rho L (Iy + Iz)``,
        ``Iyy = rho A L^3/12 + rho L Iy``, ``Izz = rho A L^3/12 + rho L Iz``;
        else ``Body(0)``.
        """
        if self.body is not None:
            return self.body
        if self.material is None or self.section is None:
            return Body(0.0)
        rho, L = self.material.density, self.length
        A, Iy, Iz = self.section.area, self.section.Iy, self.section.Iz
        bar = rho * A * L**3 / 12.0
        return Body(
            mass=rho * A * L,
            com=(self.front_length - L / 2.0, 0.0, 0.0),
            inertia=(rho * L * (Iy + Iz), bar + rho * L * Iy, bar + rho * L * Iz, 0.0, 0.0, 0.0),
        )


@dataclass
class Controller:
    """A feedback law on one free joint coordinate, evaluated in C during a simulation.

    - ``"pd"`` / ``"pid"``: ``u = kp e + ki ∫e dt + kd e_dot`` with ``e = reference - y``,
      ``y`` the joint coordinate (``measure = "joint"``) or its motor (``"motor"``);
    - ``"computed-torque"``: ``u = ID_rigid(q, q_dot, r_ddot + kd e_dot + kp e)``, the
      model's inverse dynamics in the rigid limit (modal coordinates at rest, motors
      moving with their joints), all such controllers of a model evaluated together;
      joint coordinates without one are given zero acceleration there.

    ``u`` is added to the coordinate's input profile and acts where its input acts (on
    the motor with a flexible transmission). ``reference`` is a profile (its rate and,
    for computed torque, its acceleration are used).
    """

    coordinate: str
    law: str = "pd"
    reference: Profile | None = None
    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    measure: str = "joint"


@dataclass
class Simulation:
    """Defaults of ``appell simulate`` (the ``[simulate]`` table): end time ``t_end`` (s),
    integrator ``method`` (``"dopri5"``, the default, ``"radau5"`` or ``"rk4"``, in C, or a scipy
    ``solve_ivp`` method), tolerances, the fixed step ``dt`` (s) of RK4 and the number of output
    ``samples``."""

    t_end: float = 1.0
    method: str = "dopri5"
    rtol: float = 1e-8
    atol: float = 1e-10
    dt: float = 1e-3
    samples: int = 501


@dataclass
class Spec:
    """A manipulator: its ``name`` (an identifier, used for the generated code),
    the ``links`` from the base out, ``gravity`` (m/s^2, base frame) and the
    ``simulate`` defaults (not compiled in)."""

    name: str
    links: list[Link]
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    simulate: Simulation = field(default_factory=Simulation)
    controllers: list = field(default_factory=list)  # of Controller, the [[controller]] tables

    @classmethod
    def from_toml(cls, path: str | PathLike) -> Spec:
        """Read and validate a spec file; problems are prefixed with the file name."""
        source = str(path)
        if os.path.isdir(path):
            raise SpecError([("", "is a directory; fix: give the path of a spec file (TOML)")], source=source)
        with open(path, "rb") as f:
            text = f.read()
        try:
            # utf-8-sig: a byte-order mark, which some editors write and TOML does not allow, is dropped
            data = tomllib.loads(text.decode("utf-8-sig"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise SpecError([("", f"not a valid TOML file ({exc}); fix: correct the syntax there")],
                            source=source) from None
        return cls.from_dict(data, source=source)

    @classmethod
    def from_urdf(cls, path, overlay=None, base=None, tip=None) -> Spec:
        """The serial chain of a URDF file from ``base`` to ``tip`` (see :mod:`appell.urdf`); ``overlay``
        (a dict or TOML file keyed by link name, with ``[[link]]`` keys) adds flexible beams,
        transmissions, friction and profiles. Joint limits and left-out frames are in ``spec.urdf``."""
        from .urdf import from_urdf

        return from_urdf(path, overlay, base, tip)

    @classmethod
    def from_dict(cls, d: Mapping, source: str | None = "<dict>") -> Spec:
        """Read and validate a spec from a dict shaped like the TOML file."""
        problems = Problems()
        spec = _read_spec(problems, d)
        problems.raise_if_any(source)
        return spec

    def to_dict(self) -> dict:
        """The spec as a dict shaped like the TOML file; ``from_dict`` reads it back.

        A :class:`~appell.profiles.FromCallable` profile is written as
        ``{"profile": "callable"}``, which cannot be read back.
        """
        return _spec_to_dict(self, keep_profiles=False)

    def validate(self) -> Spec:
        """Check the spec; raise one :class:`SpecError` listing every problem.

        On success, numbers are made floats and vectors tuples in place (so a
        spec built with ints and lists is normalised) and ``self`` is returned.
        """
        problems = Problems()
        checked = _read_spec(problems, _spec_to_dict(self, keep_profiles=True))
        problems.raise_if_any()
        self.name, self.gravity, self.simulate = checked.name, checked.gravity, checked.simulate
        self.controllers = checked.controllers
        links = self.links if isinstance(self.links, list) else []
        if len(links) == len(checked.links) and all(isinstance(x, Link) for x in links):
            for mine, theirs in zip(links, checked.links):
                vars(mine).update(vars(theirs))
        else:
            self.links = checked.links
        return self

    def coordinates(self) -> list[tuple[int, str, Coordinate]]:
        """``(link_index, kind, coordinate)`` of every joint coordinate, in link order,
        revolute (``kind = "q"``) before prismatic (``kind = "eta"``)."""
        out = []
        for i, link in enumerate(self.links):
            if link.has_revolute:
                out.append((i, "q", link.revolute))
            if link.has_prismatic:
                out.append((i, "eta", link.prismatic))
        return out

    def coordinate_names(self) -> list[str]:
        """``"<link>.q"`` / ``"<link>.eta"`` in the order of :meth:`coordinates`."""
        return [f"{self.links[i].name}.{kind}" for i, kind, _ in self.coordinates()]


# --------------------------------------------------------------------------
# Reading: one schema per TOML table
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Inertia:
    """Inertia entries ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` or ``[Ixx, Iyy, Izz]`` of a physical body."""

    default: Any = _ZERO6

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        if not is_sequence(value) or len(value) not in (3, 6):
            problems.add(path, f"expected 6 numbers [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] or 3 [Ixx, Iyy, Izz], "
                         f"got {show(value)}", "write the inertia entries about the centre of mass in kg m^2")
            return INVALID
        entries = Vector(len(value)).read(problems, value, path)
        if entries is INVALID:
            return INVALID
        entries = (*entries, 0.0, 0.0, 0.0)[:6]
        for i, name in enumerate(("Ixx", "Iyy", "Izz")):
            if entries[i] < 0.0:
                problems.add(join(path, i), f"diagonal entry {name} = {entries[i]:g} is negative",
                             "give moments of inertia >= 0")
                return INVALID
        trouble = _inertia_trouble(entries)
        if trouble:
            problems.add(path, trouble, "check the entries (order [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], "
                         "tensor entries about the centre of mass)")
            return INVALID
        return entries


def _inertia_trouble(entries) -> str | None:
    """Why an inertia tensor is not that of a physical body, or None.

    A body's tensor is ``I = tr(E) 1 - E`` with ``E = int r r^T dm`` positive
    semidefinite; so both ``I`` and ``E = tr(I)/2 1 - I`` must be PSD (the second
    is the triangle inequality of the principal moments).
    """
    ixx, iyy, izz, ixy, ixz, iyz = entries
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    trace = float(np.trace(inertia))
    tol = 1e-10 * trace
    principal = np.linalg.eigvalsh(inertia)
    if principal[0] < -tol:
        return f"is not positive semidefinite (principal moments {_fmt(principal)})"
    second = np.linalg.eigvalsh(trace / 2.0 * np.eye(3) - inertia)
    if second[0] < -tol:
        return (f"breaks the triangle inequality: a principal moment exceeds the sum of the other two "
                f"(principal moments {_fmt(principal)})")
    return None


def _fmt(values) -> str:
    return ", ".join(f"{v:.4g}" for v in values)


@dataclass(frozen=True)
class Sub:
    """A nested table read with its own schema into ``factory(**values)``.

    Absent: None if ``optional``, else the factory with all defaults."""

    schema: dict
    factory: type
    optional: bool = True

    @property
    def default(self) -> Any:
        return None if self.optional else self.factory()

    def read(self, problems: Problems, value: Any, path: str) -> Any:
        values = read_table(problems, value, path, self.schema)
        return INVALID if values is None else self.factory(**values)


_NONNEG = Number(lower=0.0)

_OFFSET = {"xyz": Vector(3, _ZERO3), "rpy": Vector(3, _ZERO3), "constant": Boolean(False)}
_BODY = {"mass": _NONNEG, "com": Vector(3, _ZERO3), "inertia": Inertia()}
_MATERIAL = {
    "density": _NONNEG,
    "youngs_modulus": Number(0.0, lower=0.0),
    "shear_modulus": Number(0.0, lower=0.0),
    "shear_coefficient": Number(5.0 / 6.0, lower=0.0),
}
_SECTION = {"area": _NONNEG, "Iy": _NONNEG, "Iz": _NONNEG}
_PAYLOAD = {"mass": _NONNEG, "inertia": Inertia()}
_TIP_LOAD = {"force": Vector(3, _ZERO3), "moment": Vector(3, _ZERO3)}
_DAMPING = {"kelvin_voigt": Number(0.0, lower=0.0), "air": Number(0.0, lower=0.0)}

_BACKLASH = {"half_width": _NONNEG, "stiffness": Number(0.0, lower=0.0)}
_TRANSMISSION = {
    "rotor_inertia": Number(0.0, lower=0.0),
    "gear_ratio": Number(1.0, lower=0.0, strict=True),
    "stiffness": Number(None, lower=0.0, strict=True),
    "damping": Number(0.0, lower=0.0),
    "backlash": Sub(_BACKLASH, Backlash),
    "motor_initial": Number(None),
    "motor_initial_rate": Number(None),
}
_FRICTION = {
    "coulomb": Number(0.0, lower=0.0),
    "static": Number(None, lower=0.0),
    "stribeck_velocity": Number(0.01, lower=0.0, strict=True),
    "exponent": Number(2.0, lower=0.0, strict=True),
    "viscous": Number(0.0, lower=0.0),
    "side": Choice(("joint", "motor"), "joint"),
    "regularization": Number(1e-3, lower=0.0),
}
PARTS = ("revolute", "prismatic")


def _read_points(problems: Problems, value: Any, path: str) -> Any:
    """``{ tool0 = [x, y, z], ... }``: named points fixed in the link's tip frame (m)."""
    if not isinstance(value, Mapping):
        problems.add(path, f"expected a table of name = [x, y, z], got {type(value).__name__}",
                     'write points = { tool0 = [0.0, 0.0, 0.1] } (positions in the tip frame, m)')
        return INVALID
    out = {}
    for name, xyz in value.items():
        where = join(path, str(name))
        if Identifier().read(problems, name, where) is INVALID:
            continue
        if name in ("collar", "tip"):
            problems.add(where, f"{name!r} is the name of a point every link has", "give the point another name")
            continue
        v = Vector(3).read(problems, xyz, where)
        if v is not INVALID:
            out[name] = v
    return out if len(out) == len(value) else INVALID


def _read_parts(problems: Problems, value: Any, path: str, schema: dict, factory: type) -> Any:
    """``{ revolute = {...}, prismatic = {...} }`` of a joint model."""
    parts = read_table(problems, value, path, {part: Sub(schema, factory) for part in PARTS})
    if parts is None:
        return INVALID
    return {part: v for part, v in parts.items() if v is not None}


_MODE = Choice(MODES, "free")
_INPUT = Using(read_profile, None)
# Keys of a coordinate table by mode ("profile" of a prescribed one is read separately).
_COORDINATE = {
    "free": lambda input_key: {"mode": _MODE, "initial": Number(0.0), "initial_rate": Number(0.0),
                               input_key: _INPUT},
    "locked": lambda input_key: {"mode": _MODE, "initial": Number(0.0)},
}
_INPUT_KEY = {"revolute": "torque", "prismatic": "force"}


def _coordinate_reader(part: str):
    def read(problems: Problems, value: Any, path: str) -> Any:
        return _read_coordinate(problems, value, path, _INPUT_KEY[part])

    return read


def _read_coordinate(problems: Problems, value: Any, path: str, input_key: str) -> Any:
    if not isinstance(value, Mapping):
        problems.add(path, f"expected a table, got {show(value)}",
                     'write e.g. { mode = "free", initial = 0.0 } or { mode = "prescribed", profile = ... }')
        return INVALID
    mode = _MODE.read(problems, value["mode"], join(path, "mode")) if "mode" in value else "free"
    if mode is INVALID:
        return INVALID
    if mode == "prescribed":
        return _read_prescribed(problems, value, path)
    values = read_table(problems, value, path, _COORDINATE[mode](input_key))
    if values is None:
        return INVALID
    values["input"] = values.pop(input_key, None)
    return Coordinate(**values)


def _read_prescribed(problems: Problems, value: Mapping, path: str) -> Any:
    kind = value.get("profile")
    if kind is None:
        problems.add(join(path, "profile"), "a prescribed coordinate needs a profile",
                     'add profile = "cycloidal", start = ..., travel = ..., duration = ... '
                     '(or "constant", "quintic", "sine", "table")')
        return INVALID
    if isinstance(kind, str):  # profile keys inline, as in a file
        profile = read_profile_table(problems, value, path, also=("mode",))
    elif set(value) - {"mode", "profile"}:  # keys of an inline profile beside something that is not its name
        problems.add(join(path, "profile"), f"expected the name of a profile, got {type(kind).__name__} {kind!r}",
                     'give profile = "cycloidal" (or "constant", "quintic", "sine", "table") with its keys beside '
                     "it, or an appell profile object alone")
        return INVALID
    else:  # a profile object (or anything as_profile takes), from a spec built in Python
        if read_table(problems, value, path, {"mode": _MODE, "profile": Using(lambda *a: OMIT)}) is None:
            return INVALID
        profile = read_profile(problems, kind, join(path, "profile"))
    return INVALID if profile is INVALID else Coordinate("prescribed", profile=profile)


_LINK = {
    "name": Identifier(),
    "joint": Choice(JOINTS),
    "offset": Sub(_OFFSET, Offset, optional=False),
    "revolute": Using(_coordinate_reader("revolute")),
    "prismatic": Using(_coordinate_reader("prismatic")),
    "length": Number(0.0, lower=0.0),
    "front_length": Number(0.0, lower=0.0),
    "beam": Choice(BEAMS, "rigid"),
    "body": Sub(_BODY, Body),
    "material": Sub(_MATERIAL, Material),
    "section": Sub(_SECTION, Section),
    "payload": Sub(_PAYLOAD, Payload),
    "tip_load": Sub(_TIP_LOAD, TipLoad),
    "modes": Integer(0, lower=0),
    "basis": Choice(BASES, BASES[0]),
    "tail": Choice(TAILS, "none"),
    "rotary_inertia": Boolean(False),
    "stiffening": Switch(STIFFENING, STIFFENING[0], False),
    "damping": Sub(_DAMPING, Damping, optional=False),
    "transmission": Using(lambda pr, v, path: _read_parts(pr, v, path, _TRANSMISSION, Transmission), {}),
    "friction": Using(lambda pr, v, path: _read_parts(pr, v, path, _FRICTION, Friction), {}),
    "points": Using(lambda pr, v, path: _read_points(pr, v, path), {}),
}


def _read_links(problems: Problems, value: Any, path: str) -> Any:
    if not isinstance(value, list) or not value:
        what = "no links" if isinstance(value, list) else f"expected an array of tables, got {show(value)}"
        problems.add(path, what, "add at least one [[link]] table (note the double brackets)")
        return INVALID
    links = [_read_link(problems, item, join(path, i)) for i, item in enumerate(value)]
    if any(link is INVALID for link in links):
        return INVALID
    before = len(problems)
    _check_chain(problems, links)
    return links if len(problems) == before else INVALID


def _read_link(problems: Problems, value: Any, path: str) -> Any:
    values = read_table(problems, value, path, _LINK)
    if values is None:
        return INVALID
    before = len(problems)
    _check_link(problems, values, path)
    return Link(**values) if len(problems) == before else INVALID


def _check_link(problems: Problems, v: dict, path: str) -> None:
    """Rules between the fields of one link."""
    joint = v["joint"]
    for part, has in (("revolute", joint in ("R", "RP")), ("prismatic", joint in ("P", "RP"))):
        if v[part] is not None and not has:
            problems.add(join(path, part), f'joint "{joint}" has no {part} part',
                         f"remove {part}, or choose a joint that has it")
    if v["length"] > 0.0 and v["front_length"] > v["length"]:
        problems.add(join(path, "front_length"),
                     f"front length outside the beam: {v['front_length']:g} > length {v['length']:g}",
                     "give front_length <= length")
    _check_joint_models(problems, v, path)
    if v["beam"] != "rigid":
        _check_flexible(problems, v, path)
        return
    body, material, section = v["body"], v["material"], v["section"]
    if body is not None and material is not None:
        problems.add(join(path, "body"), "body and material are both given",
                     "give one: body for a lumped rigid link, or material and section for a uniform beam")
    elif body is None and v["length"] > 0.0:
        give = "or give body = { mass = ... }"
        if material is None and section is None:
            problems.add(join(path, "body"), f"a rigid link of length {v['length']:g} has no mass given",
                         f"give material = {{ density = ... }} and section = {{ area = ..., Iy = ..., Iz = ... }}, {give}")
        elif material is None:
            problems.add(join(path, "material"), "missing: the beam's mass needs material.density",
                         f"add material = {{ density = ... }}, {give}")
        elif section is None:
            problems.add(join(path, "section"), "missing: the beam's mass needs section.area",
                         f"add section = {{ area = ..., Iy = ..., Iz = ... }}, {give}")


def _check_joint_models(problems: Problems, v: dict, path: str) -> None:
    """Transmissions and friction sit on parts the joint has, and make sense there."""
    joint = v["joint"]
    has = {"revolute": joint in ("R", "RP"), "prismatic": joint in ("P", "RP")}
    for key in ("transmission", "friction"):
        for part in v[key]:
            if not has[part]:
                problems.add(join(join(path, key), part), f'joint "{joint}" has no {part} part',
                             f"remove {key}.{part}, or choose a joint that has it")
    for part, tr in v["transmission"].items():
        where = join(join(path, "transmission"), part)
        coordinate = v[part]
        if tr.flexible and coordinate is not None and coordinate.mode == "prescribed":
            problems.add(where, "a flexible transmission drives its joint through a spring, so the joint "
                         "cannot be prescribed", f'make {part} free (or locked), or remove stiffness')
        if tr.backlash is not None and tr.flexible and tr.backlash.stiffness > tr.stiffness:
            problems.add(join(join(where, "backlash"), "stiffness"),
                         f"the stiffness inside the gap ({tr.backlash.stiffness:g}) exceeds the transmission's "
                         f"({tr.stiffness:g})", "give backlash.stiffness <= stiffness (0 for a free gap)")
        if tr.flexible and not tr.rotor_inertia > 0.0:
            problems.add(join(where, "rotor_inertia"), "a flexible transmission's motor coordinate needs inertia",
                         "give rotor_inertia > 0 (kg m^2; with gear_ratio n it adds n^2 rotor_inertia)")
        if not tr.flexible:
            for key in ("damping", "backlash", "motor_initial", "motor_initial_rate"):
                if getattr(tr, key) not in (None, 0.0):
                    problems.add(join(where, key), f"{key} needs a flexible transmission",
                                 "give stiffness (N m/rad or N/m), or remove " + key)
    for part, fr in v["friction"].items():
        where = join(join(path, "friction"), part)
        if fr.static is not None and fr.static < fr.coulomb:
            problems.add(join(where, "static"), f"static friction {fr.static:g} is below the Coulomb level "
                         f"{fr.coulomb:g}", "give static >= coulomb (or leave static out for Coulomb + viscous)")
        tr = v["transmission"].get(part)
        if fr.side == "motor" and not (tr is not None and tr.flexible):
            problems.add(join(where, "side"), 'side = "motor" needs a flexible transmission on this part '
                         "(with a rigid one the motor moves with the joint)",
                         f'use side = "joint", or give transmission.{part}.stiffness')


def _check_flexible(problems: Problems, v: dict, path: str) -> None:
    """A flexible beam needs its elastic constants, a length, modes and, if it slides, a tail."""
    beam, material, section = v["beam"], v["material"], v["section"]
    if v["body"] is not None:
        problems.add(join(path, "body"), f"a {beam} link is a uniform beam; it takes no body",
                     "remove body (use material and section; a lumped mass at the tip is a payload)")
    need = {"density": "kg/m^3", "youngs_modulus": "Pa"}
    if beam == "timoshenko":
        need.update(shear_modulus="Pa", shear_coefficient="(5/6 for a rectangle)")
    if material is None:
        problems.add(join(path, "material"), f"missing: a {beam} beam needs {', '.join(need)}",
                     "add material = { " + ", ".join(f"{k} = ..." for k in need) + " }")
    else:
        for key, unit in need.items():
            if not getattr(material, key) > 0.0:
                problems.add(join(join(path, "material"), key), f"a {beam} beam needs {key} > 0",
                             f"give {key} in {unit}")
    if section is None:
        problems.add(join(path, "section"), f"missing: a {beam} beam needs area, Iy and Iz",
                     "add section = { area = ..., Iy = ..., Iz = ... } (m^2, m^4)")
    else:
        for key in ("area", "Iy", "Iz"):
            if not getattr(section, key) > 0.0:
                problems.add(join(join(path, "section"), key), f"a {beam} beam needs {key} > 0",
                             "give the cross-section's value (m^2 for area, m^4 for Iy and Iz)")
    if not v["length"] > 0.0:
        problems.add(join(path, "length"), f"a {beam} beam needs its total length", "give length > 0 in m")
    if not v["front_length"] > 0.0:
        problems.add(join(path, "front_length"), "a flexible front section needs a length at eta = 0",
                     "give front_length > 0 in m")
    if v["modes"] < 1:
        problems.add(join(path, "modes"), f"a {beam} beam needs at least one mode per bending direction",
                     "give modes = 2 (1 to 6)")
    elif v["modes"] > 6:
        problems.add(join(path, "modes"), f"{v['modes']} modes per direction is more than appell supports",
                     "give modes between 1 and 6")
    slides = v["joint"] in ("P", "RP")
    if slides and v["tail"] == "none":
        problems.add(join(path, "tail"), "a beam that slides needs a tail so that its mass is kept",
                     'give tail = "rigid" or tail = "flexible"')
    if v["tail"] == "flexible" and not v["length"] > v["front_length"]:
        problems.add(join(path, "tail"), "a flexible tail needs length > front_length at eta = 0",
                     'lengthen the beam or use tail = "rigid"')


def _check_chain(problems: Problems, links: list[Link]) -> None:
    """Rules between links: unique names, no free coordinate that moves no mass."""
    seen: dict[str, int] = {}
    for i, link in enumerate(links):
        if link.name in seen:
            problems.add(join(join("link", i), "name"),
                         f'duplicate link name "{link.name}" (also link[{seen[link.name]}])',
                         "give each link its own name")
        seen.setdefault(link.name, i)
    massless_from = [False] * (len(links) + 1)
    massless_from[-1] = True
    for i in range(len(links) - 1, -1, -1):
        massless_from[i] = massless_from[i + 1] and _massless(links[i])
    for i, link in enumerate(links):
        if not massless_from[i]:
            continue
        for part, kind, coordinate in (("revolute", "q", link.revolute), ("prismatic", "eta", link.prismatic)):
            if coordinate is not None and coordinate.mode == "free":
                problems.add(join(join("link", i), part),
                             f'free coordinate {link.name}.{kind} moves no mass: link "{link.name}" and '
                             f"the links after it have zero mass and inertia, so its acceleration is undefined",
                             f'give link "{link.name}" or a later link a mass (body, material and section, '
                             f"or payload), or make {link.name}.{kind} prescribed or locked")


def _massless(link: Link) -> bool:
    if link.beam != "rigid":
        return False
    body = link.rigid_body()
    payload = link.payload or Payload(0.0)
    return body.mass == 0.0 and payload.mass == 0.0 and not any(body.inertia) and not any(payload.inertia)


METHODS = ("dopri5", "radau5", "rk4", "RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA", "RK4")
_SIMULATE = {
    "t_end": Number(1.0, lower=0.0, strict=True),
    "method": Choice(METHODS, "dopri5"),
    "rtol": Number(1e-8, lower=0.0, strict=True),
    "atol": Number(1e-10, lower=0.0, strict=True),
    "dt": Number(1e-3, lower=0.0, strict=True),
    "samples": Integer(501, lower=2),
}

LAWS = ("pd", "pid", "computed-torque")
_CONTROLLER = {
    "coordinate": Using(lambda pr, v, path: v if isinstance(v, str) else _not_a_name(pr, v, path), REQUIRED,
                        missing_fix='add coordinate = "<link>.q" (or "<link>.eta")'),
    "law": Choice(LAWS, "pd"),
    "reference": Using(read_profile, REQUIRED, missing_fix='add reference = { profile = "quintic", start = ..., '
                       'travel = ..., duration = ... } (or a number)'),
    "kp": Number(0.0, lower=0.0),
    "ki": Number(0.0, lower=0.0),
    "kd": Number(0.0, lower=0.0),
    "measure": Choice(("joint", "motor"), "joint"),
}


def _not_a_name(problems: Problems, value: Any, path: str) -> Any:
    problems.add(path, f"expected a coordinate name, got {show(value)}", 'write e.g. coordinate = "arm.q"')
    return INVALID


def _read_controllers(problems: Problems, value: Any, path: str) -> Any:
    if not isinstance(value, list):
        problems.add(path, f"expected an array of tables, got {show(value)}",
                     "write [[controller]] tables (note the double brackets)")
        return INVALID
    out = []
    for i, item in enumerate(value):
        if isinstance(item, Controller):
            item = {k: getattr(item, k) for k in _CONTROLLER}
        values = read_table(problems, item, join(path, i), _CONTROLLER)
        out.append(INVALID if values is None else Controller(**values))
    return INVALID if any(c is INVALID for c in out) else out


def read_controllers(spec: Spec, controllers) -> list[Controller]:
    """Check ``controllers`` (Controller objects or their tables) against ``spec``; one SpecError for all."""
    problems = Problems()
    if isinstance(controllers, (Controller, Mapping)):
        controllers = [controllers]  # one controller given bare
    out = _read_controllers(problems, list(controllers), "controllers")
    if out is not INVALID:
        _check_controllers(problems, spec.links, out)
    problems.raise_if_any()
    return out


def _check_controllers(problems: Problems, links: list[Link], controllers: list[Controller]) -> None:
    """Each controller drives a free joint coordinate once, measured where it can be."""
    parts = {}
    for i, link in enumerate(links):
        for part, kind in (("revolute", "q"), ("prismatic", "eta")):
            c = getattr(link, part)
            if c is not None:
                parts[f"{link.name}.{kind}"] = (link, part, c)
    seen = set()
    for i, ctl in enumerate(controllers):
        path = join("controller", i)
        if ctl.coordinate not in parts:
            problems.add(join(path, "coordinate"), f"{ctl.coordinate!r} is not a joint coordinate",
                         f"use one of {', '.join(parts) or '(none)'}")
            continue
        link, part, c = parts[ctl.coordinate]
        if c.mode != "free":
            problems.add(join(path, "coordinate"), f"{ctl.coordinate} is {c.mode}; a controller drives a free coordinate",
                         f'make {link.name}.{part} mode = "free", or remove this controller')
        if ctl.coordinate in seen:
            problems.add(join(path, "coordinate"), f"{ctl.coordinate} already has a controller", "keep one")
        seen.add(ctl.coordinate)
        tr = link.transmission.get(part)
        if ctl.measure == "motor" and not (tr is not None and tr.flexible):
            problems.add(join(path, "measure"), f"{ctl.coordinate} has no motor coordinate (no flexible transmission)",
                         'use measure = "joint"')
        if ctl.law == "computed-torque" and ctl.measure == "motor":
            problems.add(join(path, "measure"), "computed torque tracks the joint coordinate", 'use measure = "joint"')
        if ctl.law != "pid" and ctl.ki != 0.0:
            problems.add(join(path, "ki"), f'law "{ctl.law}" has no integral action', 'use law = "pid", or remove ki')


_SPEC = {
    "name": Identifier(),
    "gravity": Vector(3, (0.0, 0.0, -9.81)),
    "simulate": Sub(_SIMULATE, Simulation, optional=False),
    "link": Using(_read_links, REQUIRED, missing_fix="add at least one [[link]] table"),
    "controller": Using(_read_controllers, []),
}


def _read_spec(problems: Problems, value: Any) -> Spec | None:
    values = read_table(problems, value, "", _SPEC)
    if values is None:
        return None
    before = len(problems)
    _check_controllers(problems, values["link"], values["controller"])
    if len(problems) > before:
        return None
    return Spec(name=values["name"], links=values["link"], gravity=values["gravity"], simulate=values["simulate"],
                controllers=values["controller"])


# --------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------


def _spec_to_dict(spec: Spec, keep_profiles: bool) -> dict:
    links = spec.links
    if isinstance(links, (list, tuple)):
        links = [_link_to_dict(link, keep_profiles) for link in links]
    simulate = _table_to_dict(spec.simulate, _SPEC["simulate"])
    out = {"name": spec.name, "gravity": _plain(spec.gravity), "simulate": simulate, "link": links}
    if spec.controllers:
        out["controller"] = [_controller_to_dict(c, keep_profiles) for c in spec.controllers]
    return out


def _controller_to_dict(c: Any, keep_profiles: bool) -> Any:
    if not isinstance(c, Controller):
        return c
    out = {k: getattr(c, k) for k in _CONTROLLER}
    if isinstance(c.reference, Profile) and not keep_profiles:
        out["reference"] = c.reference.to_dict()
    return out


def _link_to_dict(link: Any, keep_profiles: bool) -> Any:
    if not isinstance(link, Link):
        return link
    out: dict[str, Any] = {"name": link.name, "joint": link.joint}
    for key in _LINK:
        if key in ("name", "joint"):
            continue
        value = getattr(link, key)
        if key in ("transmission", "friction"):
            if isinstance(value, dict):
                value = {part: _dataclass_to_dict(model) for part, model in value.items()}
            if value:
                out[key] = value
            continue
        if key == "points":
            if value:
                out[key] = _plain(value)
            continue
        if key in _INPUT_KEY:
            value = _coordinate_to_dict(value, _INPUT_KEY[key], keep_profiles)
        elif isinstance(_LINK[key], Sub):
            value = _table_to_dict(value, _LINK[key])
        if value is not None:
            out[key] = _plain(value)
    return out


def _dataclass_to_dict(obj: Any) -> Any:
    """A joint model's table, unset (None) fields left out."""
    if not hasattr(obj, "__dataclass_fields__"):
        return obj
    out = {}
    for key in obj.__dataclass_fields__:
        value = getattr(obj, key)
        if value is not None:
            out[key] = _dataclass_to_dict(value) if hasattr(value, "__dataclass_fields__") else _plain(value)
    return out


def _table_to_dict(obj: Any, sub: Sub) -> Any:
    if not isinstance(obj, sub.factory):
        return obj  # left for the reader to judge
    return {key: _plain(getattr(obj, key)) for key in sub.schema}


def _coordinate_to_dict(c: Any, input_key: str, keep_profiles: bool) -> Any:
    """A coordinate's table; fields its mode does not use are written only when
    set, so that validation flags them."""
    if not isinstance(c, Coordinate):
        return c

    def profile(p):
        return p if keep_profiles or not isinstance(p, Profile) else p.to_dict()

    out: dict[str, Any] = {"mode": c.mode}
    if c.mode == "prescribed" and isinstance(c.profile, Profile) and not keep_profiles:
        out.update(c.profile.to_dict())
    elif c.profile is not None:
        out["profile"] = profile(c.profile)
    if c.mode in ("free", "locked") or c.initial != 0.0:
        out["initial"] = c.initial
    if c.mode == "free" or c.initial_rate != 0.0:
        out["initial_rate"] = c.initial_rate
    if c.input is not None:
        out[input_key] = profile(c.input)
    return out


def _plain(value: Any) -> Any:
    """Tuples become lists, as TOML arrays read back."""
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value
