"""The inverse question (payload.methods.fastest): the shortest duration of a move for a
payload, in closed form on one link, dual to the capacity on real arms, and from the CLI."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import one_link_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload.methods.fastest import Outcome, fastest_path, fastest_trajectory
from payload.methods.path import path_capacity
from payload.methods.trajectory import quintic_capacity
from payload.problem.task import Task
from robot import Arm, Drives

LENGTH, MASS, IZZ, EFFORT = 0.5, 2.0, 0.05, 10.0
J0 = IZZ + MASS * (LENGTH / 2) ** 2
PEAK_S2 = 10.0 / math.sqrt(3.0)
"""max |s''| of the quintic 10 τ³ - 15 τ⁴ + 6 τ⁵, at τ = (3 ± √3) / 6."""


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    path = one_link_urdf(tmp_path_factory.mktemp("fastest"), LENGTH, MASS, IZZ, EFFORT)
    return Arm.from_urdf(path, "payload", gravity=0.0)


@pytest.mark.parametrize("m, delta", [(0.0, 1.3), (1.5, 1.3), (4.0, -0.7)])
def test_the_shortest_quintic_on_one_link_is_the_closed_form(link, m, delta):
    """Without gravity τ = (J0 + m ℓ²) Δ s''(τ) / T² <= U: T = √((J0 + m ℓ²) |Δ| 10/√3 / U)."""
    found = fastest_trajectory(link, [0.0], [delta], m, limits=False)
    expected = math.sqrt((J0 + m * LENGTH**2) * abs(delta) * PEAK_S2 / EFFORT)
    assert found.status == Outcome.FOUND
    assert found.duration == pytest.approx(expected, rel=1e-9)
    # binding where |s''| peaks: τ = (3 - √3) / 6 or its mirror
    where = found.binding.time / found.duration
    assert min(abs(where - (3 - math.sqrt(3)) / 6), abs(where - (3 + math.sqrt(3)) / 6)) < 1e-3


def test_with_viscous_friction_the_shortest_quintic_is_bisected_to_the_closed_form(link):
    """τ = J Δ s'' / T² + b Δ s' / T <= U per sample is a quadratic in 1 / T: the largest
    root over a dense grid, against the bisection on the trajectory method's verdict."""
    b, m, delta = 0.8, 1.0, 1.3
    arm = link.with_drives(Drives.zero(1).set("viscous", {0: b}, "option"))
    found = fastest_trajectory(arm, [0.0], [delta], m, limits=False)
    tau = np.linspace(0.0, 1.0, 200_001)
    s1 = 30 * tau**2 - 60 * tau**3 + 30 * tau**4
    s2 = 60 * tau - 180 * tau**2 + 120 * tau**3
    j = J0 + m * LENGTH**2
    # |j Δ s2 u² + b Δ s1 u| <= U with u = 1 / T: the positive root of each side's quadratic
    roots = []
    for sign in (1.0, -1.0):
        a2, a1 = sign * j * delta * s2, sign * b * delta * s1
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(a2 > 0, (-a1 + np.sqrt(a1**2 + 4 * a2 * EFFORT)) / (2 * a2), np.inf)
            r = np.where((a2 <= 0) & (a1 > 0), EFFORT / a1, r)
        roots.append(r)
    expected = 1.0 / float(np.min(np.minimum(*roots)))
    assert found.status == Outcome.FOUND
    assert found.duration == pytest.approx(expected, rel=1e-5)


def test_a_payload_the_motors_cannot_hold_has_no_duration(tmp_path):
    heavy = Arm.from_urdf(one_link_urdf(tmp_path, LENGTH, MASS, IZZ, EFFORT), "payload",
                          gravity=9.81)  # fmt: skip
    m = 2 * (EFFORT / 9.81 - MASS * LENGTH / 2) / LENGTH  # twice what it holds at q = 0
    for found in (fastest_trajectory(heavy, [0.0], [0.5], m),
                  fastest_path(heavy, Task([0.0], [0.5], 1.0), m)):  # fmt: skip
        assert found.status == Outcome.INFEASIBLE and found.duration is None
        assert "cannot hold" in found.binding.reason


def _window(m, q0, qf):
    """One link with gravity along the quintic: |J Δ s''/T² + G(q)| <= U per sample, with
    x = 1/T²: x <= (U - sign(A) G) / |A| everywhere and, where |G| > U and A opposes G,
    x >= (|G| - U) / |A|; (shortest, longest) T on a dense grid (inf: none)."""
    tau = np.linspace(0.0, 1.0, 200_001)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    s2 = 60 * tau - 180 * tau**2 + 120 * tau**3
    q = q0 + (qf - q0) * s
    weight = (MASS * LENGTH / 2 + m * LENGTH) * 9.81 * np.cos(q)
    a = (J0 + m * LENGTH**2) * (qf - q0) * s2
    room = EFFORT - np.sign(a) * weight
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(a != 0, np.where(room > 0, np.abs(a) / room, np.inf),
                        np.where(np.abs(weight) > EFFORT, np.inf, 0.0))  # fmt: skip
        most = np.where((np.abs(weight) > EFFORT) & (room > 0) & (a != 0),
                        np.abs(a) / (np.abs(weight) - EFFORT), np.inf)  # fmt: skip
    return math.sqrt(need.max()), math.sqrt(most.min())


def test_a_move_that_needs_speed_to_carry_has_a_longest_duration_too(tmp_path):
    """One link rising through the horizontal while it decelerates, 1.2 kg: held at both
    ends, not at the horizontal at rest (12.26 > 10 N m needed), where the deceleration takes
    part of the weight; so the quintic carries it from 0.850 s (the motor's bound while it
    accelerates) to 2.231 s only (the closed form on a dense grid), and the capacity falls
    as the move slows. Through the horizontal at the quintic's middle (no acceleration)
    nothing takes the weight: no duration (it was 'found', 1e151 s, before)."""
    heavy = Arm.from_urdf(one_link_urdf(tmp_path, LENGTH, MASS, IZZ, EFFORT), "payload",
                          gravity=9.81)  # fmt: skip
    shortest, longest = _window(1.2, -1.6, 0.4)
    assert 0.8 < shortest < longest < 2.3
    found = fastest_trajectory(heavy, [-1.6], [0.4], 1.2, limits=False)
    assert found.status == Outcome.FOUND
    assert found.duration == pytest.approx(shortest, rel=1e-6)
    inside = quintic_capacity(heavy, Task([-1.6], [0.4], 0.5 * (shortest + longest),
                                          limits=False)).capacity  # fmt: skip
    slower = quintic_capacity(heavy, Task([-1.6], [0.4], longest * 1.2, limits=False)).capacity
    assert inside >= 1.2 > slower
    assert _window(1.5, -1.2, 1.2)[0] == math.inf
    none = fastest_trajectory(heavy, [-1.2], [1.2], 1.5, limits=False)
    assert none.status == Outcome.INFEASIBLE and none.duration is None
    assert "no speed along it takes the weight off" in none.binding.reason


_ARMS = {}


def _arm(name):
    if name not in _ARMS:
        arm = Arm.from_example_robot_data(name)
        _ARMS[name] = arm.with_drives(Drives.zero(arm.nv))  # the closed form's case
    return _ARMS[name]


@pytest.mark.slow
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["ur5", "panda", "ur10"]), st.integers(0, 10_000),
       st.floats(0.1, 0.9))  # fmt: skip
def test_the_fastest_duration_and_the_capacity_are_dual(name, seed, share):
    """On random moves (ideal drives: the closed form): the trajectory capacity at the
    shortest duration for m is m, and the
    shortest duration for the capacity at T is T (to 1e-6 relative); for the path method the
    capacity at toppra's shortest duration for m is m within the search's resolution."""
    arm = _arm(name)
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    lo, hi = np.where(np.isfinite(lower), lower, -np.pi), np.where(np.isfinite(upper), upper, np.pi)
    q0 = lo + (hi - lo) * rng.uniform(0.3, 0.7, arm.nv)
    qf = np.clip(q0 + rng.uniform(-0.5, 0.5, arm.nv), lo, hi)
    holding = quintic_capacity(arm, Task(q0, qf, 50.0, limits=False)).capacity
    m = share * holding
    found = fastest_trajectory(arm, q0, qf, m, limits=False)
    assert found.status == Outcome.FOUND
    back = quintic_capacity(arm, Task(q0, qf, found.duration, limits=False)).capacity
    assert back == pytest.approx(m, rel=1e-6, abs=1e-6)
    again = fastest_trajectory(arm, q0, qf, back, limits=False)
    assert again.duration == pytest.approx(found.duration, rel=1e-6)
    path = fastest_path(arm, Task(q0, qf, 1.0, limits=False), m)
    assert path.status == Outcome.FOUND and path.duration <= found.duration * (1 + 1e-6)
    capacity = path_capacity(arm, Task(q0, qf, path.duration * (1 + 1e-6), limits=False),
                             resolution=0.01)  # fmt: skip
    assert capacity.capacity >= m - 0.01 - 1e-9


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "payload", *args], capture_output=True,
                          text=True, timeout=120)  # fmt: skip


def test_the_cli_answers_with_durations():
    r = _cli("--robot", "ur5", "--fastest", "--payload", "8", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["result"]["durations"]
    assert [row["method"] for row in rows] == ["trajectory", "path", "closed loop (slotine-li)"]
    trajectory = Task(np.zeros(6), [0.5, 0.5, 0.5, 0, 0, 0], rows[0]["duration"])
    assert quintic_capacity(_arm("ur5"), trajectory).capacity == pytest.approx(8.0, rel=1e-6)
    assert rows[1]["duration"] < rows[0]["duration"]  # time-optimal beats the quintic
    r = _cli("--robot", "ur5", "--fastest", "--payload", "12", "--method", "trajectory")
    assert r.returncode == 3 and "cannot hold 12 kg" in r.stderr
    for args, words in ((("--payload", "3"), "go together"),
                        (("--fastest",), "go together"),
                        (("--fastest", "--payload", "3", "--method", "optimal"), "not optimal"),
                        (("--fastest", "--payload", "-1"), "payload")):  # fmt: skip
        r = _cli("--robot", "ur5", *args)
        assert r.returncode != 0 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_a_path_whose_light_wrist_fails_toppras_lp_is_still_timed():
    """A UR10 move (the duality property's seed 2052) on which toppra's seidel LP fails on
    the rows of wrist 3, whose torque along the path is a millionth of its bound: solved
    without them and checked against them, the timing exists, beats the quintic's, and the
    path capacity at it is the payload to the search's resolution."""
    from payload.methods.path import path_capacity
    from payload.methods.timing import PathTiming

    arm = _arm("ur10")
    rng = np.random.default_rng(2052)
    lower, upper = arm.position_limits
    lo, hi = np.where(np.isfinite(lower), lower, -np.pi), np.where(np.isfinite(upper), upper, np.pi)
    q0 = lo + (hi - lo) * rng.uniform(0.3, 0.7, arm.nv)
    qf = np.clip(q0 + rng.uniform(-0.5, 0.5, arm.nv), lo, hi)
    m = 0.5 * quintic_capacity(arm, Task(q0, qf, 50.0, limits=False)).capacity
    task = Task(q0, qf, 1.0, limits=False)
    timing = PathTiming(arm, task, None, arm.motor_limits(), 100)
    whole = timing._solver(None, None, m).compute_trajectory(0.0, 0.0)
    assert whole is None  # toppra alone fails here
    assert timing._faint(m).tolist() == [False] * 5 + [True]
    path = fastest_path(arm, task, m)
    assert path.status == Outcome.FOUND
    assert path.duration < fastest_trajectory(arm, q0, qf, m, limits=False).duration
    capacity = path_capacity(arm, Task(q0, qf, path.duration * (1 + 1e-6), limits=False),
                             resolution=0.01)  # fmt: skip
    assert m - 0.01 - 1e-9 <= capacity.capacity <= m + 0.01
