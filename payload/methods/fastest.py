"""The inverse question: the shortest duration of a rest-to-rest move for a given payload.

- **trajectory** (the quintic from q0 to qf, scaled to T): with q = q0 + Δ s(t / T),
  q̇ = Δ s' / T and q̈ = Δ s'' / T², the rigid-body torque is A(s) / T² + g(q) (the velocity
  terms are quadratic in q̇, the rotor inertia is in M), so each sample's bound
  |A_i / T² + g_i| <= U_i is a bound on 1 / T² in closed form and the shortest T is the
  largest over the samples (refined in continuous s around the tightest), exact; the velocity
  limits add T >= 1.875 |Δ_i| / q̇_max,i. With joint friction or a speed-torque motor the
  torque is no longer a polynomial in 1 / T: the shortest T is then bisected on the
  trajectory method's own verdict (feasibility in T is monotone: the torque at T' > T lies
  between the holding torque and the torque at T).
- **path** (the straight joint-space path, time-optimal): toppra's duration at that payload.
- **closed loop**: a search on T of the closed loop's verdict with the payload, the law's
  gains made for each T (the caller's setup rule), bracketed from the trajectory answer.

Each answer is a duration with its status and binding, as a capacity is.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy.optimize import minimize_scalar

from adaptive import quintic
from robot import Arm, MotorLimits

from ..exceptions import PayloadError
from ..problem.capacity import Binding, BindingKind
from ..problem.task import Task


class Outcome(StrEnum):
    """How a shortest-duration search ended: ``found``; ``infeasible``, no duration carries
    the payload (the motors cannot hold it at rest at an end); ``not_found``, none up to
    :data:`MAX_DURATION`."""

    FOUND = "found"
    INFEASIBLE = "infeasible"
    NOT_FOUND = "not_found"


QUINTIC_SPEED = 1.875
"""The quintic's peak of s'(τ)."""
SAMPLES = 2001
MAX_DURATION = 3600.0
"""s: the longest duration searched."""


@dataclass(frozen=True)
class Fastest:
    """The shortest duration (s) of the move at ``payload`` kg by ``method``, how it was
    found (``status``) and what binds; None where there is none."""

    method: str
    payload: float
    status: Outcome
    duration: float | None
    binding: Binding
    wall_time: float
    evaluations: int = 0

    def to_dict(self) -> dict:
        return {"method": self.method, "payload": self.payload, "status": self.status,
                "duration": self.duration, "binding": self.binding.to_dict(),
                "wall_time": self.wall_time, "evaluations": self.evaluations}  # fmt: skip

    def cell(self) -> str:
        return f"{self.duration:.4f}" if self.duration is not None else str(self.status)


def _need(arm: Arm, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, payload: float,
          motor: MotorLimits) -> np.ndarray:  # fmt: skip
    """(N, nv): T² each sample of a unit-time path (q and its τ-derivatives) needs, so
    that |A / T² + g| <= U with A = τ(q, dq, ddq) - g(q): A / (U - sign(A) g); inf where no
    T does it (gravity alone beyond U and the motion's own torque adding to it, or none)."""
    return _squares(arm, q, dq, ddq, payload, motor)[0]


def _squares(arm: Arm, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, payload: float,
             motor: MotorLimits) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(need, most), each (N, nv): the bounds T² >= need and T² <= most of each sample.

    With x = 1 / T², |A x + g| <= U is an interval of x: x <= (U - sign(A) g) / |A|, and,
    where gravity alone exceeds the motor (|g| > U) and A opposes it, x >= (|g| - U) / |A|:
    there the motion must be fast enough for its own torque to carry part of the weight."""
    g = arm.torques(q, np.zeros_like(q), np.zeros_like(q), payload)
    a = arm.torques(q, dq, ddq, payload) - g
    stall = np.broadcast_to(motor.stall, g.shape)
    room = stall - np.sign(a) * g
    moving = np.abs(a) > 0
    over = np.abs(g) > stall
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(moving & (room > 0), np.abs(a) / room, np.inf)
        need = np.where(moving, need, np.where(over, np.inf, 0.0))
        most = np.where(moving & over & (room > 0), np.abs(a) / (np.abs(g) - stall), np.inf)
    return need, most


def _unreachable(names, tau, need, most, payload: float, what: str) -> Binding | None:
    """Why no duration carries ``payload`` on these samples (None if one does)."""
    k, i = np.unravel_index(np.argmax(need), need.shape)
    if not np.isfinite(need[k, i]):
        return Binding(names[i], None, f"the motors cannot hold {payload:g} kg at s = "
                       f"{tau[k]:.3f} of {what}, and no speed along it takes the weight off "
                       "them there: no duration does it", BindingKind.HOLDING)  # fmt: skip
    c, j = np.unravel_index(np.argmin(most), most.shape)
    if float(need[k, i]) > float(most[c, j]):
        return Binding(names[j], None, f"no duration carries {payload:g} kg on {what}: under "
                       f"{math.sqrt(float(need[k, i])):.4g} s joint {names[i]}'s motor cannot "
                       f"drive it, over {math.sqrt(float(most[c, j])):.4g} s joint {names[j]}'s "
                       f"cannot hold it at s = {tau[c]:.3f}", BindingKind.HOLDING)  # fmt: skip
    return None


def fastest_trajectory(
    arm: Arm, q0: np.ndarray, qf: np.ndarray, payload: float,
    motor: MotorLimits | None = None, limits: bool = True,
) -> Fastest:  # fmt: skip
    """The shortest T of the quintic from ``q0`` to ``qf`` with ``payload`` kg (module)."""
    start = time.perf_counter()
    motor = motor if motor is not None else arm.motor_limits()
    q0, qf = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
    delta = qf - q0
    names = arm.joint_names
    for end, q in (("q0", q0), ("qf", qf)):
        g = arm.gravity_torque(q, payload)
        usage = motor.usage(g[None, :], np.zeros((1, arm.nv)))[0]
        if np.any(usage > 1.0 + 1e-12):
            i = int(np.argmax(usage))
            why = (f"the motors cannot hold {payload:g} kg at rest at {end} (joint {names[i]} "
                   f"needs {usage[i]:.3f} x its capacity): no duration does it")  # fmt: skip
            return Fastest("trajectory", payload, Outcome.INFEASIBLE, None,
                           Binding(names[i], None, why, BindingKind.HOLDING),
                           time.perf_counter() - start)  # fmt: skip
    if arm.drives.has_friction or not motor.is_constant:
        return _bisected(arm, q0, qf, payload, motor, limits, start)
    tau = np.linspace(0.0, 1.0, SAMPLES)
    unit = quintic(q0, qf, 1.0)  # the path in unit time: q(t) = Q(t / T)

    def bound(t: np.ndarray) -> np.ndarray:
        return _need(arm, *unit.sample(t), payload, motor)

    need, most = _squares(arm, *unit.sample(tau), payload, motor)
    unreachable = _unreachable(names, tau, need, most, payload, "the quintic")
    if unreachable is not None:
        return Fastest("trajectory", payload, Outcome.INFEASIBLE, None, unreachable,
                       time.perf_counter() - start, SAMPLES)  # fmt: skip
    k, i = np.unravel_index(np.argmax(need), need.shape)
    best = float(need[k, i])
    h = 1.0 / (SAMPLES - 1)
    for kk, ii in zip(*np.unravel_index(np.argsort(need, axis=None)[-6:], need.shape), strict=True):
        lo, hi = max(0.0, tau[kk] - h), min(1.0, tau[kk] + h)
        found = minimize_scalar(lambda x, j=ii: -bound(np.array([x]))[0, j], bounds=(lo, hi),
                                method="bounded", options={"xatol": 1e-12})  # fmt: skip
        if -found.fun > best:
            best, k, i = float(-found.fun), kk, ii
    if not best <= float(most.min()):  # between the samples: beyond what they allow
        need[k, i] = best
        unreachable = _unreachable(names, tau, need, most, payload, "the quintic")
        return Fastest("trajectory", payload, Outcome.INFEASIBLE, None, unreachable,
                       time.perf_counter() - start, SAMPLES)  # fmt: skip
    duration = math.sqrt(best)
    joint, where, reason = names[i], float(tau[k]), "the motor bound along the quintic"
    kind = BindingKind.MOTOR
    if limits:
        vmax = arm.velocity_limits
        with np.errstate(divide="ignore", invalid="ignore"):
            speed = np.where(np.isfinite(vmax), QUINTIC_SPEED * np.abs(delta) / vmax, 0.0)
        j = int(np.argmax(speed))
        if speed[j] > duration:
            duration, joint, where = float(speed[j]), names[j], 0.5
            reason = f"joint {names[j]}'s velocity limit at the middle of the quintic"
            kind = BindingKind.VELOCITY
    binding = Binding(joint, where * duration, reason, kind)
    return Fastest("trajectory", payload, Outcome.FOUND, duration, binding,
                   time.perf_counter() - start, SAMPLES)  # fmt: skip


def fastest_samples(arm: Arm, tau: np.ndarray, q: np.ndarray, dq: np.ndarray,
                    ddq: np.ndarray, payload: float, motor: MotorLimits | None = None,
                    limits: bool = True, method: str = "trajectory") -> Fastest:  # fmt: skip
    """The shortest T of a sampled path timed as given on [0, 1] (``tau`` (N,), ``q``
    and its τ-derivatives ``dq``, ``ddq`` (N, nv)) and scaled to T: q(t) = Q(t / T). The
    closed form of :func:`fastest_trajectory` at the samples (ideal drives), else bisected
    on the trajectory verdict of the scaled samples."""
    from ..exceptions import InfeasibleAtZero
    from .trajectory import trajectory_capacity

    start = time.perf_counter()
    motor = motor if motor is not None else arm.motor_limits()
    names = arm.joint_names
    vmax = arm.velocity_limits
    with np.errstate(divide="ignore", invalid="ignore"):
        slowest = np.where(np.isfinite(vmax), np.abs(dq).max(axis=0) / vmax, 0.0)
    if arm.drives.has_friction or not motor.is_constant:
        calls = [0]

        def feasible(duration: float) -> bool:
            calls[0] += 1
            try:
                found = trajectory_capacity(arm, tau * duration, q, dq / duration,
                                            ddq / duration**2, motor, limits=limits)  # fmt: skip
            except (InfeasibleAtZero, PayloadError, ValueError):
                return False
            return found.capacity >= payload

        return search_duration(method, payload, feasible, 1.0, start,
                               Binding(None, None, "the motor bound along the path (with the "
                                       "drives)", BindingKind.MOTOR),
                               lambda: calls[0], tolerance=1e-9)  # fmt: skip
    need, most = _squares(arm, q, dq, ddq, payload, motor)
    unreachable = _unreachable(names, tau, need, most, payload, "the path")
    if unreachable is not None:
        return Fastest(method, payload, Outcome.INFEASIBLE, None, unreachable,
                       time.perf_counter() - start, int(tau.size))  # fmt: skip
    k, i = np.unravel_index(np.argmax(need), need.shape)
    duration = math.sqrt(float(need[k, i]))
    joint, where, reason = names[i], float(tau[k]), "the motor bound along the path"
    kind = BindingKind.MOTOR
    j = int(np.argmax(slowest))
    if limits and slowest[j] > duration:
        duration, joint = float(slowest[j]), names[j]
        where = float(tau[int(np.argmax(np.abs(dq[:, j])))])
        reason, kind = f"joint {names[j]}'s velocity limit", BindingKind.VELOCITY
    return Fastest(method, payload, Outcome.FOUND, duration,
                   Binding(joint, where * duration, reason, kind), time.perf_counter() - start,
                   int(tau.size))  # fmt: skip


def _bisected(arm, q0, qf, payload, motor, limits, start) -> Fastest:
    """The shortest T on the trajectory method's verdict (friction, speed-torque motors)."""
    from .trajectory import quintic_capacity

    calls = 0

    def feasible(duration: float) -> bool:
        nonlocal calls
        calls += 1
        try:
            found = quintic_capacity(arm, Task(q0, qf, duration, limits=limits), motor=motor)
        except (PayloadError, ValueError):  # InfeasibleAtZero, a limit broken at this T
            return False
        return found.capacity >= payload

    return search_duration("trajectory", payload, feasible, 1.0, start,
                           Binding(None, None, "the motor bound along the quintic (with the "
                                   "drives)", BindingKind.MOTOR), lambda: calls,
                           tolerance=1e-9)  # fmt: skip


def search_duration(
    method: str, payload: float, feasible: Callable[[float], bool], guess: float,
    start: float, binding: Binding | Callable[[], Binding],
    count: Callable[[], int] | None = None,
    tolerance: float = 1e-6, longest: float = MAX_DURATION,
) -> Fastest:  # fmt: skip
    """The shortest T with ``feasible(T)`` (monotone: feasible from it on), bracketed from
    ``guess`` by doubling and halving, then bisected to ``tolerance`` (relative); ``binding``
    (or a function giving it after the search): what binds. None longer than ``longest``
    (s) is tried: ``not_found`` then."""
    hi = max(guess, 1e-3)
    while not feasible(hi):
        hi *= 2.0
        if hi > longest:
            return Fastest(method, payload, Outcome.NOT_FOUND, None,
                           Binding(None, None, f"no duration up to {longest:g} s carries "
                                   f"{payload:g} kg"), time.perf_counter() - start,
                           count() if count else 0)  # fmt: skip
    lo = hi / 2.0
    while lo > 1e-3 and feasible(lo):
        hi, lo = lo, lo / 2.0
    while hi - lo > tolerance * hi:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    found = binding() if callable(binding) else binding
    return Fastest(method, payload, Outcome.FOUND, hi, found,
                   time.perf_counter() - start, count() if count else 0)  # fmt: skip


def fastest_path(arm: Arm, task: Task, payload: float, motor: MotorLimits | None = None,
                 gridpoints: int | None = None, waypoints: object = None) -> Fastest:  # fmt: skip
    """toppra's time-optimal duration of the straight path at ``payload`` kg (on the path
    method's own grid by default, so that the two answers are one problem's), or of the
    path through ``waypoints`` (K, nv) from q0 to qf (a cycle's linear segment)."""
    from .holding import holding_capacity
    from .path import DEFAULT_GRIDPOINTS, _constant_motor
    from .timing import PathTiming, path_points

    gridpoints = DEFAULT_GRIDPOINTS if gridpoints is None else gridpoints
    start = time.perf_counter()
    motor = _constant_motor(arm, motor)
    holding = holding_capacity(arm, task, motor)
    if payload > holding.capacity:
        return Fastest("path", payload, Outcome.INFEASIBLE, None,
                       Binding(holding.joint, None, f"the motors cannot hold {payload:g} kg at "
                               f"rest at {holding.end}: no duration does it", BindingKind.HOLDING),
                       time.perf_counter() - start)  # fmt: skip
    timed = PathTiming(arm, task, path_points(arm, task, waypoints), motor,
                       gridpoints).timed(payload)  # fmt: skip
    if timed is None:
        return Fastest("path", payload, Outcome.INFEASIBLE, None,
                       Binding(None, None, "no timing of the path within the motors"),
                       time.perf_counter() - start)  # fmt: skip
    return Fastest("path", payload, Outcome.FOUND, float(timed.duration),
                   Binding(None, None, "the motor bounds along the path, time-optimal (toppra)",
                           BindingKind.MOTOR),
                   time.perf_counter() - start, 1)  # fmt: skip
