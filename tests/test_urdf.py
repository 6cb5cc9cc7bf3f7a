"""URDF in: real robot descriptions and an odd one of our own against Pinocchio's reading of the same file."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest

import appell
from appell.errors import SpecError

pytest.importorskip("yourdfpy", reason="URDF import needs the urdf extra: pip install 'appell[urdf]'")
pin = pytest.importorskip("pinocchio")
ROBOTS = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"

ODD = """<?xml version="1.0"?>
<robot name="odd-arm">
  <link name="world"/>
  <link name="pedestal"><inertial><origin xyz="0 0 0.1"/><mass value="5"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="turret"><inertial><origin xyz="0.02 -0.01 0.05" rpy="0.1 0.2 -0.3"/><mass value="2.0"/>
    <inertia ixx="0.011" iyy="0.012" izz="0.009" ixy="0.001" ixz="-0.0005" iyz="0.0007"/></inertial></link>
  <link name="bracket"><inertial><origin xyz="0.05 0 0"/><mass value="0.4"/>
    <inertia ixx="0.0004" iyy="0.0005" izz="0.0006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="slider"><inertial><origin xyz="0.1 0.02 0" rpy="0 0.4 0"/><mass value="1.2"/>
    <inertia ixx="0.004" iyy="0.02" izz="0.021" ixy="0.0002" ixz="0" iyz="-0.0001"/></inertial></link>
  <link name="forearm"><inertial><origin xyz="0.15 0 0.01"/><mass value="0.9"/>
    <inertia ixx="0.001" iyy="0.008" izz="0.0085" ixy="0" ixz="0.0001" iyz="0"/></inertial></link>
  <link name="wrist"><inertial><origin xyz="0 0 0.03"/><mass value="0.3"/>
    <inertia ixx="0.0003" iyy="0.0003" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool0"/>
  <joint name="fix_pedestal" type="fixed"><parent link="world"/><child link="pedestal"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0 0 0.5"/></joint>
  <joint name="yaw" type="revolute"><parent link="pedestal"/><child link="turret"/>
    <origin xyz="0 0 0.2" rpy="0.3 -0.2 0.1"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="3"/></joint>
  <joint name="bracket_fix" type="fixed"><parent link="turret"/><child link="bracket"/>
    <origin xyz="0.05 0.02 0.1" rpy="0 1.5707963267948966 0"/></joint>
  <joint name="extend" type="prismatic"><parent link="bracket"/><child link="slider"/>
    <origin xyz="0.1 0 0" rpy="0.2 0 0"/><axis xyz="0 1 1"/>
    <limit lower="-0.1" upper="0.3" effort="200" velocity="0.5"/></joint>
  <joint name="elbow" type="continuous"><parent link="slider"/><child link="forearm"/>
    <origin xyz="0.2 0 0.05" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 -1"/></joint>
  <joint name="roll" type="revolute"><parent link="forearm"/><child link="wrist"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="tool_fix" type="fixed"><parent link="wrist"/><child link="tool0"/><origin xyz="0 0 0.06"/></joint>
</robot>
"""


def pin_q(model, q):
    """Pinocchio's configuration of angles ``q`` (continuous joints as cos, sin)."""
    out, k = [], 0
    for joint in model.joints[1:]:
        if joint.nq == 2:
            out += [np.cos(q[k]), np.sin(q[k])]
        else:
            out.append(q[k])
        k += 1
    return np.array(out)


def compare(path, spec, lock=(), samples=4):
    """Largest relative difference of M, the nonlinear effects and inverse dynamics against Pinocchio."""
    model = appell.build(spec)
    pm = pin.buildModelFromUrdf(str(path))
    if lock:
        pm = pin.buildReducedModel(pm, [pm.getJointId(n) for n in lock], pin.neutral(pm))
    pd = pm.createData()
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(samples):
        q = rng.uniform(-2.0, 2.0, len(model.q_names))
        v, a = rng.normal(size=len(q)), rng.normal(size=len(q))
        qp = pin_q(pm, q)
        M = pin.crba(pm, pd, qp)
        M = np.triu(M) + np.triu(M, 1).T
        x = np.concatenate([q, v])
        pairs = ((model.mass_matrix(0.0, x), M),
                 (-model.forcing(0.0, x, u=np.zeros(len(q))), pin.nonLinearEffects(pm, pd, qp, v)),
                 (model.inverse_dynamics(0.0, q, v, a), pin.rnea(pm, pd, qp, v, a)))
        worst = max(worst, *(np.linalg.norm(ours - ref) / np.linalg.norm(ref) for ours, ref in pairs))
    return model, worst


@pytest.fixture(scope="module")
def odd(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "odd.urdf"
    path.write_text(ODD)
    return path


def test_ur5_equals_pinocchio():
    path = ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf"
    spec = appell.Spec.from_urdf(path)
    model, err = compare(path, spec)
    assert len(model.q_names) == 6 and err < 1e-10, err
    assert set(spec.urdf["frames"]) >= {"ee_link", "tool0"}  # massless frames, not branches
    assert spec.urdf["limits"]["shoulder_link.q"][:2] == pytest.approx((-2 * np.pi, 2 * np.pi))


def test_panda_arm_to_its_hand_equals_pinocchio_with_the_fingers_locked():
    path = ROBOTS / "panda_description" / "urdf" / "panda.urdf"
    spec = appell.Spec.from_urdf(path, tip="panda_hand")
    model, err = compare(path, spec, lock=("panda_finger_joint1", "panda_finger_joint2"))
    assert len(model.q_names) == 7 and err < 1e-10, err
    with pytest.raises(SpecError, match=r"branches at link 'panda_hand'.*give tip="):
        appell.Spec.from_urdf(path)


def test_odd_axes_offsets_prismatic_continuous_and_fixed_joints_equal_pinocchio(odd):
    spec = appell.Spec.from_urdf(odd)
    assert [link.joint for link in spec.links] == ["R", "P", "R", "R"]
    model, err = compare(odd, spec)
    assert err < 1e-10, err
    assert spec.urdf["frames"] == ["tool0"] and "slider.eta" in spec.urdf["limits"]
    # a chain can start further out: base= takes the frames up to there as fixed
    inner = appell.Spec.from_urdf(odd, base="slider")
    assert [link.name for link in inner.links] == ["forearm", "wrist"]


def test_an_overlay_makes_a_link_flexible_and_energy_is_conserved(odd, tmp_path):
    overlay = tmp_path / "overlay.toml"
    overlay.write_text("""
[forearm]
beam = "euler-bernoulli"
modes = 2
length = 0.3
front_length = 0.3
material = { density = 2700.0, youngs_modulus = 7.0e10 }
section = { area = 2.0e-4, Iy = 6.0e-9, Iz = 2.0e-9 }
revolute = { mode = "free", initial = 0.4, initial_rate = 1.0 }
""")
    spec = appell.Spec.from_urdf(odd, overlay=overlay)
    forearm = next(link for link in spec.links if link.name == "forearm")
    assert forearm.beam == "euler-bernoulli" and forearm.body is None
    model = appell.build(spec)
    assert "forearm.v1" in model.q_names
    r = appell.simulate(model, (0.0, 0.3), method="dopri5", rtol=1e-11, atol=1e-13, samples=31)
    T, V = r.energy()
    E = T + V
    assert np.max(np.abs(E - E[0])) < 1e-6 * max(np.max(np.abs(T)), 1e-3)


def test_urdf_errors_name_what_to_fix(odd, tmp_path):
    with pytest.raises(SpecError, match="no such URDF file"):
        appell.Spec.from_urdf(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("just some text, not XML")
    with pytest.raises(SpecError, match=r"line 1: not well-formed XML"):
        appell.Spec.from_urdf(bad)
    bad.write_text("<robot name='x'>\n<link name='a'></robot")  # yourdfpy would recover: a chain with no joint
    with pytest.raises(SpecError, match=r"line 2: not well-formed XML"):
        appell.Spec.from_urdf(bad)
    with pytest.raises(SpecError, match="'nowhere' is not a link"):
        appell.Spec.from_urdf(odd, tip="nowhere")
    with pytest.raises(SpecError, match="not the child link of a movable joint"):
        appell.Spec.from_urdf(odd, overlay={"pedestal": {"beam": "euler-bernoulli"}})
    with pytest.raises(SpecError, match="nothing to move"):
        appell.Spec.from_urdf(odd, base="wrist")


def test_massless_frames_become_named_points_where_pinocchio_puts_them():
    path = ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf"
    spec = appell.Spec.from_urdf(path)
    model = appell.build(spec)
    assert {"wrist_3_link.tool0", "wrist_3_link.ee_link"} <= set(model.point_names)
    pm = pin.buildModelFromUrdf(str(path))
    pd = pm.createData()
    rng = np.random.default_rng(8)
    for _ in range(3):
        q = rng.uniform(-3.0, 3.0, 6)
        pin.framesForwardKinematics(pm, pd, q)
        pts = model.points(0.0, np.concatenate([q, np.zeros(6)]))
        for frame in ("tool0", "ee_link"):
            want = pd.oMf[pm.getFrameId(frame)].translation
            assert np.max(np.abs(pts[f"wrist_3_link.{frame}"] - want)) < 1e-12, frame


def test_named_points_of_a_spec_and_their_errors():
    base = {"name": "pointed", "link": [{"name": "a", "joint": "R", "front_length": 0.3,
                                         "body": {"mass": 1.0, "com": [0.1, 0.0, 0.0]},
                                         "points": {"probe": [0.1, 0.2, 0.0]}}]}
    model = appell.build(base)
    x = np.array([0.7, 0.0])
    c, s = np.cos(0.7), np.sin(0.7)  # the tip frame is the collar turned by q, 0.3 out along its x
    want = np.array([0.3 * c + 0.1 * c - 0.2 * s, 0.3 * s + 0.1 * s + 0.2 * c, 0.0])
    assert np.allclose(model.points(0.0, x)["a.probe"], want, atol=1e-15)
    assert np.allclose(model.points(0.0, x, p={"a.probe_y": 0.0})["a.probe"][:2], [0.4 * c, 0.4 * s], atol=1e-15)
    for bad, words in (({"tip": [0, 0, 0]}, "every link has"), ({"p": [0, 0]}, "3 numbers"), ({"1x": [0, 0, 0]},
                                                                                                  "not a valid name"),
                       ([1, 2, 3], "table of name")):
        d = {**base, "link": [{**base["link"][0], "points": bad}]}
        with pytest.raises(SpecError, match=words):
            appell.Spec.from_dict(d)


UR3 = ROBOTS / "ur_description" / "urdf" / "ur3_robot.urdf"
AL_BEAM = {"beam": "euler-bernoulli", "modes": 1, "tail": "none",
           "material": {"density": 2700.0, "youngs_modulus": 7.0e10}, "section": {"area": 4.0e-4, "Iy": 2e-8, "Iz": 2e-8}}


def ur3_with_beams(pm, links=(("upper_arm_link", "shoulder_lift_joint", "elbow_joint"),
                              ("forearm_link", "elbow_joint", "wrist_1_joint"))):
    """Pinocchio's UR3 with each overlaid link's inertia replaced by the beam's: a line of mass normal to the
    joint's axis, from the axis to the next joint."""
    for _, joint, after in links:
        p = pm.jointPlacements[pm.getJointId(after)].translation  # the next joint in this joint's frame
        axis = np.array([0.0, 1.0, 0.0])  # both UR3 axes are y
        c = (p @ axis) * axis
        length = np.linalg.norm(p - c)
        e = (p - c) / length
        m = 2700.0 * 4.0e-4 * length
        pm.inertias[pm.getJointId(joint)] = pin.Inertia(m, c + e * length / 2, m * length**2 / 12 * (np.eye(3) -
                                                                                                     np.outer(e, e)))
    return pm


@pytest.fixture(scope="module")
def ur3_flexible():
    spec = appell.Spec.from_urdf(UR3, overlay={"forearm_link": AL_BEAM, "upper_arm_link": AL_BEAM})
    return spec, appell.build(spec), ur3_with_beams(pin.buildModelFromUrdf(str(UR3)))


def test_an_overlay_beam_runs_from_its_joint_to_the_next_one(ur3_flexible):
    """UR3's forearm: the collar x of the axis alignment is normal to the line from the elbow to wrist_1; the
    upper arm: the elbow sits 0.0925 m along the shoulder's axis. The beams must point at the next joint,
    which must sit at their tips."""
    spec, model, pm = ur3_flexible
    forearm = next(link for link in spec.links if link.name == "forearm_link")
    upper = next(link for link in spec.links if link.name == "upper_arm_link")
    assert forearm.front_length == pytest.approx(0.21325, abs=1e-12) and forearm.length == forearm.front_length
    assert upper.front_length == pytest.approx(0.24365, abs=1e-12)
    pd = pm.createData()
    rigid = [k for k, n in enumerate(model.q_names) if n.endswith(".q")]
    n = len(model.q_names)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-2.0, 2.0, 6)
        x = np.zeros(2 * n)
        x[rigid] = q
        pin.forwardKinematics(pm, pd, q)
        pts = model.points(0.0, x)
        for link, joint, after in (("forearm_link", "elbow_joint", "wrist_1_joint"),
                                   ("upper_arm_link", "shoulder_lift_joint", "elbow_joint")):
            at = pd.oMi[pm.getJointId(after)].translation
            assert np.max(np.abs(pts[f"{link}.tip"] - at)) < 1e-14, link  # the next joint at the beam's tip
            beam = pts[f"{link}.tip"] - pts[f"{link}.collar"]
            axis = pd.oMi[pm.getJointId(joint)].rotation[:, 1]
            assert abs(beam @ axis) < 1e-14  # normal to the joint's axis
            to_next = at - pd.oMi[pm.getJointId(joint)].translation
            assert np.linalg.norm(np.cross(beam, to_next - (to_next @ axis) * axis)) < 1e-14  # aimed at it


def test_an_undeflected_overlay_beam_equals_pinocchio_with_the_beams_inertia(ur3_flexible):
    """At zero deflection and deflection rate the rigid coordinates' rows of M and f are those of the rigid
    arm whose links are the beams."""
    _, model, pm = ur3_flexible
    pd = pm.createData()
    rigid = [k for k, n in enumerate(model.q_names) if n.endswith(".q")]
    n = len(model.q_names)
    rng = np.random.default_rng(6)
    for _ in range(3):
        q, v = rng.uniform(-2.0, 2.0, 6), rng.normal(size=6)
        x = np.zeros(2 * n)
        x[rigid], x[n + np.array(rigid)] = q, v
        M = pin.crba(pm, pd, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.max(np.abs(model.mass_matrix(0.0, x)[np.ix_(rigid, rigid)] - M)) < 1e-10 * np.max(np.abs(M))
        nle = pin.nonLinearEffects(pm, pd, q, v)
        f = -model.forcing(0.0, x, u=np.zeros(n))[rigid]
        assert np.max(np.abs(f - nle)) < 1e-10 * np.max(np.abs(nle))


def test_stiff_overlay_beams_move_as_pinocchios_rigid_arm(ur3_flexible):
    """The rigid limit: falling under gravity for 0.2 s, the joint angles approach Pinocchio's rigid arm as
    1/E (4e-6 rad at E = 70 GPa)."""
    from scipy.integrate import solve_ivp

    _, model, pm = ur3_flexible
    pd = pm.createData()
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.1])
    ref = solve_ivp(lambda t, s: np.concatenate([s[6:], pin.aba(pm, pd, s[:6], s[6:], np.zeros(6))]), (0.0, 0.2),
                    np.concatenate([q0, np.zeros(6)]), method="DOP853", rtol=1e-12, atol=1e-12).y[:6, -1]
    rigid = [k for k, n in enumerate(model.q_names) if n.endswith(".q")]
    x0 = np.zeros(len(model.x_names))
    x0[rigid] = q0
    errs = []
    for E in (7.0e10, 7.0e11):
        p = {"forearm_link.youngs_modulus": E, "upper_arm_link.youngs_modulus": E}
        r = appell.simulate(model, (0.0, 0.2), x0=x0, p=p, method="dopri5", rtol=1e-10, atol=1e-12, samples=2)
        errs.append(np.max(np.abs(r.x[-1, rigid] - ref)))
    assert errs[0] < 1e-5 and errs[1] < errs[0] / 5, errs


def test_an_overlay_beam_that_cannot_reach_the_next_joint_is_refused(odd, tmp_path):
    with pytest.raises(SpecError, match=r"overlay.wrist_3_link: .*last link of the chain has no next joint"):
        appell.Spec.from_urdf(UR3, overlay={"wrist_3_link": AL_BEAM})
    with pytest.raises(SpecError, match=r"overlay.forearm_link.front_length: is 0.3, but the next joint is "
                                        r"0.21325 m"):
        appell.Spec.from_urdf(UR3, overlay={"forearm_link": {**AL_BEAM, "front_length": 0.3}})
    # UR3's wrist_2 sits on wrist_1's axis: no beam normal to that axis reaches it
    with pytest.raises(SpecError, match=r"overlay.wrist_1_link: the next joint lies on the axis"):
        appell.Spec.from_urdf(UR3, overlay={"wrist_1_link": AL_BEAM})
    for bad, words in ((5, r"overlay.forearm_link: expected a table of \[\[link\]\] keys"),
                       ({"beam": "rigid", "front_length": 0.2}, r"overlay.forearm_link.front_length: a rigid link's "
                                                                r"geometry comes from the URDF"),
                       ({"offset": {"xyz": [0, 0, 0]}}, r"overlay.forearm_link.offset: the URDF sets")):
        with pytest.raises(SpecError, match=words):
            appell.Spec.from_urdf(UR3, overlay={"forearm_link": bad})
    # the spec's own checks speak of the URDF link, not of link[2]
    with pytest.raises(SpecError, match=r"overlay.forearm_link.section.area: .*needs area > 0"):
        appell.Spec.from_urdf(UR3, overlay={"forearm_link": {**AL_BEAM, "section": {"area": 0.0, "Iy": 1e-8,
                                                                                    "Iz": 1e-8}}})
    with pytest.raises(SpecError, match=r"overlay: expected a dict"):
        appell.Spec.from_urdf(UR3, overlay=[1, 2])
