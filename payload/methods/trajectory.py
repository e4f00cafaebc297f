"""The exact capacity along a given trajectory: τ = κ + Φ m_p is affine in the payload.

κ is the motors' torque without payload: the arm's RNEA with its rotor inertia and the
joints' friction (:class:`robot.Drives`); Φ the payload's regressor, which neither touches.

For a fixed motion (q, q̇, q̈)(t) every sample and joint bounds m_p to an interval,
``lower_i(q̇) <= κ_i + Φ_i m_p <= upper_i(q̇)``, and the capacity is the top of the
intersection of those intervals: closed form, no simulation, no search.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from adaptive import native
from adaptive.simulate import MAX_SAMPLES
from robot import Arm, MotorLimits
from robot.checks import number

from ..config.options import TrajectoryOptions
from ..exceptions import InfeasibleAtZero, TaskError
from ..problem.capacity import Binding, BindingKind, Capacity, Motion
from ..problem.capacity_problem import CapacityProblem
from ..problem.limits import first_violation
from ..problem.status import Status
from ..problem.task import Task


@dataclass(frozen=True, eq=False)
class TrajectoryCapacity:
    """The payload interval [lower, capacity] (kg) that a trajectory allows.

    ``binding_time`` (s) and ``binding_joint`` are where the upper end is set (no time when
    the RMS torque over the cycle binds: the thermal capacity); ``lower`` is
    the smallest feasible payload (0 unless the motion needs a payload to be feasible).
    Arrays over the samples: ``t``, ``kappa`` (N, nv), ``phi`` (N, nv) and the torque at the
    capacity ``tau`` (N, nv). ``status`` is ``FOUND``, or ``UNBOUNDED`` when no payload
    loads the motors along the motion (capacity ``inf``).
    """

    capacity: float
    lower: float
    binding_time: float | None
    binding_joint: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    kappa: np.ndarray
    phi: np.ndarray

    def __repr__(self) -> str:  # the answer, not the samples
        return (
            f"TrajectoryCapacity(capacity={self.capacity!r}, lower={self.lower!r}, "
            f"binding_time={self.binding_time!r}, binding_joint={self.binding_joint!r}, "
            f"{self.t.size} samples)"
        )

    @property
    def status(self) -> Status:
        return Status.FOUND if np.isfinite(self.capacity) else Status.UNBOUNDED

    @property
    def tau(self) -> np.ndarray:
        """The torque (N, nv) at the capacity (at ``lower`` when unbounded), N m."""
        m = self.capacity if np.isfinite(self.capacity) else self.lower
        return self.kappa + self.phi * m

    def to_dict(self) -> dict:
        return {
            "capacity": self.capacity,
            "lower": self.lower,
            "status": self.status.value,
            "binding_time": self.binding_time,
            "binding_joint": self.binding_joint,
        }


UNBOUNDED = 1e300
"""kg: the refinement's stand-in for a joint's unbounded payload at an instant."""


def _upper(kappa: float, phi: float, lo: float, hi: float) -> float:
    """:func:`_bounds`' m_hi for one joint at one instant, in scalars (the refinement's
    objective: the same arithmetic, so the same number to the bit)."""
    if phi > 0.0:
        return (hi - kappa) / phi
    if phi < 0.0:
        return (lo - kappa) / phi
    return -math.inf if phi == 0.0 and (kappa < lo or kappa > hi) else math.inf


def _bounds(kappa, phi, lo, hi):
    """Per sample and joint, the payload interval [m_lo, m_hi] allowed by one constraint."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (lo - kappa) / phi
        b = (hi - kappa) / phi
    m_hi = np.where(phi > 0, b, np.where(phi < 0, a, np.inf))
    m_lo = np.where(phi > 0, a, np.where(phi < 0, b, -np.inf))
    # Φ = 0: the constraint holds for every m_p, or for none
    none = (phi == 0) & ((kappa < lo) | (kappa > hi))
    m_hi = np.where(none, -np.inf, m_hi)
    m_lo = np.where(none, np.inf, m_lo)
    return m_lo, m_hi


def trajectory_capacity(
    arm: Arm,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    motor: MotorLimits | None = None,
    *,
    limits: bool = True,
) -> TrajectoryCapacity:
    """The capacity (kg) along the sampled trajectory ``t`` (N,), ``q``, ``v``, ``a`` (N, nv).

    Exact at the samples. Raises :class:`InfeasibleAtZero` when no payload >= 0 is feasible,
    or (with ``limits``) when the motion leaves a joint's range or exceeds its velocity limit.
    """
    if not isinstance(arm, Arm):
        raise TaskError(f"arm must be a robot.Arm, got {type(arm).__name__}")
    motor = _motor(arm, motor)
    try:
        t = np.asarray(t, dtype=float)
        q, v, a = (np.asarray(x, dtype=float).reshape(t.shape[0], arm.nv) for x in (q, v, a))
    except (TypeError, ValueError, IndexError):
        raise TaskError(
            f"the trajectory needs times t (N,) and q, v, a of shape (N, {arm.nv})"
        ) from None
    if t.ndim != 1 or not 1 <= t.shape[0] <= MAX_SAMPLES:
        raise TaskError(f"t must hold 1 to {MAX_SAMPLES} sample times, got shape {t.shape}")
    if not all(np.all(np.isfinite(x)) for x in (t, q, v, a)):
        raise TaskError("the trajectory's samples must be finite")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise TaskError(
            f"the trajectory's times must not decrease: t[{k}] = {t[k]:g} s after "
            f"t[{k - 1}] = {t[k - 1]:g} s"
        )
    broken = first_violation(arm, t, q, v) if limits else None
    if broken:
        raise InfeasibleAtZero(
            f"the trajectory breaks a joint limit, for every payload: {broken}", kind=broken.kind
        )
    kappa, phi = native.torque_parts(arm, q, v, a)  # the rotor inertia in τ0 and Φ
    kappa = arm.plus_friction(kappa, v)
    lo, hi = motor.bounds(v)
    m_lo, m_hi = _bounds(kappa, phi, lo, hi)
    k, i = np.unravel_index(np.argmin(m_hi), m_hi.shape)
    capacity, lower = float(m_hi[k, i]), max(0.0, float(m_lo.max()))
    if capacity < lower:
        worst = np.unravel_index(np.argmax(motor.usage(kappa, v)), kappa.shape)
        raise InfeasibleAtZero(
            "the trajectory is infeasible for any payload >= 0: "
            f"joint {arm.joint_names[worst[1]]} at t = {t[worst[0]]:.3f} s needs "
            f"{kappa[worst]:.3f} {arm.effort_units[worst[1]]} without payload "
            f"(capacity {motor.describe(arm.effort_units)})",
            kind=BindingKind.MOTOR,
        )
    return TrajectoryCapacity(capacity, lower, float(t[k]), arm.joint_names[i], t, q, v, kappa, phi)


def _motor(arm: Arm, motor: MotorLimits | None) -> MotorLimits:
    """The motor capacity to use: the arm's by default; checked against the arm."""
    if motor is None:
        return arm.motor_limits()
    if not isinstance(motor, MotorLimits) or motor.nv != arm.nv:
        raise TaskError(f"motor must be a robot.MotorLimits for {arm.nv} joints, got {motor!r}")
    return motor


def _minima(m_hi: np.ndarray) -> list[tuple[float, float, int, int]]:
    """The sampled bound's interior local minima, the tightest four of each joint, tightest
    first: (value, dip, joint, sample). ``dip`` is the larger step to a neighbour: a smooth
    minimum between the neighbours lies less than a quarter of it below the sample (for a
    parabola through the three, c h² / 4 against c h (h + 2|x*|)), so a minimum whose value
    less its dip exceeds the best so far cannot beat it and is not refined."""
    out = []
    for j in range(m_hi.shape[1]):
        col = m_hi[:, j]
        interior = np.flatnonzero((col[1:-1] <= col[:-2]) & (col[1:-1] <= col[2:])) + 1
        for k in interior[np.argsort(col[interior])][:4]:
            if not np.isfinite(col[k]):  # unbounded there and at both neighbours
                continue
            dip = max(col[k - 1] - col[k], col[k + 1] - col[k])
            out.append((float(col[k]), float(dip), j, int(k)))
    return sorted(out)


def quintic_capacity(
    arm: Arm,
    task: Task,
    *,
    dt: float = 1e-3,
    motor: MotorLimits | None = None,
    refine: bool = True,
) -> TrajectoryCapacity:
    """The capacity along the task's quintic rest-to-rest path from q0 to qf in T.

    Sampled every ``dt`` s; with ``refine`` the binding instants are then located in
    continuous time (bounded scalar minimisation around the few tightest samples), so the
    result is exact to about 1e-9 relative, not only at the samples.
    """
    Task.require(task).check(arm)
    dt = number("dt", dt, 0.0, task.duration, TaskError, "s (duration)", low_open=True)
    if task.duration / dt > MAX_SAMPLES:
        raise TaskError(f"duration / dt exceeds {MAX_SAMPLES} samples; use a larger dt")
    motor = _motor(arm, motor)
    path = task.quintic()
    n = max(2, round(task.duration / dt) + 1)
    t = np.linspace(0.0, task.duration, n)
    q, v, a = path.sample(t)
    result = trajectory_capacity(arm, t, q, v, a, motor, limits=task.limits)
    if not refine or not np.isfinite(result.capacity):
        return result

    parts = native.torque_parts_kernel(arm)  # the compiled call itself, checks done once
    friction = arm.drives.has_friction

    def m_hi_at(s: float, joint: int) -> float:
        qs, vs, as_ = path.sample(np.array([s]))  # one sample, (1, nv) each
        kap, ph = parts(qs, vs, as_) if parts is not None else arm.torque_parts(qs, vs, as_)
        if friction:
            kap = arm.plus_friction(np.asarray(kap), vs)
        lo, hi = motor.bounds(vs[0])
        value = _upper(float(kap[0][joint]), float(ph[0][joint]), float(lo[joint]),
                       float(hi[joint]))  # fmt: skip
        # unbounded where Φ is exactly 0 (a joint the payload does not load, beside samples
        # where its rounding is not 0): finite for the minimiser's arithmetic
        return min(value, UNBOUNDED)

    lo, hi = motor.bounds(v)
    m_hi = _bounds(result.kappa, result.phi, lo, hi)[1]
    best, best_t, best_j = result.capacity, result.binding_time, result.binding_joint
    from scipy.optimize import minimize_scalar  # here: its import takes 0.6-0.8 s

    step = t[1] - t[0]
    for value, dip, j, k in _minima(m_hi):
        if value - dip > best:  # its minimum between the neighbours cannot reach the best
            continue
        opt = minimize_scalar(
            lambda s, j=j: m_hi_at(s, j),
            bounds=(max(0.0, t[k] - step), min(task.duration, t[k] + step)),
            method="bounded",
            options={"xatol": 1e-12},
        )
        if opt.fun < best:
            best, best_t, best_j = float(opt.fun), float(opt.x), arm.joint_names[j]
    return TrajectoryCapacity(best, result.lower, best_t, best_j, t, q, v, result.kappa, result.phi)


def trajectory_method(problem: CapacityProblem, options: TrajectoryOptions) -> Capacity:
    """The registry's trajectory method: the exact capacity along the task's quintic."""
    start = time.perf_counter()
    arm, task, motor = problem.arm, problem.task, problem.motor
    given = task.motion
    try:
        if given is None:
            tc = quintic_capacity(arm, task, motor=motor)
        else:  # a user's own motion: exact at its samples
            tc = trajectory_capacity(arm, given.t, given.q, given.v, given.a, motor,
                                     limits=task.limits)  # fmt: skip
    except InfeasibleAtZero as exc:
        return Capacity.infeasible("trajectory", exc, time.perf_counter() - start)
    if arm.drives.has_thermal:
        tc, thermal = _thermal(arm, task, tc)
        if thermal is not None:
            hot = InfeasibleAtZero(thermal, kind=BindingKind.THERMAL)
            return Capacity.infeasible("trajectory", hot, time.perf_counter() - start)
    found = tc.status == Status.FOUND
    carried = tc.capacity if found else tc.lower
    along = "the quintic path" if given is None else "the given trajectory"
    reason = f"the motor bound along {along}" if found else "no payload loads the motors"
    kind = BindingKind.MOTOR if found else BindingKind.OTHER
    if found and tc.binding_time is None:
        kind = BindingKind.THERMAL
        reason = (
            f"the RMS torque of {tc.binding_joint} over the cycle ({task.duration:g} s "
            f"and a dwell of {task.dwell:g} s, repeated) reaches its continuous torque"
        )
    binding = Binding(
        tc.binding_joint if found else None, tc.binding_time if found else None, reason, kind
    )
    motion = Motion(tc.t, tc.q, tc.v, tc.tau, carried)
    return Capacity(
        "trajectory", tc.status, tc.capacity if found else None, binding, motion,
        time.perf_counter() - start, 0, tc,
    )  # fmt: skip


def _thermal(arm: Arm, task: Task, tc: TrajectoryCapacity):
    """The trajectory capacity with the motors' continuous torques (the smaller of the peak
    and the thermal capacity, :func:`payload.problem.thermal.thermal_capacity`; exact), and the
    reason when no payload is within them (else None)."""
    from dataclasses import replace

    from ..problem.thermal import thermal_capacity

    th = thermal_capacity(arm, tc.t, tc.q, tc.kappa, tc.phi, task.dwell)
    lower = max(tc.lower, th.lower)
    if th.capacity < lower:
        return tc, (
            f"the RMS torque of {th.joint} over the cycle ({task.duration:g} s and a dwell of "
            f"{task.dwell:g} s, repeated) exceeds its continuous torque "
            f"{arm.drives.continuous[arm.joint_names.index(th.joint)]:g} N m for any payload"
        )
    if th.capacity < tc.capacity:
        return replace(tc, capacity=th.capacity, lower=lower, binding_time=None,
                       binding_joint=th.joint), None  # fmt: skip
    return replace(tc, lower=lower), None
