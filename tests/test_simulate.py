"""The closed loop: PD with adaptive desired gravity compensation, simulated with saturation."""

import numpy as np
import pytest
from conftest import one_link_urdf
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from adaptive import (
    AdaptivePD,
    GainError,
    PDGravity,
    SimulationError,
    Trajectory,
    quintic,
    simulate,
)
from robot import Arm, DimensionError
from robot import paper_model as pm

Q0 = np.array([0.2674, 1.4328])  # payload at 0.5 m, 45 deg (quadrant I)
QF = Q0 + np.array([np.pi / 2, 0.0])  # 135 deg (quadrant II)
KP, KV = [250.0, 90.0], [80.0, 16.0]


@pytest.fixture(scope="module")
def strong_arm():
    """The paper's arm with gravity and motors strong enough to hold it."""
    return Arm.paper(gravity=9.81).with_effort_limit([400.0, 100.0])


def test_g0_adaptation_is_inert(paper_arm):
    """With g = 0, Φ_g ≡ 0: θ̂ stays at θ0 and the run is PDGravity's (the paper's case)."""
    adaptive = AdaptivePD(KP, KV, gamma=50.0, eps0=2.0, theta0=1.5)
    r_a = simulate(paper_arm, adaptive, Q0, QF, 1.5, payload=4.0)
    r_p = simulate(paper_arm, PDGravity(KP, KV, payload_guess=1.5), Q0, QF, 1.5, payload=4.0)
    np.testing.assert_array_equal(r_a.theta_hat, 1.5)
    np.testing.assert_array_equal(r_a.q, r_p.q)
    np.testing.assert_array_equal(r_a.tau, r_p.tau)
    assert r_a.saturated  # the paper's motors saturate on this move


@pytest.mark.parametrize("payload", [0.5, 2.0, 6.0])
def test_estimate_converges_with_gravity(strong_arm, payload):
    """‖q̃‖ → 0 and θ̂ → m_p within 1 % by t = 4 s (γ = 20, ε0 = 2, from θ0 = 0)."""
    law = AdaptivePD(KP, KV, gamma=20.0, eps0=2.0)
    assert np.linalg.norm(strong_arm.gravity_regressor(QF)) > 1.0  # Φ_g(q_d) != 0
    r = simulate(strong_arm, law, Q0, QF, 6.0, payload=payload)
    late = r.t >= 4.0
    assert np.all(np.abs(r.theta_hat[late] - payload) <= 0.01 * payload)
    assert r.position_error[-1] < 1e-3
    # and the error actually shrinks
    assert r.position_error[-1] < 0.1 * r.position_error[r.t.searchsorted(2.0)]


def test_update_sign_is_pinned(strong_arm):
    """The paper's printed eq (35) (``- q̃̇``) diverges where eq (40) converges."""
    good = AdaptivePD(KP, KV, gamma=20.0, eps0=2.0, update="eq40")
    bad = AdaptivePD(KP, KV, gamma=20.0, eps0=2.0, update="eq35")
    r_good = simulate(strong_arm, good, Q0, QF, 6.0, payload=2.0)
    r_bad = simulate(strong_arm, bad, Q0, QF, 6.0, payload=2.0)
    assert abs(r_good.theta_hat[-1] - 2.0) < 0.02
    assert abs(r_bad.theta_hat[-1] - 2.0) > 100 * abs(r_good.theta_hat[-1] - 2.0)
    assert r_bad.position_error[-1] > 1.0 > 1000 * r_good.position_error[-1]


def closed_form_loop(kp, kv, gamma, eps0, qd, mp, g, limit):
    """The closed loop from the paper's eqs (7)-(12), (17), (18), (34), (40), independently."""
    kp, kv = np.asarray(kp), np.asarray(kv)
    z = np.zeros(2)
    phig = pm.payload_regressor(qd, z, z, g)
    g0 = pm.nominal(qd, z, z, g)

    def f(t, x):
        q, v, th = x[:2], x[2:4], x[4]
        e = qd - q
        tau = np.clip(kp * e - kv * v + phig * th + g0, -limit, limit)
        acc = np.linalg.solve(
            pm.mass_matrix(q, mp), tau - pm.coriolis(q, v, mp) - pm.gravity(q, mp, g)
        )
        rate = gamma * phig @ (eps0 * e / (1 + np.linalg.norm(e)) - v)
        return np.concatenate((v, acc, [rate]))

    return f


@pytest.mark.parametrize("g, limit", [(0.0, pm.U), (9.81, np.array([400.0, 100.0]))])
def test_against_closed_form_solve_ivp(g, limit):
    arm = Arm.paper(gravity=g).with_effort_limit(limit)
    law = AdaptivePD(KP, KV, gamma=20.0, eps0=2.0, theta0=0.5)
    r = simulate(arm, law, Q0, QF, 2.0, payload=3.0)
    f = closed_form_loop(KP, KV, 20.0, 2.0, QF, 3.0, g, limit)
    ref = solve_ivp(
        f, (0, 2.0), np.r_[Q0, 0, 0, 0.5], method="DOP853", t_eval=r.t, rtol=1e-12, atol=1e-12
    )
    assert np.abs(r.q - ref.y[:2].T).max() < 1e-5
    assert np.abs(r.theta_hat - ref.y[4]).max() < 1e-5


def test_accuracy_against_ten_times_finer(paper_arm):
    """Default settings against RK4 at dt/10 and against tolerances 10x tighter: 1e-6 rad."""
    law = AdaptivePD(KP, KV, gamma=1.0, eps0=1.0)
    r = simulate(paper_arm, law, Q0, QF, 1.5, payload=3.0)
    fine_rk4 = simulate(paper_arm, law, Q0, QF, 1.5, payload=3.0, method="rk4", substeps=10)
    fine_tol = simulate(paper_arm, law, Q0, QF, 1.5, payload=3.0, rtol=1e-7, atol=1e-8)
    assert np.abs(r.q - fine_rk4.q).max() < 1e-6
    assert np.abs(r.q - fine_tol.q).max() < 1e-6
    assert np.abs(r.v - fine_rk4.v).max() < 1e-5


def test_saturation(paper_arm):
    law = PDGravity(KP, KV)
    r = simulate(paper_arm, law, Q0, QF, 1.5, payload=2.0)
    assert np.all(np.abs(r.tau) <= pm.U + 1e-12)
    assert np.any(np.abs(r.tau_demand[:, 0]) > pm.U[0])  # a 90 deg step demands > 25 N m
    assert r.saturated and r.saturation_time == 0.0
    assert "joint1" in r.saturated_joints
    # without saturation the applied torque is the demand
    r_free = simulate(paper_arm, law, Q0, QF, 1.5, payload=2.0, saturate=False)
    np.testing.assert_array_equal(r_free.tau, r_free.tau_demand)
    assert np.abs(r_free.tau[:, 0]).max() > 100


def test_small_step_does_not_saturate(paper_arm):
    r = simulate(paper_arm, PDGravity(KP, KV), Q0, Q0 + 0.01, 1.0)
    assert not r.saturated and r.saturation_time is None


def test_single_link_settles(tmp_path):
    arm = Arm.from_urdf(one_link_urdf(tmp_path, effort=10.0), gravity=0.0)
    law = AdaptivePD(kp=40.0, kv=8.0, gamma=1.0, eps0=1.0)
    r = simulate(arm, law, [0.0], [1.0], 3.0, payload=1.0)
    assert r.q.shape == (3001, 1)
    assert abs(r.q[-1, 0] - 1.0) < 1e-4 and abs(r.v[-1, 0]) < 1e-3
    assert r.completed


def test_trajectory_reference(strong_arm):
    """A constant q_d given as a trajectory takes the generic path and agrees with the set point."""
    law = AdaptivePD(KP, KV, gamma=20.0, eps0=2.0)
    r_set = simulate(strong_arm, law, Q0, QF, 1.0, payload=2.0)
    zero = np.zeros(2)
    constant = Trajectory(lambda t: QF, lambda t: zero, lambda t: zero, 2)
    r_traj = simulate(strong_arm, law, Q0, constant, 1.0, payload=2.0)
    assert np.abs(r_set.q - r_traj.q).max() < 1e-9
    # a quintic is tracked, and the estimate still converges
    path = quintic(Q0, QF, 1.5)
    r = simulate(strong_arm, law, Q0, path, 4.0, payload=2.0)
    assert r.position_error.max() < 0.2
    assert abs(r.theta_hat[-1] - 2.0) < 0.05
    r_arr = simulate(strong_arm, law, Q0, (r.t, path.sample(r.t)[0]), 4.0, payload=2.0)
    assert np.abs(r_arr.q - r.q).max() < 1e-3


def test_divergence_stops_with_a_reason(strong_arm):
    law = AdaptivePD(KP, KV, gamma=2000.0, eps0=2.0, update="eq35")
    r = simulate(strong_arm, law, Q0, QF, 10.0, payload=2.0)
    assert r.status == "diverged"
    assert "bound" in r.message or "finite" in r.message
    assert np.all(np.isfinite(r.q)) and r.t[-1] < 10.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(kp=[1.0, -1.0], kv=1.0, gamma=1.0, eps0=1.0), "kp"),
        (dict(kp=1.0, kv=0.0, gamma=1.0, eps0=1.0), "kv"),
        (dict(kp=1.0, kv=1.0, gamma=-2.0, eps0=1.0), "gamma"),
        (dict(kp=1.0, kv=1.0, gamma=1.0, eps0=0.0), "eps0"),
        (dict(kp=[[1.0, 2.0], [2.0, 1.0]], kv=1.0, gamma=1.0, eps0=1.0), "kp"),
        (dict(kp=1.0, kv=1.0, gamma=1.0, eps0=1.0, update="eq41"), "update"),
    ],
)
def test_bad_gains(kwargs, name):
    with pytest.raises(GainError, match=f"gain {name} "):
        AdaptivePD(**kwargs)


def test_gain_size_checked_on_bind(paper_arm):
    with pytest.raises(GainError, match="kp must have 2 diagonal entries"):
        simulate(paper_arm, PDGravity([1.0, 2.0, 3.0], 1.0), Q0, QF, 0.1)


def test_bad_simulation_input(paper_arm):
    law = PDGravity(KP, KV)
    with pytest.raises(DimensionError, match="q0 has shape \\(3,\\)"):
        simulate(paper_arm, law, [0, 0, 0], QF, 1.0)
    with pytest.raises(DimensionError, match="qd"):
        simulate(paper_arm, law, Q0, [1.0], 1.0)
    with pytest.raises(SimulationError, match="duration"):
        simulate(paper_arm, law, Q0, QF, -1.0)
    with pytest.raises(SimulationError, match="method"):
        simulate(paper_arm, law, Q0, QF, 1.0, method="euler")


def test_saturation_needs_motor_capacity():
    from robot import ModelError

    arm = Arm.from_example_robot_data("double_pendulum", "link2")
    with pytest.raises(ModelError, match="effort_limit"):
        simulate(arm, PDGravity(10.0, 1.0), [0, 0], [0.1, 0.1], 0.5)
    # without saturation the capacity is not needed
    r = simulate(arm, PDGravity(10.0, 1.0), [0, 0], [0.1, 0.1], 0.5, saturate=False)
    assert r.completed


@pytest.mark.parametrize("drive", ["line", "current_limited"])
def test_speed_torque_motor_against_solve_ivp(drive):
    """Korayem's motor line τ in [-K1 - K2 q̇, K1 - K2 q̇], and the current-limited drive
    (the same line, never beyond K1), against an independent integration."""
    from robot import MotorLimits

    k1, k2 = np.array([25.0, 9.0]), np.array([4.0, 1.5])
    arm = Arm.paper()
    law = PDGravity(KP, KV)
    motor = MotorLimits.speed_torque(k1, k2, drive=drive)
    r = simulate(arm, law, Q0, QF, 1.5, payload=2.0, motor=motor)
    kp, kv = np.asarray(KP), np.asarray(KV)

    def f(t, x):
        q, v = x[:2], x[2:]
        if drive == "line":
            lo, hi = -k1 - k2 * v, k1 - k2 * v
        else:
            lo, hi = -k1 - k2 * np.minimum(v, 0.0), k1 - k2 * np.maximum(v, 0.0)
        tau = np.clip(kp * (QF - q) - kv * v, lo, hi)
        acc = np.linalg.solve(pm.mass_matrix(q, 2.0), tau - pm.coriolis(q, v, 2.0))
        return np.concatenate((v, acc))

    ref = solve_ivp(
        f, (0, 1.5), np.r_[Q0, 0, 0], method="DOP853", t_eval=r.t, rtol=1e-12, atol=1e-12
    )
    assert np.abs(r.q - ref.y[:2].T).max() < 1e-5
    assert r.torque_usage.max() <= 1 + 1e-9
    lo, hi = r.motor.bounds(r.v)
    assert np.all(r.tau >= lo - 1e-9) and np.all(r.tau <= hi + 1e-9)


def test_tuple_of_numbers_is_a_set_point(paper_arm):
    """qd=(1.0, 0.5) is a position, not a trajectory of samples."""
    law = PDGravity(KP, KV)
    r_tuple = simulate(paper_arm, law, Q0, tuple(QF), 0.5)
    r_array = simulate(paper_arm, law, Q0, QF, 0.5)
    np.testing.assert_array_equal(r_tuple.q, r_array.q)


def test_saturated_trajectory_tracking_against_fine_reference(paper_arm):
    """A quintic reference that saturates the paper's motors: the demand is no longer affine
    in the state, the kinks are located on the dense output by regula falsi."""
    law = PDGravity(KP, KV)
    path = quintic(Q0, QF, 0.8)
    r = simulate(paper_arm, law, Q0, path, 1.2, payload=4.0)
    assert r.saturated
    fine = simulate(paper_arm, law, Q0, path, 1.2, payload=4.0, method="rk4", substeps=10)
    assert np.abs(r.q - fine.q).max() < 1e-6


def test_quintic_at_equals_sample():
    path = quintic(Q0, QF, 1.3)
    t = np.linspace(-0.1, 1.5, 33)
    q, v, a = path.sample(t)
    for k, tk in enumerate(t):
        for got, want in zip(path.at(float(tk)), (q[k], v[k], a[k]), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_default_accuracy_holds_across_payloads(paper_arm):
    """The benchmark's case (a 90° turn in 1.5 s, saturated) at 129 payloads from 0 to 20 kg:
    the default tolerances stay within the stated 1e-6 rad of a tight run everywhere. Before
    the root finder returned a step's end for a root near its start, and a kink at a step's
    start hid a second one a few ms later: 3.3e-6 rad at 5.08 kg, 7.6e-7 at 9.52 kg."""
    q0 = np.array([0.2674, 1.4328])
    qf = q0 + np.array([np.pi / 2, 0.0])
    law = AdaptivePD([250.0, 90.0], [80.0, 16.0], 20.0, 2.0)
    worst = 0.0
    regressions = [5.079365079365079, 9.523809523809524]  # where the two bugs showed
    for m in np.concatenate((np.linspace(0.0, 20.0, 129), regressions)):
        default = simulate(paper_arm, law, q0, qf, 1.5, payload=m)
        tight = simulate(paper_arm, law, q0, qf, 1.5, payload=m, rtol=1e-10, atol=1e-11)
        worst = max(worst, float(np.abs(default.q - tight.q).max()))
    assert worst <= 1e-6
    # the tight run itself against fixed-step RK4 at dt/10 (another integrator)
    for m in regressions:
        tight = simulate(paper_arm, law, q0, qf, 1.5, payload=m, rtol=1e-10, atol=1e-11)
        fine = simulate(paper_arm, law, q0, qf, 1.5, payload=m, method="rk4", substeps=10)
        assert np.abs(tight.q - fine.q).max() <= 1e-7


def test_steps_end_on_the_stops_where_the_rhs_kinks():
    """x' = |t - 0.3|: exact x(1) = (0.3² + 0.7²) / 2. Ending a step on the kink makes it
    exact to rounding; straddling it costs accuracy (dopri5 at rtol 1e-6)."""
    from adaptive.integrators import Events, dopri5

    def f(t, x):
        return np.array([abs(t - 0.3)])

    exact = (0.3**2 + 0.7**2) / 2
    kw = dict(rtol=1e-6, atol=1e-9, max_step=0.5)
    on = dopri5(f, np.zeros(1), 1.0, 1.0, events=Events(stops=np.array([0.3])), **kw)
    across = dopri5(f, np.zeros(1), 1.0, 1.0, **kw)
    assert abs(on.x[-1, 0] - exact) <= 1e-14
    assert abs(across.x[-1, 0] - exact) > 1e-12
    # a sampled trajectory's inner samples are its kinks
    from adaptive import Trajectory

    ref = Trajectory.from_arrays(np.array([0.0, 0.5, 1.0, 2.0]), np.zeros((4, 2)))
    np.testing.assert_array_equal(ref.kinks(), [0.5, 1.0])


def test_a_projected_component_reaching_its_bound():
    """z' = -1 projected onto z >= 0 (its rate zero at the bound), y' = z, from (0.5, 0):
    z(1) = 0 and y(1) = 1/8 exactly. Dormand-Prince ends its step where z reaches 0 and puts
    z on it: exact to rounding, z never below 0. Without the bound the step straddles the
    jump of the rate: z ends below 0 and y is off by the tolerance. RK4 clips z."""
    from adaptive.integrators import Bounds, Events, dopri5, rk4

    def f(t, x):
        return np.array([0.0 if x[0] <= 0.0 else -1.0, x[0]])

    x0, bounds = np.array([0.5, 0.0]), Bounds(0, 0.0, np.inf)
    for rtol in (1e-6, 1e-12):
        kw = dict(rtol=rtol, atol=rtol / 10, max_step=0.5)
        on = dopri5(f, x0, 1.0, 0.25, events=Events(bounds=bounds), **kw)
        assert on.x[-1, 0] == 0.0 and on.x[:, 0].min() == 0.0
        assert abs(on.x[-1, 1] - 0.125) <= 1e-15
        across = dopri5(f, x0, 1.0, 0.25, **kw)
        assert across.x[:, 0].min() < 0.0 and abs(across.x[-1, 1] - 0.125) > 1e-13
    assert rk4(f, x0, 1.0, 0.25, substeps=3, bounds=bounds).x[:, 0].min() == 0.0


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_projected_estimate_at_its_bound_keeps_tight_tolerances(engine):
    """The paper's arm with gravity, saturated, 7.3 kg: the projected θ̂ falls to its lower
    bound 0 at 0.61 s with a rate of about -1400 kg/s. Before the steps ended there the
    error control shrank the step across that jump until it underflowed (rtol 1e-10 and
    tighter) and rtol 1e-8 was off by 6.6e-6 rad; now θ̂ stays on the bound, every tolerance
    completes and the runs converge as the tolerance tightens."""
    from adaptive import native
    from payload import setup
    from payload.config.scenarios import get_scenario
    from robot import MotorLimits

    if engine == "compiled" and not native.available():
        pytest.skip(native.BUILD_ERROR)
    s = setup.from_options(get_scenario("fig5"), gravity=9.81)
    motor = MotorLimits.constant(s.arm.effort_limit)
    for reference in (s.task.qf, quintic(s.task.q0, s.task.qf, s.task.duration)):

        def run(rtol, ref=reference):
            r = simulate(s.arm, s.controller, s.task.q0, ref, s.task.horizon, payload=7.3,
                         motor=motor, rtol=rtol, atol=rtol / 10, engine=engine)  # fmt: skip
            assert r.status == "completed", r.message
            assert r.theta_hat.min() == s.controller.bounds[0]
            return r

        tight = run(1e-12)
        assert np.abs(run(1e-9).q - tight.q).max() <= 5e-8
        assert np.abs(run(1e-10).q - tight.q).max() <= 5e-9


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_prepared_run_is_the_simulation_to_the_bit(engine):
    """adaptive.prepare(...).run(m), the arguments checked and the law bound once for a
    search's payloads, is simulate(..., payload=m) exactly, for each payload in turn."""
    from adaptive import native
    from adaptive.simulate import prepare
    from payload.config.setup import from_options

    if engine == "compiled" and not native.available():
        pytest.skip("the compiled loop is not built")
    s = from_options(robot="ur5", q0=[0.0, -1.2, 1.5, -1.9, -1.57, 0.0], law="adaptive_pd",
                     qf=[1.0, -1.0, 1.2, -1.5, -1.2, 0.5], duration=1.0)  # fmt: skip
    args = (s.arm, s.controller, s.task.q0, s.task.qf, s.task.horizon)
    prepared = prepare(*args, motor=s.motor, engine=engine)
    for m in (3.0, 0.0, 7.5, 3.0):
        got = prepared.run(m)
        want = simulate(*args, m, motor=s.motor, engine=engine)
        assert got.payload == want.payload == m
        for name in ("t", "q", "v", "tau", "tau_demand", "theta_hat"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert (got.status, got.nfev, got.engine) == (want.status, want.nfev, want.engine)


@given(
    rows=st.integers(0, 12),
    cols=st.integers(1, 4),
    bad=st.sampled_from([np.nan, np.inf, -np.inf, 1e308]),
    where=st.integers(0, 47),
    seed=st.integers(0, 2**16),
)
@settings(max_examples=200, deadline=None)
def test_finite_rows_counts_the_rows_before_the_first_non_finite(rows, cols, bad, where, seed):
    """engines.finite_rows (its whole-array sum first) is the number of leading rows with
    every entry finite: NaN and both infinities anywhere, and huge finite entries whose sum
    overflows (all rows then finite)."""
    from adaptive.engines import finite_rows

    x = np.random.default_rng(seed).normal(size=(rows, cols))
    if rows:
        x.flat[where % x.size] = bad
        if bad == 1e308:
            x.flat[(where + 1) % x.size] = 1e308  # the sum overflows, every entry finite
    ok = np.isfinite(x).all(axis=1)
    expected = rows if ok.all() else int(np.flatnonzero(~ok)[0])
    assert finite_rows(x) == expected
