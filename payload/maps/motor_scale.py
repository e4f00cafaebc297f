"""The motors a payload needs: the torque per joint, and the smallest uniform scale s of the
motor capacity (stall torque and speed-torque slope both times s) that carries it.

- ``trajectory``: exact along the quintic path at its 1 ms samples: τ(t) with the payload is
  known, so s = max over t and joints of |τ| / bound(q̇) (the usage of the motors).
- the closed loop (``bisection``, ``sweep``): the same controller, the motors scaled; s by
  bisection on the verdict of one simulation with the payload (the loop's feasibility in s
  is not guaranteed monotonic: the s found is where the bisection's bracket closed).
- any other method (``optimal``, ``path``): s by bisection on "the method's capacity with the
  scaled motors is at least the payload"; the torque is the peak of its motion there.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from robot import MotorLimits

from ..config.setup import Setup
from ..exceptions import InfeasibleAtZero, PayloadError
from ..methods.registry import METHODS, get_method
from ..methods.verdict import feasibility
from ..problem.limits import first_violation
from ..problem.status import Status

SCALE_TOLERANCE = 1e-3
"""The relative width of the final bracket on the scale."""
MAX_SCALE = 64.0
"""The largest scale tried; beyond it the answer is 'at least'."""


@dataclass(frozen=True)
class MotorNeed:
    """The motors ``payload`` (kg) needs by ``method``: ``scale`` (None: not found), its
    status (``found``, ``at_least`` = beyond ``max_scale``, ``not_converged``), the peak
    torque (N m), speed (rad/s) and mechanical power |τ q̇| (W) per joint there, and how many
    evaluations it took."""

    method: str
    payload: float
    status: Status
    scale: float | None
    torque: list[float] | None
    binding_joint: str | None
    reason: str
    evaluations: int
    wall_time: float
    speed: list[float] | None = None
    power: list[float] | None = None

    def to_record(self) -> dict:
        return {
            "status": self.status.value,
            "scale": self.scale,
            "torque": self.torque,
            "speed": self.speed,
            "power": self.power,
            "binding_joint": self.binding_joint,
            "binding_reason": self.reason,
            "evaluations": self.evaluations,
        }


def scaled(motor: MotorLimits, s: float) -> MotorLimits:
    """The motor with stall torque and slope times ``s``."""
    return MotorLimits(motor.stall * s, motor.slope * s, motor.drive)


def required_motors(
    setup: Setup,
    method: str,
    payload: float,
    *,
    tolerance: float = SCALE_TOLERANCE,
    max_scale: float = MAX_SCALE,
) -> MotorNeed:
    """What ``payload`` needs on ``setup``'s task by ``method`` (see the module)."""
    if not (math.isfinite(payload) and payload >= 0):
        raise PayloadError(f"payload must be a mass >= 0 kg, got {payload!r}")
    start = time.perf_counter()
    if method == "trajectory":
        return _quintic_need(setup, payload, start)
    peaks: dict[float, np.ndarray] = {}
    carries = _carries(setup, method, payload, peaks)
    return _smallest_scale(setup, method, payload, carries, peaks, (tolerance, max_scale), start)


def _quintic_need(setup: Setup, payload: float, start: float) -> MotorNeed:
    """The trajectory method's need: the quintic's peak usage, in closed form."""
    arm, task, motor, method = setup.arm, setup.task, setup.motor, "trajectory"
    names = arm.joint_names
    path = task.quintic()
    t = np.linspace(0.0, task.duration, max(2, round(task.duration / 1e-3) + 1))
    q, v, a = path.sample(t)
    broken = first_violation(arm, t, q, v) if task.limits else None
    if broken:
        return MotorNeed(
            method, payload, Status.INFEASIBLE_AT_ZERO, None, None, None,
            f"the quintic path breaks a joint limit: {broken}", 0, time.perf_counter() - start,
        )  # fmt: skip
    tau = arm.torques(q, v, a, payload)
    usage = motor.usage(tau, v)
    k, j = np.unravel_index(np.argmax(usage), usage.shape)
    if not np.isfinite(usage[k, j]):
        return MotorNeed(
            method, payload, Status.INFEASIBLE_AT_ZERO, None, None, names[j],
            f"beyond the motor's no-load speed at t = {t[k]:.3f} s: no scale carries it",
            0, time.perf_counter() - start,
        )  # fmt: skip
    peak = _peaks(tau, v)
    return MotorNeed(
        method, payload, Status.FOUND, float(usage[k, j]), peak[0].tolist(),
        names[j], f"the quintic path's peak usage, at t = {t[k]:.3f} s", 0,
        time.perf_counter() - start, peak[1].tolist(), peak[2].tolist(),
    )  # fmt: skip


def _peaks(tau: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per joint: the peak |τ| (N m), |q̇| (rad/s) and mechanical power |τ q̇| (W)."""
    tau, v = np.asarray(tau, dtype=float), np.asarray(v, dtype=float)
    return np.abs(tau).max(axis=0), np.abs(v).max(axis=0), np.abs(tau * v).max(axis=0)


def _carries(setup: Setup, method: str, payload: float, peaks: dict):
    """``carries(s)``: whether the motors scaled by s carry ``payload`` by ``method`` (the
    peak torques of each motion that does, in ``peaks``)."""
    arm, task, motor = setup.arm, setup.task, setup.motor
    function = get_method(method)  # a clear error for an unknown name
    own_options = setup.options_for(METHODS[method].options)
    if method in ("bisection", "sweep"):
        controller = setup.controller

        def carries(s: float) -> bool:
            verdict = feasibility(
                arm, controller, task, payload, setup.search.saturate, motor=scaled(motor, s),
                engine=setup.search.engine, reference=setup.reference, sampling=setup.sampling,
            )  # fmt: skip
            if verdict.feasible:
                peaks[s] = _peaks(verdict.simulation.tau, verdict.simulation.v)
            return verdict.feasible

        return carries

    def carries_by_method(s: float) -> bool:
        problem = dataclasses.replace(setup.problem, motor=scaled(motor, s))
        try:
            result = function(problem, own_options)
        except InfeasibleAtZero:
            return False
        ok = result.status.is_answer and (result.capacity is None or result.capacity >= payload)
        if ok and result.status != Status.UNBOUNDED and result.motion is not None:
            peaks[s] = _peaks(result.motion.tau, result.motion.v)
        return ok

    return carries_by_method


def _smallest_scale(setup, method, payload, carries, peaks, limits, start) -> MotorNeed:
    """The smallest motor scale that carries the payload: doubled until it does, then
    bisected to ``tolerance`` (relative); past ``max_scale`` it is only "at least"."""
    tolerance, max_scale = limits
    motor, names = setup.motor, setup.arm.joint_names
    evaluations = 0
    lo, hi = 0.0, 1.0
    while True:
        evaluations += 1
        if carries(hi):
            break
        lo, hi = hi, hi * 2
        if hi > max_scale:
            return MotorNeed(
                method, payload, Status.AT_LEAST, max_scale, None, None,
                f"not carried with the motors scaled by {max_scale:g}", evaluations,
                time.perf_counter() - start,
            )  # fmt: skip
    while hi - lo > tolerance * hi:
        mid = 0.5 * (lo + hi)
        evaluations += 1
        if carries(mid):
            hi = mid
        else:
            lo = mid
    peak = peaks.get(hi)
    joint = None
    if peak is not None:
        joint = names[int(np.argmax(peak[0] / scaled(motor, hi).stall))]
    torque, speed, power = (None, None, None) if peak is None else (x.tolist() for x in peak)
    return MotorNeed(
        method, payload, Status.FOUND, hi, torque, joint,
        f"carried with the motors scaled by {hi:.4g}, not by {lo:.4g}", evaluations,
        time.perf_counter() - start, speed, power,
    )  # fmt: skip
