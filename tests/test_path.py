"""The path capacity (toppra): a closed form on one link, the ordering between the fixed and
the free timing, and the timed trajectory it gives, replayed exactly."""

import numpy as np
import pytest
from conftest import one_link_urdf

from payload import (
    InfeasibleAtZero,
    SearchError,
    Task,
    TaskError,
    get_scenario,
    load_scenarios,
    optimal_capacity,
    quintic_capacity,
    trajectory_capacity,
)
from payload.methods.path import path_capacity
from payload.methods.registry import capacity
from robot import Arm, MotorLimits

GRID_TOL = 2e-3
"""Relative: how far toppra's capacity may be from the exact one at 1000 grid points (the
constraints hold at the grid points only)."""


def test_single_link_equals_the_bang_bang_optimum(tmp_path):
    """One link turning Δθ in T, no gravity: the time-optimal motion is bang-bang, so
    m = (U T² / (4 Δθ) - J) / ℓ², J the link's inertia about the joint."""
    length, mass, inertia, effort = 0.5, 2.0, 0.05, 10.0
    arm = Arm.from_urdf(one_link_urdf(tmp_path, length, mass, inertia, effort), gravity=0.0)
    J = inertia + mass * (length / 2) ** 2
    dtheta, T = 1.2, 1.0
    exact = (effort * T**2 / (4 * dtheta) - J) / length**2
    task = Task([0.0], [dtheta], T)
    found = path_capacity(arm, task, gridpoints=1000, resolution=1e-4)
    assert found.status == "found"
    assert abs(found.capacity - exact) <= 2e-4  # twice the resolution: 7.63329 vs 7.63333 kg
    # the optimal program on the same (only) path agrees within its own resolution
    optimal = optimal_capacity(arm, task, knots=40)
    assert abs(optimal.capacity - found.capacity) <= 0.01 * exact


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(load_scenarios()))
def test_quintic_below_path_below_optimal_on_every_scenario(name, scenario_optimum):
    sc = get_scenario(name)
    arm, task = sc.arm(), sc.task()
    answers = {m: capacity(arm, task, m, upper=sc.upper) for m in ("trajectory", "path")}
    answers["optimal"] = scenario_optimum(name)  # solved once for the run (test_optimal's)
    value = {m: (a.capacity if a.capacity is not None else 0.0) for m, a in answers.items()}
    assert answers["optimal"].status == "found"
    assert value["trajectory"] <= value["path"] * (1 + GRID_TOL) + 0.01
    assert value["path"] <= value["optimal"] * (1 + GRID_TOL)


@pytest.mark.slow
def test_quintic_below_path_below_optimal_on_a_ur5():
    ur5 = Arm.from_example_robot_data("ur5")
    task = Task(np.zeros(6), [0.4, -0.5, 0.5, 0, 0, 0], 1.5)
    quintic = quintic_capacity(ur5, task).capacity
    path = path_capacity(ur5, task).capacity
    optimal = optimal_capacity(ur5, task).capacity
    assert quintic <= path * (1 + GRID_TOL) and path <= optimal * (1 + GRID_TOL)
    # the optimal program restricted to the same straight path: the same question
    same = optimal_capacity(ur5, task, straight=True)
    assert same.status == "found" and abs(same.capacity - path) <= 0.01 * path


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig5", "fig6"])
def test_optimal_on_the_straight_path_equals_the_path_capacity(name):
    """The optimal program restricted to the straight path answers the path capacity's
    question from below (its spline), toppra from above (its grid): they meet within 1.5 %
    at 20 knots (fig5: 45.79 and 46.21 kg)."""
    sc = get_scenario(name)
    path = path_capacity(sc.arm(), sc.task(), gridpoints=1000).capacity
    same = optimal_capacity(sc.arm(), sc.task(), straight=True)
    assert same.status == "found"
    assert same.capacity <= path * (1 + GRID_TOL)
    assert same.capacity >= path * (1 - 0.015)
    assert np.abs(same.q - sc.q0 - np.outer((same.q - sc.q0)[:, 0] / (sc.qf - sc.q0)[0],
                  sc.qf - sc.q0)).max() < 1e-12  # fmt: skip


def test_the_timed_trajectory_replays_within_the_motors():
    """The time-optimal trajectory at the capacity, through the exact trajectory capacity:
    it carries the path capacity (to the grid error) and never needs more than the motors
    give (beyond the grid error)."""
    sc = get_scenario("fig5")
    arm = sc.arm()
    found = path_capacity(arm, sc.task(), gridpoints=1000)
    assert found.min_time <= sc.duration
    replay = trajectory_capacity(arm, found.t, found.q, found.v, found.a, limits=False)
    assert abs(replay.capacity - found.capacity) <= 5 * GRID_TOL * found.capacity
    usage = np.abs(found.tau) / arm.effort_limit
    assert usage.max() <= 1 + 5 * GRID_TOL
    assert usage.max() > 1 - 5 * GRID_TOL  # time-optimal: a motor is at its bound


def test_waypoints_and_refusals(paper_arm):
    sc = get_scenario("fig5")
    mid = 0.5 * (sc.q0 + sc.qf) + np.array([0.0, 0.2])
    bent = path_capacity(paper_arm, sc.task(), waypoints=[sc.q0, mid, sc.qf])
    straight = path_capacity(paper_arm, sc.task())
    assert bent.capacity != pytest.approx(straight.capacity)
    with pytest.raises(SearchError, match="constant torque bounds only"):
        path_capacity(paper_arm, sc.task(), motor=MotorLimits.speed_torque([25, 9], [3, 1]))
    with pytest.raises(TaskError, match="must start at the task's q0"):
        path_capacity(paper_arm, sc.task(), waypoints=[sc.qf, sc.q0])
    with pytest.raises(InfeasibleAtZero, match=r"cannot be run in T = 1\.2 s even without payload"):
        path_capacity(paper_arm, get_scenario("fig7").task())


def test_the_cli_runs_the_path_method(capsys):
    from payload.cli import main

    assert main(["--method", "path", "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "found" and data["result"]["method"] == "path"
    assert data["result"]["details"]["min_time"] <= 1.2
    assert data["result"]["binding"]["joint"] in ("joint1", "joint2")
