"""A URDF corpus of our own (tests/urdf/): every file either equals Pinocchio's reading of it (mass matrix,
nonlinear effects with gravity, inverse dynamics, to 1e-10) or is refused with one SpecError that names the
element, its line and the fix. Nothing is welded, zeroed or recovered silently."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import appell
from appell.errors import SpecError

pytest.importorskip("yourdfpy", reason="URDF import needs the urdf extra: pip install 'appell[urdf]'")
pin = pytest.importorskip("pinocchio")

from test_urdf import ROBOTS, compare  # noqa: E402

CORPUS = Path(__file__).parent / "urdf"


def test_a_tilted_mount_as_base_takes_the_world_gravity_into_its_frame():
    path = CORPUS / "tilted_mount.urdf"
    spec = appell.Spec.from_urdf(path, base="mount")
    c, s = np.cos, np.sin  # the mount's rotation Rz(0) Ry(0.3) Rx(1.2); gravity is R^T (0, 0, -9.81)
    R = np.array([[c(0.3), 0, s(0.3)], [0, 1, 0], [-s(0.3), 0, c(0.3)]]) @ \
        np.array([[1, 0, 0], [0, c(1.2), -s(1.2)], [0, s(1.2), c(1.2)]])
    assert np.allclose(spec.gravity, R.T @ [0.0, 0.0, -9.81], atol=1e-14)
    assert spec.urdf["world"] == "world"
    model, err = compare(path, spec)  # Pinocchio: the same file, the same root, gravity along the world's -z
    assert [link.joint for link in spec.links] == ["R", "R", "P"] and err < 1e-10, err
    # the whole file from its root reads the same
    _, err = compare(path, appell.Spec.from_urdf(path))
    assert err < 1e-10, err


def test_zero_masses_are_kept_as_given_a_massless_link_with_inertia_too():
    path = CORPUS / "zero_mass.urdf"
    spec = appell.Spec.from_urdf(path)
    rotor = next(link for link in spec.links if link.name == "rotor")
    assert rotor.body.mass == 0.0 and rotor.body.inertia[2] == pytest.approx(0.003)  # about its axis, now z
    _, err = compare(path, spec)
    assert err < 1e-10, err


def test_a_floating_base_is_refused_and_the_chain_after_it_equals_pinocchio():
    path = CORPUS / "floating_base.urdf"
    with pytest.raises(SpecError, match=r"joint float \(line 8\).*'floating'.*give base='torso'"):
        appell.Spec.from_urdf(path)
    spec = appell.Spec.from_urdf(path, base="torso")
    _, err = compare(path, spec, lock=("float",))  # Pinocchio's free flyer locked at its neutral (identity)
    assert len(spec.links) == 2 and err < 1e-10, err


@pytest.mark.parametrize("name, words", [
    ("planar.urdf", r"joint table \(line 8\): type 'planar' .*two prismatic joints and a revolute one"),
    ("spherical.urdf", r"joint table \(line 8\): type 'spherical' .*make it revolute, continuous, prismatic"),
    ("mimic.urdf", r"joint follower \(line 8\): mimics joint 'drive'.*independent coordinate.*fix:"),
    ("loop.urdf", r"line 14: link 'coupler' has two parent joints, 'j_a' \(line 12\) and 'j_b'.*closed loop"),
    ("malformed.urdf", r"line 1[01]: not well-formed XML.*fix: correct the file there"),
    ("negative_mass.urdf", r"line 5: link 'b' has a negative mass -0.5 kg; fix:"),
    ("unknown_child.urdf", r"line 8: joint 'follower': its child link 'bb' is not a <link> of the file"),
])
def test_a_urdf_appell_cannot_model_faithfully_is_refused_with_the_element_and_its_line(name, words):
    with pytest.raises(SpecError, match=words) as info:
        appell.Spec.from_urdf(CORPUS / name)
    assert str(CORPUS / name) in str(info.value)


def test_a_mimic_joint_off_the_chain_is_locked_like_the_rest_of_the_tree():
    spec = appell.Spec.from_urdf(CORPUS / "mimic.urdf", tip="a")
    assert [link.name for link in spec.links] == ["a"]


def test_a_tree_whose_parents_run_in_a_circle_is_a_loop(tmp_path):
    path = tmp_path / "circle.urdf"
    path.write_text("""<robot name="c">
  <link name="a"/><link name="b"/>
  <joint name="ab" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
  <joint name="ba" type="revolute"><parent link="b"/><child link="a"/><axis xyz="0 0 1"/></joint>
</robot>""")
    with pytest.raises(SpecError, match=r"closed loop through links"):
        appell.Spec.from_urdf(path)


def test_a_xacro_file_or_another_xml_is_named_as_such(tmp_path):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text('<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:macro name="m"/></robot>')
    with pytest.raises(SpecError, match="xacro file.*expand it first"):
        appell.Spec.from_urdf(path)
    path.write_text("<sdf version='1.6'><model name='m'/></sdf>")
    with pytest.raises(SpecError, match=r"line 1: the root element is <sdf>, not <robot>"):
        appell.Spec.from_urdf(path)
