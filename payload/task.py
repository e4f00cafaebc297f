"""A point-to-point task: from rest at q0 to the desired position qf within T."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adaptive.trajectory import Quintic
from robot import Arm
from robot._checks import vector

from .exceptions import TaskError


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise TaskError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        raise TaskError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return x


@dataclass(frozen=True, eq=False)
class Task:
    """Start at rest at ``q0`` (rad); the desired position is the constant ``qf`` (rad).

    Feasible when the payload frame is within ``tolerance`` (m) of qf's position over the
    whole window [duration, duration + hold] (s).
    """

    q0: np.ndarray
    qf: np.ndarray
    duration: float
    tolerance: float = 0.005
    hold: float = 0.3

    def __init__(
        self,
        q0: object,
        qf: object,
        duration: float,
        tolerance: float = 0.005,
        hold: float = 0.3,
    ) -> None:
        q0a = vector("q0", q0, int(np.size(q0)))
        qfa = vector("qf", qf, q0a.shape[0])
        object.__setattr__(self, "q0", q0a)
        object.__setattr__(self, "qf", qfa)
        object.__setattr__(self, "duration", _positive("duration", duration))
        object.__setattr__(self, "tolerance", _positive("tolerance", tolerance))
        object.__setattr__(self, "hold", _positive("hold", hold, allow_zero=True))

    @property
    def horizon(self) -> float:
        """Simulated time, duration + hold, s."""
        return self.duration + self.hold

    def check(self, arm: Arm) -> Task:
        """Raise :class:`TaskError` unless q0 and qf fit the arm."""
        if self.q0.shape[0] != arm.nv:
            raise TaskError(
                f"task has {self.q0.shape[0]} joint positions, {arm.name} has {arm.nv} "
                f"({', '.join(arm.joint_names)})"
            )
        return self

    def quintic(self) -> Quintic:
        """The quintic rest-to-rest path from q0 to qf in ``duration``."""
        return Quintic(self.q0, self.qf, self.duration)

    def to_dict(self) -> dict:
        return {
            "q0": self.q0.tolist(),
            "qf": self.qf.tolist(),
            "duration": self.duration,
            "tolerance": self.tolerance,
            "hold": self.hold,
        }
