"""The sampled controller (adaptive.sampling): a zero-order hold at a control rate, a
one-sample delay, the encoder's resolution; against a hand-written discrete-time loop, the
continuous loop as the rate grows, and the gain rules' bound on the fastest pole."""

import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import one_link_urdf
from scipy.integrate import solve_ivp

from adaptive import AdaptivePD, PDGravity, Sampling, SimulationError, simulate
from adaptive.bandwidth import tracking_gains
from adaptive.sampling import POLE_DT, bandwidth_cap
from payload.config.setup import from_options
from payload.exceptions import PayloadError
from payload.methods.registry import run
from robot import Arm, Drives

G = 9.81
LENGTH, MASS, INERTIA = 0.5, 2.0, 0.05  # conftest.one_link_urdf's defaults


def _hand_loop(law, payload, q0, qd, duration, rate, *, delay=False, counts=None,
               gamma=0.0, eps0=0.0, theta0=0.0, bounds=(0.0, 100.0), viscous=0.0):  # fmt: skip
    """The single link under a sampled PD with (adaptive) desired gravity compensation,
    written out: u_k from the k-th reading, held until the next sample (or one more with
    the delay), θ̂ by Euler over each period, the link's ODE integrated between samples."""
    kp, kv = law
    period = 1.0 / rate
    inertia = INERTIA + MASS * (LENGTH / 2) ** 2 + payload * LENGTH**2
    weight = MASS * LENGTH / 2 + payload * LENGTH
    state = np.array([q0, 0.0])
    theta, previous_u, last_read = theta0, None, None
    times, positions = [0.0], [q0]
    k, t = 0, 0.0
    pending = 0.0
    while t < duration - 1e-12:
        theta = min(max(theta + pending, bounds[0]), bounds[1])
        q, v = state
        if counts is not None:
            resolution = 2 * math.pi / counts
            read = round(q / resolution) * resolution
            v = v if last_read is None else (read - last_read) / period
            last_read, q = read, read
        error = qd - q
        phi = LENGTH * G * math.cos(qd)
        u = kp * error - kv * v + phi * theta + MASS * LENGTH / 2 * G * math.cos(qd)
        pending = period * gamma * phi * (eps0 * error / (1 + abs(error)) - v)
        applied = (previous_u if previous_u is not None else u) if delay else u
        previous_u = u

        def rhs(_, x, applied=applied):
            return [x[1], (applied - weight * G * math.cos(x[0]) - viscous * x[1]) / inertia]

        end = min((k + 1) * period, duration)
        sol = solve_ivp(rhs, (t, end), state, method="DOP853", rtol=1e-12, atol=1e-13)
        state = sol.y[:, -1]
        k, t = k + 1, end
        times.append(t)
        positions.append(state[0])
    return np.array(times), np.array(positions)


@pytest.fixture
def link(tmp_path):
    return Arm.from_urdf(one_link_urdf(tmp_path), "payload", gravity=G)


@pytest.mark.parametrize("delay, counts", [(False, None), (True, None), (False, 4096),
                                           (True, 2**12)])  # fmt: skip
def test_the_sampled_loop_is_the_hand_written_discrete_loop(link, delay, counts):
    """PD with gravity compensation at 50 Hz on the single link, 1.2 kg carried: the state
    at every sample agrees with the loop written out by hand to 1e-8 rad."""
    law = PDGravity([40.0], [4.0], payload_guess=0.5)
    rate, duration = 50.0, 1.0
    out = simulate(link, law, [0.0], [0.8], duration, payload=1.2, dt=0.02, saturate=False,
                   sampling=Sampling(rate, delay, counts), rtol=1e-11, atol=1e-12)  # fmt: skip
    t, q = _hand_loop((40.0, 4.0), 1.2, 0.0, 0.8, duration, rate, delay=delay, counts=counts,
                      theta0=0.5, gamma=0.0)  # fmt: skip
    assert out.completed
    np.testing.assert_allclose(out.t, t, atol=1e-12)
    np.testing.assert_allclose(out.q[:, 0], q, rtol=0, atol=1e-8)
    # the continuous loop is another motion: the hold matters at 50 Hz
    continuous = simulate(link, law, [0.0], [0.8], duration, payload=1.2, dt=0.02,
                          saturate=False)  # fmt: skip
    assert np.abs(continuous.q[:, 0] - q).max() > 1e-3


def test_the_adaptive_law_updates_its_estimate_once_a_sample(link):
    """AdaptivePD's θ̂ takes its Euler step per period (a digital update law), projected:
    the positions agree with the hand loop to 1e-8 rad and θ̂ is constant between samples."""
    law = AdaptivePD([40.0], [4.0], gamma=3.0, eps0=2.0, bounds=(0.0, 100.0))
    out = simulate(link, law, [0.0], [0.8], 1.5, payload=1.2, dt=0.005, saturate=False,
                   sampling=Sampling(40.0), rtol=1e-11, atol=1e-12)  # fmt: skip
    _t, q = _hand_loop((40.0, 4.0), 1.2, 0.0, 0.8, 1.5, 40.0, gamma=3.0, eps0=2.0)
    at_samples = np.isin(np.round(out.t / 0.025, 9) % 1, [0.0])
    np.testing.assert_allclose(out.q[at_samples, 0], q, rtol=0, atol=1e-8)
    theta = out.theta_hat
    assert theta[-1] > 0.5  # it learns
    within = [np.ptp(theta[(out.t > k * 0.025 + 1e-9) & (out.t < (k + 1) * 0.025 - 1e-9)])
              for k in range(60)]  # fmt: skip
    assert max(within) == 0.0


def test_rk4_and_dopri5_give_the_same_sampled_loop(link):
    law = PDGravity([40.0], [4.0], payload_guess=0.5)
    drives = Drives.zero(1).set("viscous", {0: 0.4}, "option")
    arm = link.with_drives(drives)
    kwargs = dict(payload=1.2, dt=0.002, saturate=False, sampling=Sampling(100.0, True))
    a = simulate(arm, law, [0.0], [0.8], 1.0, method="rk4", substeps=5, **kwargs)
    b = simulate(arm, law, [0.0], [0.8], 1.0, rtol=1e-10, atol=1e-12, **kwargs)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-7)
    _t, q = _hand_loop((40.0, 4.0), 1.2, 0.0, 0.8, 1.0, 100.0, delay=True, theta0=0.5,
                      viscous=0.4)  # fmt: skip
    np.testing.assert_allclose(b.q[::5, 0], q, rtol=0, atol=1e-8)
    with pytest.raises(SimulationError, match="whole number of its steps"):
        simulate(arm, law, [0.0], [0.8], 0.9, payload=1.2, dt=0.003, method="rk4",
                 sampling=Sampling(100.0))  # fmt: skip


def test_the_loop_approaches_the_continuous_one_as_the_rate_grows(paper_arm_gravity):
    """The paper's arm under its law: the largest gap to the continuous motion shrinks as
    the rate grows (roughly as the period: the hold's half-period lag)."""
    from payload import get_scenario

    scenario = get_scenario("fig5")
    law = scenario.controller()
    task = scenario.task()
    continuous = simulate(paper_arm_gravity, law, task.q0, task.qf, 2.0, payload=1.0,
                          rtol=1e-9, atol=1e-11)  # fmt: skip
    gaps = []
    for rate in (500.0, 2000.0, 8000.0):
        out = simulate(paper_arm_gravity, law, task.q0, task.qf, 2.0, payload=1.0,
                       sampling=Sampling(rate), rtol=1e-9, atol=1e-11)  # fmt: skip
        gaps.append(float(np.abs(out.q - continuous.q).max()))
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.3 * gaps[1] < 0.1 * gaps[0]


@pytest.mark.parametrize("robot", ["ur5", "panda", "kinova"])
@pytest.mark.parametrize("rate", [125.0, 500.0, 1000.0])
def test_the_tracking_rule_keeps_the_fastest_pole_within_its_bound(robot, rate):
    """λ_max(M⁻¹ K_v) Δt <= POLE_DT at the goal with the rule's gains at a control rate;
    continuous gains are kept where they are within it already."""
    setup = from_options(robot=robot, law="dcal")
    ref, duration = setup.task.quintic(), setup.task.duration
    arm, goal = setup.arm, setup.task.qf
    continuous = tracking_gains(arm, ref, duration)
    sampled = tracking_gains(arm, ref, duration, period=1.0 / rate)
    mass = arm.mass_matrix(goal, 0.0)  # without the payload: the fastest pole
    kv = 2.0 * sampled.inertia * sampled.omega  # the gains' inertia (the design payload's)
    pole = np.linalg.eigvals(np.linalg.solve(mass, np.diag(kv))).real.max()
    assert pole / rate <= POLE_DT * (1 + 1e-9)
    assert np.all(sampled.omega <= continuous.omega + 1e-12)
    kv0 = 2.0 * continuous.inertia * continuous.omega
    if np.linalg.eigvals(np.linalg.solve(mass, np.diag(kv0))).real.max() / rate <= POLE_DT:
        np.testing.assert_array_equal(sampled.omega, continuous.omega)
    np.testing.assert_array_equal(
        bandwidth_cap(arm, goal, 1e-9, continuous.omega, continuous.inertia), continuous.omega
    )


@pytest.mark.slow
@pytest.mark.parametrize("robot, law", [("ur5", "dcal"), ("panda", "slotine_li")])
def test_at_1khz_the_capacity_is_the_continuous_one(robot, law):
    """The issue's figure: the tracking laws' default gains at 1 kHz within 2 % of the
    continuous capacity (measured: the same to the search's resolution)."""
    continuous = run(from_options(robot=robot, law=law, resolution=0.01), "bisection")
    sampled = run(from_options(robot=robot, law=law, resolution=0.01, control_rate=1000.0),
                  "bisection")  # fmt: skip
    assert continuous.capacity > 1.0
    assert sampled.capacity == pytest.approx(continuous.capacity, rel=0.02)


def test_the_cli_says_the_rate_and_refuses_what_needs_one():
    def cli(*args):
        return subprocess.run([sys.executable, "-m", "payload", *args], capture_output=True,
                              text=True, timeout=120)  # fmt: skip

    r = cli("--method", "trajectory", "--control-rate", "500")
    assert r.returncode == 0, r.stderr
    r = cli("--robot", "ur5", "--law", "dcal", "--control-rate", "1000", "--control-delay",
            "--encoder-counts", "524288", "--duration", "1.5", "--resolution", "0.5")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert ("control at 1000 Hz (zero-order hold, one-sample delay, encoder 524288 "
            "counts/rev)") in r.stdout  # fmt: skip
    for args, why in (
        (("--control-delay",), "give its rate too"),
        (("--encoder-counts", "1000"), "give its rate too"),
        (("--control-rate", "0"), "control rate"),
        (("--control-rate", "1e9"), "control rate"),
        (("--control-rate", "500", "--encoder-counts", "2"), "encoder counts"),
    ):
        r = cli("--robot", "ur5", "--law", "dcal", *args)
        assert r.returncode != 0 and why in r.stderr, (args, r.stderr)
        assert r.stderr.count("\n") == 1, r.stderr


@pytest.mark.parametrize("robot, law, rate, delay, counts", [
    ("ur5", "dcal", 125.0, False, None), ("ur5", "slotine_li", 500.0, True, 2**16),
    ("panda", "dcal", 1000.0, False, 2**18), ("ur5", "adaptive_pd", 500.0, True, None),
])  # fmt: skip
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_the_compiled_loop_runs_the_sampled_controller_as_the_python_loop(
    robot, law, rate, delay, counts, method
):
    """Both engines, the rule's gains at that rate, 3 kg carried (Panda's friction on):
    the same motion to 1e-10 rad and the same held torques; with an encoder, within two of
    its counts (a reading's rounding at a near tie may go either way by 1e-16, and the
    loop then follows the other count)."""
    from adaptive import native

    if not native.available():
        pytest.skip(native.BUILD_ERROR)
    setup = from_options(robot=robot, law=law, control_rate=rate, control_delay=delay,
                         encoder_counts=counts)  # fmt: skip
    reference = setup.task.quintic() if law != "adaptive_pd" else setup.task.qf
    runs = [simulate(setup.arm, setup.controller, setup.task.q0, reference, setup.task.horizon,
                     payload=3.0, sampling=setup.sampling, engine=engine, method=method)
            for engine in ("python", "compiled")]  # fmt: skip
    assert [r.engine for r in runs] == ["python", "compiled"]
    assert runs[0].completed and runs[1].completed
    if counts is None:
        np.testing.assert_allclose(runs[1].q, runs[0].q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(runs[1].tau_demand, runs[0].tau_demand, rtol=0, atol=1e-8)
    else:
        np.testing.assert_allclose(runs[1].q, runs[0].q, rtol=0, atol=2 * 2 * np.pi / counts)


def test_sampling_is_checked():
    with pytest.raises(SimulationError, match="control rate"):
        Sampling(-5.0)
    with pytest.raises(SimulationError, match="delay"):
        Sampling(100.0, delay="yes")  # type: ignore[arg-type]
    with pytest.raises(PayloadError, match="give its rate too"):
        from_options(robot="ur5", control_delay=True)
