"""What a model is made of, in names: coordinates, parameters, points.

The layout is computed from a :class:`~appell.spec.Spec` without sympy, so the
runtime and the code generator agree on the order of every array that crosses
the C interface:

* ``x = [q, q_dot]`` for the free coordinates (``q_names``);
* ``pr = [q_p, q_p_dot, q_p_ddot]`` for the prescribed and locked coordinates
  (``prescribed_names``), evaluated by the runtime from their profiles;
* ``p``, the runtime parameters (``param_names``), every physical number;
* ``u``, the generalised forces applied to the free coordinates;
* the outputs of inverse dynamics, one per free then prescribed coordinate
  (``effort_names``).

Only the topology (links, joint types, coordinate modes, which bodies have
mass, payloads) changes the compiled code; :meth:`Layout.topology` is the
canonical description that is hashed into the generated file's stamp.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

INERTIA_KEYS = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
MOTOR_KINDS = ("q_motor", "eta_motor")  # coordinates of flexible transmissions, not of the mechanism
PART_KIND = {"revolute": "q", "prismatic": "eta"}
ROTATION_KEYS = tuple(f"R{i}{j}" for i in range(1, 4) for j in range(1, 4))


@dataclass(frozen=True)
class CoordinateInfo:
    """One joint coordinate: ``kind`` is ``"q"`` (revolute) or ``"eta"`` (prismatic)."""

    name: str
    link: int
    kind: str
    mode: str  # "free", "prescribed" or "locked"

    @property
    def is_free(self) -> bool:
        return self.mode == "free"


class Layout:
    """Names and array positions of one model (see the module docstring)."""

    def __init__(self, spec):
        self.name = spec.name
        self.links = [link.name for link in spec.links]
        joint = {i: [] for i in range(len(spec.links))}
        for i, kind, coord in spec.coordinates():
            joint[i].append(CoordinateInfo(f"{spec.links[i].name}.{kind}", i, kind, coord.mode))
        self.coordinates = []
        for i, link in enumerate(spec.links):
            self.coordinates += joint[i]
            self.coordinates += [CoordinateInfo(f"{link.name}.{kind}", i, kind, "free") for kind in modal_kinds(link)]
            self.coordinates += [CoordinateInfo(f"{link.name}.{kind}_motor", i, f"{kind}_motor", "free")
                                 for part, kind in PART_KIND.items()
                                 if link.transmission.get(part) is not None and link.transmission[part].flexible]
        self.free = [c for c in self.coordinates if c.is_free]
        self.prescribed = [c for c in self.coordinates if not c.is_free]
        self.q_names = [c.name for c in self.free]
        self.x_names = self.q_names + [n + "_dot" for n in self.q_names]
        self.prescribed_names = [c.name for c in self.prescribed]
        self.effort_names = self.q_names + self.prescribed_names
        self.massive = [_has_mass(link) for link in spec.links]
        self.spec = spec
        self.payloads = [link.payload is not None for link in spec.links]
        self.beams = [link.beam for link in spec.links]
        self.joints = [link.joint for link in spec.links]
        self.param_names = _param_names(spec, self.massive, self.payloads)
        self.param_index = {n: k for k, n in enumerate(self.param_names)}
        self.point_names = [f"{n}.{w}" for n in self.links for w in ("collar", "tip")]
        # named points of the links (in their tip frames), after every collar and tip
        self.extra_points = [(i, p) for i, link in enumerate(spec.links) for p in link.points]
        self.point_names += [f"{self.links[i]}.{p}" for i, p in self.extra_points]
        self.joint_force_names = [
            name
            for link in spec.links
            for part, kind in PART_KIND.items()
            for name in _joint_force_names(link, part, f"{link.name}.{kind}")
        ]
        self.deflection_names = [
            f"{link.name}.{section}{w}"
            for link in spec.links
            if link.beam != "rigid"
            for section in (("tip_",) + (("tail_tip_",) if link.tail == "flexible" else ()))
            for w in ("v", "w")
        ]

    @property
    def nq(self) -> int:
        return len(self.free)

    @property
    def npr(self) -> int:
        return len(self.prescribed)

    def topology(self) -> dict:
        """Everything that is compiled in, as plain JSON-able data."""
        return {
            "name": self.name,
            "links": [
                {
                    "name": name,
                    "joint": joint,
                    "beam": beam,
                    "massive": massive,
                    "payload": payload,
                    "coordinates": {c.kind: c.mode for c in self.coordinates if c.link == i},
                    **_flexible_topology(link),
                    **_joint_model_topology(link),
                    **({"offset": link.offset.compiled()} if link.offset.constant else {}),
                    **({"tip_load": True} if link.tip_load is not None else {}),
                    **({"points": list(link.points)} if link.points else {}),
                }
                for i, (link, name, joint, beam, massive, payload) in enumerate(
                    zip(self.spec.links, self.links, self.joints, self.beams, self.massive, self.payloads)
                )
            ],
        }

    def topology_hash(self) -> str:
        text = json.dumps(self.topology(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def modal_kinds(link) -> list[str]:
    """Modal coordinates of a flexible link: front ``v1..``, ``w1..``, then the tail's."""
    if link.beam == "rigid":
        return []
    sections = [""] + (["tail_"] if link.tail == "flexible" else [])
    return [f"{s}{d}{j}" for s in sections for d in ("v", "w") for j in range(1, link.modes + 1)]


def _flexible_topology(link) -> dict:
    if link.beam == "rigid":
        return {}
    return {
        "modes": link.modes,
        "tail": link.tail,
        "rotary_inertia": bool(link.rotary_inertia or link.beam == "timoshenko"),
        "stiffening": link.stiffening or False,
    }


def _joint_force_names(link, part, joint):
    tr, fr = link.transmission.get(part), link.friction.get(part)
    flexible = tr is not None and tr.flexible
    if flexible:
        yield f"{joint}.transmission"
    if fr is not None:
        yield f"{joint}_motor.friction" if fr.side == "motor" else f"{joint}.friction"


def _joint_model_topology(link) -> dict:
    out = {}
    tr = {PART_KIND[part]: {"flexible": t.flexible, "backlash": t.backlash is not None}
          for part, t in link.transmission.items()}
    fr = {PART_KIND[part]: {"side": f.side, "exact": f.exact, "stribeck": f.stribeck}
          for part, f in link.friction.items()}
    if tr:
        out["transmission"] = tr
    if fr:
        out["friction"] = fr
    return out


def joint_model_params(link) -> list[str]:
    """Parameters of the transmissions and friction of one link, ``<link>.<q|eta>_<key>``."""
    names = []
    for part, t in link.transmission.items():
        pre = f"{link.name}.{PART_KIND[part]}_"
        names += [pre + "rotor_inertia", pre + "gear_ratio"]
        if t.flexible:
            names += [pre + "stiffness", pre + "damping"]
        if t.backlash is not None:
            names += [pre + "backlash_half_width", pre + "backlash_stiffness"]
    for part, f in link.friction.items():
        pre = f"{link.name}.{PART_KIND[part]}_"
        names += [pre + k for k in ("coulomb", "static", "stribeck_velocity", "exponent", "viscous")
                  if f.stribeck or k in ("coulomb", "viscous")]
        if not f.exact:
            names.append(pre + "regularization")
    return names


def _joint_model_values(link) -> dict:
    values = {}
    for part, t in link.transmission.items():
        pre = f"{link.name}.{PART_KIND[part]}_"
        values.update({pre + "rotor_inertia": t.rotor_inertia, pre + "gear_ratio": t.gear_ratio,
                       pre + "stiffness": t.stiffness, pre + "damping": t.damping})
        if t.backlash is not None:
            values.update({pre + "backlash_half_width": t.backlash.half_width,
                           pre + "backlash_stiffness": t.backlash.stiffness})
    for part, f in link.friction.items():
        pre = f"{link.name}.{PART_KIND[part]}_"
        values.update({pre + "coulomb": f.coulomb, pre + "static": f.coulomb if f.static is None else f.static,
                       pre + "stribeck_velocity": f.stribeck_velocity, pre + "exponent": f.exponent,
                       pre + "viscous": f.viscous, pre + "regularization": f.regularization})
    return values


FLEXIBLE_KEYS = ("length", "density", "area", "Iy", "Iz", "youngs_modulus", "kelvin_voigt", "air")


def _has_mass(link) -> bool:
    if link.beam != "rigid":
        return True
    body = link.rigid_body()
    return body.mass != 0.0 or any(v != 0.0 for v in body.inertia)


def _param_names(spec, massive, payloads) -> list[str]:
    names = ["gravity_x", "gravity_y", "gravity_z"]
    for link, has_mass, has_payload in zip(spec.links, massive, payloads):
        n = link.name
        if not link.offset.constant:
            names += [f"{n}.offset_x", f"{n}.offset_y", f"{n}.offset_z"]
            names += [f"{n}.offset_{k}" for k in ROTATION_KEYS]
        names.append(f"{n}.front_length")
        if link.beam != "rigid":
            names += [f"{n}.{k}" for k in FLEXIBLE_KEYS]
            if link.beam == "timoshenko":
                names += [f"{n}.shear_modulus", f"{n}.shear_coefficient"]
        elif has_mass:
            names += [f"{n}.mass", f"{n}.com_x", f"{n}.com_y", f"{n}.com_z"]
            names += [f"{n}.{k}" for k in INERTIA_KEYS]
        if has_payload:
            names.append(f"{n}.payload_mass")
            names += [f"{n}.payload_{k}" for k in INERTIA_KEYS]
        if link.tip_load is not None:
            names += [f"{n}.tip_{w}_{a}" for w in ("force", "moment") for a in "xyz"]
        names += [f"{n}.{p}_{a}" for p in link.points for a in "xyz"]
        names += joint_model_params(link)
    return names


def default_params(spec, layout: Layout | None = None) -> dict[str, float]:
    """The parameter values a spec gives, keyed by :attr:`Layout.param_names`."""
    layout = layout or Layout(spec)
    values: dict[str, float] = {}
    values.update(zip(("gravity_x", "gravity_y", "gravity_z"), map(float, spec.gravity)))
    for link in spec.links:
        n = link.name
        values.update(zip((f"{n}.offset_x", f"{n}.offset_y", f"{n}.offset_z"), map(float, link.offset.xyz)))
        rot = np.asarray(link.offset.rotation(), dtype=float)
        for (i, j), key in zip(np.ndindex(3, 3), ROTATION_KEYS):
            values[f"{n}.offset_{key}"] = float(rot[i, j])
        values[f"{n}.front_length"] = float(link.front_length)
        if link.beam != "rigid":
            m, sec = link.material, link.section
            values.update({
                f"{n}.length": link.length, f"{n}.density": m.density, f"{n}.area": sec.area,
                f"{n}.Iy": sec.Iy, f"{n}.Iz": sec.Iz, f"{n}.youngs_modulus": m.youngs_modulus,
                f"{n}.kelvin_voigt": link.damping.kelvin_voigt, f"{n}.air": link.damping.air,
                f"{n}.shear_modulus": m.shear_modulus, f"{n}.shear_coefficient": m.shear_coefficient,
            })
        body = link.rigid_body()
        values[f"{n}.mass"] = float(body.mass)
        values.update(zip((f"{n}.com_x", f"{n}.com_y", f"{n}.com_z"), map(float, body.com)))
        values.update({f"{n}.{k}": float(v) for k, v in zip(INERTIA_KEYS, body.inertia)})
        if link.payload is not None:
            values[f"{n}.payload_mass"] = float(link.payload.mass)
            values.update({f"{n}.payload_{k}": float(v) for k, v in zip(INERTIA_KEYS, link.payload.inertia)})
        if link.tip_load is not None:
            for w in ("force", "moment"):
                values.update(zip((f"{n}.tip_{w}_{a}" for a in "xyz"), map(float, getattr(link.tip_load, w))))
        for point, xyz in link.points.items():
            values.update(zip((f"{n}.{point}_{a}" for a in "xyz"), map(float, xyz)))
        values.update(_joint_model_values(link))
    return {name: float(values[name]) for name in layout.param_names}
