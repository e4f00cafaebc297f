"""The closed loop along a whole cycle (payload.methods.cycle_loop): each segment starting
where the one before ended (the arm's state and the law's estimate), the payload in the
plant only where the segments carry it."""

import json
import subprocess
import sys

import numpy as np
import pytest
from test_cycle import ABOVE, HOME, PICK, PICK_CYCLE, _file, _q

from adaptive import AdaptivePD, native
from adaptive.simulate import prepare
from adaptive.trajectory import SetPoint
from payload.config.options import ClosedLoopOptions
from payload.config.setup import from_options
from payload.cycles.cycle import read_cycle
from payload.cycles.cycle_problem import CycleProblem
from payload.methods.cycle_capacity import cycle_capacity
from payload.methods.cycle_loop import CycleJudge, cycle_loop_capacity, loop_controller
from payload.methods.registry import run
from payload.problem.status import Status
from payload.problem.task import HOLD
from robot import Arm

CAP = ClosedLoopOptions().search_cap
"""kg: the default search's cap, onto which a default law projects its estimate."""

ENGINES = ["python"] + (["compiled"] if native.available() else [])


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5")


@pytest.mark.parametrize("engine", ENGINES)
def test_a_run_continues_from_where_another_ended(ur5, engine):
    """Two seconds in one run, or one and then one more from the first's state (q, q̇ and
    the estimate), to rounding: a set point and a time-invariant law, RK4's fixed grid."""
    law = AdaptivePD(np.full(6, 400.0), np.full(6, 40.0), 2.0, 1.0)
    goal = SetPoint(np.array(ABOVE))
    ready = {T: prepare(ur5, law, HOME, goal, T, engine=engine, method="rk4", substeps=2)
             for T in (1.0, 2.0)}  # fmt: skip
    whole = ready[2.0].run(3.0)
    half = ready[1.0].run(3.0)
    rest = ready[1.0].run(3.0, state=half.state)
    assert whole.theta_hat is not None and abs(whole.theta_hat[-1]) > 1e-3  # it learnt
    np.testing.assert_allclose(rest.q[-1], whole.q[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rest.theta_hat[-1], whole.theta_hat[-1], rtol=0, atol=1e-12)
    assert np.abs(rest.q[0] - half.q[-1]).max() == 0.0
    with pytest.raises(Exception, match="state must be 13 finite numbers"):
        ready[1.0].run(3.0, state=half.state[:-1])


def test_a_one_segment_cycle_in_the_closed_loop_is_the_single_move(ur5, tmp_path):
    """To the bit: the same law and gains, reference, bracket and verdicts."""
    text = _q("a", HOME) + _q("b", ABOVE) + (
        '[[segment]]\nfrom = "a"\nto = "b"\nduration = 1.5\ncarry = true\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    setup = from_options(robot="ur5", q0=HOME, qf=ABOVE, duration=1.5)
    today = run(setup, "bisection")
    found = cycle_loop_capacity(
        CycleProblem.along(setup.problem, cycle), setup.options_for(ClosedLoopOptions)
    )
    assert today.status == Status.FOUND and found.status == Status.FOUND
    assert found.capacity == today.capacity
    assert found.search.n_simulations == today.evaluations
    # the gains the cycle's default takes are the setup's rule for its one segment
    mine = loop_controller(CycleProblem(ur5, cycle), cycle.segments[0], CAP)
    assert type(mine) is type(setup.controller)
    for name in ("k", "lam", "gamma", "bounds"):
        np.testing.assert_array_equal(getattr(mine, name), getattr(setup.controller, name))


def test_the_payload_is_in_the_plant_only_where_a_segment_carries_it(ur5, tmp_path):
    """At rest at the end of a dwell the motors hold the plant's load: G(q, 0) after an
    empty segment, G(q, m) after a carrying one (equilibrium, whatever the law believes);
    each segment starts where the one before ended, the estimate with it."""
    text = _q("home", HOME) + _q("above", ABOVE) + _q("pick", PICK) + (
        '[[segment]]\nfrom = "home"\nto = "above"\nduration = 1.2\ndwell = 0.5\n'
        '[[segment]]\nto = "pick"\nduration = 1.2\ncarry = true\ndwell = 0.5\n'
        '[[segment]]\nto = "above"\nduration = 1.2\ndwell = 0.5\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    m = 5.0
    verdict = CycleJudge(ur5, loop_controller(CycleProblem(ur5, cycle), cycle.segments[1], CAP),
                         cycle)(m)  # fmt: skip
    assert verdict.feasible, verdict.reason
    run_at = verdict.simulation
    assert run_at.t[-1] == pytest.approx(3 * 1.2 + 2 * 0.5 + max(0.5, HOLD), abs=1e-9)
    assert np.abs(np.diff(run_at.q, axis=0)).max() < 0.01  # no jump anywhere
    for end, load in ((1.7, 0.0), (3.4, m), (run_at.t[-1], 0.0)):
        k = int(np.searchsorted(run_at.t, end - 1e-9))
        q, tau = run_at.q[k], run_at.tau[k]
        effect = np.abs(ur5.gravity_torque(q, m) - ur5.gravity_torque(q, 0.0)).max()
        assert np.abs(run_at.v[k]).max() < 1e-3
        assert np.abs(tau - ur5.gravity_torque(q, load)).max() < 0.02 * effect, end
    theta = run_at.theta_hat
    assert abs(theta[int(np.searchsorted(run_at.t, 1.7 - 1e-9))]) < 1e-6  # nothing to learn
    place = int(np.searchsorted(run_at.t, 3.4 - 1e-9))
    assert theta[place] == pytest.approx(m, rel=0.05)  # learnt while carrying
    assert abs(theta[place + 1] - theta[place]) < 0.01 * m  # carried into the next segment


def test_the_cli_runs_the_closed_loop_along_a_cycle(tmp_path):
    path = _file(tmp_path, PICK_CYCLE)
    out = tmp_path / "set"
    r = subprocess.run([sys.executable, "-m", "payload", "--robot", "ur5", "--cycle", str(path),
                        "--method", "bisection", "--json", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    res = data["result"]
    assert res["method"] == "bisection" and res["status"] == "found"
    assert [s["segment"][:2] for s in res["segments"]] == ["1:", "2:", "3:", "4:"]
    assert data["controller"]["law"] == "slotine_li" and data["gains_for"].startswith("3:")
    empty = [s for s in res["segments"] if not s["carry"]]
    assert all(abs(s["estimate"]) < 1e-6 for s in empty)  # nothing to learn before the pick
    assert res["segments"][-1]["estimate"] > 0.5 * res["capacity"]
    assert 0.5 < res["capacity"] / cycle_trajectory(path) < 1.1
    assert (out / "cycle.png").stat().st_size > 10_000
    assert "meshcat" in (out / "motion.html").read_text()[:100_000].lower()  # the recording
    assert json.loads((out / "result.json").read_text())["result"] == res


def cycle_trajectory(path):
    arm = Arm.from_example_robot_data("ur5")
    return cycle_capacity(arm, read_cycle(path, arm), "trajectory").capacity


def test_the_heat_over_the_simulated_cycle_binds_the_closed_loop(ur5, tmp_path):
    """The RMS torque of the whole simulated cycle (its dwells included) against the
    continuous torques: just above it is feasible, just below it is not, naming the joint
    (the continuous torque changes no dynamics: the same runs)."""
    from dataclasses import replace

    from payload.problem.capacity import BindingKind
    from payload.problem.thermal import rms_torque

    text = _q("home", HOME) + _q("pick", PICK) + (
        '[[segment]]\nfrom = "home"\nto = "pick"\nduration = 1.2\ndwell = 0.5\n'
        '[[segment]]\nto = "home"\nduration = 1.2\ncarry = true\ndwell = 0.2\n')  # fmt: skip
    cycle = read_cycle(_file(tmp_path, text), ur5)
    law = loop_controller(CycleProblem(ur5, cycle), cycle.segments[1], CAP)
    cool = CycleJudge(ur5, law, cycle)(4.0)
    assert cool.feasible
    run_at = cool.simulation
    k = int(np.searchsorted(run_at.t, cycle.period + 1e-12))  # one period: 3.1 s
    assert run_at.t[k - 1] == pytest.approx(3.1) and run_at.t[-1] > 3.1 + 0.05
    rms = rms_torque(ur5, run_at.t[:k], run_at.q[:k], run_at.tau[:k], 4.0)
    for scale, feasible in ((1.001, True), (0.999, False)):
        drives = replace(ur5.drives, continuous=np.where(np.arange(6) == 1, scale * rms[1], np.inf))
        verdict = CycleJudge(ur5.with_drives(drives), law, cycle)(4.0)
        assert verdict.feasible == feasible, verdict.reason
        if not feasible:
            assert verdict.kind == BindingKind.THERMAL and verdict.joint == "shoulder_lift_joint"
