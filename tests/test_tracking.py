"""The tracking laws (adaptive/tracking.py) and the gain rules (adaptive/gains.py,
adaptive/bandwidth.py): closed forms on one link, the regressor against Pinocchio's, the
estimate's convergence, the Lyapunov functions of the proofs, the rules on real arms."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import one_link_urdf
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive import Trajectory, default_gains, native, quintic, simulate
from adaptive.bandwidth import tracking_gains
from adaptive.gains import STABILITY_MARGIN, stability_margin
from adaptive.tracking import DesiredCompensation, SlotineLi
from payload import Task, feasibility, quintic_capacity
from payload.cli import main
from payload.config.setup import from_options
from robot import Arm, Payload

LENGTH, MASS, INERTIA, G = 0.5, 2.0, 0.05, 9.81


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    path = one_link_urdf(tmp_path_factory.mktemp("link"), LENGTH, MASS, INERTIA, effort=50.0)
    return Arm.from_urdf(path, gravity=G)


def _kappa(q, a):
    """The single link's torque without payload at (q, a) (one joint: no Coriolis)."""
    return (INERTIA + MASS * (LENGTH / 2) ** 2) * a + G * np.cos(q) * MASS * LENGTH / 2


def _phi(q, a):
    """The single link's torque per kg of payload at its tip."""
    return LENGTH**2 * a + G * LENGTH * np.cos(q)


def _states(rng, ref):
    """Random (t, q, v, θ̂) on one link, with the reference (q_d, q̇_d, q̈_d) at t."""
    for _ in range(20):
        t, q, v = rng.uniform(0, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)
        theta = rng.uniform(0, 5)
        yield (t, q, v, theta, *(x[0] for x in ref.at(t)))


def _check(bound, t, q, v, theta, torque, rate):
    """The bound law's torque and rate at (t, q, v, θ̂) against the ones written out."""
    got = bound.torque(t, np.array([q]), np.array([v]), np.array([theta]))
    np.testing.assert_allclose(got, [torque], rtol=1e-12, atol=1e-12)
    got = bound.rate(t, np.array([q, v, theta]))
    np.testing.assert_allclose(got, [rate], rtol=1e-12, atol=1e-12)


def test_slotine_li_on_one_link_is_the_law_written_out(link, rng):
    """τ = J q̈_r + κ_g(q) + Φ(q, q̈_r) θ̂ + K s, θ̂̇ = Γ Φ s (no Coriolis on one joint)."""
    k, lam, gamma = 7.0, 3.0, 0.4
    ref = quintic([0.2], [1.1], 1.5)
    bound = SlotineLi(k, lam, gamma).bind(link, ref)
    for t, q, v, theta, qd, vd, ad in _states(rng, ref):
        e, de = qd - q, vd - v
        ar, s = ad + lam * de, de + lam * e
        torque = _kappa(q, ar) + _phi(q, ar) * theta + k * s
        _check(bound, t, q, v, theta, torque, gamma * _phi(q, ar) * s)


def test_dcal_on_one_link_is_the_law_written_out(link, rng):
    """τ = κ(q_d, q̈_d) + Φ(q_d, q̈_d) θ̂ + Kp e + Kv r + k_n e² r, θ̂̇ = Γ Φ_d r."""
    kp, kv, lam, kn, gamma = 30.0, 6.0, 2.0, 50.0, 0.3
    ref = quintic([0.2], [1.1], 1.5)
    bound = DesiredCompensation(kp, kv, lam, gamma, kn=kn).bind(link, ref)
    for t, q, v, theta, qd, vd, ad in _states(rng, ref):
        e, de = qd - q, vd - v
        r = de + lam * e
        torque = _kappa(qd, ad) + _phi(qd, ad) * theta + kp * e + kv * r + kn * e * e * r
        _check(bound, t, q, v, theta, torque, gamma * _phi(qd, ad) * r)


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("estimate, columns", [("mass", 1), ("moments", 4), ("rigid", 10)])
def test_slotine_li_regressor_on_the_motion_is_pinocchios(name, estimate, columns, rng):
    """Where the arm is on its reference (e = 0), q̇_r = q̇ and q̈_r = q̈_d: the Slotine-Li
    regressor, built from two RNEA passes at other velocities (the Christoffel C), must be
    the RNEA regressor of the payload's parameters at the motion itself."""
    arm = Arm.from_example_robot_data(name)
    n = arm.nv
    for _ in range(3):
        q0, qf = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        ref = quintic(q0, qf, 1.0)
        t = float(rng.uniform(0.1, 0.9))
        qd, vd, ad = ref.at(t)
        bound = SlotineLi(5.0, 2.0, 1.0, estimate=estimate).bind(arm, ref)
        s, kappa, phi = bound._terms(t, qd, vd)
        np.testing.assert_allclose(s, 0.0, atol=1e-14)
        np.testing.assert_allclose(kappa, arm.nominal_torque(qd, vd, ad), rtol=1e-10, atol=1e-9)
        if estimate == "mass":
            want = arm.payload_regressor(qd, vd, ad).reshape(-1, 1)
        else:
            want = arm.payload_parameter_regressor(qd, vd, ad)[:, :columns]
        assert phi.shape == (n, columns)
        np.testing.assert_allclose(phi, want, rtol=1e-9, atol=1e-9)


def test_auto_runs_the_tracking_laws_in_the_compiled_loop():
    from adaptive import native

    arm = Arm.from_example_robot_data("ur5")
    q0, qf = np.zeros(6), np.array([0.3, -0.3, 0.3, 0, 0, 0])
    gains = tracking_gains(arm, quintic(q0, qf, 1.0), 1.0)
    for law in (gains.slotine_li(), gains.dcal()):
        run = simulate(arm, law, q0, quintic(q0, qf, 1.0), 0.2)
        assert run.engine == ("compiled" if native.available() else "python")


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_slotine_li_coriolis_is_the_christoffel_matrix(name, rng):
    """C(q, v) w from the two RNEA passes is the Christoffel matrix: C(q, v) v is RNEA's
    velocity terms (Pinocchio's nonLinearEffects - g), C(q, v) w = C(q, w) v, and
    wᵀ (Ṁ - 2C) w = 0 (Ṁ by central differences of CRBA along v), the skew property the
    Lyapunov argument needs."""
    import pinocchio as pin

    from adaptive.tracking import _Regressors, reference_torques

    arm = Arm.from_example_robot_data(name)
    model, data, n = arm.model, arm.model.createData(), arm.nv
    terms = _Regressors(arm, "mass")
    zero = np.zeros(n)

    def coriolis(q, v, w):  # C(q, v) w: the reference torque at a_r = 0 without gravity
        return reference_torques(terms, q, v, w, zero)[0] - pin.computeGeneralizedGravity(
            model, data, q
        )

    def mass(q):
        m = pin.crba(model, data, q)
        return np.triu(m) + np.triu(m, 1).T

    for _ in range(5):
        q, v, w = rng.uniform(-1.5, 1.5, (3, n))
        want = pin.nonLinearEffects(model, data, q, v) - pin.computeGeneralizedGravity(
            model, data, q
        )
        np.testing.assert_allclose(coriolis(q, v, v), want, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(coriolis(q, v, w), coriolis(q, w, v), rtol=1e-10, atol=1e-10)
        h = 1e-5
        mdot = (mass(q + h * v) - mass(q - h * v)) / (2 * h)
        skew = w @ mdot @ w - 2.0 * w @ coriolis(q, v, w)
        assert abs(skew) <= 1e-7 * max(1.0, abs(w @ mdot @ w)), skew


def _exciting(arm: Arm, q0: np.ndarray) -> Trajectory:
    """Sines on every joint at unrelated frequencies: persistent excitation (the wrist's turn
    the payload's offsets through gravity)."""
    amp = np.array([0.4, 0.3, 0.4, 1.0, 1.0, 1.0])
    freq = np.array([0.9, 1.3, 1.7, 1.1, 1.5, 0.7])
    n = arm.nv

    def pos(t):
        return q0 + amp * np.sin(freq * t)

    def vel(t):
        return amp * freq * np.cos(freq * t)

    def acc(t):
        return -amp * freq**2 * np.sin(freq * t)

    return Trajectory(pos, vel, acc, n)


@pytest.mark.slow
@pytest.mark.parametrize("law_name", ["slotine_li", "dcal"])
def test_the_estimate_converges_under_persistent_excitation(law_name):
    """On a UR5 the estimate of each tracking law converges to the true payload from
    θ̂(0) = 0 along sines on every joint (sampled at 1 ms: the compiled loop), over 60 s,
    its mean over the last 30 s: the mass within 0.5 %, and with the moments estimate m c
    within 0.006 kg m (c within 2 mm; measured 0.0013 for DCAL, 0.0026 for Slotine-Li)."""
    q0 = np.array([0.0, -1.2, 1.2, 0.0, 0.0, 0.0])
    com = np.array([0.05, -0.03, 0.1])
    rule = tracking_gains(Arm.from_example_robot_data("ur5"), quintic(q0, q0 + 0.3, 3.0), 3.0)
    arm = Arm.from_example_robot_data("ur5", payload=Payload.point(com))
    exciting = _exciting(arm, q0)
    t = np.arange(0.0, 60.0 + 1e-9, 1e-3)[:, None]
    reference = Trajectory.from_arrays(
        t[:, 0], exciting.position(t), exciting.velocity(t), exciting.acceleration(t)
    )
    for estimate in ("mass", "moments"):
        law = getattr(rule, law_name)(estimate=estimate)
        run = simulate(arm, law, q0, reference, 60.0, payload=3.0, saturate=False, dt=0.01)
        assert run.status == "completed"
        late = np.atleast_2d(run.theta_hat.T).T[run.t >= 30.0].mean(axis=0)
        assert abs(late[0] - 3.0) < 0.015, (estimate, late)
        if estimate == "moments":
            np.testing.assert_allclose(late[1:], 3.0 * com, atol=0.006)


@pytest.mark.parametrize("law_name", ["slotine_li", "dcal"])
def test_lyapunov_function_decreases_along_an_unsaturated_run(law_name):
    """V of each law's proof (adaptive/tracking.py) never rises along an unsaturated run on
    a UR5 with 4 kg the estimate starts without (θ̂(0) = 0)."""
    arm = Arm.from_example_robot_data("ur5")
    q0, qf = np.array([0.0, -1.2, 1.2, 0, 0, 0]), np.array([0.5, -0.8, 0.8, 0.3, 0, 0])
    ref = quintic(q0, qf, 2.0)
    law = getattr(tracking_gains(arm, ref, 2.0), law_name)()
    run = simulate(arm, law, q0, ref, 2.5, payload=4.0, saturate=False, dt=2e-3, rtol=1e-9,
                   atol=1e-10)  # fmt: skip
    bound = law.bind(arm, ref)
    x = np.column_stack((run.q, run.v, np.atleast_2d(run.theta_hat.T).T))
    values = np.array(
        [bound.lyapunov(t, xk, np.array([4.0]), 4.0) for t, xk in zip(run.t, x, strict=True)]
    )
    # at rest on the reference V is ½ θ̃² / Γ alone: the unknown payload, a real V to decrease
    assert values[0] == pytest.approx(0.5 * 4.0**2 / law.gamma, rel=1e-9) and values[0] > 1e-3
    rises = np.diff(values)
    assert rises.max() <= 1e-9 * values[0], rises.max()  # measured: 5e-18 and -2e-16
    assert values[-1] < 1e-6 * values[0]


def _erd_task(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = arm.position_limits
    mid = np.where(np.isfinite(lower), 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)), 0.0)
    goal = mid.copy()
    for j in range(min(3, arm.nv)):
        goal[j] += 0.3 if mid[j] + 0.3 <= upper[j] else -0.3
    return mid, goal


ARMS = ["ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "talos_arm", "so100",
        "tiago", "double_pendulum"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_the_paper_laws_default_gains_hold_the_goal_on_every_arm(name):
    """λmin(Kp + ∂G/∂q) > 0 along the move, with the rule's margin, for the default gains."""
    effort = [30.0, 12.0] if name == "double_pendulum" else None
    arm = Arm.from_example_robot_data(name, effort_limit=effort)
    q0, qf = _erd_task(arm)
    gains = default_gains(arm, q0, qf)
    margin = stability_margin(arm, gains.kp, q0, qf)
    assert margin > 0
    assert margin >= STABILITY_MARGIN * gains.kp.min() * (1 - 1e-6)


@pytest.mark.parametrize(
    "name, q0, qf",
    [
        ("kinova", [0, 3.0, 1.5, 0, 3.0, 0], [0.5, 3.5, 2.0, 0, 3.0, 0]),
        ("so100", None, None),
    ],
)
@pytest.mark.parametrize("law", ["dcal", "slotine_li"])
def test_the_tracking_laws_carry_light_arms_where_the_step_fails(name, q0, qf, law):
    """The issue's kinova move (and one of so100's, from mid-range): feasible at zero payload
    with the tracking laws' default gains, θ̂(0) = 0."""
    if q0 is None:
        q0, qf = (x.tolist() for x in _erd_task(Arm.from_example_robot_data(name)))
    setup = from_options(robot=name, q0=q0, qf=qf, duration=3.0, law=law)
    verdict = feasibility(setup.arm, setup.controller, setup.task, 0.0, reference="quintic")
    assert verdict.feasible, verdict.reason


@pytest.mark.slow
@pytest.mark.parametrize("law", ["dcal", "slotine_li"])
def test_three_quarters_of_the_trajectory_capacity_on_a_ur5(law):
    """The closed-loop capacity of each tracking law along the quintic is at least 75 % of
    the exact trajectory capacity of that quintic (the README's table has every arm)."""
    q0 = [0.0, -1.57, 1.57, 0.0, 0.0, 0.0]
    qf = [0.5, -1.2, 1.2, 0.0, 0.0, 0.0]
    task = Task(q0, qf, 2.0)
    exact = quintic_capacity(Arm.from_example_robot_data("ur5"), task).capacity
    setup = from_options(robot="ur5", q0=q0, qf=qf, duration=2.0, law=law)
    assert feasibility(setup.arm, setup.controller, setup.task, 0.75 * exact).feasible


def test_the_cli_takes_a_law_and_a_reference(capsys):
    args = ["--robot", "ur5", "--q0=0,-1.57,1.57,0,0,0", "--qf=0.3,-1.3,1.3,0,0,0",
            "--duration", "2", "--resolution", "1", "--upper", "4", "--max-upper", "4"]  # fmt: skip
    assert main([*args, "--law", "slotine-li", "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert data["controller"]["law"] == "slotine_li"
    assert data["controller"]["reference"] == "quintic"
    assert data["engine"] == ("compiled" if native.available() else "python")
    assert main([*args, "--law", "dcal", "--reference", "path"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "law dcal along the path" in header
    assert main([*args, "--law", "adaptive-pd", "--estimate", "rigid"]) == 2
    assert "the laws that take it: dcal, slotine-li" in capsys.readouterr().err
    # no --law: an arm other than the paper's runs Slotine-Li along the quintic, and says so
    assert main([*args, "--json"]) == 0
    controller = json.loads(capsys.readouterr().out)["controller"]
    assert controller["law"] == "slotine_li" and controller["law_default"] is True
    assert main([*args]) == 0
    assert "(the default for an arm other than the paper's" in capsys.readouterr().out
    python = main([*args, "--law", "dcal", "--engine", "python", "--json"])
    assert python == 0 and json.loads(capsys.readouterr().out)["engine"] == "python"


def test_no_law_carries_more_than_the_motors_hold_at_rest():
    """The task starts and ends at rest: a tracking law that would let the arm sag at q0 with
    a payload beyond the holding capacity is infeasible by the verdict, saying why."""
    from payload.methods.holding import holding_capacity

    q0, qf = [0.0] * 6, [0.5, 0.5, 0.5, 0.0, 0.0, 0.0]
    setup = from_options(robot="ur5", q0=q0, qf=qf, duration=3.0, law="slotine_li")
    held = holding_capacity(setup.arm, setup.task, setup.motor)
    verdict = feasibility(setup.arm, setup.controller, setup.task, held.capacity + 0.1)
    assert not verdict.feasible
    assert f"cannot hold {held.capacity + 0.1:.4g} kg at rest at {held.end}" in verdict.reason


def test_the_design_payload_is_the_references_trajectory_capacity():
    """The gain rule's design payload m* is the trajectory capacity at the rule's samples of
    the reference (payload.trajectory_capacity, the exact method, on the same samples), and
    the gains' inertia the mass matrix's diagonal at the goal with m* there (UR5's default
    task: the unloaded-bandwidth bound does not bind)."""
    from adaptive.bandwidth import MAX_UNLOADED_BANDWIDTH, SAMPLES
    from payload import trajectory_capacity
    from payload.config.setup import from_options

    setup = from_options(robot="ur5")
    arm, task = setup.arm, setup.task
    rule = tracking_gains(arm, task.quintic(), task.duration)
    t = np.linspace(0.0, task.duration, SAMPLES)
    q, v, a = task.quintic().sample(t)
    exact = trajectory_capacity(arm, t, q, v, a, limits=False).capacity
    assert rule.design_payload == pytest.approx(exact, rel=1e-12)
    loaded = np.diag(arm.mass_matrix(task.qf, exact))
    own = np.diag(arm.mass_matrix(task.qf, 0.0))
    assert np.all(rule.omega * np.sqrt(loaded / own) < MAX_UNLOADED_BANDWIDTH)
    np.testing.assert_allclose(rule.inertia, loaded, rtol=1e-12)
    # every joint feels the payload at tool0 but wrist 3, whose axis runs through the point
    assert np.all(rule.inertia[:5] > own[:5]) and rule.inertia[5] == pytest.approx(own[5])


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["ur5", "ur10", "panda"])
@settings(max_examples=2, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16))
def test_the_default_law_carries_three_quarters_of_the_trajectory_capacity(robot, seed):
    """The issue's property over random rest-to-rest tasks (q0, qf in 10-90 % of the ranges,
    the duration twice the quintic's shortest within the velocity limits): the default law
    with its default gains carries at least 75 % of the exact trajectory capacity where that
    is feasible (measured over 20 tasks per arm in docs/laws.md)."""
    from payload.config.setup import from_options
    from payload.methods.registry import run

    arm = Arm.from_example_robot_data(robot)
    rng = np.random.default_rng(seed)
    lower, upper = (np.where(np.isfinite(x), x, s * np.pi) for x, s in
                    zip(arm.position_limits, (-1, 1), strict=True))  # fmt: skip
    q0, qf = (lower + (upper - lower) * rng.uniform(0.1, 0.9, arm.nv) for _ in range(2))
    fastest = (1.875 * np.abs(qf - q0) / arm.velocity_limits).max()
    task = {"robot": robot, "q0": q0.tolist(), "qf": qf.tolist(),
            "duration": float(max(1.0, 2.0 * fastest)), "friction_viscous": [0.0],
            "friction_coulomb": [0.0], "resolution": 0.02}  # fmt: skip
    traj = run(from_options(**task), "trajectory")
    if traj.status != "found":
        return
    closed = run(from_options(**task), "bisection")
    assert closed.status == "found", closed.binding
    assert closed.capacity >= 0.75 * traj.capacity, (closed.capacity, traj.capacity)


def test_holding_joints_keeps_the_others_dynamics():
    """Arm.with_joints_held (the gain rule's calibration of a partial move): the moving
    joints' M is the full arm's submatrix at that configuration, their gravity torque the
    full arm's (tiago's gain rule, three of its 48 joints moving: 23 s -> 0.02 s)."""
    arm = Arm.from_example_robot_data("ur5")
    rng = np.random.default_rng(2)
    q = rng.uniform(-1.0, 1.0, arm.nv)
    held = np.array([False, True, False, True, True, False])
    sub = arm.with_joints_held(q, held)
    keep = ~held
    assert sub.nv == 3 and sub.joint_names == list(np.array(arm.joint_names)[keep])
    np.testing.assert_allclose(sub.mass_matrix(q[keep], 0.0),
                               arm.mass_matrix(q, 0.0)[np.ix_(keep, keep)], atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(sub.gravity_torque(q[keep], 0.0),
                               arm.gravity_torque(q, 0.0)[keep], atol=1e-12)  # fmt: skip
    np.testing.assert_array_equal(sub.effort_limit, arm.effort_limit[keep])
    assert sub.payload_frame == "tool0"  # on wrist 3, which moves
    wrist_held = arm.with_joints_held(q, [False] * 5 + [True])  # tool0 rides on wrist 2 now
    assert wrist_held.nv == 5 and wrist_held.payload_frame == "tool0"
    np.testing.assert_allclose(wrist_held.payload_position(q[:5]), arm.payload_position(q),
                               atol=1e-12)  # fmt: skip


def test_a_tracking_laws_gains_are_named_as_its_arguments():
    """SlotineLi(k, lam, ...) and DesiredCompensation(kp, kv, lam, ...): a bad gain is named
    by its own argument (the CLI's --kv, Slotine-Li's K, by its flag), a lam of another
    length than the other gains is refused when the law is made."""
    from adaptive import GainError
    from adaptive.tracking import DesiredCompensation, SlotineLi

    cases = [
        (lambda: SlotineLi([-1.0] * 6, [1.0] * 6, 1.0), "gain k must be > 0 on the diagonal"),
        (lambda: SlotineLi([1.0] * 6, "a", 1.0), "gain lam must be numbers"),
        (lambda: SlotineLi([1.0] * 6, [2e6] * 6, 1.0), "gain lam must be at most 1e+06"),
        (lambda: SlotineLi([1.0] * 6, [1.0] * 5, 1.0),
         "gain lam must be for as many joints as k (6)"),
        (lambda: DesiredCompensation([1.0] * 6, [1.0] * 6, [1.0] * 5, 1.0),
         "gain lam must be for as many joints as kp (6)"),
        (lambda: DesiredCompensation([1.0] * 6, [1.0] * 6, [-1.0] * 6, 1.0),
         "gain lam must be > 0"),
    ]  # fmt: skip
    for make, words in cases:
        with pytest.raises(GainError) as caught:
            make()
        assert str(caught.value).startswith(words), str(caught.value)
    assert SlotineLi(2.0, [3.0] * 6, 1.0).lam.tolist() == [3.0] * 6
