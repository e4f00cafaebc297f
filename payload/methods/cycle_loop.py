"""The closed loop along a whole cycle (``--cycle F --method bisection``; API:
:func:`cycle_loop_capacity`): the law follows each segment in turn, the plant carries the
payload on the carrying segments and nothing on the others, and each segment starts where the
one before ended: the arm's position and velocity and the law's own state (its payload
estimate, learnt while carrying, still held after the place until the law unlearns it).

A segment's run lasts its duration and its dwell (the last one's at least the task's hold);
the payload frame must be within the tolerance of the segment's end over [T, T + dwell] (at T
where there is no dwell), the motors must hold what a carrying segment carries at rest at
both its ends, no joint may leave its range or exceed its speed, and with the drives'
continuous torques the RMS torque over the whole cycle (repeated) must be within them. The
capacity is the largest payload for which every segment passes, found by the closed loop's
search (:func:`payload.methods.search.search`), the binding segment named.

What a law follows: a tracking law each segment's own motion (a joint segment's quintic, a
linear one's IK samples), the paper's set-point law a step to each segment's end."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from adaptive import ControlLaw, Trajectory, quintic
from adaptive.kernels import payload_positions
from adaptive.simulate import Prepared, SimulationResult, prepare
from robot import Arm, MotorLimits

from ..config.options import ClosedLoopOptions
from ..cycles.cycle import Cycle, Segment
from ..cycles.cycle_problem import CycleProblem
from ..exceptions import InfeasibleAtZero, PayloadError
from ..problem.capacity import Binding, BindingKind
from ..problem.limits import first_violation
from ..problem.settings import RESOLUTION
from ..problem.status import Status
from ..problem.task import HOLD, TOLERANCE, ReferenceKind
from .cycle_capacity import CycleCapacity, cycle_capacity
from .search import search
from .verdict import Verdict, excess, holding_usage

LOOP_METHODS = ("bisection", "sweep")


class _Fail(NamedTuple):
    """Why a segment fails: what binds, the joint it names (or None), the words, and its
    ratio to its bound (the search's excess; None for a joint limit, which has none)."""

    kind: BindingKind
    joint: str | None
    why: str
    ratio: float | None = None


@dataclass(frozen=True, eq=False)
class _Leg:
    """One segment as the loop runs it: the segment, its prepared simulation, how long it
    runs (its duration and dwell) and where its end puts the payload frame."""

    segment: Segment
    prepared: Prepared
    horizon: float
    target: np.ndarray


def segment_reference(seg: Segment, kind: ReferenceKind) -> object:
    """What a law of reference ``kind`` follows on ``seg``: the step to its end, or its own
    motion (the quintic; a linear segment's samples)."""
    if kind == ReferenceKind.STEP:
        return seg.qf
    if kind != ReferenceKind.QUINTIC:
        raise PayloadError(
            f"along a cycle a law follows each segment's motion (quintic) or a step to its "
            f"end (step); the {kind.value} reference is for a single move"
        )
    if seg.kind == "joint":
        return quintic(seg.q0, seg.qf, seg.duration)
    return Trajectory.from_arrays(*seg.samples)  # type: ignore[misc]


class CycleJudge:
    """The verdict on one payload along the whole cycle (a :class:`Verdict`, its reason
    naming the segment), with each segment's simulation prepared once for every payload
    of a search."""

    @classmethod
    def of(cls, problem: CycleProblem, controller: ControlLaw, options: ClosedLoopOptions, *,
           arm: Arm | None = None, cycle: Cycle | None = None) -> CycleJudge:  # fmt: skip
        """The judge of ``problem``'s cycle (or ``cycle``: the problem's retimed) under
        ``controller``, with the closed loop's ``options`` (saturation, engine), on the
        problem's arm (or ``arm``: the arm within its peak torques alone)."""
        return cls(arm if arm is not None else problem.arm, controller,
                   cycle if cycle is not None else problem.cycle, options.saturate,
                   motor=problem.motors, reference=problem.reference, limits=problem.limits,
                   hold=problem.hold, tolerance=problem.tolerance, engine=options.engine,
                   sampling=problem.sampling)  # fmt: skip

    def __init__(self, arm: Arm, controller: ControlLaw, cycle: Cycle, saturate: bool = True, *,
                 motor: MotorLimits | None = None, reference: object = None,
                 limits: bool = True, hold: float = HOLD, tolerance: float = TOLERANCE,
                 **simulate_options: object) -> None:  # fmt: skip
        from .references import default_kind

        if cycle.fastest:
            raise PayloadError(
                f'segment {cycle.fastest[0].name}\'s duration is "fastest": the closed loop '
                "runs a cycle of given durations"
            )
        self.arm, self.cycle, self.saturate, self.limits = arm, cycle, saturate, limits
        self.tolerance, self.hold, self.controller = tolerance, hold, controller
        self.motor = motor if motor is not None else arm.motor_limits()
        self.kind = default_kind(controller) if reference is None else ReferenceKind.of(reference)
        self.simulate_options = simulate_options
        last = len(cycle.segments) - 1
        self.legs = tuple(self.leg(seg, i == last) for i, seg in enumerate(cycle.segments))
        # G(q, m) = G0(q) + Φ_g(q) m where a carrying segment starts and ends, for holding
        self.ends = [(f"segment {seg.name}'s {end}", *arm.gravity_terms(q))
                     for seg in cycle.segments if seg.carry
                     for end, q in (("start", seg.q0), ("end", seg.qf))]  # fmt: skip

    def leg(self, seg: Segment, last: bool = False) -> _Leg:
        """``seg``'s simulation prepared: its duration and dwell (the last segment's dwell at
        least the hold)."""
        horizon = seg.duration + (max(seg.dwell, self.hold) if last else seg.dwell)
        ready = prepare(self.arm, self.controller, seg.q0, segment_reference(seg, self.kind),
                        horizon, saturate=self.saturate, motor=self.motor,
                        **self.simulate_options)  # type: ignore[arg-type]  # fmt: skip
        return _Leg(seg, ready, horizon, self.arm.payload_position(seg.qf))

    def __call__(self, payload: float) -> Verdict:
        m = float(payload)
        held, unheld = holding_usage(self.arm, self.motor, self.ends, m)
        if unheld:
            return Verdict(m, False, math.inf, None, unheld[0], None, excess(held),
                           BindingKind.HOLDING, unheld[1])  # fmt: skip
        runs: list[SimulationResult] = []
        state, margin, worst = None, 0.0, held
        for leg in self.legs:
            seg = leg.segment
            run = leg.prepared.run(m if seg.carry else 0.0, state=state)
            runs.append(run)
            found = self.judge(leg, run)
            if isinstance(found, str | _Fail):  # undecided, or a reason it fails
                return self._fails(m, runs, found, worst)
            margin, worst = max(margin, found[0]), max(worst, found[1])
            state = run.state
        whole = joined(runs, self.cycle)
        heat, hot = self._heat(whole, m)
        worst = max(worst, heat)
        if hot:
            return Verdict(m, False, margin, None, hot[1], whole, excess(worst),
                           BindingKind.THERMAL, hot[0])  # fmt: skip
        return Verdict(m, True, margin, None, "ok", whole, excess(worst))

    def judge(self, leg: _Leg, run: SimulationResult):
        """``(margin, worst ratio)`` of a segment that passes, else why it fails (a
        :class:`_Fail`; words alone where the run stopped undecided)."""
        seg, arm = leg.segment, self.arm
        where = f"segment {seg.name}: "
        window = run.t >= min(seg.duration, run.t[-1]) - 1e-12  # the grid may end dt/2 short
        broken = first_violation(arm, run.t, run.q, run.v) if self.limits else None
        if broken:
            return _Fail(broken.kind, broken.joint, where + broken.text)
        if not run.completed or not window.any():
            return where + (run.message or str(run.status))
        positions = payload_positions(arm, run.q[window], compiled=run.engine == "compiled")
        margin = float(np.max(np.linalg.norm(positions - leg.target, axis=1)))
        ratio = 0.0
        if not self.saturate:
            usage = self.motor.usage(run.tau, run.v)
            ratio = float(np.max(usage))
            if ratio > 1.0:
                k, i = np.unravel_index(np.argmax(usage), usage.shape)
                name = arm.joint_names[i]
                return _Fail(BindingKind.MOTOR, name, where + (
                    f"torque demand {ratio:.3f} x the motor capacity ({name} at t = "
                    f"{run.t[k]:.3f} s of the segment)"), ratio)  # fmt: skip
        if margin > self.tolerance:
            return _Fail(BindingKind.TOLERANCE, None, where + (
                f"payload frame {margin * 1e3:.2f} mm from {seg.end} after T "
                f"(tolerance {self.tolerance * 1e3:g} mm)"), margin / self.tolerance)  # fmt: skip
        return margin, max(margin / self.tolerance, ratio)

    def _fails(self, m: float, runs: list, found, worst: float) -> Verdict:
        if isinstance(found, str):  # the run stopped before any verdict: inconclusive
            return Verdict(m, False, math.inf, None, found, runs[-1])
        kind, joint, why, ratio = found
        if ratio is None:  # a joint limit broken: no excess, no motion kept
            return Verdict(m, False, math.inf, None, why, None, None, kind, joint)
        return Verdict(m, False, math.inf, None, why, joined(runs, self.cycle),
                       excess(max(worst, ratio)), kind, joint)  # fmt: skip

    def _heat(self, whole: SimulationResult, payload: float):
        """The largest RMS over continuous torque over one cycle (its runs end to end, the
        dwells simulated, the last segment's hold beyond its dwell left out), and (the
        joint, why) it is too hot, or None."""
        arm = self.arm
        if not np.any(np.isfinite(arm.drives.continuous)):
            return 0.0, None
        from ..problem.thermal import hottest, rms_torque

        k = int(np.searchsorted(whole.t, self.cycle.period + 1e-12))  # not the last hold
        rms = rms_torque(arm, whole.t[:k], whole.q[:k], whole.tau[:k], payload)
        ratio, i = hottest(arm, rms)
        if ratio <= 1.0 + 1e-9:
            return ratio, None
        name = arm.joint_names[i]
        return ratio, (name, (
            f"joint {name}'s RMS torque over the {self.cycle.period:g} s cycle, {rms[i]:.4g} "
            f"N m, exceeds its continuous torque {arm.drives.continuous[i]:.4g} N m"))  # fmt: skip


def joined(runs: list[SimulationResult], cycle: Cycle) -> SimulationResult:
    """The segments' runs end to end as one run from the cycle's start (each segment's first
    sample, the one before's last, dropped), its reference the segments' references so
    joined; ``payload`` the cycle's carried mass where some segment carries it."""
    if len(runs) == 1:
        return runs[0]
    parts: dict[str, list] = {k: [] for k in ("t", "q", "v", "tau", "tau_demand", "theta", "z")}
    refs: list = [[], [], []]
    start = 0.0
    for k, run in enumerate(runs):
        keep = slice(0 if k == 0 else 1, None)
        t = run.t[keep]
        parts["t"].append(t + start)
        for name in ("q", "v", "tau", "tau_demand"):
            parts[name].append(getattr(run, name)[keep])
        if run.theta_hat is not None:
            parts["theta"].append(run.theta_hat[keep])
        if run.z is not None:
            parts["z"].append(run.z[keep])
        for r, x in zip(refs, run.reference.sample(t), strict=True):
            r.append(x)
        start += float(run.t[-1])
    t = np.concatenate(parts["t"])
    reference = Trajectory.from_arrays(t, *(np.concatenate(r) for r in refs))
    carried = [r.payload for r in runs if r.payload > 0.0]
    last = runs[-1]
    return dataclasses.replace(
        last, t=t, q=np.concatenate(parts["q"]), v=np.concatenate(parts["v"]),
        tau=np.concatenate(parts["tau"]), tau_demand=np.concatenate(parts["tau_demand"]),
        theta_hat=np.concatenate(parts["theta"]) if len(parts["theta"]) == len(runs) else None,
        z=np.concatenate(parts["z"]) if len(parts["z"]) == len(runs) else None,
        payload=carried[0] if carried else 0.0, reference=reference,
        nfev=sum(r.nfev for r in runs), nsteps=sum(r.nsteps for r in runs),
        wall_time=sum(r.wall_time for r in runs),
    )  # fmt: skip


def loop_controller(problem: CycleProblem, seg: Segment, cap: float) -> ControlLaw:
    """The problem's controller, else the default law of an arm other than the paper's (a
    tracking law, :func:`payload.config.specs.default_law`) with its gain rule for ``seg``'s
    quintic (the segment that binds the cycle's trajectory capacity), its estimate projected
    onto [0, ``cap``] kg."""
    if problem.controller is not None:
        return problem.controller
    from adaptive.bandwidth import tracking_gains
    from adaptive.laws import Estimate
    from adaptive.registry import law_kind

    from ..config.specs import default_law

    rule = tracking_gains(problem.arm, quintic(seg.q0, seg.qf, seg.duration), seg.duration,
                          period=problem.period)  # fmt: skip
    return law_kind(default_law(False)).rule(rule, {}, (0.0, cap), Estimate.MASS)


def binding_segment(problem: CycleProblem, resolution: float = RESOLUTION,
                    along: CycleCapacity | None = None,
                    ) -> tuple[Segment, CycleCapacity]:  # fmt: skip
    """The carrying segment of the least trajectory capacity (the first carrying one where
    none has a finite one) and the cycle's trajectory capacity (``along``, where the caller
    has it already; else found to ``resolution`` kg)."""
    if along is None:
        along = cycle_capacity(problem.arm, problem.cycle, "trajectory", motor=problem.motor,
                               limits=problem.limits, resolution=resolution)  # fmt: skip
    carrying = [(s, c) for s, c in along.rows if s.carry]
    finite = [(c.capacity, i) for i, (s, c) in enumerate(carrying)
              if c.capacity is not None and math.isfinite(c.capacity)]  # fmt: skip
    seg = carrying[min(finite)[1]][0] if finite else (carrying or list(along.rows))[0][0]
    return seg, along


def cycle_loop_capacity(problem: CycleProblem, options: ClosedLoopOptions | None = None, *,
                        method: str = "bisection",
                        along: CycleCapacity | None = None) -> CycleCapacity:  # fmt: skip
    """The closed loop's capacity along the whole cycle of ``problem`` (the module), by the
    search ``method`` (bisection or sweep). The first upper bound of a tracking law's bisection is
    :data:`~payload.methods.closed_loop.BRACKET_ABOVE` times the cycle's trajectory capacity
    (where ``options.upper`` is the default), as on a single move; ``along``: that
    trajectory capacity, where the caller has it (:func:`binding_segment`'s)."""
    from .closed_loop import bracket_from

    if method not in LOOP_METHODS:
        raise PayloadError(
            f"the closed loop's search is {' or '.join(LOOP_METHODS)}, got {method!r}"
        )
    options = options if options is not None else ClosedLoopOptions()
    cycle = problem.cycle
    start = time.perf_counter()
    seg, along = binding_segment(problem, options.resolution, along)
    controller = loop_controller(problem, seg, options.search_cap)
    judge = CycleJudge.of(problem, controller, options)
    upper = bracket_from(options, controller, lambda: along, problem.reference)
    try:
        res = search(judge, upper, options.resolution, method, options.progress,
                     max_upper=options.max_upper, guess=options.guess)  # fmt: skip
    except InfeasibleAtZero as exc:
        zero = exc.verdict if isinstance(exc.verdict, Verdict) else None
        kind = zero.kind if zero is not None else BindingKind.OTHER
        joint = zero.joint if zero is not None else None
        why = f"the cycle is infeasible even empty: {zero.reason if zero else exc}"
        return CycleCapacity(method, Status.INFEASIBLE_AT_ZERO, None,
                             Binding(joint, None, why, kind), (),
                             time.perf_counter() - start)  # fmt: skip
    above = [e for e in res.evaluations if not e.feasible and e.payload == res.bracket[1]]
    decided = bool(above) and res.status == Status.FOUND
    binding = (Binding(above[0].joint, None, above[0].reason, above[0].kind) if decided
               else Binding(None, None, res.stop_reason))  # fmt: skip
    verdict = res.capacity_verdict
    return CycleCapacity(method, res.status, res.capacity, binding, (),
                         time.perf_counter() - start, search=res,
                         motion=None if verdict is None else verdict.simulation,
                         details=_details(cycle, verdict))  # fmt: skip


def _details(cycle: Cycle, verdict: Verdict | None) -> tuple[dict, ...]:
    """Each segment at the capacity: its span in the cycle, the estimate at its end (kg)
    and the motors' largest usage on it."""
    if verdict is None or verdict.simulation is None:
        return ()
    run = verdict.simulation
    usage = run.torque_usage if run.motor is not None else None
    out, start = [], 0.0
    for seg in cycle.segments:
        end = start + seg.duration + seg.dwell
        on = (run.t >= start - 1e-12) & (run.t <= end + 1e-12)
        k = int(np.flatnonzero(on)[-1]) if on.any() else run.t.size - 1
        out.append({
            "segment": seg.name, "kind": seg.kind, "duration": seg.duration, "carry": seg.carry,
            "dwell": seg.dwell, "start": start,
            "estimate": None if run.theta_hat is None else float(run.theta_hat[k]),
            "usage": None if usage is None or not on.any() else float(usage[on].max()),
        })  # fmt: skip
        start = end
    return tuple(out)


__all__ = ["CycleJudge", "cycle_loop_capacity", "joined", "segment_reference"]
