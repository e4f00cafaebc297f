"""The arm's joint limits as part of a task: positions within range, speeds within limit.

The URDF's position and velocity limits (:attr:`robot.Arm.position_limits`,
:attr:`robot.Arm.velocity_limits`; none means unlimited) bind every capacity method unless
the task says ``limits=False``: a start or goal outside its range is refused; a motion that
leaves a range or exceeds a speed is infeasible, and the verdict names the joint, the time and
the excess.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive.kernels import first_limit_violation
from robot import Arm

from ..exceptions import TaskError
from .capacity import BindingKind

LIMIT_TOL = 1e-6
"""rad (m), rad/s (m/s): the slack on a limit (a goal on its bound, and the integrator's
rounding around it, are within)."""


def check_within(arm: Arm, q: np.ndarray, name: str) -> None:
    """Raise :class:`TaskError` if a joint of ``q`` is outside its position range."""
    lower, upper = arm.position_limits
    bad = np.flatnonzero((q < lower - LIMIT_TOL) | (q > upper + LIMIT_TOL))
    if bad.size:
        i = int(bad[0])
        unit = arm.joint_units[i]
        raise TaskError(
            f"{name}[{i}] = {q[i]:g} {unit} is outside the range of joint "
            f"{arm.joint_names[i]!r}, [{lower[i]:g}, {upper[i]:g}] {unit} (ignore the "
            "limits with limits=False)"
        )


def excess(arm: Arm, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per sample (N,), the worst excess over a position or velocity limit (<= 0 within)."""
    lower, upper = arm.position_limits
    vmax = arm.velocity_limits
    with np.errstate(invalid="ignore"):
        over = np.maximum.reduce([q - upper, lower - q, np.abs(v) - vmax])
    return np.nan_to_num(over, nan=0.0, neginf=-np.inf).max(axis=1)


def first_out(
    q: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray, vmax: np.ndarray
) -> tuple[int, int, bool] | None:
    """(sample, joint, is_speed) of the first sample with a joint out of its range or over
    its speed (a position before a speed in that sample, the first joint of each), or None
    (:func:`adaptive.kernels.first_limit_violation`, compiled where it is built)."""
    return first_limit_violation(q, v, (lower, upper, vmax), LIMIT_TOL)


@dataclass(frozen=True)
class Violation:
    """A limit broken: its kind (a position or a velocity limit), the joint, and the words
    (joint, time, excess; ``str()`` of it)."""

    kind: BindingKind
    joint: str
    text: str

    def __str__(self) -> str:
        return self.text


def first_violation(arm: Arm, t: np.ndarray, q: np.ndarray, v: np.ndarray) -> Violation | None:
    """The first limit a sampled motion breaks (:class:`Violation`), or None."""
    lower, upper = arm.position_limits
    vmax = arm.velocity_limits
    found = first_out(q, v, lower, upper, vmax)
    if found is None:
        return None
    k, i, speed = found
    units = arm.joint_units
    name = arm.joint_names[i]
    if not speed:
        return Violation(BindingKind.POSITION, name, (
            f"joint {name} leaves its range [{lower[i]:g}, {upper[i]:g}] "
            f"{units[i]} at t = {t[k]:.3f} s (q = {q[k, i]:.4g} {units[i]})"
        ))  # fmt: skip
    return Violation(BindingKind.VELOCITY, name, (
        f"joint {name} exceeds its velocity limit {vmax[i]:g} {units[i]}/s at "
        f"t = {t[k]:.3f} s (|v| = {abs(v[k, i]):.4g} {units[i]}/s)"
    ))  # fmt: skip
