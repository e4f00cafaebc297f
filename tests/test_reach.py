"""The reach shell (robot.reach): every configuration's payload frame lies within it (a
property over random configurations of several arms), it is the paper's annulus in closed
form, and a goal it rejects is one the inverse kinematics cannot reach either; likewise the
shell of a pose (the payload frame's position and orientation, ``outside_pose_reach``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payload.maps import define_workspace, run_map
from robot import Arm
from robot.ik import inverse_kinematics
from robot.reach import outside_pose_reach, outside_reach, reach_shell

ARMS = {name: Arm.from_example_robot_data(name) for name in ("ur5", "panda", "z1", "kinova")}
ARMS["paper"] = Arm.paper()


def test_the_paper_arm_is_its_annulus():
    centre, inner, outer = reach_shell(ARMS["paper"])
    np.testing.assert_allclose(centre, 0.0, atol=1e-15)
    assert inner == pytest.approx(0.4 - 0.25) and outer == pytest.approx(0.4 + 0.25)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(name=st.sampled_from(sorted(ARMS)), seed=st.integers(0, 2**31 - 1))
def test_every_configuration_lies_in_the_shell(name, seed):
    arm = ARMS[name]
    lower, upper = arm.position_limits
    lo, hi = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    q = lo + (hi - lo) * np.random.default_rng(seed).random((50, arm.nv))
    centre, inner, outer = reach_shell(arm)
    d = np.linalg.norm(arm.payload_positions(q) - centre, axis=1)
    assert np.all(d <= outer + 1e-12) and np.all(d >= inner - 1e-12)
    assert all(outside_reach(arm, p) == "" for p in arm.payload_positions(q))


@pytest.mark.parametrize("name", ["paper", "ur5"])
def test_what_the_shell_rejects_the_ik_cannot_reach(name):
    arm = ARMS[name]
    centre, inner, outer = reach_shell(arm)
    rng = np.random.default_rng(3)
    rejected = 0
    for _ in range(40):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        for r in (1.05 * outer, 1.5 * outer, 0.5 * inner):
            target = centre + r * direction
            if not outside_reach(arm, target):
                continue
            rejected += 1
            ik = inverse_kinematics(arm, target, np.zeros(arm.nv), restarts=2)
            assert not ik.success
    assert rejected >= 40


def test_a_map_outside_the_reach_has_the_same_cells_at_once():
    """A grid across the reach's edge: the cells the shell rejects are unreachable, with the
    shell's reason; the others as the IK finds them (each cell checked against it)."""
    definition = define_workspace("trajectory", grid="7x7", extent=[[-0.9, 0.9], [-0.9, 0.9]])
    frame = run_map(definition, workers=0, progress=False).frame
    arm = ARMS["paper"]
    for _, row in frame.iterrows():
        target = np.array([row["x"], row["y"], row["z"]])
        beyond = outside_reach(arm, target)
        if beyond:
            assert row["status"] == "unreachable" and "reach" in row["binding_reason"]
        elif row["status"] != "unreachable":
            q0 = np.asarray(definition.start[0])
            assert inverse_kinematics(arm, target, q0).success


def _poses(arm: Arm, q: np.ndarray) -> list[pin.SE3]:
    data = arm.model.createData()
    out = []
    for row in q:
        pin.framesForwardKinematics(arm.model, data, row)  # nq = nv on these arms
        out.append(pin.SE3(data.oMf[arm.payload_frame_id]))
    return out


@settings(max_examples=30, deadline=None, derandomize=True)
@given(name=st.sampled_from(["ur5", "panda", "z1", "paper"]), seed=st.integers(0, 2**31 - 1))
def test_every_configurations_pose_is_within_its_shell(name, seed):
    arm = ARMS[name]
    lower, upper = arm.position_limits
    lo, hi = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    q = lo + (hi - lo) * np.random.default_rng(seed).random((30, arm.nv))
    for pose in _poses(arm, q):
        assert outside_pose_reach(arm, pose.translation, pose.rotation) == ""


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_pose_its_shell_rejects_the_ik_cannot_reach(name):
    """Goals within the position's shell, with the orientation of a random configuration:
    the ones the pose's shell rejects, the IK (position and orientation) fails on."""
    arm = ARMS[name]
    centre, _, outer = reach_shell(arm)
    rng = np.random.default_rng(5)
    lower, upper = arm.position_limits
    lo, hi = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    rejected = 0
    for pose in _poses(arm, lo + (hi - lo) * rng.random((25, arm.nv))):
        direction = rng.normal(size=3)
        target = centre + (outer - 0.02) * direction / np.linalg.norm(direction)
        assert outside_reach(arm, target) == ""
        why = outside_pose_reach(arm, target, pose.rotation)
        if not why:
            continue
        assert "with this orientation" in why
        rejected += 1
        ik = inverse_kinematics(arm, target, np.zeros(arm.nv), pose.rotation, restarts=2)
        assert not ik.success
    assert rejected >= 5
