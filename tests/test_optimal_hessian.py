"""The optimal program's Lagrangian Hessian (payload/methods/optimal_hessian.py), which IPOPT
takes where the motors' heat is in the program: against finite differences of the exact
constraint Jacobian over random motions and multipliers on several arms, and IPOPT with it
against SLSQP (another solver, with its own quasi-Newton Hessian) on Fig. 5's heat."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload.methods import optimal
from payload.methods.optimal_heat import Heat
from payload.methods.optimal_hessian import Lift, band, point_hessians
from payload.problem.task import Task
from robot import Arm, Drives, MotorLimits


def _with_drive(arm: Arm) -> Arm:
    """Friction (sharp Coulomb, viscous), armature and half-peak continuous torques."""
    n = arm.nv
    d = Drives.zero(n)
    for field, values in (("viscous", 0.5), ("coulomb", 0.02 * arm.effort_limit),
                          ("armature", 0.3), ("continuous", 0.5 * arm.effort_limit)):  # fmt: skip
        d = d.set(field, dict(enumerate(np.broadcast_to(values, n).tolist())), "option")
    return arm.with_drives(d.with_width(0.2))


@pytest.fixture(scope="module")
def arms():
    return {name: _with_drive(Arm.from_example_robot_data(name)) for name in ("ur5", "panda")}


def _program(arm: Arm, straight: bool, seed: int, knots: int = 6):
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    middle = np.where(np.isfinite(lower + upper), 0.5 * (lower + upper), 0.0)
    q0 = middle + rng.uniform(-0.4, 0.4, arm.nv)
    qf = middle + rng.uniform(-0.4, 0.4, arm.nv)
    task = Task(q0, qf, 1.0, dwell=0.5)
    spline = optimal._Spline(task, knots, straight=straight)
    x = np.concatenate((spline.fit(task.quintic()), [rng.uniform(0.5, 3.0)]))
    x[:-1] += 0.05 * rng.standard_normal(x.size - 1)
    problem = optimal._Problem(arm, spline, MotorLimits.constant(arm.effort_limit),
                               spline.collocation_times())  # fmt: skip
    return problem, Heat(arm, spline, task), x, rng


@settings(max_examples=6, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(name=st.sampled_from(["ur5", "panda"]), straight=st.booleans(),
       seed=st.integers(0, 2**31 - 1))  # fmt: skip
def test_the_hessian_is_the_jacobians_derivative(arms, name, straight, seed):
    """Σ λ ∇²g over the torque and heat rows, against central differences of the exact
    Jacobian's λᵀ J (step 1e-6, their error ~1e-9 of the entries): equal to 1e-5 of the
    largest entry in the band (the Hessian's own forward differences along q, of step
    STEP = 1e-6 rad, err by about 1e-6 of it: measured up to 1.1e-6), and nothing outside the
    band; on both the free path and the straight one."""
    arm = arms[name]
    problem, heat, x, rng = _program(arm, straight, seed)
    ng = problem.shape[0] + heat.joints.size
    values, rows, cols = optimal._hessian(problem, heat, ng)
    lam = rng.standard_normal(ng)

    def gradient(x):
        J = np.zeros((ng, x.size))
        np.add.at(J, (problem.rows, problem.cols), problem.jacobian_values(x))
        J[problem.shape[0] :] = heat.jac(x)
        return J.T @ lam

    n = x.size
    fd = np.empty((n, n))
    for c in range(n):
        e = np.zeros(n)
        e[c] = 1e-6
        fd[:, c] = (gradient(x + e) - gradient(x - e)) / 2e-6
    fd = np.triu(0.5 * (fd + fd.T))
    got = np.zeros((n, n))
    got[rows, cols] = values(x, lam)
    scale = np.abs(fd).max()
    assert np.abs(got - fd).max() <= 1e-5 * scale
    outside = np.ones((n, n), dtype=bool)
    outside[rows, cols] = False
    assert np.abs(fd[outside]).max(initial=0.0) <= 1e-9 * scale


def test_a_point_hessian_is_the_torques_second_derivative(arms):
    """At one state, Σ μ_i ∇²τ_i over (q, q̇, q̈, m) against central differences of the
    motors' torque itself (no first derivatives of Pinocchio's involved)."""
    arm = arms["panda"]
    rng = np.random.default_rng(3)
    n = arm.nv
    q, v, a = (rng.uniform(-1, 1, (1, n)) for _ in range(3))
    m, mu = 1.5, rng.standard_normal((1, n))
    got = point_hessians(arm, q, v, a, m, mu)[0]

    def f(z):
        return float(mu[0] @ arm.motor_torques(z[:n][None], z[n : 2 * n][None],
                                               z[2 * n : 3 * n][None], z[-1])[0])  # fmt: skip

    z = np.concatenate((q[0], v[0], a[0], [m]))
    h = 1e-4
    fd = np.empty((z.size, z.size))
    for i in range(z.size):
        for j in range(z.size):
            ei, ej = np.eye(z.size)[i] * h, np.eye(z.size)[j] * h
            fd[i, j] = (f(z + ei + ej) - f(z + ei - ej) - f(z - ei + ej) + f(z - ei - ej)) / (
                4 * h * h
            )
    assert np.abs(got - fd).max() <= 2e-4 * np.abs(fd).max()
    assert np.all(got[2 * n : 3 * n, 2 * n : 3 * n] == 0.0)  # τ is linear in q̈
    assert got[-1, -1] == 0.0  # and affine in m


def test_the_band_holds_every_pair_of_points_that_share_an_interval():
    """A cubic B-spline's point touches four control points: the band's pairs are those at
    most three apart (all joints), and the payload's row; the lift puts nothing elsewhere."""
    task = Task([0.0, 0.0], [1.0, 0.5], 1.0)
    spline = optimal._Spline(task, 9)
    rows, cols = band(spline)
    assert np.all(rows <= cols)
    point = np.arange(spline.n_free * 2 + 1) // 2
    inner = cols < spline.n_free * 2
    assert np.all(np.abs(point[rows[inner]] - point[cols[inner]]) <= 3)
    t = np.linspace(0.0, 1.0, 57)
    lift = Lift(spline, t)
    H = lift.lift(np.ones((t.size, 7, 7)))
    mask = np.zeros(H.shape, dtype=bool)
    mask[rows, cols] = True
    assert np.all(np.triu(H)[~mask] == 0.0) and np.allclose(H, H.T)


@pytest.mark.slow
def test_ipopt_with_the_hessian_and_slsqp_agree_on_fig5s_heat():
    """Fig. 5 with continuous torques 9 and 5 N m (the heat binds joint 2): IPOPT with the
    Lagrangian's Hessian converges on both meshes (it did not on 40 knots with its
    limited-memory Hessian) and agrees with SLSQP to 1e-6 (measured 1.5e-9)."""
    from payload.config.setup import from_options
    from payload.methods.registry import run

    got = {}
    for solver in ("ipopt", "slsqp"):
        c = run(from_options("fig5", continuous_torque=[9.0, 5.0], solver=solver), "optimal")
        assert c.status == "found" and c.binding.kind == "thermal", c.binding.reason
        got[solver] = c
    assert got["ipopt"].capacity == pytest.approx(got["slsqp"].capacity, rel=1e-6)
    assert [k for k, _ in got["ipopt"].result.refinement] == [20, 40]
    assert got["ipopt"].capacity > 12.0  # the quintic's 0.089 kg


def test_the_frictions_curvature_is_its_slopes_derivative(arms):
    """Drives.friction_curvature against central differences of friction_slope (the Coulomb
    tanh's; the viscous part adds none), across the turn at q̇ = 0."""
    drives = arms["panda"].drives
    v = np.linspace(-1.0, 1.0, 41)[:, None] * np.ones(drives.nv)
    h = 1e-6
    fd = (drives.friction_slope(v + h) - drives.friction_slope(v - h)) / (2 * h)
    got = drives.friction_curvature(v)
    assert np.abs(got - fd).max() <= 1e-6 * np.abs(fd).max()
    assert np.all(got[20] == 0.0)  # odd in q̇
