"""The Stäubli RX-90 (6R) as an appell spec, for the comparison with OpenSYMORO's inverse dynamics.

OpenSYMORO's published RX-90 model (the figures quoted in issue 5) uses modified Denavit–Hartenberg parameters: frame ``j``
from frame ``j-1`` by ``Rx(alpha_j) Tx(d_j) Rz(theta_j) Tz(r_j)`` with

    j      1    2      3    4      5      6
    alpha  0    pi/2   0    -pi/2  pi/2   -pi/2
    d      0    0      D3   0      0      0
    r      0    0      0    RL4    0      0

full symbolic inertia of every link, rotor inertia, Coulomb and viscous
friction at every joint, an external wrench on link 6 and gravity along base
z; its inverse dynamics costs 378 multiplications and 329 additions
(:data:`OPENSYMORO_OPS`).

In appell's convention (DESIGN.md) the collar frame of link ``j`` is the tip
frame of link ``j-1`` moved by ``xyz`` and turned by ``R = Rz(yaw) Ry(pitch)
Rx(roll)``, then by ``q_j`` about its z axis; a rigid link of ``front_length``
0 has its tip at its collar. ``Rx(a) Tx(d) Rz(q) Tz(r)`` equals
``Trans(d, -r sin a, r cos a) Rx(a) Rz(q)`` (``Tz`` commutes with ``Rz``, ``Tx``
with ``Rx``), so every MDH row is one offset ``xyz = (d, -r sin a, r cos a)``,
``rpy = (a, 0, 0)``: :func:`rx90_dict`.

The numbers are placeholders (nonzero, physically valid inertias from a seeded
generator, D3 = RL4 = 0.45 m as on the real arm): op counts do not depend on
them, and every physical number stays a runtime parameter (with
``constant_offsets`` the offsets are compiled in as numbers, so that the zeros
and ones of the MDH placement fold, as they do in OpenSYMORO's symbolic model).
"""

from __future__ import annotations

import math

import numpy as np

from .chains import SEED, _valid_inertia

#: OpenSYMORO's published RX-90 inverse dynamics: multiplications and additions (as quoted in issue 5)
OPENSYMORO_OPS = {"mul": 378, "add": 329}
#: D3 and RL4 of the real arm (m)
D3, RL4 = 0.45, 0.45
#: (alpha, d, r) of the six MDH rows
MDH = (
    (0.0, 0.0, 0.0),
    (math.pi / 2, 0.0, 0.0),
    (0.0, D3, 0.0),
    (-math.pi / 2, 0.0, RL4),
    (math.pi / 2, 0.0, 0.0),
    (-math.pi / 2, 0.0, 0.0),
)
#: constant wrench on link 6, at its tip frame (= collar frame, length 0), in that frame
TIP_FORCE, TIP_MOMENT = [3.0, -2.0, 5.0], [0.4, 0.3, -0.2]


def _offset(alpha: float, d: float, r: float, constant: bool) -> dict:
    s, c = math.sin(alpha), math.cos(alpha)
    xyz = [d, -r * s if abs(s) > 1e-12 else 0.0, r * c if abs(c) > 1e-12 else 0.0]
    out = {"xyz": [0.0 if v == 0 else float(v) for v in xyz], "rpy": [float(alpha), 0.0, 0.0]}
    if constant:
        out["constant"] = True
    return out


def rx90_dict(constant_offsets: bool = True, tip_load: bool = True, seed: int = SEED) -> dict:
    """The RX-90 spec dict: six rigid R links of length 0 on MDH offsets, full inertias,
    rotor inertia and exact-sign Coulomb + viscous friction on every joint, a wrench on link 6."""
    rng = np.random.default_rng([seed, 90])
    links = []
    for j, (alpha, d, r) in enumerate(MDH, 1):
        link = {
            "name": f"l{j}",
            "joint": "R",
            "offset": _offset(alpha, d, r, constant_offsets),
            "body": {"mass": float(rng.uniform(1.0, 10.0)),
                     "com": [float(v) for v in rng.uniform(-0.1, 0.1, 3)],
                     "inertia": _valid_inertia(rng)},
            "transmission": {"revolute": {"rotor_inertia": float(rng.uniform(1e-5, 1e-4)),
                                          "gear_ratio": float(rng.uniform(50.0, 120.0))}},
            "friction": {"revolute": {"coulomb": float(rng.uniform(1.0, 5.0)), "viscous": float(rng.uniform(0.5, 3.0)),
                                      "regularization": 0.0}},
        }
        if j == 6 and tip_load:
            link["tip_load"] = {"force": list(TIP_FORCE), "moment": list(TIP_MOMENT)}
        links.append(link)
    tag = "c" if constant_offsets else "p"
    return {"name": f"rx90_{tag}", "gravity": [0.0, 0.0, -9.81], "link": links}


def rx90(constant_offsets: bool = True, tip_load: bool = True):
    """The validated :class:`appell.Spec` of :func:`rx90_dict`."""
    import appell

    return appell.Spec.from_dict(rx90_dict(constant_offsets, tip_load),
                                 source=f"<RX-90, {'constant' if constant_offsets else 'runtime'} offsets>")


def reference_inverse_dynamics(spec, q, qd, qdd) -> np.ndarray:
    """The RX-90's joint torques from Pinocchio: ``rnea`` plus rotor inertia ``n^2 J_r qdd``,
    Coulomb ``F_c sgn(qd)`` and viscous ``F_v qd`` friction, minus ``J_6^T w`` of the tip wrench.

    Independent of appell's code: the check that the counted function computes the RX-90's dynamics.
    """
    import pinocchio as pin

    from .chains import pinocchio_model

    model = pinocchio_model(spec)
    data = model.createData()
    tau = np.array(pin.rnea(model, data, q, qd, qdd), dtype=float)
    for k, link in enumerate(spec.links):
        tr, fr = link.transmission.get("revolute"), link.friction.get("revolute")
        if tr is not None:
            tau[k] += tr.gear_ratio**2 * tr.rotor_inertia * qdd[k]
        if fr is not None:
            tau[k] += fr.coulomb * np.sign(qd[k]) + fr.viscous * qd[k]
    last = spec.links[-1]
    if last.tip_load is not None:
        pin.computeJointJacobians(model, data, q)
        J = pin.getJointJacobian(model, data, model.njoints - 1, pin.ReferenceFrame.LOCAL)
        w = np.concatenate([np.asarray(last.tip_load.force, dtype=float), np.asarray(last.tip_load.moment, dtype=float)])
        tau -= J.T @ w
    return tau
