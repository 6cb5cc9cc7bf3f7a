"""Spec builders for the benchmarks: spatial revolute chains and their Pinocchio twins,
and spatial chains of flexible links on RP joints.

A chain of ``N`` rigid links, each on a revolute joint ``"R"``. Successive
collar frames are twisted by ``+-pi/2`` about the parent's x axis (roll), so
neighbouring joint axes are perpendicular and the motion is spatial, not
planar. Masses, centres of mass and inertias are drawn from a seeded
``numpy.random.Generator`` and are physically valid: positive masses, and
inertia tensors ``Q diag(I1, I2, I3) Q^T`` with principal moments in
``[0.02, 0.03]`` kg m^2, which satisfy the triangle inequality
``I1 <= I2 + I3`` by construction.

The same numbers go to appell (:func:`revolute_chain`) and to Pinocchio
(:func:`pinocchio_model`), so ``model.rhs`` and ``pin.aba`` compute the same
thing; :func:`check_against_pinocchio` says by how much they differ.

:func:`flexible_chain` builds ``N`` flexible aluminium beams, each on a joint
``"RP"`` (it turns about the collar's z axis and slides through the collar
along x), rolled like the rigid chain; there is no external tool for such
links, so it has no twin. :func:`random_flexible_state` is its small random
state, :func:`yuksel_fig2` the Fig. 2 model of the examples.
"""

from __future__ import annotations

import math

import numpy as np

#: collar-to-tip distance of every link (m)
FRONT_LENGTH = 0.3
#: seed of every random draw; a chain of N links is the same in every run
SEED = 20240611


def _valid_inertia(rng: np.random.Generator) -> list[float]:
    """``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (kg m^2) of a random rotated valid tensor."""
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))  # a proper random orthogonal matrix, not biased by qr's sign choice
    J = Q @ np.diag(rng.uniform(0.02, 0.03, 3)) @ Q.T
    return [float(J[0, 0]), float(J[1, 1]), float(J[2, 2]), float(J[0, 1]), float(J[0, 2]), float(J[1, 2])]


def revolute_chain_dict(n: int, seed: int = SEED) -> dict:
    """The spec dict (TOML shape, DESIGN.md) of a spatial revolute chain of ``n`` links.

    Link ``i`` sits at a small offset (a few cm) in the tip frame of link
    ``i - 1``, rolled by ``+pi/2`` (even ``i``) or ``-pi/2`` (odd ``i``); the
    first link is rolled too, so its joint axis is horizontal and gravity does
    work on every joint. ``seed`` fixes the random bodies.
    """
    if n < 1:
        raise ValueError(f"a chain needs at least one link, got n = {n}")
    rng = np.random.default_rng([seed, n])
    links = []
    for i in range(n):
        roll = math.pi / 2 if i % 2 == 0 else -math.pi / 2
        xyz = [0.0, 0.0, 0.0] if i == 0 else [float(v) for v in rng.uniform(-0.03, 0.03, 3)]
        com = [float(FRONT_LENGTH / 2 + rng.uniform(-0.03, 0.03)), float(rng.uniform(-0.02, 0.02)),
               float(rng.uniform(-0.02, 0.02))]
        links.append(
            {
                "name": f"l{i}",
                "joint": "R",
                "offset": {"xyz": xyz, "rpy": [roll, 0.0, 0.0]},
                "front_length": FRONT_LENGTH,
                "body": {"mass": float(rng.uniform(0.5, 2.0)), "com": com, "inertia": _valid_inertia(rng)},
            }
        )
    return {"name": f"bench_chain{n}", "gravity": [0.0, 0.0, -9.81], "link": links}


def revolute_chain(n: int, seed: int = SEED):
    """The validated :class:`appell.Spec` of :func:`revolute_chain_dict`."""
    import appell

    return appell.Spec.from_dict(revolute_chain_dict(n, seed), source=f"<benchmark chain N={n}>")


def _inertia_matrix(entries) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in entries)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def pinocchio_model(spec):
    """The Pinocchio model of a rigid chain ``spec`` (joints R and P, bodies and payloads).

    A joint is placed at ``tip_{i-1} . offset_i``: the tip frame of a rigid
    link is its collar frame moved by ``front_length`` along x, so the
    placement is ``(R_offset, xyz + [l0_{i-1}, 0, 0])`` in the parent joint's
    frame. Revolute joints turn about z (``JointModelRZ``), prismatic ones
    slide along x (``JointModelPX``).
    """
    import pinocchio as pin

    model = pin.Model()
    parent, prev_l0 = 0, 0.0
    for link in spec.links:
        if link.beam != "rigid":
            raise ValueError(f"link {link.name!r}: only rigid links have a Pinocchio twin here")
        place = pin.SE3(link.offset.rotation(), np.array(link.offset.xyz, dtype=float) + [prev_l0, 0.0, 0.0])
        if link.has_revolute:
            parent = model.addJoint(parent, pin.JointModelRZ(), place, f"{link.name}_R")
            place = pin.SE3.Identity()
        if link.has_prismatic:
            parent = model.addJoint(parent, pin.JointModelPX(), place, f"{link.name}_P")
        body = link.rigid_body()
        if body.mass > 0:
            inertia = pin.Inertia(float(body.mass), np.array(body.com, dtype=float), _inertia_matrix(body.inertia))
            model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        if link.payload is not None and link.payload.mass > 0:
            P = link.payload
            inertia = pin.Inertia(float(P.mass), np.array([link.front_length, 0.0, 0.0]), _inertia_matrix(P.inertia))
            model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        prev_l0 = link.front_length
    model.gravity.linear = np.array(spec.gravity, dtype=float)
    return model


def random_state(nq: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles in ``[-pi, pi]`` (rad) and rates in ``[-1, 1]`` (rad/s)."""
    return rng.uniform(-math.pi, math.pi, nq), rng.uniform(-1.0, 1.0, nq)


def check_against_pinocchio(model, pin_model, rng: np.random.Generator, samples: int = 3) -> float:
    """Largest relative difference of appell's ``rhs`` accelerations and ``pin.aba``.

    Measured at ``samples`` random states with zero joint torques; a number
    near round-off (1e-12 or less) says both libraries time the same dynamics.
    """
    import pinocchio as pin

    data = pin_model.createData()
    nq = len(model.q_names)
    worst = 0.0
    for _ in range(samples):
        q, qd = random_state(nq, rng)
        qdd = model.rhs(0.0, np.concatenate([q, qd]))[nq:]
        ref = pin.aba(pin_model, data, q, qd, np.zeros(nq))
        worst = max(worst, float(np.abs(qdd - ref).max() / max(np.abs(ref).max(), 1e-300)))
    return worst


# -- flexible chains -------------------------------------------------------------

#: beam theories of the flexible benchmark, and their short tags in spec names
THEORIES = {"euler-bernoulli": "eb", "timoshenko": "tbt"}
#: assumed modes per bending direction (local y and z) of every flexible link
FLEX_MODES = 2
#: one flexible link of the benchmark chain: an aluminium beam of 0.8 m, 0.5 m of it
#: in front of the collar at eta = 0, rigid tail, 0.1 kg payload at the tip
FLEX_LINK = {
    "length": 0.8,
    "front_length": 0.5,
    "modes": FLEX_MODES,
    "tail": "rigid",
    "rotary_inertia": True,
    "stiffening": True,
    "material": {"density": 2700.0, "youngs_modulus": 7.0e10, "shear_modulus": 2.6e10, "shear_coefficient": 0.8333},
    "section": {"area": 7.5e-4, "Iy": 1.406e-7, "Iz": 1.563e-8},
    "payload": {"mass": 0.1},
}
#: collar of link i in the (deformed) tip frame of link i - 1, before the roll (m)
FLEX_OFFSET = [0.0, 0.0, 0.05]
#: the Fig. 2 model of Yuksel & Gurgoze (1997), relative to the repository root
FIG2_TOML = "examples/yuksel1997_fig2.toml"


def flexible_chain_dict(n: int, theory: str = "euler-bernoulli") -> dict:
    """The spec dict of a spatial chain of ``n`` flexible links on free RP joints.

    Every link is :data:`FLEX_LINK` with beam theory ``theory``
    (``"euler-bernoulli"`` or ``"timoshenko"``); its collar sits at
    :data:`FLEX_OFFSET` in the previous link's tip frame, rolled by ``+pi/2``
    (even ``i``) or ``-pi/2`` (odd ``i``) as in :func:`revolute_chain_dict`, so
    neighbouring joint axes are perpendicular. Gravity is on. Nothing is random.
    """
    if n < 1:
        raise ValueError(f"a chain needs at least one link, got n = {n}")
    if theory not in THEORIES:
        raise ValueError(f"theory must be one of {sorted(THEORIES)}, got {theory!r}")
    links = []
    for i in range(n):
        roll = math.pi / 2 if i % 2 == 0 else -math.pi / 2
        links.append({"name": f"l{i}", "joint": "RP", "offset": {"xyz": list(FLEX_OFFSET), "rpy": [roll, 0.0, 0.0]},
                      "beam": theory, **{k: (dict(v) if isinstance(v, dict) else v) for k, v in FLEX_LINK.items()}})
    return {"name": f"bench_flex{n}_{THEORIES[theory]}", "gravity": [0.0, 0.0, -9.81], "link": links}


def flexible_chain(n: int, theory: str = "euler-bernoulli"):
    """The validated :class:`appell.Spec` of :func:`flexible_chain_dict`."""
    import appell

    return appell.Spec.from_dict(flexible_chain_dict(n, theory), source=f"<benchmark flexible chain {theory} N={n}>")


def yuksel_fig2(root=None):
    """The :class:`appell.Spec` of ``examples/yuksel1997_fig2.toml`` (``root``: repository root)."""
    from pathlib import Path

    import appell

    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    return appell.Spec.from_toml(root / FIG2_TOML)


def random_flexible_state(layout, rng: np.random.Generator) -> np.ndarray:
    """A small random state ``x = [q, q_dot]`` over ``layout.q_names`` (:class:`appell.layout.Layout`).

    Joint angles in ``[-pi, pi]`` rad, slides ``eta`` in ``[-0.05, 0.05]`` m, joint
    rates in ``[-0.1, 0.1]`` rad/s or m/s; modal coordinates and their rates in
    ``[-1e-3, 1e-3]`` (m, m/s: small deflections of a beam a metre long).
    """
    q, qd = [], []
    for c in layout.free:
        if c.kind == "q":
            q.append(rng.uniform(-math.pi, math.pi))
            qd.append(rng.uniform(-0.1, 0.1))
        elif c.kind == "eta":
            q.append(rng.uniform(-0.05, 0.05))
            qd.append(rng.uniform(-0.1, 0.1))
        else:
            q.append(rng.uniform(-1e-3, 1e-3))
            qd.append(rng.uniform(-1e-3, 1e-3))
    return np.array(q + qd, dtype=float)
