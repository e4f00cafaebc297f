"""The closed loop's shortest cycle (``--cycle F --method bisection --fastest --payload M``;
API: :func:`cycle_loop_fastest`): each segment's shortest duration in the closed loop, in
the cycle's order, each from where the one before ended at its own shortest (the arm's
state and the law's estimate carried on, as :mod:`payload.methods.cycle_loop` runs a
cycle). A segment's shortest duration is the search on T of the move's ``--fastest``
(:func:`payload.methods.fastest.search_duration`: bracketed from the trajectory method's
shortest by doubling and halving, bisected to 1e-3 relative) on the segment's verdict:
the payload frame within the tolerance of its end over its dwell, no joint limit broken,
within the motors. The segments not timed keep the file's durations and must pass as they
are. One law for the whole cycle: the problem's controller, else the setup's rule for the
quickest carrying segment at its trajectory shortest (the most demanding one).

With the drives' continuous torques the segments are timed within the peak torques; the
simulated cycle's RMS then gives the rest at its last waypoint that cools it
(:func:`payload.problem.thermal.cooling_rest`), as the trajectory method's shortest cycle does."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from adaptive.registry import kind_of
from adaptive.simulate import SimulationResult
from robot import Arm, MotorLimits

from ..config.options import ClosedLoopOptions
from ..cycles.cycle import Cycle, Segment, retimed
from ..cycles.cycle_problem import CycleProblem
from ..problem.capacity import Binding, BindingKind
from .cycle_capacity import cycle_fastest, peak_only
from .cycle_loop import CycleJudge, _Fail, joined, loop_controller
from .fastest import Fastest, Outcome, search_duration
from .verdict import holding_usage

LONGEST = 8.0
"""The longest duration a segment's search tries, as a multiple of its first guess (a
closed-loop run grows with T; a law that fails at 8 x the trajectory method's shortest is
reported ``not_found``, not searched to an hour)."""
TOLERANCE_T = 1e-3
"""The shortest duration's relative resolution (the move's closed-loop ``--fastest``'s)."""


@dataclass(frozen=True)
class LoopTimes:
    """The closed loop's shortest cycle: a row per segment run (``(segment, Fastest)``,
    up to the first that fails), the cycle time (s; None where a segment fails), the
    simulated cycle at those durations, and with continuous torques the rest (s) at the
    last waypoint that cools it and the joint that sets it (``inf``: resting cannot)."""

    rows: tuple[tuple[Segment, Fastest], ...]
    period: float | None
    motion: SimulationResult | None = None
    rest: float = 0.0
    rest_joint: str | None = None


def gains_segment(arm: Arm, cycle: Cycle, guesses: list) -> Segment:
    """The carrying segment with the shortest trajectory-method duration (``guesses``:
    :func:`cycle_fastest`'s rows), retimed to it: the one the law's gain rule is made for."""
    timed = [(f.duration, i) for i, (s, f) in enumerate(guesses)
             if s.carry and f.duration is not None]  # fmt: skip
    if not timed:
        timed = [(f.duration, i) for i, (_, f) in enumerate(guesses) if f.duration is not None]
    if not timed:
        return cycle.segments[0]
    duration, i = min(timed)
    return retimed(cycle.segments[i], duration)


def cycle_loop_fastest(problem: CycleProblem, payload: float,
                       options: ClosedLoopOptions | None = None, *, every: bool = True,
                       guesses: list | None = None) -> LoopTimes:  # fmt: skip
    """Each segment's shortest duration in the closed loop along ``problem``'s cycle
    carrying ``payload`` kg where it carries (``every`` False: only the ``"fastest"`` ones;
    the others at the file's), and the cycle time (the module). ``guesses``: the trajectory
    method's rows (:func:`cycle_fastest`), where the caller has them."""
    options = options if options is not None else ClosedLoopOptions()
    arm, cycle, motor = problem.arm, problem.cycle, problem.motors
    m = float(payload)
    if guesses is None:
        guesses, _ = cycle_fastest(arm, cycle, m, motor=motor, limits=problem.limits,
                                   every=every)  # fmt: skip
    timed = [every or s.fastest for s in cycle.segments]
    first = Cycle(cycle.waypoints, tuple(
        retimed(s, f.duration) if t and f.duration is not None else retimed(s, s.duration)
        for s, f, t in zip(cycle.segments, [f for _, f in guesses], timed, strict=True)
    ), cycle.source)  # fmt: skip
    controller = loop_controller(problem, gains_segment(arm, first, guesses), options.search_cap)
    judge = CycleJudge.of(problem, controller, options, cycle=first,
                          arm=peak_only(arm) if arm.drives.has_thermal else arm)  # fmt: skip
    kind = kind_of(controller)
    law = kind.flag if kind is not None else type(controller).__name__
    rows: list[tuple[Segment, Fastest]] = []
    runs: list[SimulationResult] = []
    state = None
    for i, seg in enumerate(first.segments):
        start = time.perf_counter()
        load = m if seg.carry else 0.0
        unheld = _unheld(judge, seg, m)
        if unheld is not None:
            rows.append((seg, Fastest(f"closed loop ({law})", load, Outcome.INFEASIBLE, None,
                                      unheld, time.perf_counter() - start)))  # fmt: skip
            return LoopTimes(tuple(rows), None)
        last = i == len(first.segments) - 1
        if timed[i]:
            found, run = _shortest(judge, seg, last, load, state, law, start)
        else:
            found, run = _as_given(judge, seg, last, load, state, law, start)
        rows.append((retimed(seg, found.duration) if run is not None else seg, found))
        if run is None:
            return LoopTimes(tuple(rows), None)
        runs.append(run)
        state = run.state
    final = Cycle(cycle.waypoints, tuple(s for s, _ in rows), cycle.source)
    whole = joined(runs, final)
    rest, joint = _cooling(arm, final, runs, m)
    return LoopTimes(tuple(rows), final.period, whole, rest, joint)


def loop_times_by_rule(arm: Arm, cycle: Cycle, payload: float, rule: Callable, *,
                       motor: MotorLimits | None = None, limits: bool = True,
                       every: bool = True) -> tuple[LoopTimes, Segment, Any]:  # fmt: skip
    """:func:`cycle_loop_fastest` with the law a setup's rule makes for the quickest carrying
    segment (:func:`gains_segment` of the trajectory method's shortest durations):
    ``rule(segment) -> setup``, the :class:`~payload.config.setup.Setup` of that segment's
    task (its problem's law, reference, sampling and criterion are the cycle's, its options
    the closed loop's); the times, that segment and its setup (the CLI's and the cycle-time
    map's)."""
    guesses, _ = cycle_fastest(arm, cycle, payload, motor=motor, limits=limits, every=every)
    seg = gains_segment(arm, cycle, guesses)
    setup = rule(seg)
    found = cycle_loop_fastest(CycleProblem.along(setup.problem, cycle), payload,
                               setup.options_for(ClosedLoopOptions), every=every,
                               guesses=guesses)  # fmt: skip
    return found, seg, setup


def _unheld(judge: CycleJudge, seg: Segment, m: float) -> Binding | None:
    """Why the motors cannot hold what ``seg`` carries at rest at its ends (no duration
    helps), or None."""
    if not seg.carry:
        return None
    ends = [(f"segment {seg.name}'s {end}", *judge.arm.gravity_terms(q))
            for end, q in (("start", seg.q0), ("end", seg.qf))]  # fmt: skip
    _, unheld = holding_usage(judge.arm, judge.motor, ends, m)
    if unheld is None:
        return None
    return Binding(unheld[1], None, unheld[0] + ": no duration does it", BindingKind.HOLDING)


def _passes(found: object) -> bool:
    return not isinstance(found, str | _Fail)


def _why(found: object) -> tuple[str, BindingKind, str | None]:
    if isinstance(found, _Fail):
        return found.why, found.kind, found.joint
    return str(found), BindingKind.OTHER, None


def _shortest(judge: CycleJudge, seg: Segment, last: bool, load: float, state, law: str,
              start: float) -> tuple[Fastest, SimulationResult | None]:  # fmt: skip
    """``seg``'s shortest duration from ``state`` and its run there."""
    tried: dict[float, SimulationResult] = {}
    below: dict = {}
    calls = [0]

    def feasible(duration: float) -> bool:
        calls[0] += 1
        leg = judge.leg(retimed(seg, duration), last)
        run = leg.prepared.run(load, state=state)
        found = judge.judge(leg, run)
        if _passes(found):
            tried[duration] = run
            return True
        if duration > below.get("t", -1.0):
            below.update(t=duration, why=_why(found))
        return False

    def why() -> Binding:
        if not below:
            return Binding(None, None, "the closed loop's verdict")
        words, kind, joint = below["why"]
        return Binding(joint, None, f"just faster ({below['t']:.4g} s): {words}", kind)

    found = search_duration(f"closed loop ({law})", load, feasible, seg.duration, start, why,
                            lambda: calls[0], tolerance=TOLERANCE_T,
                            longest=LONGEST * seg.duration)  # fmt: skip
    if found.status != Outcome.FOUND:
        words, kind, joint = below["why"]
        return dataclasses.replace(found, binding=Binding(
            joint, None, f"{found.binding.reason} (at {below['t']:.4g} s: {words})", kind,
        )), None  # fmt: skip
    return found, tried[found.duration]


def _as_given(judge: CycleJudge, seg: Segment, last: bool, load: float, state, law: str,
              start: float) -> tuple[Fastest, SimulationResult | None]:  # fmt: skip
    """``seg`` at the file's duration from ``state``: that duration where it passes."""
    leg = judge.leg(seg, last)
    run = leg.prepared.run(load, state=state)
    found = judge.judge(leg, run)
    method = f"closed loop ({law})"
    if _passes(found):
        return Fastest(method, load, Outcome.FOUND, seg.duration,
                       Binding(None, None, "the file's duration"), time.perf_counter() - start,
                       1), run  # fmt: skip
    words, kind, joint = _why(found)
    return Fastest(method, load, Outcome.INFEASIBLE, None,
                   Binding(joint, None, f"the file's duration {seg.duration:g} s fails: {words}",
                           kind), time.perf_counter() - start, 1), None  # fmt: skip


def _cooling(arm: Arm, cycle: Cycle, runs: list, m: float) -> tuple[float, str | None]:
    """The rest at the cycle's end that cools the simulated cycle (0 without continuous
    torques): each run over its segment and dwell (the last one's hold left out)."""
    if not arm.drives.has_thermal:
        return 0.0, None
    from ..problem.thermal import Piece, cooling_rest

    parts = []
    for seg, run in zip(cycle.segments, runs, strict=True):
        k = int(np.searchsorted(run.t, seg.duration + seg.dwell + 1e-12))
        tau = run.tau[:k]
        parts.append(Piece(run.t[:k], run.q[:k], tau, np.zeros_like(tau), 0.0, seg.carry))
    rest, joint = cooling_rest(arm, parts, m)
    return (rest if rest > 0.0 or math.isinf(rest) else 0.0), joint


__all__ = ["LONGEST", "LoopTimes", "cycle_loop_fastest", "gains_segment"]
