"""Every simulation is bounded: bad settings are refused up front, a runaway run stops with
a status; the estimate can be projected; the two speed-torque drives."""

import numpy as np
import pytest

from adaptive import AdaptivePD, GainError, PDGravity, SimulationError, simulate
from payload import Task, quintic_capacity
from robot import Arm, ModelError, MotorLimits

Q0, QF = [0.54245, 1.88862], [1.327848, 1.88862]
LAW = PDGravity([500.0, 180.0], [100.0, 23.0])


@pytest.mark.parametrize(
    "options, message",
    [
        ({"max_step": 0}, r"max_step must be in \(0, inf\] s, got 0"),
        ({"dt": 0}, r"dt must be in \(0, 1.5\] s"),
        ({"rtol": -1}, r"rtol must be in \(0, 0.1\], got -1"),
        ({"atol": 0}, r"atol must be in \(0, 1\], got 0"),
        ({"method": "rk4", "substeps": 0}, r"substeps must be in \[1, 2000000\], got 0"),
        ({"method": "rk4", "substeps": 1.5}, "substeps must be a whole number"),
        ({"method": "rk4", "substeps": 10_000}, "more than 2000000"),
        ({"dt": 1e-9}, "exceeds the limit of 1000000"),
        ({"max_steps": 0}, r"max_steps must be in \[1, "),
        ({"method": "euler"}, "method must be one of dopri5, rk4"),
    ],
)
def test_bad_settings_are_refused(paper_arm, options, message):
    with pytest.raises(SimulationError, match=message):
        simulate(paper_arm, LAW, Q0, QF, 1.5, **options)


@pytest.mark.parametrize("duration", [1e9, float("nan"), -1.0, "long", None])
def test_bad_duration_is_refused_before_any_allocation(paper_arm, duration):
    with pytest.raises(SimulationError, match="duration"):
        simulate(paper_arm, LAW, Q0, QF, duration)


def test_wrong_objects_are_named(paper_arm):
    with pytest.raises(SimulationError, match="controller must be a ControlLaw, got str"):
        simulate(paper_arm, "pd", Q0, QF, 1.0)
    with pytest.raises(SimulationError, match=r"arm must be a robot\.Arm, got NoneType"):
        simulate(None, LAW, Q0, QF, 1.0)
    with pytest.raises(SimulationError, match=r"motor must be a robot\.MotorLimits"):
        simulate(paper_arm, LAW, Q0, QF, 1.0, motor=[25.0, 9.0])


def test_step_budget_stops_a_stiff_run_with_a_status(paper_arm):
    stiff = PDGravity(1e6, 1e5)
    run = simulate(paper_arm, stiff, Q0, QF, 1.5, max_steps=500)
    assert run.status == "out_of_budget" and not run.completed
    assert "step budget (500 steps) ran out at t = " in run.message
    assert run.t[-1] < 1.5


@pytest.mark.parametrize(
    "gains, message",
    [
        ({"kp": 1e12}, r"gain kp must be at most 1e\+06"),
        ({"kv": 1e9}, "gain kv must be at most 100000"),
        ({"gamma": 1e9}, r"gain gamma must be at most 1e\+06"),
        ({"eps0": 1e9}, "gain eps0 must be at most 1000"),
        ({"kp": "500"}, "gain kp must be numbers"),
        ({"kp": None}, "gain kp must be numbers"),
        ({"gamma": "20"}, "gain gamma must be a finite number"),
        ({"bounds": (5.0, 1.0)}, "must have lower < upper"),
        ({"bounds": (1.0, 5.0)}, "theta0 must lie within bounds"),
    ],
)
def test_gains_beyond_the_limits_are_refused(gains, message):
    args = {"kp": 500.0, "kv": 100.0, "gamma": 20.0, "eps0": 2.0, **gains}
    with pytest.raises(GainError, match=message):
        AdaptivePD(**args)


@pytest.mark.parametrize(
    "stall, slope, drive, message",
    [
        ([25.0, 9.0], 1e7, "current_limited", r"slope K2 must be in \[0, 10000\]"),
        ([25.0, -9.0], 0.0, "line", r"stall torque K1 must be in \(0, 1e\+06\]"),
        ("25", 0.0, "line", "stall torque K1 must be numbers"),
        ([25.0, 9.0], 0.0, "ideal", "drive must be one of current_limited, line"),
    ],
)
def test_bad_motors_are_refused(stall, slope, drive, message):
    with pytest.raises(ModelError, match=message):
        MotorLimits.speed_torque(stall, slope, drive=drive)


def test_projection_keeps_the_estimate_in_its_bounds():
    """Notebook 4's UR5 run: unprojected the estimate dips to -8.6 kg on its way to 3 kg;
    projected onto [0, 20] it stays non-negative (to the integrator's accuracy) and still
    converges to the payload."""
    ur5 = Arm.from_example_robot_data("ur5", payload_frame="tool0")
    q0, qf = np.zeros(6), np.array([0.0, -1.0, 1.0, 0.0, 0.0, 0.0])
    gains = {"kp": [400] * 3 + [60] * 3, "kv": [80] * 3 + [8] * 3, "gamma": 20, "eps0": 2}
    free = simulate(ur5, AdaptivePD(**gains), q0, qf, 4.0, payload=3.0)
    assert free.theta_hat.min() < -5.0
    projected = simulate(ur5, AdaptivePD(**gains, bounds=(0.0, 20.0)), q0, qf, 4.0, payload=3.0)
    assert projected.theta_hat.min() >= -1e-5
    assert projected.theta_hat.max() <= 20.0
    assert abs(projected.theta_hat[-1] - 3.0) < 0.05


@pytest.mark.slow
def test_current_limited_drive_never_beats_the_stall_torque(paper_arm):
    """Nested torque bounds give nested capacities where the method is exact or optimal:
    current-limited (inside the constant K1) <= constant, and <= Korayem's line (which
    brakes beyond K1). The closed loop is not ordered so: a saturated PD loop is not
    optimal, and a weaker motor can settle it better (reported in the README, not asserted).
    """
    from payload import get_scenario, optimal_capacity

    task = get_scenario("fig5").task()
    limited = MotorLimits.speed_torque([25.0, 9.0], [3.0, 1.0])
    line = MotorLimits.speed_torque([25.0, 9.0], [3.0, 1.0], drive="line")
    traj = {
        name: quintic_capacity(paper_arm, task, motor=motor).capacity
        for name, motor in (("const", None), ("limited", limited), ("line", line))
    }
    assert traj["limited"] <= traj["const"] and traj["limited"] <= traj["line"]
    opt = {
        name: optimal_capacity(paper_arm, task, motor=motor).capacity
        for name, motor in (("const", None), ("limited", limited), ("line", line))
    }
    assert opt["limited"] <= opt["const"] + 1e-6 and opt["limited"] <= opt["line"] + 1e-6


def test_bounds_of_the_current_limited_drive():
    motor = MotorLimits.speed_torque([10.0], [2.0])
    lo, hi = motor.bounds(np.array([[3.0], [-3.0], [0.0]]))
    np.testing.assert_array_equal(hi[:, 0], [4.0, 10.0, 10.0])
    np.testing.assert_array_equal(lo[:, 0], [-10.0, -4.0, -10.0])


def test_task_check_uses_the_arm(paper_arm):
    with pytest.raises(Exception, match="task has 3 joint positions"):
        quintic_capacity(paper_arm, Task([0, 0, 0], [1, 1, 1], 1.0))


def test_a_limit_broken_before_the_budget_ran_out_is_a_verdict():
    """A run that breaks a joint's velocity limit and then exhausts its step budget is
    infeasible (the broken limit decides it, whatever would have followed), not "no
    verdict": the verdict names the limit at the time the run itself shows, and a search
    goes on past it. Without the limits the same run is no verdict."""
    from payload.config.setup import from_options
    from payload.methods.verdict import Judge

    setup = from_options(robot="ur5", q0=[0.0, -1.2, 1.5, -1.9, -1.57, 0.0],
                         qf=[2.5, -0.2, 0.2, -0.5, 0.2, 2.5], duration=1.0, law="dcal")  # fmt: skip
    # its shoulder passes 3.15 rad/s at 0.29 s; 200 steps reach 0.5 s of the 1.3 s run
    judge = Judge(setup.arm, setup.controller, setup.task, reference="quintic", max_steps=200)
    verdict = judge(8.0)
    run = judge.prepared.run(8.0)
    assert run.status == "out_of_budget" and run.t[-1] < setup.task.duration
    from payload.problem.limits import first_violation

    broken = first_violation(setup.arm, run.t, run.q, run.v)
    assert broken is not None and verdict.conclusive and not verdict.feasible
    assert verdict.reason.startswith(broken.text) and verdict.kind == broken.kind
    assert "the run then stopped" in verdict.reason
    loose = from_options(robot="ur5", q0=[0.0, -1.2, 1.5, -1.9, -1.57, 0.0],
                         qf=[2.5, -0.2, 0.2, -0.5, 0.2, 2.5], duration=1.0, law="dcal",
                         limits=False)  # fmt: skip
    free = Judge(loose.arm, loose.controller, loose.task, reference="quintic", max_steps=200)
    assert not free(8.0).conclusive
