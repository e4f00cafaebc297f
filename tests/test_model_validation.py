"""A URDF that is not a physical arm is refused on load, naming the link or joint."""

import pytest

from robot import Arm, FrameNotFound, ModelError, bundled_urdf_path

BASE = bundled_urdf_path().read_text()
LINK1_INERTIA = 'ixx="0.001" ixy="0" ixz="0" iyy="0.416739" iyz="0" izz="0.416739"'
LINK2_BODY = (
    '<mass value="15"/>\n      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.205625" iyz="0" '
    'izz="0.205625"/>'
)
LIMITS1 = 'lower="-6.283185307179586" upper="6.283185307179586" effort="25"'


def load(tmp_path, old, new, **options):
    assert old in BASE
    path = tmp_path / "arm.urdf"
    path.write_text(BASE.replace(old, new, 1))
    return Arm.from_urdf(path, "payload", **options)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('iyy="0.416739" iyz', 'iyy="-0.2" iyz', "link 'link1' .* not positive semi-definite"),
        (LINK1_INERTIA, LINK1_INERTIA.replace('ixy="0"', 'ixy="5"'), "link 'link1' .* not pos"),
        (
            LINK1_INERTIA,
            'ixx="0.001" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.416739"',
            "link 'link1' .* triangle inequality",
        ),
        ('<mass value="29.58"/>', '<mass value="nan"/>', "link 'link1': mass is 'nan'; it must"),
        ('<mass value="29.58"/>', '<mass value="-3"/>', "link 'link1' .* has mass -3.0 kg"),
        ('<mass value="29.58"/>', "", "link 'link1'.* no <mass"),
        ('<mass value="15"/>', '<mass value="1e-9"/>', "link 'link2' .* radius of gyration"),
        (
            LINK2_BODY,
            '<mass value="1e-9"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" '
            'izz="0"/>',
            "joint 'joint2' .* moves almost no inertia",
        ),
        ('<axis xyz="0 -1 0"/>', '<axis xyz="0 0 0"/>', "joint 'joint1' .* has axis '0 0 0'"),
        (LIMITS1, LIMITS1.replace('effort="25"', 'effort="-25"'), "joint 'joint1' .* has effort"),
        (
            '<axis xyz="0 -1 0"/>',
            '<axis xyz="0 -1 0"/><mimic joint="joint2"/>',
            "joint 'joint1' .* mimics 'joint2'",
        ),
    ],
)
def test_unphysical_urdf_is_refused(tmp_path, old, new, message):
    with pytest.raises(ModelError, match=message):
        load(tmp_path, old, new)
    with pytest.raises(ModelError, match=message):
        load(tmp_path, old, new, strict=True)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('<mass value="29.58"/>', '<mass value="0"/>', "link 'link1' .* zero mass"),
        (LIMITS1, 'lower="1" upper="-1" effort="25"', "joint 'joint1' .* has limits lower = 1.0 >"),
    ],
)
def test_what_strict_refuses(tmp_path, old, new, message):
    """Refused with strict=True, loaded with a warning by default (test_urdf_in_the_wild)."""
    with pytest.raises(ModelError, match=message):
        load(tmp_path, old, new, strict=True)


def test_the_paper_arm_passes():
    arm = Arm.paper()
    assert arm.nv == 2


@pytest.mark.parametrize("frame", ["", 3])
def test_payload_frame_must_be_a_name(frame):
    with pytest.raises(ModelError, match="payload_frame must be the name of a frame"):
        Arm.from_urdf(bundled_urdf_path(), frame)


def test_mimic_joints_accepted_when_locked():
    with pytest.raises(ModelError, match=r"panda_finger_joint2.* mimics 'panda_finger_joint1'"):
        Arm.from_example_robot_data(
            "panda", "panda_hand", unlock=["panda_finger_joint1", "panda_finger_joint2"]
        )
    fingers = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    arm = Arm.from_example_robot_data("panda", "panda_hand", lock=fingers)
    assert arm.nv == 7 and "panda_finger_joint1" not in arm.joint_names


def test_lock_names_and_values_are_checked():
    with pytest.raises(FrameNotFound, match="no joint 'finger'"):
        Arm.from_urdf(bundled_urdf_path(), lock={"finger": 0.0})
    with pytest.raises(ModelError, match=r"cannot lock joint 'joint2' .* at 9"):
        Arm.from_urdf(bundled_urdf_path(), lock={"joint2": 9})


def test_locking_a_joint_gives_the_one_joint_dynamics():
    """joint2 locked at 0: the arm is one rigid link, its inertia about joint1 the sum."""
    arm = Arm.from_urdf(bundled_urdf_path(), "payload", gravity=0.0, lock={"joint2": 0.0})
    full = Arm.paper()
    assert arm.nv == 1
    m_full = full.mass_matrix([0.3, 0.0], payload=2.0)
    assert abs(arm.mass_matrix([0.3], payload=2.0)[0, 0] - m_full[0, 0]) < 1e-12


def test_a_link_named_like_a_joint_is_renamed_so_the_joint_can_be_locked():
    """so100's link and joint 'gripper' share a name; Pinocchio cannot lock the joint then."""
    arm = Arm.from_example_robot_data("so100")
    assert arm.locked == {"gripper": 0.0} and arm.nv == 5
    assert "gripper_link" in arm.frame_names
