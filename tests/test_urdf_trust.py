"""The URDF that is validated is the one Pinocchio builds (issue 20): what urdfdom would drop
or refuse is refused in one line naming the link or joint, before a number is computed."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from robot import Arm, ModelError, URDFParseError, bundled_urdf_path
from robot.consistency import compare_model
from robot.urdf_tree import MAX_LINKS, read_tree

BASE = bundled_urdf_path().read_text()
MASS1 = '<mass value="29.58"/>'
LIMIT1 = 'lower="-6.283185307179586" upper="6.283185307179586" effort="25"'


def write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "payload", *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    "old, new, message",
    [
        (MASS1, '<mass value="29.58 "/>', r"link 'link1': mass is '29.58 ', not a number"),
        (MASS1, '<mass value="2_9.58"/>', r"link 'link1': mass is '2_9.58', not a number"),
        (MASS1, '<mass value="２９.58"/>', r"link 'link1': mass is .*not a number"),
        ('ixy="0"', "", r"link 'link1': <inertia> has no ixy"),
        (LIMIT1, LIMIT1.replace('effort="25"', 'effort="2 5"'), r"joint 'joint1': effort limit"),
        (LIMIT1, LIMIT1.replace('lower="-6.283185307179586"', 'lower="-inf"'), r"'-inf'; it must"),
        ('type="revolute"', 'type="spherical"', r"joint 'joint1' has type 'spherical'"),
        ('<child link="link2"/>', '<child link="nowhere"/>', r"child link 'nowhere' is not"),
        ('<link name="link2">', '<link name="link1">', r"two links are named 'link1'"),
        (f"<limit {LIMIT1}", "<nolimit", r"joint 'joint1' is revolute without <limit>"),
    ],
)
def test_what_urdfdom_drops_or_refuses_is_one_line(tmp_path, old, new, message):
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(ModelError, match=message) as info:
        Arm.from_urdf(path, "payload")
    assert "\n" not in str(info.value)
    run = cli("--urdf", str(path), "--q0", "0,0", "--qf", "0.1,0.1", "--duration", "1")
    assert run.returncode == 2 and run.stdout == ""
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr  # urdfdom's lines captured


def test_a_trailing_space_no_longer_makes_the_arm_lighter(tmp_path):
    """urdfdom drops the <inertial> of '29.58 ': the capacity was 34.80 kg instead of 24.80."""
    path = write(tmp_path, BASE.replace(MASS1, '<mass value="29.58 "/>'))
    model = pin.buildModelFromXML(path.read_text())  # what Pinocchio alone makes of it
    assert model.inertias[1].mass == 0.0  # link1's mass lost
    with pytest.raises(URDFParseError, match=r"29\.58 "):
        Arm.from_urdf(path, "payload")


def test_entities_are_refused(tmp_path):
    text = BASE.replace("<robot ", '<!DOCTYPE robot [<!ENTITY m "29.58">]>\n<robot ', 1)
    text = text.replace(MASS1, '<mass value="&m;"/>')
    with pytest.raises(URDFParseError, match="entities"):
        Arm.from_urdf(write(tmp_path, text), "payload")


def test_a_closed_chain_is_refused(tmp_path):
    extra = (
        '<joint name="loop" type="fixed"><parent link="base_link"/><child link="link2"/>'
        "</joint></robot>"
    )
    text = BASE.replace("</robot>", extra)
    with pytest.raises(URDFParseError, match="link 'link2' is the child of two joints"):
        Arm.from_urdf(write(tmp_path, text), "payload")


def test_two_roots_and_no_links(tmp_path):
    with pytest.raises(URDFParseError, match="2 root links"):
        Arm.from_urdf(write(tmp_path, BASE.replace("</robot>", '<link name="x"/></robot>')))
    with pytest.raises(URDFParseError, match="no <link>"):
        Arm.from_urdf(write(tmp_path, '<robot name="r"></robot>'))


def test_a_huge_chain_is_refused_in_one_line(tmp_path):
    n = 2000
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" '
        'ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        for i in range(n + 1)
    )
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(n)
    )
    path = write(tmp_path, f'<robot name="long">{links}{joints}</robot>')
    with pytest.raises(ModelError, match=f"2001 links; the toolkit reads at most {MAX_LINKS}"):
        Arm.from_urdf(path)
    run = cli("--urdf", str(path), "--q0", "0", "--qf", "0.1", "--duration", "1")
    assert run.returncode == 2 and "at most" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


def test_the_built_model_is_compared_with_the_validated_urdf():
    """compare_model catches what a parser dropped: here a model built from another URDF."""
    text = BASE
    tree = read_tree(text, "paper")
    model = pin.buildModelFromXML(text)
    compare_model(model, tree, "paper")  # the same: passes
    lighter = pin.buildModelFromXML(text.replace(MASS1, '<mass value="19.58"/>'))
    with pytest.raises(ModelError, match=r"joint 'joint1' .* 19.58 kg, the links 'link1'"):
        compare_model(lighter, tree, "paper")
    moved = model.copy()
    moved.jointPlacements[2] = pin.SE3(np.eye(3), np.array([0.5, 0, 0]))
    with pytest.raises(ModelError, match=r"joint 'joint2' .* Pinocchio placed it"):
        compare_model(moved, tree, "paper")
    limited = model.copy()
    limited.effortLimit[0] = 24.0
    with pytest.raises(
        ModelError, match=r"joint 'joint1' of paper: its effort limit .* 24, the URDF's 25"
    ):
        compare_model(limited, tree, "paper")


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["ur5", "panda", "kinova", "so100", "baxter", "talos_arm"])
def test_real_arms_pass_the_comparison(robot):
    arm = Arm.from_example_robot_data(robot)
    assert arm.nv >= 5
