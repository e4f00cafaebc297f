"""Cycles (payload.cycles.cycle): waypoints, joint and straight-line segments, carry and dwell; the
capacity of a cycle as the smallest over its carrying segments."""

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from adaptive import quintic
from payload.config.setup import from_options
from payload.cycles.cycle import CycleError, read_cycle
from payload.methods.cycle_capacity import cycle_capacity
from payload.methods.registry import run
from payload.problem.status import Status
from robot import Arm, Drives

HOME = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]
ABOVE = [0.6, -1.0, 1.2, -1.8, -1.57, 0.0]
PICK = [0.6, -0.9, 1.3, -2.0, -1.57, 0.0]


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5")


def _file(tmp_path, text, name="cycle.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _q(name, q):
    return f'[[waypoint]]\nname = "{name}"\nq = {list(q)}\n'


PICK_CYCLE = (
    _q("home", HOME)
    + _q("above", ABOVE)
    + _q("pick", PICK)
    + """
[[segment]]
from = "home"
to = "above"
duration = 1.2
[[segment]]
to = "pick"
kind = "linear"
duration = 0.6
dwell = 0.3
[[segment]]
to = "above"
kind = "linear"
duration = 0.6
carry = true
[[segment]]
to = "home"
duration = 1.2
carry = true
"""
)


@pytest.mark.parametrize("method", ["trajectory", "path", "static", "optimal"])
def test_a_cycle_of_one_joint_segment_is_todays_task(ur5, tmp_path, method):
    """To the bit, for each method."""
    text = _q("a", HOME) + _q("b", ABOVE) + (
        '[[segment]]\nfrom = "a"\nto = "b"\nduration = 1.5\ncarry = true\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    found = cycle_capacity(ur5, cycle, method)
    today = run(from_options(robot="ur5", q0=HOME, qf=ABOVE, duration=1.5), method)
    assert found.capacity == today.capacity
    assert found.status == today.status


def test_a_linear_segment_keeps_the_payload_frame_on_the_line(ur5, tmp_path):
    """At every sample the payload frame is within 0.1 mm of the straight line at the
    quintic's s(t) and within 0.1 mrad of the slerp (forward kinematics, Pinocchio's own)."""
    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), ur5)
    seg = cycle.segments[1]
    t, q, v, a = seg.samples
    model, data = ur5.model, ur5.model.createData()

    def pose(x):
        pin.framesForwardKinematics(model, data, x)
        return data.oMf[ur5.payload_frame_id].copy()

    p0, p1 = pose(seg.q0), pose(seg.qf)
    turn = pin.log3(p0.rotation.T @ p1.rotation)
    tau = t / t[-1]
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    worst_p = worst_r = 0.0
    for k in range(t.size):
        here = pose(q[k])
        line = p0.translation + s[k] * (p1.translation - p0.translation)
        slerp = p0.rotation @ pin.exp3(s[k] * turn)
        worst_p = max(worst_p, float(np.linalg.norm(here.translation - line)))
        worst_r = max(worst_r, float(np.linalg.norm(pin.log3(slerp.T @ here.rotation))))
    assert worst_p <= 1e-4 and worst_r <= 1e-4, (worst_p, worst_r)
    # at rest at both ends (the spline's end conditions, to its evaluation's rounding)
    assert np.allclose(v[[0, -1]], 0.0, atol=1e-9) and np.allclose(a[[0, -1]], 0.0, atol=1e-7)


def test_the_cycles_capacity_is_the_smallest_carrying_segments(ur5, tmp_path):
    """The smallest over the carrying segments, the binding segment named; the empty ones
    do not limit it; trajectory <= path <= static on every carrying segment."""
    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), ur5)
    found = {m: cycle_capacity(ur5, cycle, m) for m in ("trajectory", "path", "static")}
    for method, result in found.items():
        carried = [c.capacity for s, c in result.rows if s.carry]
        assert result.capacity == min(carried), method
        assert "segment 3" in result.binding.reason or "segment 4" in result.binding.reason
    for k in (2, 3):
        t, p, s = (found[m].rows[k][1].capacity for m in ("trajectory", "path", "static"))
        assert t <= p + 1e-9 <= s + 2e-9
    assert cycle.period == pytest.approx(1.2 + 0.6 + 0.3 + 0.6 + 1.2)


@pytest.mark.slow
def test_the_optimal_program_per_segment(ur5, tmp_path):
    """--method optimal on a cycle: a joint segment's is the single move's optimal program
    (a one-segment cycle's is, to the bit: above); a linear segment's path is fixed, so its
    answer is the path method's (said so); trajectory <= optimal <= static on every carrying
    segment (to the path search's resolution on a line), the cycle's the smallest carrying
    one."""
    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), ur5)
    best = cycle_capacity(ur5, cycle, "optimal")
    path = cycle_capacity(ur5, cycle, "path")
    trajectory = cycle_capacity(ur5, cycle, "trajectory")
    static = cycle_capacity(ur5, cycle, "static")
    assert best.status == Status.FOUND
    assert best.capacity == min(c.capacity for s, c in best.rows if s.carry)
    assert best.rows[3][1].method == "optimal"  # a joint segment's: the move's (above)
    line = best.rows[2][1]
    assert line.capacity == path.rows[2][1].capacity
    assert line.binding.reason.startswith("the line's path is fixed, its best timing")
    for k in (2, 3):
        t, o, st_ = (r.rows[k][1].capacity for r in (trajectory, best, static))
        assert t <= o + 0.01 and o <= st_ + 1e-9


def test_a_cartesian_waypoint_is_solved_by_the_ik(ur5, tmp_path):
    model, data = ur5.model, ur5.model.createData()
    pin.framesForwardKinematics(model, data, np.array(PICK))
    target = data.oMf[ur5.payload_frame_id]
    rpy = pin.rpy.matrixToRpy(target.rotation)
    text = (_q("above", ABOVE) + '[[waypoint]]\nname = "pick"\n'
            f"xyz = {target.translation.tolist()}\nrpy = {rpy.tolist()}\n"
            '[[segment]]\nfrom = "above"\nto = "pick"\nkind = "linear"\nduration = 0.6\n'
            "carry = true\n")  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    pin.framesForwardKinematics(model, data, cycle.waypoints["pick"])
    here = data.oMf[ur5.payload_frame_id]
    assert np.linalg.norm(here.translation - target.translation) < 1e-8
    assert np.linalg.norm(pin.log3(here.rotation.T @ target.rotation)) < 1e-8


BAD = {
    "unknown waypoint": ('[[segment]]\nfrom = "a"\nto = "nowhere"\nduration = 1\ncarry = true\n',
                         "'nowhere' is no waypoint"),
    "no duration": ('[[segment]]\nfrom = "a"\nto = "b"\ncarry = true\n', "needs a duration"),
    "carry not bool": ('[[segment]]\nfrom = "a"\nto = "b"\nduration = 1\ncarry = "yes"\n',
                       "carry must be true or false"),
    "unknown key": ('[[segment]]\nfrom = "a"\nto = "b"\nduration = 1\ncarry = true\nspeed = 2\n',
                    "unknown key 'speed'"),
    "nothing carried": ('[[segment]]\nfrom = "a"\nto = "b"\nduration = 1\n', "no segment carries"),
    "to itself": ('[[segment]]\nfrom = "a"\nto = "a"\nduration = 1\ncarry = true\n',
                  "to itself"),
    "bad kind": ('[[segment]]\nfrom = "a"\nto = "b"\nkind = "arc"\nduration = 1\ncarry = true\n',
                 "kind must be 'joint' or 'linear'"),
    "negative duration": ('[[segment]]\nfrom = "a"\nto = "b"\nduration = -1\ncarry = true\n',
                          "duration must be a number"),
    "an hour's cycle": ('[[segment]]\nfrom = "a"\nto = "b"\nduration = 3000\ncarry = true\n'
                        '[[segment]]\nto = "a"\nduration = 1\ndwell = 600\n',
                        "3601 s of segments and dwells, more than the 600 s"),
    "70 s of lines": (''.join(f'[[segment]]\nfrom = "{x}"\nto = "{y}"\nkind = "linear"\n'
                              'duration = 1\ncarry = true\n'
                              for x, y in [("a", "b"), ("b", "a")] * 35),
                      "need 70070 samples .one per 1 ms., more than the 60000"),
    "via not a list": ('[[segment]]\nfrom = "a"\nto = "b"\nvia = "a"\nduration = 1\n'
                       'carry = true\n', "via must be a list of 1 to 100 waypoint names"),
    "via unknown": ('[[segment]]\nfrom = "a"\nto = "b"\nvia = ["c"]\nduration = 1\n'
                    'carry = true\n', "via 'c' is no waypoint"),
    "via on a line": ('[[segment]]\nfrom = "a"\nto = "b"\nkind = "linear"\nvia = ["a"]\n'
                      'duration = 1\ncarry = true\n', "via is for a joint segment"),
    "via at an end": ('[[segment]]\nfrom = "a"\nto = "b"\nvia = ["a"]\nduration = 1\n'
                      'carry = true\n', "goes from 'a' to 'a' at the same joints"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_cycle_file_is_one_line_naming_what(ur5, tmp_path, case):
    text, words = BAD[case]
    path = _file(tmp_path, _q("a", HOME) + _q("b", ABOVE) + text)
    with pytest.raises(CycleError, match=words) as caught:
        read_cycle(path, ur5)
    assert "\n" not in str(caught.value)


def test_a_waypoint_needs_q_or_xyz_and_a_line_must_stay_reachable(ur5, tmp_path):
    with pytest.raises(CycleError, match=r"needs q \(joints\) or xyz"):
        read_cycle(_file(tmp_path, '[[waypoint]]\nname = "a"\nq = [0,0,0,0,0,0]\n'
                                   "xyz = [0.3, 0, 0.3]\n"), ur5)  # fmt: skip
    with pytest.raises(CycleError, match="the IK finds no configuration"):
        read_cycle(_file(tmp_path, _q("a", HOME) + '[[waypoint]]\nname = "far"\n'
                         "xyz = [3.0, 0.0, 0.5]\n[[segment]]\nfrom = \"a\"\nto = \"far\"\n"
                         "duration = 1\ncarry = true\n"), ur5)  # fmt: skip


def test_the_cli_runs_a_cycle_and_refuses_a_move_with_it(tmp_path):
    path = _file(tmp_path, PICK_CYCLE)

    def cli(*args):
        command = [sys.executable, "-m", "payload", "--robot", "ur5", "--cycle", str(path)]
        return subprocess.run([*command, *args], capture_output=True, text=True, timeout=120)

    r = cli("--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["result"]["method"] == "trajectory" and len(data["result"]["segments"]) == 4
    assert data["period"] == pytest.approx(3.9)
    r = cli()
    assert "cycle capacity" in r.stdout and "segment 3" in r.stdout
    for args, words in ((("--q0=0,0,0,0,0,0",), "--q0 is for a single move"),
                        (("--method", "all"), "a cycle's capacity is by")):  # fmt: skip
        r = cli(*args)
        assert r.returncode != 0 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr


_ALPHABET = '[]=."\n abcdefghijklmnopqrstuvwxyz0123456789-,'


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.one_of(st.binary(max_size=400), st.text(alphabet=_ALPHABET, max_size=400)))
def test_any_bytes_as_a_cycle_file_give_a_cycle_or_one_error(ur5, tmp_path, data):
    raw = data.encode() if isinstance(data, str) else data
    path = tmp_path / "fuzz.toml"
    path.write_bytes(raw)
    try:
        read_cycle(path, ur5)
    except CycleError as exc:
        assert "\n" not in str(exc)


def test_the_shortest_cycle_is_dual_to_the_cycles_capacity(ur5, tmp_path):
    """--fastest on a cycle: each segment's shortest duration at the payload (the carrying
    ones), and the cycle rewritten with those durations carries that payload: exactly on a
    joint segment, to the sampling on a linear one (its IK samples fall elsewhere along the
    line at another duration)."""
    from payload.methods.cycle_capacity import cycle_fastest

    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), ur5)
    rows, period = cycle_fastest(ur5, cycle, 8.0)
    assert period == pytest.approx(sum(f.duration + s.dwell for s, f in rows))
    durations = [f.duration for _, f in rows]
    text = PICK_CYCLE
    for old, new in zip(("1.2", "0.6", "0.6", "1.2"), durations, strict=True):
        text = text.replace(f"duration = {old}\n", f"duration = {new!r}\nX", 1)
    fast = read_cycle(_file(tmp_path, text.replace("\nX", "\n"), "fast.toml"), ur5)
    found = cycle_capacity(ur5, fast, "trajectory")
    carried = {s.index: c.capacity for s, c in found.rows if s.carry}
    assert carried[3] == pytest.approx(8.0, rel=1e-6)  # joint: exact
    assert carried[2] == pytest.approx(8.0, rel=2e-3)  # linear: to its samples
    r = subprocess.run([sys.executable, "-m", "payload", "--robot", "ur5", "--cycle",
                        str(_file(tmp_path, PICK_CYCLE)), "--fastest", "--payload", "8"],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0 and f"shortest cycle {period:.4f} s" in r.stdout, r.stderr


@pytest.mark.slow
def test_fastest_segments_take_their_shortest_and_the_others_keep_the_files(ur5, tmp_path):
    """A segment's duration "fastest": with --payload M the cycle time is that segment's
    shortest duration carrying M (the trajectory method's, the same as timing the move alone)
    plus the file's other durations and the dwells; the capacity question refuses such a
    cycle, and a given duration too short for M is the cycle's infeasibility, said."""
    from payload.methods.fastest import fastest_trajectory

    text = _q("home", HOME) + _q("above", ABOVE) + _q("pick", PICK) + (
        '[[segment]]\nfrom = "home"\nto = "above"\nduration = 1.2\n'
        '[[segment]]\nto = "pick"\nduration = "fastest"\ndwell = 0.3\n'
        '[[segment]]\nto = "home"\nduration = "fastest"\ncarry = true\ndwell = 0.2\n'
    )  # fmt: skip
    path = _file(tmp_path, text)
    cycle = read_cycle(path, ur5)
    assert [s.fastest for s in cycle.segments] == [False, True, True]
    assert np.isnan(cycle.period)
    motor = ur5.motor_limits()
    down = fastest_trajectory(ur5, np.array(ABOVE), np.array(PICK), 0.0, motor, True)
    back = fastest_trajectory(ur5, np.array(PICK), np.array(HOME), 8.0, motor, True)
    expected = 1.2 + down.duration + 0.3 + back.duration + 0.2
    base = [sys.executable, "-m", "payload", "--robot", "ur5", "--cycle", str(path)]
    r = subprocess.run([*base, "--payload", "8", "--json"], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["period"] == pytest.approx(expected, rel=1e-12)
    assert [row["duration"] for row in data["segments"]] == pytest.approx(
        [1.2, down.duration, back.duration], rel=1e-12
    )
    # --fastest: every segment at its shortest, the first one too (shorter than the file's)
    r = subprocess.run([*base, "--payload", "8", "--fastest", "--json"], capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    first = fastest_trajectory(ur5, np.array(HOME), np.array(ABOVE), 0.0, motor, True).duration
    assert json.loads(r.stdout)["period"] == pytest.approx(expected - 1.2 + first, rel=1e-12)
    assert first < 1.2
    # the capacity question has no answer for such a cycle: one line, exit 2
    r = subprocess.run(base, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'duration is "fastest"' in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1
    # a given duration that cannot carry the payload: infeasible, exit 3, the segment named
    slow = text.replace("duration = 1.2\n", "duration = 1.2\ncarry = true\n")
    r = subprocess.run([sys.executable, "-m", "payload", "--robot", "ur5", "--cycle",
                        str(_file(tmp_path, slow, "slow.toml")), "--payload", "60"],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 3 and "the file's duration 1.2 s does not carry 60 kg" in r.stderr
    with pytest.raises(CycleError, match='duration must be a number of s or "fastest"'):
        read_cycle(_file(tmp_path, text.replace('"fastest"', '"quick"', 1), "bad.toml"), ur5)


@pytest.mark.slow
def test_the_path_methods_cycle_times_are_toppras_and_never_slower(ur5, tmp_path):
    """--fastest --method path on a cycle: each segment's geometric path timed optimally
    (toppra; a joint segment's the same answer as timing the move alone, a linear one's
    through its IK points), never slower than the trajectory method's quintic timing of the
    same path, the cycle time their sum with the dwells."""
    from payload.methods.cycle_capacity import cycle_fastest
    from payload.methods.fastest import fastest_path
    from payload.problem.task import Task

    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), ur5)
    quintic, quintic_period = cycle_fastest(ur5, cycle, 8.0)
    rows, period = cycle_fastest(ur5, cycle, 8.0, method="path")
    assert period == pytest.approx(sum(f.duration + s.dwell for s, f in rows), rel=1e-12)
    for (seg, path), (_, traj) in zip(rows, quintic, strict=True):
        assert path.status == "found" and path.duration <= traj.duration * (1 + 1e-9)
        if seg.kind == "joint":
            m = 8.0 if seg.carry else 0.0
            alone = fastest_path(ur5, Task(seg.q0, seg.qf, seg.duration), m)
            assert path.duration == alone.duration
    assert period < quintic_period
    r = subprocess.run([sys.executable, "-m", "payload", "--robot", "ur5", "--cycle",
                        str(_file(tmp_path, PICK_CYCLE)), "--fastest", "--payload", "8",
                        "--method", "path", "--json"],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["period"] == pytest.approx(period, rel=1e-9)


def _cycle_rms(arm, cycle, payload, rest=0.0):
    """Each joint's RMS torque over the repeated cycle, written out here: the motors' torque
    (RNEA with the payload where it is carried, friction) on each segment's own samples
    (the quintic on 1 ms for a joint segment) by the trapezoidal rule, each dwell at rest
    (the holding torque), and ``rest`` s more at the last waypoint."""
    energy, span = np.zeros(arm.nv), 0.0
    for seg in cycle.segments:
        m = payload if seg.carry else 0.0
        if seg.samples is None:
            t = np.linspace(0.0, seg.duration, round(seg.duration / 1e-3) + 1)
            x, T, dq = t / seg.duration, seg.duration, seg.qf - seg.q0
            s, ds, dds = 10 * x**3 - 15 * x**4 + 6 * x**5, 30 * x**2 * (1 - x) ** 2, 60 * x * (
                1 - x) * (1 - 2 * x)  # fmt: skip
            q, v, a = seg.q0 + np.outer(s, dq), np.outer(ds / T, dq), np.outer(dds / T**2, dq)
        else:
            t, q, v, a = seg.samples
        tau = arm.motor_torques(q, v, a, m)
        energy += np.trapezoid(tau**2, t, axis=0)
        hold = arm.gravity_torque(q[-1], m)
        energy += seg.dwell * hold**2
        span += t[-1] - t[0] + seg.dwell
    last = cycle.segments[-1]
    energy += rest * arm.gravity_torque(last.qf, payload if last.carry else 0.0) ** 2
    return np.sqrt(energy / (span + rest))


def test_the_heat_of_a_whole_cycle_bounds_its_capacity(tmp_path):
    """With continuous torques, the cycle's trajectory capacity is where the RMS over the
    whole repeated cycle (every segment, carrying or not, and every dwell) meets the
    binding joint's continuous torque: exact against the torques summed here. A segment's
    heat alone is not the cycle's: the same segments judged each as its own repeated cycle
    give another number. The path method says it does not judge a cycle's heat."""
    plain = from_options(robot="ur5")
    cont = [40.0, 40.0, 30.0, 5.0, 5.0, 5.0]
    setup = from_options(robot="ur5", continuous_torque=cont)
    arm = setup.arm
    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), arm)
    peak = cycle_capacity(plain.arm, cycle, "trajectory")
    hot = cycle_capacity(arm, cycle, "trajectory")
    assert hot.status == "found" and hot.capacity < peak.capacity
    assert hot.binding.kind == "thermal" and hot.binding.time is None
    assert "over the cycle (3.9 s, repeated)" in hot.binding.reason
    rms = _cycle_rms(arm, cycle, hot.capacity)
    j = arm.joint_names.index(hot.binding.joint)
    assert abs(rms[j] - cont[j]) <= 1e-9 * cont[j], (rms, cont)
    assert np.all(rms <= np.asarray(cont) * (1 + 1e-9))
    assert np.any(_cycle_rms(arm, cycle, hot.capacity + 1e-3) > cont)
    from payload.methods.cycle_capacity import segment_capacity

    alone = segment_capacity(arm, cycle.segments[3], "trajectory", arm.motor_limits(), True, 0.01)
    assert alone.binding.kind == "thermal" and alone.capacity < hot.capacity - 0.03
    with pytest.raises(Exception, match="judged over the whole cycle by the trajectory"):
        cycle_capacity(arm, cycle, "path")
    # continuous torques so low the arm cannot even hold itself through the cycle
    cold = from_options(robot="ur5", continuous_torque=[1.0] * 6).arm
    none = cycle_capacity(cold, cycle, "trajectory")
    assert none.status == "infeasible_at_zero" and "for any payload" in none.binding.reason


def test_the_shortest_cycle_rests_to_cool_and_says_when_it_cannot(tmp_path):
    """--fastest on a cycle with continuous torques: the fastest segments (peak torques) and
    then the rest at the last waypoint that brings the RMS torques within the continuous
    ones; at it the binding joint's RMS over the cycle (summed here) is its continuous
    torque. A joint whose holding torque there is above its continuous torque cannot be
    cooled by resting: the CLI says so and exits 3."""
    import dataclasses

    from payload.methods.cycle_capacity import cycle_cooling, cycle_fastest, peak_only

    cont = [40.0, 90.0, 60.0, 10.0, 10.0, 10.0]  # UR5 holds 8 kg at home with 80 N m (j2)
    arm = from_options(robot="ur5", continuous_torque=cont).arm
    path = _file(tmp_path, PICK_CYCLE)
    cycle = read_cycle(path, arm)
    rows, period = cycle_fastest(peak_only(arm), cycle, 8.0)
    rest, joint = cycle_cooling(arm, rows, 8.0)
    assert joint == "shoulder_pan_joint" and rest > 0.1
    segments = []
    for seg, found in rows:  # the cycle at its shortest durations, the lines' samples scaled
        if seg.samples is None:
            segments.append(dataclasses.replace(seg, duration=found.duration))
        else:
            t, q, v, a = seg.samples
            k = t[-1] / found.duration
            segments.append(dataclasses.replace(seg, duration=found.duration,
                                                samples=(t / k, q, v * k, a * k * k)))  # fmt: skip
    fast = dataclasses.replace(cycle, segments=tuple(segments))
    rms = _cycle_rms(arm, fast, 8.0, rest)
    assert abs(rms[0] - 40.0) <= 1e-9 * 40.0 and np.all(rms <= np.asarray(cont) * (1 + 1e-9))
    assert _cycle_rms(arm, fast, 8.0)[0] > 40.0 * 1.05  # without the rest: too hot
    base = [sys.executable, "-m", "payload", "--robot", "ur5", "--cycle", str(path),
            "--fastest", "--payload", "8", "--continuous-torque"]  # fmt: skip
    r = subprocess.run([*base, ",".join(map(str, cont))], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert f"with the heat {period + rest:.4f} s (a rest of {rest:.4f} s at home" in r.stdout
    hot = [40.0, 75.0, 60.0, 10.0, 10.0, 10.0]
    r = subprocess.run([*base, ",".join(map(str, hot)), "--json"], capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    data = json.loads(r.stdout)
    assert r.returncode == 3 and data["status"] == "infeasible"
    assert data["heat"]["joint"] == "shoulder_lift_joint" and data["heat"]["period"] is None


@pytest.mark.slow
def test_the_cycle_time_map_is_the_shortest_cycle_per_payload(ur5, tmp_path):
    """max-payload map cycle-time: each cell the cycle's shortest time carrying its payload
    by its method (cycle_fastest's, to the bit), the path's never slower than the
    trajectory's; a payload no duration carries is infeasible with the segment named; the
    cycle travels in the definition (the file removed before the cells run)."""
    from payload.maps import run_map
    from payload.maps.kinds import define_cycle_time
    from payload.methods.cycle_capacity import cycle_fastest

    path = _file(tmp_path, PICK_CYCLE)
    definition = define_cycle_time(cycle=str(path), payloads="0,8,40", robot="ur5")
    path.unlink()  # the cells need no file
    frame = run_map(definition, workers=0, progress=False).frame.set_index(["payload", "method"])
    cycle = read_cycle(_file(tmp_path, PICK_CYCLE, "again.toml"), ur5)
    for m in (0.0, 8.0):
        for method in ("trajectory", "path"):
            _, period = cycle_fastest(ur5, cycle, m, method=method)
            assert frame.loc[(m, method), "status"] == "found"
            assert frame.loc[(m, method), "duration"] == period
        assert frame.loc[(m, "path"), "duration"] <= frame.loc[(m, "trajectory"), "duration"]
    heavy = frame.loc[(40.0, "trajectory")]
    assert heavy["status"] == "infeasible" and np.isnan(heavy["duration"])
    assert heavy["binding_reason"].startswith("segment 3: pick -> above (linear)")
    r = subprocess.run([sys.executable, "-m", "payload", "map", "duration", "--robot", "ur5",
                        "--cycle", str(tmp_path / "again.toml"), "--workers", "0"],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 2 and "--cycle is an option of cycle-time maps, not of duration" in (
        r.stderr
    )


@pytest.mark.slow
def test_the_path_methods_shortest_cycle_carries_its_payload(ur5, tmp_path):
    """Duality for the path method: a cycle rewritten with the path method's shortest
    durations for half its capacity m carries m, to the search's resolution. Its empty
    segment is judged by the path method too (by the quintic it would be infeasible at a
    time-optimal duration, and the cycle with it). Joint segments: a linear one is sampled
    anew at another duration, and its path with it."""
    from payload.methods.cycle_capacity import cycle_fastest

    text = _q("home", HOME) + _q("pick", PICK) + (
        '[[segment]]\nfrom = "home"\nto = "pick"\nduration = 1.5\n'
        '[[segment]]\nto = "home"\nduration = 1.5\ncarry = true\n'
    )  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    m = 0.5 * cycle_capacity(ur5, cycle, "path").capacity
    rows, _ = cycle_fastest(ur5, cycle, m, method="path")
    for _, f in rows:
        text = text.replace("duration = 1.5\n", f"duration = {f.duration!r}\nX", 1)
    fast = read_cycle(_file(tmp_path, text.replace("\nX", "\n"), "fast.toml"), ur5)
    found = cycle_capacity(ur5, fast, "path")
    assert found.status == "found", found.binding
    assert found.capacity == pytest.approx(m, abs=0.011)
    empty = found.rows[0]
    assert not empty[0].carry and empty[1].method == "path" and empty[1].status == "found"
    quintic = cycle_capacity(ur5, fast, "trajectory")  # the quintic cannot move that fast
    assert quintic.status == "infeasible_at_zero"


def _random_cycle(arm, rng, durations=None):
    """Three joint waypoints from the middle of the ranges; a -> b carrying, b -> c empty,
    c -> a carrying (durations 2 s unless given)."""
    from payload.cycles.cycle import cycle_from_data

    lower, upper = arm.position_limits
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    points = [lo + (hi - lo) * rng.uniform(0.35, 0.65, arm.nv) for _ in range(3)]
    durations = [2.0, 2.0, 2.0] if durations is None else durations
    data = {
        "waypoint": [{"name": n, "q": p.tolist()} for n, p in zip("abc", points, strict=True)],
        "segment": [
            {"from": "a", "to": "b", "duration": durations[0], "carry": True},
            {"to": "c", "duration": durations[1], "dwell": 0.2},
            {"to": "a", "duration": durations[2], "carry": True},
        ],
    }
    return data, cycle_from_data(data, arm, "random")


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["ur5", "panda", "ur10"]), st.integers(0, 10_000), st.floats(0.2, 0.9))
def test_the_fastest_cycle_and_its_capacity_are_dual(name, seed, share):
    """Random joint cycles on three arms (ideal drives): the trajectory capacity of
    the fastest cycle for m (m below what the cycle carries in 2 s a segment) is m (1e-6
    relative), bound by a carrying segment, and the fastest cycle for that capacity is the
    same cycle. (From the other side it need not hold: a quintic's capacity need not fall as
    T grows, tests/test_fastest.py, so the fastest cycle for the capacity at T can be
    shorter than T.)"""
    from payload.cycles.cycle import cycle_from_data
    from payload.methods.cycle_capacity import cycle_fastest
    from payload.methods.fastest import Outcome

    arm = Arm.from_example_robot_data(name)
    arm = arm.with_drives(Drives.zero(arm.nv))  # the closed form's case (Panda's URDF damps)
    rng = np.random.default_rng(seed)
    data, cycle = _random_cycle(arm, rng)
    at_two = cycle_capacity(arm, cycle, "trajectory", limits=False)  # every segment in 2 s
    assume(at_two.status == Status.FOUND and at_two.capacity > 0.05)
    m = share * at_two.capacity  # carried in 2 s: each segment has a shortest duration
    rows, period = cycle_fastest(arm, cycle, m, limits=False)
    assert period is not None and all(f.status == Outcome.FOUND for _, f in rows)
    shortest = [f.duration * (1 + 1e-9) for _, f in rows]  # just inside each boundary
    data["segment"] = [{**s, "duration": d} for s, d in zip(data["segment"], shortest,
                                                             strict=True)]  # fmt: skip
    fastest = cycle_from_data(data, arm, "fastest")
    found = cycle_capacity(arm, fastest, "trajectory", limits=False)
    assert found.status == Status.FOUND
    assert found.capacity == pytest.approx(m, rel=1e-6)
    assert found.binding.reason.startswith(("segment 1", "segment 3"))
    again, _ = cycle_fastest(arm, fastest, found.capacity, limits=False)
    for (seg, f), (_, g) in zip(rows, again, strict=True):
        if seg.carry:
            assert g.duration == pytest.approx(f.duration, rel=1e-6)


def test_the_cycles_motion_at_its_capacity_touches_a_bound_and_rests_in_its_dwells(ur5, tmp_path):
    """The pick cycle at its trajectory capacity, end to end: as long as the cycle, at rest
    through each dwell, within the motors everywhere and at a bound (to 1e-6 of the stall
    torque) on the binding segment; --out writes it as result.json and cycle.png, the JSON
    the same as --json's."""
    from payload.cli import main
    from payload.cycles.motion import cycle_motion

    path = _file(tmp_path, PICK_CYCLE)
    cycle = read_cycle(path, ur5)
    found = cycle_capacity(ur5, cycle, "trajectory")
    motion = cycle_motion(found.rows, found.capacity)
    assert motion.t[-1] == pytest.approx(cycle.period, abs=1e-12)
    assert np.all(np.diff(motion.t) >= 0)  # a waypoint twice: the torque jumps at a pick
    _, end, seg = motion.spans[1]  # the linear descent, then 0.3 s at rest at the pick
    resting = (motion.t > end) & (motion.t < end + seg.dwell)
    assert resting.any() and np.all(motion.v[resting] == 0.0)
    use = np.abs(motion.tau) / ur5.effort_limit
    assert use.max() <= 1.0 + 1e-6
    index = int(found.binding.reason.split(":")[0].split()[-1]) - 1  # "segment 4: ..."
    b0, b1, _ = motion.spans[index]
    inside = (motion.t >= b0) & (motion.t <= b1)
    assert use[inside].max() == pytest.approx(1.0, abs=1e-6)
    args = ["--robot", "ur5", "--cycle", str(path)]
    assert main([*args, "--out", str(tmp_path / "set")]) == 0
    assert (tmp_path / "set" / "cycle.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (tmp_path / "set" / "motion.html").read_text()  # the cycle recorded (meshcat)
    assert "meshcat" in html.lower() and len(html) > 100_000
    written = json.loads((tmp_path / "set" / "result.json").read_text())
    assert main([*args, "--json"]) == 0
    assert written["result"]["capacity"] == found.capacity
    assert written["period"] == cycle.period


FOLD = _q("a", HOME) + _q("b", [0.0, -1.2, 3.0, -1.9, -1.57, 0.0]) + (
    '[[segment]]\nfrom = "a"\nto = "b"\nduration = 1.5\ncarry = true\n')  # fmt: skip


def test_a_cycle_that_folds_the_arm_into_itself_is_refused_naming_the_links(ur5, tmp_path):
    """The elbow folding to 3 rad brings the upper arm onto the wrist: refused, naming the
    links and the time; at that configuration Pinocchio's own collision check of the pair
    agrees, at the segment's start it does not touch. The pick cycle does not collide; an
    SRDF allowing the pair moves the refusal on to another pair or lets the cycle through."""
    import re

    path = _file(tmp_path, FOLD)
    with pytest.raises(CycleError, match=r"upper_arm_link touches wrist_1_link") as err:
        read_cycle(path, ur5)
    message = str(err.value)
    assert "\n" not in message and "at t = 1.132 s" in message
    q = np.array([float(x) for x in re.search(r"q = \[([^\]]*)\]", message).group(1).split(",")])
    geometry = pin.buildGeomFromUrdfString(ur5.model, ur5.urdf_xml, pin.GeometryType.COLLISION,
                                           package_dirs=list(ur5.package_dirs))  # fmt: skip
    names = [g.name for g in geometry.geometryObjects]
    pair = pin.CollisionPair(names.index("upper_arm_link_0"), names.index("wrist_1_link_0"))
    geometry.addCollisionPair(pair)
    data = geometry.createData()
    for config, touching in ((q, True), (np.array(HOME), False)):
        pin.computeCollisions(ur5.model, ur5.model.createData(), geometry, data, config, False)
        assert data.collisionResults[0].isCollision() == touching
    assert read_cycle(path, ur5, collisions=False).segments[0].name.startswith("1")
    read_cycle(_file(tmp_path, PICK_CYCLE, "pick.toml"), ur5)  # checked, no contact
    srdf = tmp_path / "allow.srdf"
    srdf.write_text('<robot name="ur5"><disable_collisions link1="upper_arm_link" '
                    'link2="wrist_1_link" reason="test"/></robot>')  # fmt: skip
    try:
        read_cycle(path, ur5, collisions=srdf)
    except CycleError as again:
        assert "touches" in str(again) and "upper_arm_link touches wrist_1_link" not in str(again)


def test_the_cli_says_a_collision_in_one_line_and_can_skip_the_check(tmp_path, capsys):
    from payload.cli.single import main

    path = _file(tmp_path, FOLD)
    assert main(["--robot", "ur5", "--cycle", str(path)]) != 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "collides with itself" in err
    assert main(["--robot", "ur5", "--cycle", str(path), "--no-collision-check"]) == 0
    assert "cycle capacity" in capsys.readouterr().out
    assert main(["--robot", "ur5", "--no-collision-check"]) != 0
    assert "are for a cycle" in capsys.readouterr().err


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["ur5", "panda", "ur10"]), st.integers(0, 10_000), st.floats(0.2, 0.9))
def test_the_path_methods_fastest_cycle_and_its_capacity_are_dual(name, seed, share):
    """The path method's side of the duality, over random joint cycles on three arms (ideal
    drives): the cycle rewritten with its shortest durations for m (toppra's, each segment
    on the path method's grid) has the path capacity m, to the search's resolution, bound by
    a carrying segment; the fastest cycle for that capacity is the same cycle, to toppra's
    own discretisation of the search's resolution."""
    from payload.cycles.cycle import cycle_from_data
    from payload.methods.cycle_capacity import cycle_fastest
    from payload.methods.fastest import Outcome

    arm = Arm.from_example_robot_data(name)
    arm = arm.with_drives(Drives.zero(arm.nv))
    data, cycle = _random_cycle(arm, np.random.default_rng(seed))
    at_two = cycle_capacity(arm, cycle, "path", limits=False)
    assume(at_two.status == Status.FOUND and at_two.capacity > 0.05)
    m = share * at_two.capacity
    rows, period = cycle_fastest(arm, cycle, m, limits=False, method="path")
    assert period is not None and all(f.status == Outcome.FOUND for _, f in rows)
    shortest = [f.duration * (1 + 1e-9) for _, f in rows]
    data["segment"] = [{**s, "duration": d} for s, d in zip(data["segment"], shortest,
                                                             strict=True)]  # fmt: skip
    fastest = cycle_from_data(data, arm, "fastest")
    found = cycle_capacity(arm, fastest, "path", limits=False)
    assert found.status == Status.FOUND
    assert m - 0.01 - 1e-9 <= found.capacity <= m + 0.01 + 1e-9
    assert found.binding.reason.startswith(("segment 1", "segment 3"))
    again, _ = cycle_fastest(arm, fastest, found.capacity, limits=False, method="path")
    for (seg, f), (_, g) in zip(rows, again, strict=True):
        if seg.carry:  # the capacity within 0.01 kg of m: the time within that payload's
            assert g.duration == pytest.approx(f.duration, rel=0.02)


def test_a_via_segment_passes_its_waypoints_without_stopping(ur5, tmp_path):
    """``via = [...]``: a C² joint path through the waypoints, at rest only at its ends; its
    samples' velocity and acceleration are the derivatives of its positions; a via point on
    the straight line makes it the joint segment's quintic, the same trajectory capacity at
    the same samples; trajectory <= path <= static, and the optimal method says at least the
    path's (the program through via points is not built)."""
    from payload.methods.trajectory import trajectory_capacity

    mid = [0.3, -1.4, 1.4, -1.6, -1.57, 0.2]
    text = _q("a", HOME) + _q("b", ABOVE) + _q("m", mid) + (
        '[[segment]]\nfrom = "a"\nto = "b"\nvia = ["m"]\nduration = 1.5\ncarry = true\n'
        '[[segment]]\nto = "a"\nduration = 1.2\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    seg = cycle.segments[0]
    assert seg.kind == "via" and seg.name == "1: a -> b (via m)"
    t, q, v, a = seg.samples
    speed = np.abs(v).max()
    assert np.linalg.norm(q - np.array(mid), axis=1).min() <= speed * 1e-3  # within a sample
    assert np.abs(v[len(t) // 2]).max() > 0.1 * speed  # it does not stop on the way
    assert np.allclose(v[[0, -1]], 0.0) and np.allclose(a[[0, -1]], 0.0)
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[1:-1], v[1:-1], atol=1e-5 * speed)
    np.testing.assert_allclose(np.gradient(v, t, axis=0)[1:-1], a[1:-1],
                               atol=2e-3 * np.abs(a).max())  # fmt: skip
    found = {m: cycle_capacity(ur5, cycle, m) for m in ("trajectory", "path", "static")}
    tr, pa, st_ = (found[m].capacity for m in ("trajectory", "path", "static"))
    assert tr <= pa + 1e-9 <= st_ + 2e-9
    # a via point on the straight line: the quintic itself
    line = (np.array(HOME) + np.array(ABOVE)) / 2
    text = (
        _q("a", HOME)
        + _q("b", ABOVE)
        + _q("m", line.tolist())
        + ('[[segment]]\nfrom = "a"\nto = "b"\nvia = ["m"]\nduration = 1.5\ncarry = true\n')
    )
    straight = read_cycle(_file(tmp_path, text, "straight.toml"), ur5).segments[0]
    t, q, v, a = straight.samples
    qq, vv, aa = quintic(HOME, ABOVE, 1.5).sample(t)
    for got, want in ((q, qq), (v, vv), (a, aa)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert trajectory_capacity(ur5, t, q, v, a).capacity == pytest.approx(
        trajectory_capacity(ur5, t, qq, vv, aa).capacity, rel=1e-12
    )


@pytest.mark.parametrize("method", ["trajectory", "bisection"])
def test_a_cycle_time_question_refuses_an_out_set(tmp_path, capsys, method):
    """``--out`` writes a cycle capacity's set: with ``--fastest``/``--payload`` (the cycle
    time, by the trajectory method or the closed loop) it is refused in one line, exit 2,
    before anything runs."""
    from payload.cli.single import main

    path = _file(tmp_path, PICK_CYCLE)
    args = ["--robot", "ur5", "--cycle", str(path), "--method", method, "--fastest",
            "--payload", "1", "--out", str(tmp_path / "set")]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out writes a cycle's capacity set" in err
    assert not (tmp_path / "set").exists()
