"""Packing a model's profiles, inputs and controllers for the C drive (:mod:`appell._drive`).

:func:`make_drive` turns the spec's prescribed profiles, input profiles and
``[[controller]]`` tables (or replacements given to :func:`appell.simulate`)
into flat arrays once; the integrator then calls :class:`appell._drive.Drive`,
which evaluates all of them in C at every step.
"""

from __future__ import annotations


from .errors import AppellError
from .profiles import Constant, Cycloidal, Profile, Quintic, Sine, Table, as_profile
from .spec import read_controllers

LAWS = {"pd": 0, "pid": 0, "computed-torque": 1}


def pack_profile(profile: Profile | None):
    """``(code, data)`` of a profile for the C drive; code 6 means a Python callable."""
    if profile is None:
        return 0, []
    if isinstance(profile, Constant):
        return 1, [profile.value]
    if isinstance(profile, Cycloidal):
        return 2, [profile.start, profile.travel, profile.duration]
    if isinstance(profile, Quintic):
        return 3, [profile.start, profile.travel, profile.duration]
    if isinstance(profile, Sine):
        return 4, [profile.amplitude, profile.frequency, profile.phase, profile.offset]
    if isinstance(profile, Table):
        s = profile._spline
        n = s.c.shape[1]
        return 5, [float(n), *s.x, *s.c.ravel()]
    return 6, profile  # FromCallable or any other Profile: called back from C


def pack(model, inputs=None, controllers=None) -> dict:
    """The flat arrays of a drive of ``model``: profiles (``kinds``, ``offsets``, ``data``, ``callables``:
    prescribed coordinates, then the inputs over ``q_names``, then the controllers' references) and the
    controllers (``law``, ``measure``, ``act``, ``zslot``, ``kp``, ``ki``, ``kd``, ``ct_motor``), plus
    ``joint_of_motor`` and ``rigid_zero`` over ``q_names`` (for computed torque)."""
    model_inputs = model.with_inputs(inputs) if inputs else model
    if controllers is None:
        controllers = model.spec.controllers
    else:
        controllers = read_controllers(model.spec, controllers)
    kinds, offsets, data, callables = [], [], [], []

    def add(profile):
        code, values = pack_profile(profile)
        kinds.append(code)
        if code == 6:
            offsets.append(len(callables))
            callables.append(values)
        else:
            offsets.append(len(data))
            data.extend(float(v) for v in values)

    for profile in model._prescribed:
        add(profile)
    for name in model.q_names:
        add(model_inputs._inputs[model.q_names.index(name)])
    q = {n: k for k, n in enumerate(model.q_names)}
    law, measure, act, zslot, kp, ki, kd, ct_motor = [], [], [], [], [], [], [], []
    for c in controllers:
        add(as_profile(c.reference, f"controller {c.coordinate}: reference"))
        law.append(LAWS[c.law])
        measured = c.coordinate + "_motor" if c.measure == "motor" else c.coordinate
        measure.append(q[measured])
        act.append(q[model._input_target(c.coordinate)])
        zslot.append(sum(1 for z in zslot if z >= 0) if c.law == "pid" else -1)
        kp.append(c.kp)
        ki.append(c.ki)
        kd.append(c.kd)
        motor = c.coordinate + "_motor"
        ct_motor.append(q.get(motor, -1))
    joint_kinds = {"q", "eta"}
    coords = {c.name: c for c in model.layout.coordinates}
    rigid_zero = [int(coords[n].kind not in joint_kinds and not n.endswith("_motor")) for n in model.q_names]
    joint_of_motor = [q.get(n[: -len("_motor")], -1) if n.endswith("_motor") else -1 for n in model.q_names]
    return dict(kinds=kinds, offsets=offsets, data=data, callables=callables, law=law, measure=measure, act=act,
                zslot=zslot, kp=kp, ki=ki, kd=kd, joint_of_motor=joint_of_motor, rigid_zero=rigid_zero,
                ct_motor=ct_motor)


def integral_count(packed: dict) -> int:
    """The PID integral states of a packed drive (:func:`pack`)."""
    return sum(1 for z in packed["zslot"] if z >= 0)


def make_drive(model, p=None, inputs=None, controllers=None):
    """A :class:`appell._drive.Drive` for ``model`` with parameters ``p``.

    ``inputs``: dict coordinate -> profile replacing the spec's (as in
    :func:`appell.simulate`); ``controllers``: list of :class:`appell.Controller`
    replacing the spec's ``[[controller]]`` tables (``[]`` for none).
    """
    from . import _drive

    a = pack(model, inputs, controllers)
    try:
        drive = _drive.Drive(model._c.capsules(), len(model.q_names), len(model.prescribed_names),
                             model.params(p), a["kinds"], a["offsets"], a["data"], a["callables"], a["law"],
                             a["measure"], a["act"], a["zslot"], a["kp"], a["ki"], a["kd"], a["joint_of_motor"],
                             a["rigid_zero"], a["ct_motor"])
    except AttributeError as exc:  # a module compiled before the drive existed
        raise AppellError(f"{model.module_file} has no C drive interface; rebuild it ({exc})") from None
    drive.set_names(model.q_names, model.prescribed_names)
    return drive


__all__ = ["integral_count", "make_drive", "pack", "pack_profile"]
