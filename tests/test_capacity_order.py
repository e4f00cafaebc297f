"""Rest-to-rest capacities are ordered: trajectory <= path <= optimal, and the path (which
relaxes only the timing) is at most what the motors hold still at the two ends (issue 20)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from payload import Status
from payload.config.setup import from_options
from payload.exceptions import InfeasibleAtZero
from payload.methods.holding import holding_capacity
from payload.methods.registry import run

RESOLUTION = 0.01  # kg: the path's bisection; the optimal program has no bracket
ARMS = ["ur5", "panda", "xarm7", "talos_arm"]


def _task(robot: str, draw) -> dict:
    """A move of the three proximal joints from inside their ranges, 1.5-4 s."""
    from robot import Arm

    arm = _arm(robot)
    lower, upper = arm.position_limits
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    q0 = mid + draw(st.floats(-0.3, 0.3)) * half
    qf = q0.copy()
    for j in range(3):
        qf[j] += draw(st.sampled_from([-1, 1])) * draw(st.floats(0.2, 0.6))
    qf = np.clip(qf, lo + 1e-3, hi - 1e-3)
    assert isinstance(arm, Arm)
    return {"q0": q0.tolist(), "qf": qf.tolist(), "duration": draw(st.floats(1.5, 4.0))}


_ARMS = {}


def _arm(robot):
    """The robot with ideal drives: xarm7's and talos_arm's URDFs carry joint friction (Coulomb
    1 N m on wrists of 1e-4 kg m², a stiff closed loop and open-loop check: 70 s an optimal
    solve against 1 s); the orderings with drives are test_drives'."""
    from robot import Arm, Drives

    if robot not in _ARMS:
        arm = Arm.from_example_robot_data(robot)
        _ARMS[robot] = arm.with_drives(Drives.zero(arm.nv))
    return _ARMS[robot]


@pytest.mark.slow
@pytest.mark.parametrize("robot", ARMS)
@settings(
    max_examples=3,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_trajectory_path_optimal_are_ordered_and_path_holds_at_rest(robot, data):
    task = _task(robot, data.draw)
    setup = from_options(robot=robot, arm=_arm(robot), resolution=RESOLUTION, **task)
    try:
        holding = holding_capacity(setup.arm, setup.task, setup.motor).capacity
    except InfeasibleAtZero:  # the motors cannot hold the arm itself at an end: no task
        assume(False)
    trajectory, path = run(setup, "trajectory"), run(setup, "path")
    if path.status == Status.FOUND:
        assert path.capacity <= holding + 1e-9, (path.capacity, holding)
    if trajectory.status == Status.FOUND and path.status == Status.FOUND:
        assert trajectory.capacity <= path.capacity + RESOLUTION, (trajectory, path)
    optimal = run(setup, "optimal")
    if optimal.status == Status.FOUND:
        assert optimal.capacity <= holding  # clipped to it: IPOPT relaxes bounds by 1e-8
        if path.status == Status.FOUND:
            assert path.capacity <= optimal.capacity + RESOLUTION, (path, optimal)


def test_path_is_bound_by_holding_at_rest_on_ur5():
    """The issue's case: the time-optimal timing starts by accelerating against gravity; the
    path capacity was 14.01 kg where the motors hold 11.33 kg at q0."""
    setup = from_options(robot="ur5", q0=[0.0] * 6, qf=[0.5, 0.5, 0.5, 0, 0, 0], duration=3.0)
    holding = holding_capacity(setup.arm, setup.task, setup.motor)
    path = run(setup, "path")
    assert holding.end == "q0" and holding.joint == "shoulder_lift_joint"
    assert path.status == Status.FOUND
    assert holding.capacity - RESOLUTION <= path.capacity <= holding.capacity
    assert path.binding.joint == "shoulder_lift_joint" and path.binding.time == 0.0
    assert "holding the payload at rest at q0" in path.binding.reason
    # holding it needs G + Φ_g m within the bound at q0: check the closed form independently
    arm = setup.arm
    tau = arm.gravity_torque(np.zeros(6), payload=holding.capacity)
    assert np.max(np.abs(tau) / arm.effort_limit) == pytest.approx(1.0, abs=1e-9)


def test_optimal_names_holding_when_it_binds():
    # UR5's default move backwards: a motion carries all the shoulder can hold at rest at
    # qf, which binds (talos_arm's move showed the same in 4x the time)
    setup = from_options(robot="ur5", q0=[0.5, 0.5, 0.5, 0, 0, 0], qf=[0.0] * 6, duration=3)
    optimal = run(setup, "optimal")
    assert optimal.status == Status.FOUND
    assert "holding the payload at rest at qf" in optimal.binding.reason
    assert optimal.binding.time == 3.0
    assert optimal.capacity == pytest.approx(run(setup, "static").capacity, rel=1e-6)
