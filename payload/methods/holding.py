"""The holding capacity: the largest payload the motors hold still at the task's two ends.

A rest-to-rest task starts at rest at q0 and ends at rest at qf, so whatever the motion in
between, the motors must hold the payload still there: τ = G(q) + Φ_g(q) m within the
bounds at q0 and at qf. That is a closed form (τ is affine in m), an upper bound on every
rest-to-rest capacity: the path and optimal methods are bounded by it, and say so when it is
what binds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot import Arm, MotorLimits

from ..exceptions import InfeasibleAtZero
from ..problem.capacity import BindingKind
from ..problem.task import Task
from .trajectory import TrajectoryCapacity, trajectory_capacity


@dataclass(frozen=True)
class Holding:
    """The holding capacity (kg), the joint that limits it and where: ``"q0"`` (t = 0) or
    ``"qf"`` (t = T)."""

    capacity: float
    joint: str
    end: str
    time: float

    @property
    def reason(self) -> str:
        return f"holding the payload at rest at {self.end} (joint {self.joint}'s motor)"


def at_rest(arm: Arm, task: Task, motor: MotorLimits | None) -> TrajectoryCapacity:
    """The payload interval of holding still at q0 (t = 0) and at qf (t = T): the
    trajectory capacity of those two samples at rest (the static method's too);
    :class:`InfeasibleAtZero` if the motors cannot hold even the arm alone there."""
    rest = np.zeros((2, arm.nv))
    ends = np.stack((task.q0, task.qf))
    try:
        return trajectory_capacity(arm, [0.0, task.duration], ends, rest, rest, motor, limits=False)
    except InfeasibleAtZero as exc:
        detail = str(exc).split(": ", 1)[-1]
        raise InfeasibleAtZero(
            f"the motors cannot hold the arm at rest at q0 (t = 0) or qf (t = "
            f"{task.duration:g} s) even without payload: {detail}",
            kind=BindingKind.HOLDING,
        ) from exc


def holding_capacity(arm: Arm, task: Task, motor: MotorLimits) -> Holding:
    """The holding capacity of ``task`` (closed form); :class:`InfeasibleAtZero` if the
    motors cannot hold even the arm alone at q0 or qf."""
    found = at_rest(arm, task, motor)
    end = "q0" if found.binding_time == 0.0 else "qf"
    return Holding(found.capacity, found.binding_joint, end, found.binding_time)
