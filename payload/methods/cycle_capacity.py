"""The capacity of a cycle (:mod:`payload.cycles.cycle`): the smallest over its carrying segments,
each a method's capacity for that segment alone; the binding segment named. A segment that
carries nothing must still be feasible empty (its motion at zero payload): else the cycle is
infeasible whatever it carries."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from adaptive import native
from robot import Arm, MotorLimits

from ..cycles.cycle import Cycle, Segment, path_share, retimed
from ..exceptions import InfeasibleAtZero, PayloadError
from ..problem.capacity import Binding, BindingKind, Capacity
from ..problem.status import Status
from ..problem.task import Task
from ..problem.thermal import Piece, cooling_rest, cycle_thermal_capacity

CYCLE_METHODS = ("trajectory", "path", "static", "optimal")
PATH_POINTS = 60
"""Points of a linear segment's joint path given to toppra (a spline through them)."""


@dataclass(frozen=True, eq=False)
class CycleCapacity:
    """The cycle's capacity (kg; None where there is none), its status, the binding
    segment, and each segment's own answer (``rows``: (segment, Capacity)), carrying or
    not."""

    method: str
    status: Status
    capacity: float | None
    binding: Binding
    rows: tuple[tuple[Segment, Capacity], ...]
    wall_time: float
    search: object = None
    """The closed loop's :class:`~payload.methods.search.SearchResult` (its rows are empty:
    the cycle is one run, not a capacity per segment; ``details`` say how each segment went
    at the capacity)."""
    motion: object = None
    """The closed loop's run at the capacity, end to end (an
    :class:`adaptive.SimulationResult`), or None."""
    details: tuple[dict, ...] = ()

    def to_dict(self) -> dict:
        segments = [{"segment": s.name, "kind": s.kind, "duration": s.duration,
                     "carry": s.carry, "dwell": s.dwell, "status": c.status,
                     "capacity": c.capacity, "binding": c.binding.to_dict()}
                    for s, c in self.rows] or [dict(d) for d in self.details]  # fmt: skip
        out = {"method": self.method, "status": self.status, "capacity": self.capacity,
               "binding": self.binding.to_dict(), "wall_time": self.wall_time,
               "segments": segments}  # fmt: skip
        if self.search is not None:
            out["n_simulations"] = self.search.n_simulations  # type: ignore[attr-defined]
        return out


def segment_capacity(arm: Arm, seg: Segment, method: str, motor: MotorLimits,
                     limits: bool, resolution: float) -> Capacity:  # fmt: skip
    """``method``'s capacity of one segment alone (rest to rest). The optimal program's on a
    joint segment is over every motion between its waypoints in its duration; a linear
    segment's path is fixed, so the best it leaves is the best timing of that path: the path
    method's, said so in its binding."""
    from .path import path_capacity
    from .registry import capacity
    from .trajectory import trajectory_capacity

    task = Task(seg.q0, seg.qf, seg.duration, limits=limits)
    start = time.perf_counter()
    if seg.kind == "joint" or method == "static":  # static: holding at the ends alone
        return capacity(arm, task, method, motor=motor, resolution=resolution)
    if method == "optimal":
        found = segment_capacity(arm, seg, "path", motor, limits, resolution)
        b = found.binding
        if seg.kind == "via":  # any motion through the via points: at least this path's
            why = (f"the optimal program through via points is not built: at least the best "
                   f"timing of the spline through them (the path method): {b.reason}")  # fmt: skip
            status = Status.AT_LEAST if found.status == Status.FOUND else found.status
            return replace(found, status=status, binding=Binding(b.joint, b.time, why, b.kind))
        why = f"the line's path is fixed, its best timing (the path method): {b.reason}"
        return replace(found, binding=Binding(b.joint, b.time, why, b.kind))
    t, q, v, a = seg.samples  # type: ignore[misc]
    try:
        if method == "trajectory":
            found = trajectory_capacity(arm, t, q, v, a, motor, limits=limits)
            joint, when = found.binding_joint, found.binding_time
            return Capacity(method, Status.FOUND, found.capacity,
                            Binding(joint, when, f"the motor bound along the {_shape(seg)}",
                                    BindingKind.MOTOR), None,
                            time.perf_counter() - start, 0, found)  # fmt: skip
        # the line's points evenly along it (the samples are even in time, the quintic's
        # s(t) bunches them at the ends: toppra's spline through those would swing)
        found = path_capacity(arm, task, waypoints=_line_points(seg), motor=motor,
                              resolution=resolution)  # fmt: skip
        return Capacity(method, found.status, found.capacity,
                        Binding(found.binding_joint, found.binding_time, found.binding_reason,
                                found.binding_kind),
                        None, time.perf_counter() - start, 0, found)  # fmt: skip
    except InfeasibleAtZero as exc:
        return Capacity.infeasible(method, exc, time.perf_counter() - start)


def _shape(seg: Segment) -> str:
    return "spline through the via points" if seg.kind == "via" else "line"


def peak_only(arm: Arm) -> Arm:
    """The arm with its drives but no continuous torques: the peak limits alone."""
    return arm.with_drives(replace(arm.drives, continuous=np.full(arm.nv, math.inf)))


def pieces(rows: list[tuple[Segment, Capacity]]) -> list[Piece]:
    """The cycle's segments as :class:`~payload.problem.thermal.Piece` s from their trajectory
    answers (τ = κ + Φ m on the samples; Φ = 0 on the empty segments)."""
    out = []
    for seg, found in rows:
        tc = found.result
        phi = tc.phi if seg.carry else np.zeros_like(tc.phi)
        out.append(Piece(tc.t, tc.q, tc.kappa, phi, seg.dwell, seg.carry))
    return out


def _cycle_heat(arm: Arm, cycle: Cycle, rows: list, best, start: float):
    """The cycle's RMS torques against the continuous ones (exact, over every segment and
    dwell): the :class:`CycleCapacity` when the heat binds or forbids the empty cycle,
    else None (the segments' peak answer ``best`` stands)."""
    th = cycle_thermal_capacity(arm, pieces(rows))
    if th.joint is None:  # no payload loads a joint with a continuous torque
        return None
    where = f"over the cycle ({cycle.period:g} s, repeated)"
    limit = arm.drives.continuous[arm.joint_names.index(th.joint)]
    if th.capacity < th.lower or th.lower > 0.0:
        why = f"the RMS torque of {th.joint} {where} exceeds its continuous torque {limit:g} N m"
        why += (" for any payload" if th.capacity < th.lower
                else f" without payload (within it only from {th.lower:.4g} kg)")  # fmt: skip
        return CycleCapacity("trajectory", Status.INFEASIBLE_AT_ZERO, None,
                             Binding(th.joint, None, why, BindingKind.THERMAL), tuple(rows),
                             time.perf_counter() - start)  # fmt: skip
    if best is not None and th.capacity >= best[0]:
        return None
    why = f"the RMS torque of {th.joint} {where} reaches its continuous torque {limit:g} N m"
    return CycleCapacity("trajectory", Status.FOUND, th.capacity,
                         Binding(th.joint, None, why, BindingKind.THERMAL),
                         tuple(rows), time.perf_counter() - start)  # fmt: skip


def cycle_fastest(arm: Arm, cycle: Cycle, payload: float, *,
                  motor: MotorLimits | None = None, limits: bool = True,
                  every: bool = True, method: str = "trajectory"):  # fmt: skip
    """Each segment's shortest duration by the trajectory method (the carrying ones with
    ``payload`` kg, the others empty; a linear segment's IK path scaled in time, exact at
    its samples) and the cycle time: their sum and the dwells. ``(rows, period or None)``.
    ``every`` False: only the segments whose duration is ``"fastest"``; the others keep the
    file's, each checked to carry its load then (:func:`_given`). ``method`` ``"path"``:
    each segment's geometric path timed optimally instead (toppra; a linear segment's IK
    points evenly along the line), the quintic's timing set aside. Within the peak torques:
    a segment's own heat is not the cycle's (:func:`peak_only`; :func:`cycle_cooling` for
    the cycle's)."""
    from .fastest import Outcome, fastest_path, fastest_samples, fastest_trajectory

    if method not in ("trajectory", "path"):
        raise PayloadError(f"a cycle's shortest durations are by the trajectory or the path "
                           f"method, got {method!r}")  # fmt: skip
    motor = motor if motor is not None else arm.motor_limits()
    if arm.drives.has_thermal:
        arm = peak_only(arm)
    rows = []
    for seg in cycle.segments:
        m = payload if seg.carry else 0.0
        if not every and not seg.fastest:
            found = _given(arm, seg, m, motor, limits, method)
        elif method == "path":
            task = Task(seg.q0, seg.qf, seg.duration, limits=limits)
            found = fastest_path(arm, task, m, motor, waypoints=_line_points(seg))
        elif seg.kind == "joint":
            found = fastest_trajectory(arm, seg.q0, seg.qf, m, motor, limits)
        else:
            t, q, v, a = seg.samples  # type: ignore[misc]
            span = t[-1]
            found = fastest_samples(arm, t / span, q, v * span, a * span**2, m, motor, limits)
        rows.append((seg, found))
    ok = all(f.status == Outcome.FOUND for _, f in rows)
    period = sum(f.duration + s.dwell for s, f in rows) if ok else None
    return rows, period


def _line_points(seg: Segment) -> np.ndarray | None:
    """A linear or via segment's joint path as toppra takes it: its samples evenly along
    the path (the samples are even in time, the quintic's s(t) bunches them at the ends: a
    spline through those would swing); None for a joint segment (the straight line)."""
    if seg.kind == "joint":
        return None
    t, q, _, _ = seg.samples  # type: ignore[misc]
    s = path_share(t)
    pick = np.unique(np.searchsorted(s, np.linspace(0.0, 1.0, PATH_POINTS)).clip(0, t.size - 1))
    return q[pick]


def _given(arm: Arm, seg: Segment, m: float, motor: MotorLimits, limits: bool,
           method: str = "trajectory"):  # fmt: skip
    """A segment at the file's duration as a row of :func:`cycle_fastest`: that duration
    where it carries ``m`` kg (its capacity by ``method``), else infeasible, saying so."""
    from .fastest import Fastest, Outcome

    start = time.perf_counter()
    found = segment_capacity(arm, seg, method, motor, limits, 0.01)
    b = found.binding
    if found.capacity is not None and found.capacity >= m:
        binding = Binding(b.joint, b.time, f"the file's duration ({b.reason} at "
                          f"{found.capacity:.4g} kg)", b.kind)  # fmt: skip
        return Fastest("trajectory", m, Outcome.FOUND, seg.duration, binding,
                       time.perf_counter() - start)  # fmt: skip
    why = (f"the file's duration {seg.duration:g} s does not carry {m:g} kg (its capacity "
           f"{found.cell()} kg: {b.reason})")  # fmt: skip
    return Fastest("trajectory", m, Outcome.INFEASIBLE, None, Binding(b.joint, b.time, why, b.kind),
                   time.perf_counter() - start)  # fmt: skip


def cycle_cooling(arm: Arm, rows: list, payload: float) -> tuple[float, str | None]:
    """With the drives' continuous torques: the rest (s) at the cycle's last waypoint that
    the cycle of ``rows`` (:func:`cycle_fastest`'s, each segment at its shortest duration)
    needs for every joint's RMS torque to be within its continuous torque at ``payload`` kg,
    and the joint that sets it (:func:`payload.problem.thermal.cooling_rest`: exact; ``inf`` when
    resting there cannot cool a joint). Such a cycle is within the heat; a shorter one may
    exist with slower segments and less rest."""
    from adaptive import quintic

    parts = []
    for seg, found in rows:
        T = float(found.duration)
        if seg.kind == "joint":
            t = np.linspace(0.0, T, max(2, math.ceil(T / 1e-3) + 1))
            q, v, a = quintic(seg.q0, seg.qf, T).sample(t)
        else:
            t, q, v, a = retimed(seg, T).samples  # type: ignore[misc]
        kappa, phi = native.torque_parts(arm, q, v, a)
        kappa = arm.plus_friction(kappa, v)
        phi = phi if seg.carry else np.zeros_like(kappa)
        parts.append(Piece(t, q, kappa, phi, seg.dwell, seg.carry))
    return cooling_rest(arm, parts, payload)


def cycle_capacity(arm: Arm, cycle: Cycle, method: str = "trajectory", *,
                   motor: MotorLimits | None = None, limits: bool = True,
                   resolution: float = 0.01) -> CycleCapacity:  # fmt: skip
    """The cycle's capacity by ``method`` (trajectory, path or static; module)."""
    if cycle.fastest:
        raise PayloadError(
            f'segment {cycle.fastest[0].name}\'s duration is "fastest": it depends on the '
            "payload, so the cycle has no capacity of its own; give --payload M (kg) for the "
            "cycle time carrying M, or a duration in s"
        )
    if method not in CYCLE_METHODS:
        raise PayloadError(
            f"a cycle's capacity is by {', '.join(CYCLE_METHODS)} (--method), or the closed "
            f"loop's along the whole cycle (payload.methods.cycle_loop), got {method!r}"
        )
    heat = arm.drives.has_thermal
    if heat and method != "trajectory":
        raise PayloadError(
            f"a cycle's heat (the drives' continuous torques) is judged over the whole cycle "
            f"by the trajectory method (exact); --method {method} on a cycle with continuous "
            f"torques is not built"
        )
    start = time.perf_counter()
    motor = motor if motor is not None else arm.motor_limits()
    each = peak_only(arm) if heat else arm  # a segment's own heat is not the cycle's
    rows = []
    best: tuple[float, Segment, Capacity] | None = None
    for seg in cycle.segments:  # an empty one by the same method: it must be feasible empty
        found = segment_capacity(each, seg, method, motor, limits, resolution)
        rows.append((seg, found))
        if found.status == Status.INFEASIBLE_AT_ZERO:
            why = f"segment {seg.name} is infeasible even empty: {found.binding.reason}"
            return CycleCapacity(method, Status.INFEASIBLE_AT_ZERO, None,
                                 Binding(None, None, why, found.binding.kind), tuple(rows),
                                 time.perf_counter() - start)  # fmt: skip
        if seg.carry and not found.status.is_answer:  # no answer there: none for the cycle
            b = found.binding
            return CycleCapacity(method, found.status, None,
                                 Binding(b.joint, b.time, f"segment {seg.name}: {b.reason}",
                                         b.kind), tuple(rows),
                                 time.perf_counter() - start)  # fmt: skip
        if seg.carry and found.capacity is not None and math.isfinite(found.capacity):
            if best is None or found.capacity < best[0]:
                best = (found.capacity, seg, found)
    if heat:
        hot = _cycle_heat(arm, cycle, rows, best, start)
        if hot is not None:
            return hot
    wall = time.perf_counter() - start
    if best is None:
        return CycleCapacity(method, Status.UNBOUNDED, math.inf,
                             Binding(None, None, "no carrying segment loads the motors"),
                             tuple(rows), wall)  # fmt: skip
    m, seg, found = best
    status = found.status if found.status in (Status.AT_LEAST, Status.UNVERIFIED) else Status.FOUND
    b = found.binding
    binding = Binding(b.joint, b.time, f"segment {seg.name}: {b.reason}", b.kind)
    return CycleCapacity(method, status, m, binding, tuple(rows), wall)
