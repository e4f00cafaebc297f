"""The closed loop's shortest cycle (payload.methods.cycle_loop_times): each segment's
shortest duration in turn, from where the one before ended."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from test_cycle import ABOVE, HOME, PICK, PICK_CYCLE, _file, _q

from payload.config.options import ClosedLoopOptions
from payload.cycles.cycle import Cycle, read_cycle, retimed
from payload.cycles.cycle_problem import CycleProblem
from payload.methods.cycle_capacity import cycle_fastest
from payload.methods.cycle_loop import CycleJudge, loop_controller
from payload.methods.cycle_loop_times import cycle_loop_fastest, gains_segment
from payload.methods.fastest import Outcome, fastest_trajectory, search_duration
from payload.methods.verdict import Judge
from payload.problem.task import Task
from robot import Arm

CAP = ClosedLoopOptions().search_cap
"""kg: the default search's cap, onto which a default law projects its estimate."""


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5")


def test_a_one_segment_cycle_is_the_moves_closed_loop_search(ur5, tmp_path):
    """To the bit: the single move's verdict (its Judge) searched on T from the trajectory
    method's shortest with the same law gives the cycle's one segment's shortest."""
    text = _q("a", HOME) + _q("b", ABOVE) + (
        '[[segment]]\nfrom = "a"\nto = "b"\nduration = 1.5\ncarry = true\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    m = 4.0
    found = cycle_loop_fastest(CycleProblem(ur5, cycle), m)
    ((seg, row),) = found.rows
    assert row.status == Outcome.FOUND and found.period == row.duration == seg.duration
    guess = fastest_trajectory(ur5, np.array(HOME), np.array(ABOVE), m)
    law = loop_controller(CycleProblem(ur5, cycle), retimed(seg, guess.duration), CAP)

    def feasible(T):
        return Judge(ur5, law, Task(HOME, ABOVE, T))(m).feasible

    move = search_duration("move", m, feasible, guess.duration, 0.0, None, tolerance=1e-3)
    assert move.duration == row.duration
    assert row.binding.reason.startswith("just faster (")


def test_the_shortest_cycle_runs_as_found_and_each_segment_is_at_its_edge(ur5, tmp_path):
    """The pick cycle at 5 kg: the cycle rewritten with the found durations passes the
    closed loop's verdict along it (the same runs in turn); each timed segment 0.1 % faster
    fails from the state the segments before left; the cycle time is the durations' and
    dwells' sum, and the law's gains are the quickest carrying segment's."""
    cycle = read_cycle(_file(tmp_path, PICK_CYCLE), ur5)
    m = 5.0
    guesses, _ = cycle_fastest(ur5, cycle, m)
    found = cycle_loop_fastest(CycleProblem(ur5, cycle), m, guesses=guesses)
    assert all(f.status == Outcome.FOUND for _, f in found.rows)
    segments = tuple(s for s, _ in found.rows)
    assert found.period == pytest.approx(sum(s.duration + s.dwell for s in segments), rel=1e-12)
    quick = gains_segment(ur5, cycle, guesses)
    assert quick.carry and quick.duration == min(f.duration for s, f in guesses if s.carry)
    law = loop_controller(CycleProblem(ur5, cycle), quick, CAP)
    fast = Cycle(cycle.waypoints, segments, cycle.source)
    judge = CycleJudge(ur5, law, fast)
    verdict = judge(m)
    assert verdict.feasible, verdict.reason
    np.testing.assert_array_equal(verdict.simulation.q, found.motion.q)
    state = None
    for i, seg in enumerate(segments):
        load = m if seg.carry else 0.0
        slower = judge.leg(seg, i == len(segments) - 1)
        faster = judge.leg(retimed(seg, seg.duration * (1 - 1e-3)), i == len(segments) - 1)
        # a pass is (margin, ratio), a failure a _Fail (a named tuple) or words
        assert type(judge.judge(faster, faster.prepared.run(load, state=state))) is not tuple
        run = slower.prepared.run(load, state=state)
        assert type(judge.judge(slower, run)) is tuple
        state = run.state


def test_the_rest_that_cools_the_simulated_cycle(ur5, tmp_path):
    """With a continuous torque on the shoulder below the cycle's RMS, the rest at the last
    waypoint brings its RMS (the simulated cycle, then the rest holding the payload) to the
    continuous torque exactly; above the RMS no rest, below the holding torque no rest
    can."""
    from payload.problem.thermal import rms_torque

    text = _q("home", HOME) + _q("pick", PICK) + (
        '[[segment]]\nfrom = "home"\nto = "pick"\nduration = 1.2\ndwell = 0.2\n'
        '[[segment]]\nto = "home"\nduration = 1.2\ncarry = true\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    m = 3.0
    free = cycle_loop_fastest(CycleProblem(ur5, cycle), m)
    whole, period = free.motion, free.period
    k = int(np.searchsorted(whole.t, period + 1e-12))
    rms = rms_torque(ur5, whole.t[:k], whole.q[:k], whole.tau[:k], m)[1]
    hold = abs(ur5.gravity_torque(np.array(HOME), m)[1])  # resting at home, carrying
    assert hold < rms
    for limit in (1.01 * rms, 0.5 * (hold + rms), 0.99 * hold):
        drives = replace(ur5.drives, continuous=np.where(np.arange(6) == 1, limit, np.inf))
        hot = cycle_loop_fastest(CycleProblem(ur5.with_drives(drives), cycle), m)
        assert hot.period == period  # timed within the peak torques: the same segments
        if limit > rms:
            assert hot.rest == 0.0
            continue
        assert hot.rest_joint == "shoulder_lift_joint"
        if limit < hold:  # resting there cannot cool it
            assert hot.rest == np.inf
            continue
        cooled = rms_torque(ur5, whole.t[:k], whole.q[:k], whole.tau[:k], m, dwell=hot.rest)
        assert hot.rest > 0.0 and cooled[1] == pytest.approx(limit, rel=1e-9)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "payload", "--robot", "ur5", *args],
                          capture_output=True, text=True, timeout=300)  # fmt: skip


def test_the_cli_gives_the_closed_loops_cycle_time(tmp_path):
    path = str(_file(tmp_path, PICK_CYCLE))
    r = _cli("--cycle", path, "--method", "bisection", "--fastest", "--payload", "5", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    rows = data["segments"]
    assert data["status"] == "found" and len(rows) == 4
    assert all(row["method"] == "closed loop (slotine-li)" for row in rows)
    assert data["period"] == pytest.approx(sum(row["duration"] + row["dwell"] for row in rows))
    r = _cli("--cycle", path, "--method", "bisection", "--fastest", "--payload", "50")
    assert r.returncode == 3 and r.stderr.count("\n") == 1
    assert "cannot hold 50 kg" in r.stderr and "no duration does it" in r.stderr
    r = _cli("--cycle", path, "--method", "sweep", "--fastest", "--payload", "5")
    assert r.returncode == 2 and "is a bisection on each segment's duration" in r.stderr
