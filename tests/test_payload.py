"""The maximum payload: bisection against the sweep, the exact trajectory capacity, brackets."""

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import one_link_urdf
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive import QUINTIC_PEAK_ACCELERATION, AdaptivePD, PDGravity
from payload import (
    InfeasibleAtZero,
    SearchError,
    Status,
    Task,
    TaskError,
    Verdict,
    feasibility,
    get_scenario,
    load_scenarios,
    max_payload,
    quintic_capacity,
    search,
)
from robot import Arm, MotorLimits

SCENARIOS = sorted(load_scenarios())


def test_quintic_peak_constant():
    """max |s''| of 10τ³ - 15τ⁴ + 6τ⁵ is 10/√3 = 5.7735..., at τ = (3 - √3)/6."""
    assert QUINTIC_PEAK_ACCELERATION == pytest.approx(5.7735026919, abs=1e-10)
    tau = np.linspace(0, 1, 2_000_001)
    dds = 60 * tau - 180 * tau**2 + 120 * tau**3
    assert np.abs(dds).max() == pytest.approx(10 / math.sqrt(3), rel=1e-11)
    assert tau[np.argmax(dds)] == pytest.approx((3 - math.sqrt(3)) / 6, abs=1e-6)


@pytest.mark.parametrize("dtheta, T", [(1.0, 1.0), (0.5, 0.8), (2.0, 1.5)])
def test_single_link_trajectory_capacity_closed_form(tmp_path, dtheta, T):
    """(U T² / (5.7735 Δθ) - J_link) / ℓ² for a quintic move of one link without gravity."""
    length, mass, inertia, U = 0.5, 2.0, 0.05, 10.0
    arm = Arm.from_urdf(one_link_urdf(tmp_path, length, mass, inertia, effort=U), gravity=0.0)
    J = inertia + mass * (length / 2) ** 2  # link inertia about the joint axis
    expected = (U * T**2 / (QUINTIC_PEAK_ACCELERATION * dtheta) - J) / length**2
    result = quintic_capacity(arm, Task([0.0], [dtheta], T))
    assert result.capacity == pytest.approx(expected, rel=1e-6, abs=1e-9)
    assert result.binding_time == pytest.approx(T * (3 - math.sqrt(3)) / 6, abs=1e-5)
    assert result.lower == 0.0
    # sampled only, the capacity is an upper bound of the exact one (the peak falls between)
    coarse = quintic_capacity(arm, Task([0.0], [dtheta], T), dt=0.01, refine=False)
    assert coarse.capacity >= result.capacity - 1e-12


def test_trajectory_capacity_is_exact_at_samples(paper_arm, rng):
    """At the capacity one sample hits the bound; the torque never exceeds it anywhere."""
    task = get_scenario("fig5").task()
    tc = quintic_capacity(paper_arm, task, refine=False)
    usage = np.abs(tc.tau) / paper_arm.effort_limit
    assert usage.max() == pytest.approx(1.0, abs=1e-12)
    tau_above = tc.kappa + tc.phi * (tc.capacity + 1e-6)
    assert (np.abs(tau_above) / paper_arm.effort_limit).max() > 1.0
    # the affine form equals RNEA at the capacity
    k = rng.integers(len(tc.t))
    np.testing.assert_allclose(
        paper_arm.inverse_dynamics(
            tc.q[k], tc.v[k], task.quintic().sample(tc.t[k : k + 1])[2][0], tc.capacity
        ),
        tc.tau[k],
        rtol=1e-12,
        atol=1e-12,
    )


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1))
def test_the_refinements_bound_is_the_samples_bound(seed):
    """The refinement's one-joint m_hi (payload.methods.trajectory._upper, scalars) is
    _bounds' at the samples to the bit: Φ of either sign, exactly 0 with τ0 inside and outside
    the bounds, and not finite."""
    from payload.methods.trajectory import _bounds, _upper

    rng = np.random.default_rng(seed)
    kappa, lo, hi = rng.normal(size=(3, 64)) * 10.0
    lo, hi = np.minimum(lo, hi) - 1.0, np.maximum(lo, hi) + 1.0
    phi = rng.normal(size=64)
    phi[rng.random(64) < 0.3] = 0.0
    phi[rng.random(64) < 0.05] = np.nan
    want = _bounds(kappa, phi, lo, hi)[1]
    got = np.array([_upper(*x) for x in zip(kappa, phi, lo, hi, strict=True)])
    np.testing.assert_array_equal(got, want)


def test_trajectory_infeasible_without_payload(paper_arm):
    with pytest.raises(InfeasibleAtZero, match="joint1"):
        quintic_capacity(paper_arm, get_scenario("fig7").task())


def test_trajectory_capacity_with_speed_torque_motor(paper_arm):
    task = get_scenario("fig5").task()
    const = quintic_capacity(paper_arm, task)
    slow = quintic_capacity(
        paper_arm, task, motor=MotorLimits.speed_torque([25.0, 9.0], [2.0, 1.0])
    )
    assert slow.capacity < const.capacity


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_bisection_agrees_with_sweep(name):
    sc = get_scenario(name)
    arm, law, task = sc.arm(), sc.controller(), sc.task()
    resolution = 0.05
    try:
        bis = max_payload(arm, law, task, upper=sc.upper, resolution=resolution)
    except InfeasibleAtZero:
        with pytest.raises(InfeasibleAtZero):
            max_payload(arm, law, task, upper=sc.upper, resolution=resolution, method="sweep")
        return
    sweep = max_payload(arm, law, task, upper=sc.upper, resolution=resolution, method="sweep")
    assert abs(bis.max_payload - sweep.max_payload) <= resolution
    assert bis.n_simulations < sweep.n_simulations / 10
    lo, hi = bis.bracket
    assert hi - lo <= resolution and lo == bis.max_payload
    assert bis.monotonic and sweep.monotonic
    # the verdicts behind the bracket
    assert feasibility(arm, law, task, lo).feasible
    assert not feasibility(arm, law, task, hi).feasible


def test_search_result_fields(paper_arm):
    sc = get_scenario("fig5")
    res = max_payload(paper_arm, sc.controller(), sc.task(), upper=sc.upper, resolution=0.01)
    assert res.method == "bisection" and not res.at_least
    halving = 2 + math.ceil(math.log2(sc.upper / 0.01)) + 3  # + 3 verifications
    # Brent's steps on the loop's excess (smooth in m): a third fewer simulations or more
    assert res.n_simulations == len(res.evaluations) <= 2 * halving // 3
    assert res.evaluations[0].payload == 0.0 and res.evaluations[0].feasible
    assert res.evaluations[1].payload == sc.upper and not res.evaluations[1].feasible
    assert "resolution" in res.stop_reason and res.wall_time > 0
    v = res.capacity_verdict
    assert v.feasible and v.payload == res.max_payload and v.margin <= sc.tolerance
    d = res.to_dict()
    assert d["max_payload"] == res.max_payload and len(d["evaluations"]) == res.n_simulations


def test_no_saturation_capacity_respects_the_torque_bound(tmp_path):
    """Korayem's form: at the capacity |τ| <= U over the run; just above it, violated.

    One link holding its payload horizontal against gravity with U = 20 N m: no controller
    can hold more than m* = (U/g - m_l ℓ/2)/ℓ at the goal, and the adaptive transient needs
    some torque on top.
    """
    length, mass, U, g = 0.5, 2.0, 20.0, 9.81
    arm = Arm.from_urdf(one_link_urdf(tmp_path, length, mass, 0.05, effort=U), gravity=g)
    law = AdaptivePD(kp=40.0, kv=10.0, gamma=20.0, eps0=2.0)
    task = Task([0.3], [0.0], 3.0, tolerance=0.01)
    res = max_payload(arm, law, task, upper=10.0, resolution=0.01, saturate=False)
    hold_bound = (U / g - mass * length / 2) / length
    assert 0.5 < res.max_payload <= hold_bound
    at = feasibility(arm, law, task, res.max_payload, saturate=False)
    assert at.feasible and at.torque_ratio <= 1.0
    assert np.all(np.abs(at.simulation.tau) <= U)
    above = feasibility(arm, law, task, res.bracket[1], saturate=False)
    assert not above.feasible and above.torque_ratio > 1.0
    assert "torque demand" in above.reason and "j at t =" in above.reason
    assert np.any(np.abs(above.simulation.tau) > U)
    # the saturated loop is not failed by a torque peak: it carries at least as much
    sat = max_payload(arm, law, task, upper=10.0, resolution=0.01)
    assert sat.max_payload >= res.max_payload


def test_infeasible_at_zero_is_an_error(paper_arm):
    sc = get_scenario("fig7")
    with pytest.raises(InfeasibleAtZero, match="even without payload") as info:
        max_payload(paper_arm, sc.controller(), sc.task())
    assert not info.value.verdict.feasible


def test_feasible_at_upper_is_at_least(paper_arm):
    sc = get_scenario("fig6")
    res = max_payload(paper_arm, sc.controller(), sc.task(), upper=5.0, max_upper=5.0)
    assert res.at_least and res.max_payload == 5.0 and res.n_simulations == 2
    assert res.status == Status.AT_LEAST and res.capacity == 5.0
    assert res.summary().startswith("max payload >= 5 kg")
    assert "upper bound" in res.stop_reason
    sweep = max_payload(
        paper_arm, sc.controller(), sc.task(), upper=1.0, resolution=0.25, method="sweep"
    )
    assert sweep.at_least and sweep.max_payload == 1.0


def test_the_bracket_grows_to_the_same_answer(paper_arm):
    """From upper = 5 kg the bracket doubles (5, 10, 20, 40) and bisection ends where a
    search from upper = 60 kg does, to the resolution."""
    sc = get_scenario("fig6")
    grown = max_payload(paper_arm, sc.controller(), sc.task(), upper=5.0)
    wide = max_payload(paper_arm, sc.controller(), sc.task(), upper=60.0, max_upper=60.0)
    assert grown.status == Status.FOUND and not grown.at_least and grown.upper == 40.0
    assert abs(grown.capacity - wide.capacity) <= 0.01
    capped = max_payload(paper_arm, sc.controller(), sc.task(), upper=5.0, max_upper=30.0)
    assert capped.status == Status.AT_LEAST and capped.capacity == 30.0


def _fake(feasible_set):
    def oracle(m):
        ok = feasible_set(m)
        return Verdict(m, ok, 0.0 if ok else 1.0, None, "ok" if ok else "no", None)

    return oracle


def test_non_monotonic_is_reported():
    """Feasible on [0, 1.5] and [2.5, 4]: each method sees the other side when it verifies."""
    oracle = _fake(lambda m: m <= 1.5 or 2.5 <= m <= 4.0)
    sweep = search(oracle, upper=10.0, resolution=0.1, method="sweep")
    assert sweep.max_payload == pytest.approx(1.5)  # Korayem's answer: the first boundary
    assert not sweep.monotonic and "feasible at 3.7" in sweep.non_monotonic_note
    bis = search(oracle, upper=7.0, resolution=0.1)  # mid 3.5 feasible, then 5.25 not
    assert bis.max_payload == pytest.approx(4.0, abs=0.1)
    assert not bis.monotonic and "infeasible at 1.99" in bis.non_monotonic_note
    assert bis.to_dict()["monotonic"] is False
    # without verification bisection cannot see it: its verdicts are ordered by construction
    blind = search(oracle, upper=7.0, resolution=0.1, verify=0)
    assert blind.monotonic and blind.n_simulations == bis.n_simulations - 3
    # a monotonic oracle
    mono = search(_fake(lambda m: m <= 3.3), upper=10.0, resolution=0.01)
    assert mono.monotonic and abs(mono.max_payload - 3.3) <= 0.01


def test_searches_are_bounded():
    with pytest.raises(SearchError, match="sweep steps exceeds 10000"):
        search(_fake(lambda m: True), upper=1e3, resolution=1e-3, method="sweep")
    with pytest.raises(SearchError, match=r"upper must be in \(0, 100000\] kg, got 1000000000.0"):
        search(_fake(lambda m: True), upper=1e9, resolution=1e-6)
    # bisection: a few doublings and log2(upper / resolution) halvings, never more
    res = search(_fake(lambda m: m <= 123.456), upper=1.0, resolution=1e-6, verify=0)
    assert res.status == Status.FOUND and abs(res.capacity - 123.456) <= 1e-6
    assert res.n_simulations <= 2 + 8 + math.ceil(math.log2(256 / 1e-6))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(method="golden"), "method"),
        (dict(upper=-1.0), "upper"),
        (dict(resolution=0.0), "resolution"),
    ],
)
def test_bad_search_settings(kwargs, match):
    with pytest.raises(SearchError, match=match):
        search(_fake(lambda m: True), **kwargs)


def test_bad_task(paper_arm):
    with pytest.raises(TaskError, match="duration"):
        Task([0, 0], [1, 1], 0.0)
    with pytest.raises(TaskError, match="tolerance"):
        Task([0, 0], [1, 1], 1.0, tolerance=-1)
    with pytest.raises(TaskError, match="3 joint positions"):
        max_payload(paper_arm, PDGravity(1.0, 1.0), Task([0, 0, 0], [1, 1, 1], 1.0))


def test_progress_bar(paper_arm, capsys):
    sc = get_scenario("fig5")
    max_payload(
        paper_arm, sc.controller(), sc.task(), upper=sc.upper, resolution=1.0, progress=True
    )
    err = capsys.readouterr().err
    assert "max payload (bisection)" in err and "kg" in err


def test_speed_torque_motor_in_the_search(paper_arm):
    """Korayem's motors, τ in [-K1 - K2 q̇, K1 - K2 q̇]: the run at the capacity stays inside
    the speed-dependent bound and rides it (not the constant one) while it saturates."""
    sc = get_scenario("fig5")
    motor = MotorLimits.speed_torque([25.0, 9.0], [3.0, 1.0])
    res = max_payload(
        paper_arm, sc.controller(), sc.task(), upper=sc.upper, resolution=0.05, motor=motor
    )
    run = res.capacity_verdict.simulation
    assert run.motor is motor
    assert run.torque_usage.max() <= 1.0 + 1e-9
    riding = run.torque_usage[:, 0] > 1 - 1e-9
    assert riding.any()
    assert np.abs(run.tau[riding, 0]).min() < 25.0 - 1.0  # the bound moved with the speed


def test_feasibility_margin_grows_with_payload(paper_arm):
    sc = get_scenario("fig5")
    margins = [feasibility(paper_arm, sc.controller(), sc.task(), m).margin for m in (0, 10, 20)]
    assert margins[0] < margins[1] < margins[2]
    assert margins[0] < sc.tolerance < margins[2]


def test_capacity_verdict_is_at_the_answer():
    """Verification runs never replace the verdict kept for the answer's simulation."""
    oracle = _fake(lambda m: m <= 1.5 or 2.5 <= m <= 4.0)
    sweep = search(oracle, upper=10.0, resolution=0.1, method="sweep")
    assert sweep.capacity_verdict.payload == sweep.max_payload
    bis = search(oracle, upper=7.0, resolution=0.1)
    assert bis.capacity_verdict.payload == bis.max_payload


def test_sweep_upper_not_a_whole_number_of_steps():
    res = search(_fake(lambda m: m <= 1.0), upper=1.05, resolution=0.1, method="sweep")
    assert res.max_payload == pytest.approx(1.0) and not res.at_least
    res = search(_fake(lambda m: True), upper=1.05, resolution=0.1, method="sweep")
    assert res.max_payload == 1.05 and res.at_least


def test_results_print_as_their_answers_in_a_line():
    """A notebook's cell that ends in a result shows its answer in one short line (the
    arrays' sizes, not their numbers): a simulation, a capacity, a search, a trajectory,
    optimal and map result, an excitation."""
    import adaptive
    from payload import max_payload, optimal_capacity, quintic_capacity
    from payload.config.setup import build
    from payload.cycles.cycle import read_cycle
    from payload.identification import excitation, identify, log_from_arrays
    from payload.maps import workspace_map
    from payload.methods.registry import run
    from payload.problem.motion_file import trajectory_from_arrays

    s = build("fig5")
    capacity = run(s, "bisection")
    shown = {
        "SimulationResult(1501 samples over 1.5 s, payload=3 kg, status='completed'":
            adaptive.simulate(s.arm, s.controller, s.task.q0, s.task.qf, 1.5, payload=3.0),
        f"Capacity(method='bisection', status='found', capacity={capacity.capacity!r}, "
        "binding='tolerance', reason='payload frame 5.00 mm": capacity,
        "SearchResult(max_payload=": max_payload(s.arm, s.controller, s.task),
        "TrajectoryCapacity(capacity=24.7996": quintic_capacity(s.arm, s.task),
        "OptimalCapacity(capacity=": optimal_capacity(s.arm, s.task, knots=10, max_knots=10),
        "MapResult(workspace 3x3, methods=['trajectory'], 9 of 9 cells: ": workspace_map(
            ("trajectory",), grid="3x3", workers=0
        ),
        "Excitation(2 joints, 4 harmonics over 2 s, condition=": excitation(s.arm, 2.0),
    }  # fmt: skip
    ur5 = Arm.from_example_robot_data("ur5")
    t = np.linspace(0.0, 2.0, 1001)
    q, v, a = excitation(ur5, 2.0, payload_guess=1.0).sample(t)
    log = log_from_arrays(ur5, t, q, ur5.torques(q, v, a, 1.0), v, a)
    shown |= {
        "MotionLog(1001 samples of 6 joints over 2 s: t, q, tau, v, a; source='log')": log,
        "Identification(status='identified', mass=1.0000000": identify(ur5, log),
        "GivenMotion(2001 samples of 6 joints over 2 s, source='trajectory')":
            trajectory_from_arrays(ur5, t, q),
        "Cycle(5 waypoints, 6 segments (3 carrying), period 6.3 s, source=": read_cycle(
            Path(__file__).resolve().parents[1] / "docs" / "examples" / "pick_place.toml", ur5),
    }  # fmt: skip
    for start, result in shown.items():
        text = repr(result)
        assert text.startswith(start), text
        assert "\n" not in text and len(text) < 400 and "array(" not in text, text
