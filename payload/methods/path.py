"""The path capacity: a given geometric path with its time-optimal timing (toppra).

Between the quintic (one fixed timing) and the optimal-control bound (any path, any timing)
stands what planners use: the path is given, its timing is free. toppra (TOPP-RA,
Pham & Pham 2018) gives the fastest timing of a path under joint torque and velocity
constraints; the path capacity is the largest payload m for which that minimal time is at
most T, found by bisection on m (each step one toppra solve, the torque constraint from the
arm's inverse dynamics with payload m).

The path is the straight line in joint space from q0 to qf by default, or a natural cubic
spline through given waypoints (q0 first, qf last). toppra enforces the constraints at its
grid points (``gridpoints`` uniform in the path parameter s ∈ [0, 1]); between them the
torque can exceed the bound by the grid error, which shrinks with the grid (on the paper's
Fig. 5 path: 46.179, 46.204 and 46.210 kg at 100, 400 and 1000 points).

Speed-torque motors are refused: toppra's torque constraint is constant per joint, and the
bound K1 - K2 q̇ with q̇ = p'(s) ṡ is linear in ṡ, which is not of TOPP-RA's form (linear in
s̈ and ṡ²).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from robot import Arm, MotorLimits
from robot.checks import whole

from ..config.options import PathOptions
from ..exceptions import InfeasibleAtZero, SearchError
from ..problem import settings
from ..problem.capacity import Binding, BindingKind, Capacity, Motion
from ..problem.capacity_problem import CapacityProblem
from ..problem.limits import first_violation
from ..problem.status import Status
from ..problem.task import Task
from ..progress import ProgressCallback
from .holding import Holding, holding_capacity
from .search import SearchResult, search
from .timing import PathTiming, path_points
from .verdict import Verdict, excess

DEFAULT_GRIDPOINTS = 400


@dataclass(frozen=True, eq=False)
class PathCapacity:
    """The path capacity (kg) and the time-optimal motion at it.

    ``min_time`` (s) is the fastest the path can be run with the capacity payload (at most
    T); ``binding_joint`` and ``binding_s`` (path parameter, 0 to 1) are where the torque
    bound is tightest along it, at ``binding_time`` (s), or, when the motors' holding of the
    payload at rest at q0 or qf is what binds (``holding``, :mod:`payload.methods.holding`), that
    joint at t = 0 or T; ``binding_reason`` says which (``binding_kind``). Arrays on a 1 ms
    grid over [0, min_time]: ``t``, ``q``, ``v``, ``a`` and the torque ``tau`` (N m, exact inverse
    dynamics). ``search`` is the bisection behind it.
    """

    capacity: float | None
    status: Status
    min_time: float | None
    binding_joint: str | None
    binding_s: float | None
    binding_time: float | None
    gridpoints: int
    binding_reason: str
    holding: Holding
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    search: SearchResult = field(repr=False)
    binding_kind: BindingKind = BindingKind.MOTOR

    def to_dict(self) -> dict:
        return {
            "capacity": self.capacity,
            "status": self.status.value,
            "min_time": self.min_time,
            "binding_joint": self.binding_joint,
            "binding_s": self.binding_s,
            "binding_time": self.binding_time,
            "gridpoints": self.gridpoints,
            "binding_reason": self.binding_reason,
            "binding_kind": self.binding_kind.value,
            "holding_capacity": self.holding.capacity,
            "search": self.search.to_dict(),
        }


class _Path(PathTiming):
    """The path's timing (:class:`~payload.methods.timing.PathTiming`) and its verdict on a
    payload: the time-optimal duration within T, and the heat over the cycle."""

    def verdict(self, m: float) -> Verdict:
        trajectory = self.timed(m)
        if trajectory is None:
            return Verdict(m, False, np.inf, None, "no timing of the path within the motors", None)
        duration = float(trajectory.duration)
        feasible = duration <= self.task.duration
        reason = "ok" if feasible else (
            f"the fastest timing of the path takes {duration:.4g} s "
            f"(more than T = {self.task.duration:g} s)"
        )  # fmt: skip
        if feasible and self.arm.drives.has_thermal:
            hot = self._heat(trajectory, m)
            if hot is not None:
                ratio, joint, why = hot
                return Verdict(m, False, ratio - 1.0, None, why, None, excess(ratio),
                               BindingKind.THERMAL, joint)  # fmt: skip
        return Verdict(m, feasible, duration - self.task.duration, None, reason, None,
                       excess(duration / self.task.duration))  # fmt: skip

    def _heat(self, trajectory, m: float, dt: float = 1e-3) -> tuple[float, str, str] | None:
        """(the largest RMS over continuous torque, the joint, why) when the path's timing in
        T,
        repeated with the task's dwell at rest, overheats a joint; None when it does not.
        Two timings are tried, the cooler one kept: toppra's time-optimal one stretched
        uniformly to T (q(t d / T): every velocity term scaled by (d / T)², where it stays
        within the motors) and the time-optimal one followed by rest at qf until T. (Another
        timing within T may run cooler still: the verdict is for these.)"""
        from ..problem.thermal import hottest, rms_torque

        arm, task = self.arm, self.task
        duration = float(trajectory.duration)
        t = np.linspace(0.0, duration, max(2, round(duration / dt) + 1))
        q, v, a = (np.asarray(trajectory(t, k)).reshape(t.size, arm.nv) for k in (0, 1, 2))
        continuous = arm.drives.continuous
        best = None
        c = duration / task.duration if task.duration > 0 else 1.0
        for label, times, speed, acc, rest in (
            ("stretched to T", t / c, v * c, a * c * c, task.dwell),
            ("time-optimal, then at rest", t, v, a, task.duration - duration + task.dwell),
        ):
            tau = arm.motor_torques(q, speed, acc, m)
            if label == "stretched to T" and np.any(np.abs(tau) > self.motor.stall * (1 + 1e-9)):
                continue
            rms = rms_torque(arm, times, q, tau, m, rest)
            ratio, i = hottest(arm, rms)
            if best is None or ratio < best[0]:
                best = (ratio, i, rms, label)
        assert best is not None
        ratio, i, rms, label = best
        if ratio <= 1.0 + 1e-9:
            return None
        joint = arm.joint_names[i]
        return ratio, joint, (
            f"joint {joint}'s RMS torque over the {task.duration + task.dwell:g} s "
            f"cycle (the path's timing {label}), {rms[i]:.4g} N m, exceeds its continuous "
            f"torque {continuous[i]:.4g} N m"
        )  # fmt: skip


def path_capacity(
    arm: Arm,
    task: Task,
    *,
    waypoints: object = None,
    motor: MotorLimits | None = None,
    gridpoints: int = DEFAULT_GRIDPOINTS,
    upper: float = settings.UPPER,
    resolution: float = settings.RESOLUTION,
    max_upper: float | None = None,
    progress: ProgressCallback | bool | None = None,
    dt: float = 1e-3,
) -> PathCapacity:
    """The largest payload (kg) for which the path's time-optimal timing takes at most T.

    Args:
        waypoints: (K, nv) positions the path passes through, q0 first and qf last
            (rad); default the straight line in joint space from q0 to qf.
        motor: constant torque bounds (default the arm's effort limits); a speed-torque
            motor is refused (see the module).
        gridpoints: toppra's grid along the path (100 to 10,000).
        upper, resolution, max_upper: the bisection's (see :func:`payload.search`).
        dt: the timed trajectory's sampling, s.

    The task starts and ends at rest, so the capacity is at most the holding capacity at q0
    and qf (:func:`payload.methods.holding.holding_capacity`): toppra leaves the path acceleration
    free at the ends, and a timing that starts by accelerating against gravity does not
    have to hold the payload still.

    Raises :class:`InfeasibleAtZero` when even without payload the path cannot be run in T
    (or it breaks a joint's position range, or the motors cannot hold the arm at q0 or qf).
    """
    Task.require(task).check(arm)
    motor = _constant_motor(arm, motor)
    gridpoints = whole("gridpoints", gridpoints, 100, 10_000, SearchError)
    path = _Path(arm, task, path_points(arm, task, waypoints), motor, gridpoints)
    if task.limits:
        s = np.linspace(0.0, 1.0, 10 * gridpoints + 1)
        broken = first_violation(arm, s, path.geometry(s), np.zeros((s.size, arm.nv)))
        if broken:
            raise InfeasibleAtZero(
                f"the path breaks a joint limit, for every payload: {broken}", kind=broken.kind
            )
    holding = holding_capacity(arm, task, motor)

    def verdict(m: float) -> Verdict:
        if m > holding.capacity:
            reason = (
                f"the motors cannot hold {m:.4g} kg at rest at {holding.end}: the holding "
                f"capacity there is {holding.capacity:.4g} kg (joint {holding.joint})"
            )
            held = excess(m / holding.capacity) if holding.capacity > 0.0 else None
            return Verdict(m, False, m - holding.capacity, None, reason, None, held,
                           BindingKind.HOLDING, holding.joint)  # fmt: skip
        return path.verdict(m)

    try:
        found = search(
            verdict, upper, resolution, "bisection", progress, verify=0, max_upper=max_upper
        )
    except InfeasibleAtZero as exc:
        raise InfeasibleAtZero(
            f"the path cannot be run in T = {task.duration:g} s even without payload: "
            f"{exc.verdict.reason if exc.verdict is not None else exc}",
            exc.verdict,
        ) from exc
    return _answer(path, found, holding, resolution, dt)


def _constant_motor(arm: Arm, motor: MotorLimits | None) -> MotorLimits:
    """The motor (default the arm's effort limits); a speed-torque one is refused."""
    if motor is None:
        return arm.motor_limits()
    if not isinstance(motor, MotorLimits) or motor.nv != arm.nv:
        raise SearchError(f"motor must be a robot.MotorLimits for {arm.nv} joints, got {motor!r}")
    if not motor.is_constant:
        raise SearchError(
            "the path method takes constant torque bounds only: toppra's torque constraint "
            "is constant per joint, and K1 - K2 q̇ is linear in the path speed ṡ, not in ṡ²; "
            "use the trajectory, optimal or closed-loop method for speed-torque motors"
        )
    return motor


def _answer(
    path: _Path, found: SearchResult, holding: Holding, resolution: float, dt: float
) -> PathCapacity:
    """The path capacity from the search: the timed motion at it and what binds."""
    arm, motor = path.arm, path.motor
    m = found.max_payload
    holds = bool(
        found.capacity is not None
        and np.isfinite(holding.capacity)
        and m >= holding.capacity - resolution
        and path.verdict(holding.capacity).feasible
    )  # the path could carry more in T: holding still at an end is what binds
    capacity = found.capacity
    if holds:  # the closed form, not the bisection's lower end (trajectory <= path exactly)
        capacity = m = holding.capacity
    trajectory = path.timed(m)
    duration = float(trajectory.duration)
    t = np.linspace(0.0, duration, max(2, round(duration / dt) + 1))
    q, v, a = (np.asarray(trajectory(t, order)).reshape(t.size, arm.nv) for order in (0, 1, 2))
    tau = arm.motor_torques(q, v, a, m)
    usage = np.abs(tau) / motor.stall
    k, i = np.unravel_index(np.argmax(usage), usage.shape)
    # the path parameter at that instant, from toppra's time at each grid point
    s_of_t = float(np.interp(t[k], trajectory._ts, trajectory._ss))
    above = [e for e in found.evaluations
             if not e.feasible and e.payload == found.bracket[1]]  # fmt: skip
    hot = bool(above) and above[0].kind == BindingKind.THERMAL
    if holds:
        joint, s_at, when = holding.joint, float(holding.end == "qf"), holding.time
        reason, kind = holding.reason, BindingKind.HOLDING
    elif hot:
        joint, s_at, when = above[0].joint, None, None
        reason, kind = above[0].reason, BindingKind.THERMAL
    else:
        joint, s_at, when = arm.joint_names[i], s_of_t, float(t[k])
        reason, kind = f"the motor bound at s = {s_of_t:.3f} of the path", BindingKind.MOTOR
    return PathCapacity(
        capacity, found.status, duration, joint, s_at, when, path.grid.size - 1, reason,
        holding, t, q, v, a, tau, found, kind,
    )  # fmt: skip


def path_method(problem: CapacityProblem, options: PathOptions) -> Capacity:
    """The registry's path method: the straight line's time-optimal capacity (toppra)."""
    start = time.perf_counter()
    try:
        pc = path_capacity(
            problem.arm, problem.task, motor=problem.motor, upper=options.upper,
            resolution=options.resolution, max_upper=options.max_upper,
            progress=options.progress,
        )  # fmt: skip
    except InfeasibleAtZero as exc:
        return Capacity.infeasible("path", exc, time.perf_counter() - start)
    binding = Binding(pc.binding_joint, pc.binding_time, pc.binding_reason, pc.binding_kind)
    motion = Motion(
        pc.t, pc.q, pc.v, pc.tau, pc.capacity if pc.capacity is not None else pc.search.max_payload
    )
    wall = time.perf_counter() - start
    return Capacity(
        "path", pc.status, pc.capacity, binding, motion, wall, pc.search.n_simulations, pc
    )
