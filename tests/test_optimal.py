"""The optimal-control capacity: bang-bang closed form, bounds, gradients, the scenarios."""

import numpy as np
import pytest
from conftest import one_link_urdf

from payload import Task, get_scenario, load_scenarios, max_payload, quintic_capacity
from payload.exceptions import InfeasibleAtZero
from payload.methods.optimal import DEFAULT_KNOTS, _Problem, _Spline, optimal_capacity
from payload.problem.settings import OPTIMAL_GAP
from robot import Arm, MotorLimits

BOUND_TOL = 1e-6  # N m


@pytest.mark.parametrize("solver", ["slsqp", "ipopt"])
@pytest.mark.parametrize("dtheta, T", [(1.0, 1.0), (0.6, 0.8)])
def test_single_link_bang_bang(tmp_path, dtheta, T, solver):
    """m* = (U T² / (4 Δθ) - J_link) / ℓ²: approached from below; the refined answer within
    0.2 % (the refinement stops at an estimated 0.25 % gap; the issue's bound is 0.5 %)."""
    length, mass, inertia, U = 0.5, 2.0, 0.05, 10.0
    arm = Arm.from_urdf(one_link_urdf(tmp_path, length, mass, inertia, effort=U), gravity=0.0)
    J = inertia + mass * (length / 2) ** 2
    exact = (U * T**2 / (4 * dtheta) - J) / length**2
    task = Task([0.0], [dtheta], T)
    assert DEFAULT_KNOTS == 20
    res = optimal_capacity(arm, task, solver=solver, progress=False)
    assert res.success and res.status.value == "found"
    assert exact * (1 - 2e-3) <= res.capacity <= exact * (1 + 1e-7)
    assert res.estimated_gap < OPTIMAL_GAP and res.refinement[0][0] == DEFAULT_KNOTS
    assert res.max_violation <= BOUND_TOL
    # bang-bang: the torque rides +U, then -U, but for the interval where the cubic switches
    h = T / res.knots
    away = np.abs(res.t - T / 2) > h
    assert np.abs(res.tau[away]).min() > 0.99 * U
    # coarser meshes give less (the optimum is approached from below), each doubling more
    meshes = [optimal_capacity(arm, task, knots=k, check=False, converge=0) for k in (5, 10, 20)]
    values = [m.capacity for m in meshes] + [res.capacity]
    assert np.all(np.diff(values) >= -1e-8 * np.array(values[1:])), values
    # and the optimum beats the quintic's exact capacity by the ratio of peak accelerations
    quintic = quintic_capacity(arm, task).capacity
    assert res.capacity > quintic


SCENARIOS = sorted(load_scenarios())


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_optimal_bounds_the_other_capacities(name, scenario_optimum):
    """optimal >= quintic trajectory capacity and >= closed-loop capacity.

    The closed loop only has to come within the tolerance (5 mm) of the goal, where the
    optimal motion must stop exactly on it; on these tasks the optimum is far above, so the
    comparison holds without a tolerance allowance.
    """
    sc = get_scenario(name)
    arm, task = sc.arm(), sc.task()
    opt = scenario_optimum(name)
    assert opt.success, opt.status
    assert opt.max_violation <= BOUND_TOL
    lo, hi = MotorLimits.constant(arm.effort_limit).bounds(opt.v)
    assert np.all(opt.tau <= hi + BOUND_TOL) and np.all(opt.tau >= lo - BOUND_TOL)
    assert opt.residual is not None and opt.residual < task.tolerance
    try:
        assert opt.capacity >= quintic_capacity(arm, task).capacity
    except InfeasibleAtZero:
        pass
    try:
        closed = max_payload(arm, sc.controller(), task, upper=sc.upper, resolution=0.05)
    except InfeasibleAtZero:
        return
    assert opt.capacity >= closed.max_payload


@pytest.mark.slow  # the fixture solves Fig. 5 (3 s) once for the run
def test_boundary_conditions_built_in(scenario_optimum):
    opt = scenario_optimum("fig5")
    sc = get_scenario("fig5")
    np.testing.assert_allclose(opt.q[0], sc.q0, atol=1e-12)
    np.testing.assert_allclose(opt.q[-1], sc.qf, atol=1e-12)
    np.testing.assert_allclose(opt.v[[0, -1]], 0.0, atol=1e-12)


@pytest.mark.parametrize("slope", [0.0, 2.5])
def test_gradients_against_finite_differences(paper_arm_gravity, rng, slope):
    arm = paper_arm_gravity.with_effort_limit([200.0, 60.0])
    task = Task([0.3, 1.2], [1.1, 0.8], 1.0)
    spline = _Spline(task, 8)
    motor = MotorLimits.speed_torque(arm.effort_limit, slope)
    problem = _Problem(arm, spline, motor, spline.collocation_times())
    for _ in range(3):
        x = np.concatenate(
            (
                spline.fit(task.quintic()) + rng.normal(0, 0.2, spline.n_free * 2),
                [rng.uniform(0.5, 5.0)],
            )
        )
        J = problem.jacobian(x)
        eps = 1e-6
        fd = np.empty_like(J)
        for j in range(x.shape[0]):
            dx = np.zeros_like(x)
            dx[j] = eps
            fd[:, j] = (problem.constraints(x + dx) - problem.constraints(x - dx)) / (2 * eps)
        assert np.abs(J - fd).max() <= 1e-6 * max(1.0, np.abs(fd).max())


@pytest.mark.slow
def test_speed_torque_optimal(paper_arm):
    sc = get_scenario("fig5")
    motor = MotorLimits.speed_torque([25.0, 9.0], [3.0, 1.0])
    res = optimal_capacity(paper_arm, sc.task(), motor=motor)
    lo, hi = motor.bounds(res.v)
    assert np.all(res.tau <= hi + BOUND_TOL) and np.all(res.tau >= lo - BOUND_TOL)
    assert res.residual < sc.tolerance


@pytest.mark.slow
def test_result_fields(scenario_optimum):
    opt = scenario_optimum("fig5")
    d = opt.to_dict()
    assert {
        "capacity",
        "status",
        "success",
        "iterations",
        "max_violation",
        "wall_time",
        "knots",
        "residual",
    } <= set(d)
    assert opt.t.shape[0] == opt.q.shape[0] == opt.tau.shape[0]
    assert opt.check is not None and opt.check.completed


# ---------------------------------------------------------------------- the two solvers
UR5_TASK = ([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [2.0, -0.6, 0.6, -1.2, -0.8, 1.0], 1.5)
PANDA_TASK = ([0, -0.5, 0, -2.0, 0, 1.6, 0.8], [1.5, 0.5, 0.8, -1.0, 1.0, 2.5, -0.5], 1.5)


@pytest.fixture(scope="module")
def fig5_converged():
    """Fig. 5's optimum: the mesh refined to 160 knots, 57.046 kg (an independent
    multiple-shooting transcription gave 57.05 kg, issue 20; 320 knots add 0.005 kg and took
    two thirds of this fixture's 37 s in CI)."""
    sc = get_scenario("fig5")
    return optimal_capacity(sc.arm(), sc.task(), converge=1e-6, max_knots=160, progress=False)


@pytest.mark.slow
def test_fig5_optimal_is_within_half_a_percent_of_its_converged_value(
    fig5_converged, scenario_optimum
):
    sc = get_scenario("fig5")
    res = scenario_optimum("fig5")
    assert res.status.value == "found" and res.estimated_gap < OPTIMAL_GAP
    converged = fig5_converged.capacity
    assert [k for k, _ in fig5_converged.refinement] == [20, 40, 80, 160]
    assert abs(converged - 57.05) <= 0.01  # the independent transcription's number
    assert converged * (1 - 5e-3) <= res.capacity <= converged * (1 + 1e-9)
    assert res.max_violation <= 1e-6 and res.residual <= sc.tolerance
    # the changes fall by about 4 per doubling (second order): the gap estimate is honest
    values = [c for _, c in fig5_converged.refinement]
    changes = np.diff(values)
    assert np.all(changes > 0) and np.all(3.0 <= changes[:-1] / changes[1:])
    assert converged - res.capacity <= 2 * res.estimated_gap * res.capacity


@pytest.mark.slow
def test_slsqp_says_when_it_cannot_refine():
    """SLSQP fails on the 40-knot mesh of Fig. 5: its 20-knot answer is 'at least'."""
    sc = get_scenario("fig5")
    res = optimal_capacity(sc.arm(), sc.task(), solver="slsqp", progress=False)
    if res.status.value == "at_least":
        assert "the mesh refinement stopped at" in res.reasons[-1]
        assert res.capacity < 57.05
    else:
        assert res.status.value == "found" and res.estimated_gap < OPTIMAL_GAP


@pytest.mark.parametrize(("name", "task"), [("ur5", UR5_TASK), ("panda", PANDA_TASK)])
@pytest.mark.parametrize("solver", ["slsqp", "ipopt"])
def test_real_arms_converge_within_the_bound(name, task, solver):
    """Gravity on: the bound holds on the 1 ms grid and the interval shots of the optimal
    torques end within the task's tolerance; both solvers give the same capacity."""
    arm = Arm.from_example_robot_data(name)
    t = Task(*task)
    res = optimal_capacity(arm, t, solver=solver, progress=False)
    assert res.status.value == "found", res.reasons
    assert res.max_violation <= 1e-6 and res.residual <= t.tolerance
    other = optimal_capacity(arm, t, solver="slsqp" if solver == "ipopt" else "ipopt",
                             progress=False)  # fmt: skip
    assert abs(res.capacity - other.capacity) <= 1e-6 * other.capacity


@pytest.mark.parametrize(("name", "task"), [("ur5", UR5_TASK), ("panda", PANDA_TASK)])
def test_real_arms_converge_on_longer_motions(name, task):
    """The same moves in 3.5 s (gravity on): converged, the bound and the shots hold."""
    arm = Arm.from_example_robot_data(name)
    t = Task(task[0], task[1], 3.5)
    res = optimal_capacity(arm, t, progress=False)
    assert res.status.value == "found", res.reasons
    assert res.max_violation <= 1e-6 and res.residual <= t.tolerance
    # no faster than holding still at the worse end: the static capacity bounds it
    assert res.capacity <= optimal_capacity(arm, Task(task[1], task[1], 3.5)).capacity + 1e-6


def test_an_unknown_solver_is_named():
    from payload.exceptions import SearchError

    sc = get_scenario("fig5")
    with pytest.raises(SearchError, match="solver must be one of ipopt, slsqp, got 'newton'"):
        optimal_capacity(sc.arm(), sc.task(), solver="newton")
