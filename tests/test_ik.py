"""The inverse kinematics (robot.ik): a reachable pose is met to its tolerance, the answer is
deterministic, and the compiled iteration (adaptive.native.ik_attempt) is the Python one to
rounding: the same verdict on reachable and unreachable goals, the same configuration."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive import native
from robot import Arm
from robot.ik import TOLERANCE, inverse_kinematics

ARMS = {name: Arm.from_example_robot_data(name) for name in ("ur5", "panda", "kinova")}
ARMS["paper"] = Arm.paper()

needs_native = pytest.mark.skipif(
    os.environ.get("REQUIRE_NATIVE") != "1" and not native.available(),
    reason=f"the compiled loop is not built: {native.BUILD_ERROR}",
)


def _pose(arm: Arm, q: np.ndarray) -> pin.SE3:
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, q)
    return pin.SE3(data.oMf[arm.payload_frame_id])


def _goal(arm: Arm, seed: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """A goal (position, rotation or None) and a seed: a random configuration's pose, moved
    by up to 0.4 m for some (often out of the arm's reach with that orientation)."""
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    lo, hi = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    pose = _pose(arm, lo + (hi - lo) * rng.random(arm.nv))
    target = pose.translation + (rng.uniform(-0.4, 0.4, 3) if rng.random() < 0.4 else 0.0)
    rotation = pose.rotation if arm.nv >= 6 and rng.random() < 0.7 else None
    return target, rotation, lo + (hi - lo) * rng.random(arm.nv)


@needs_native
@settings(max_examples=60, deadline=None, derandomize=True)
@given(name=st.sampled_from(sorted(ARMS)), seed=st.integers(0, 2**31 - 1))
def test_the_compiled_iteration_is_the_python_one(name, seed):
    arm = ARMS[name]
    target, rotation, start = _goal(arm, seed)
    a = inverse_kinematics(arm, target, start, rotation)
    b = inverse_kinematics(arm, target, start, rotation, attempt=native.ik_attempt(arm))
    assert a.success == b.success
    if a.success:
        np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-8)
        pose = _pose(arm, b.q)
        assert np.linalg.norm(pose.translation - target) <= TOLERANCE


def test_a_reached_pose_is_met_and_the_answer_is_the_same_each_time():
    arm = ARMS["ur5"]
    target, _, start = _goal(arm, 11)
    rotation = _pose(arm, np.array([0.3, -1.2, 1.4, -1.0, -1.5, 0.2])).rotation
    target = _pose(arm, np.array([0.3, -1.2, 1.4, -1.0, -1.5, 0.2])).translation
    first = inverse_kinematics(arm, target, start, rotation)
    again = inverse_kinematics(arm, target, start, rotation)
    assert first.success and first.error <= TOLERANCE
    np.testing.assert_array_equal(first.q, again.q)
    pose = _pose(arm, first.q)
    np.testing.assert_allclose(pose.rotation, rotation, atol=1e-9)
