"""Compile-time options: constant offsets, Coulomb-only friction, and the tip load."""

from __future__ import annotations

import math

import numpy as np
import pytest

import appell
from appell.codegen import derive
from appell.codegen.printer import total
from appell.layout import default_params
from appell.models import generate_sources

from conftest import rel_err

HALF_PI = math.pi / 2
MDH_ALPHA = (0.0, HALF_PI, 0.0, -HALF_PI, HALF_PI, -HALF_PI)


def mdh_arm(constant, n=4):
    """A 6R-like arm with modified Denavit–Hartenberg twists as offsets."""
    links = []
    for i in range(n):
        links.append({"name": f"j{i}", "joint": "R",
                      "offset": {"xyz": [0.3 if i == 2 else 0.0, 0.2 if i == 3 else 0.0, 0.0],
                                 "rpy": [MDH_ALPHA[i], 0.0, 0.0], "constant": constant},
                      "body": {"mass": 1.0 + i, "com": [0.05, 0.02, 0.01 * i],
                               "inertia": [0.02, 0.03, 0.04, 0.001, 0.002, 0.003]}})
    return appell.Spec.from_dict({"name": f"mdh_{int(constant)}", "link": links})


def _numeric(spec):
    eom = derive(spec)
    p = list(default_params(spec).values()) + [0.0] * (len(eom.param_names) - len(default_params(spec)))
    return eom.lambdify(), p


def test_constant_offsets_give_the_same_dynamics_with_fewer_ops():
    rng = np.random.default_rng(3)
    (fa, pa), (fb, pb) = _numeric(mdh_arm(False)), _numeric(mdh_arm(True))
    assert len(pb) == len(pa) - 4 * 12  # no offset parameters
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, 4), rng.normal(size=4), rng.normal(size=4)
        assert rel_err(np.array(fb["mass_matrix"](q, [], pb)), np.array(fa["mass_matrix"](q, [], pa))) < 1e-13
        assert rel_err(np.array(fb["forcing"](q, qd, [], pb, [0] * 4)), np.array(fa["forcing"](q, qd, [], pa, [0] * 4))) < 1e-13
        assert rel_err(np.array(fb["points"](q, [], pb)), np.array(fa["points"](q, [], pa))) < 1e-13
    ops_a = generate_sources(mdh_arm(False))[1]["ops"]["inverse_dynamics"]
    ops_b = generate_sources(mdh_arm(True))[1]["ops"]["inverse_dynamics"]
    assert total(ops_b) < 0.8 * total(ops_a)


def test_constant_offset_changes_the_topology():
    a, b = mdh_arm(True), mdh_arm(True)
    b.links[2].offset.xyz = (0.31, 0.0, 0.0)
    from appell.layout import Layout

    assert Layout(a).topology_hash() != Layout(b).topology_hash()
    assert Layout(mdh_arm(False)).topology_hash() == Layout(_moved(mdh_arm(False))).topology_hash()


def _moved(spec):
    spec.links[2].offset.xyz = (0.31, 0.0, 0.0)
    return spec


@pytest.mark.parametrize("formulation", ["gibbs-appell", "newton-euler"])
def test_tip_load_is_balanced_by_the_joint_efforts(formulation):
    """Static arm: a force F_y and moment M_z at the tip of a revolute link of front length l
    need the joint torque -(l F_y + M_z); a force F_x on a slide needs -F_x."""
    l, Fy, Mz, Fx = 0.7, 3.0, 0.5, 2.0
    spec = appell.Spec.from_dict({"name": "loaded", "gravity": [0, 0, 0], "link": [
        {"name": "arm", "joint": "RP", "front_length": l, "body": {"mass": 1.0, "inertia": [0.1] * 3 + [0.0] * 3},
         "tip_load": {"force": [Fx, Fy, 0.0], "moment": [0.0, 0.0, Mz]}}]})
    eom = derive(spec, formulation)
    fn = eom.lambdify()
    p = list(default_params(spec).values())
    tau = fn["inverse_dynamics"]([0.4, 0.0], [0.0, 0.0], [0.0, 0.0], [], p)
    assert rel_err(tau, [-(l * Fy + Mz), -Fx]) < 1e-14
    # the load turns with the link: the same torque at any angle; forcing is its negative
    f = fn["forcing"]([2.0, 0.1], [0.0, 0.0], [], p, [0.0, 0.0])
    assert rel_err(f, [(l + 0.1) * Fy + Mz, Fx]) < 1e-14


def test_coulomb_viscous_friction_compiles_no_stribeck_term():
    spec = appell.Spec.from_dict({"name": "cv", "link": [
        {"name": "arm", "joint": "R", "body": {"mass": 1.0, "inertia": [0.1] * 3 + [0.0] * 3},
         "friction": {"revolute": {"coulomb": 0.5, "viscous": 0.2, "regularization": 0.0}}}]})
    eom = derive(spec)
    assert [n for n in eom.layout.param_names if n.startswith("arm.q_")] == ["arm.q_coulomb", "arm.q_viscous"]
    (name, F), = eom.joint_forces
    assert not F.has(appell.codegen.joints.sp.exp)
    fn = eom.lambdify()["joint_forces"]
    p = list(default_params(spec).values())
    for v in (-2.0, 0.0, 0.3):
        assert fn([0.0], [v], [], p)[0] == (0.5 * math.copysign(1.0, v) if v else 0.0) + 0.2 * v
