"""A point-to-point task: from rest at q0 to the desired position qf within T."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from adaptive.trajectory import Quintic, Trajectory
from robot import Arm
from robot.checks import number, vector

from ..exceptions import TaskError
from .settings import HOLD, TOLERANCE

MAX_JOINT_VALUE = 100.0
"""rad (m for prismatic joints): the largest |q0|, |qf| accepted (about 16 turns)."""
DURATION_RANGE = (1e-3, 100.0)
"""s: the motion times accepted."""
MAX_HOLD = 100.0
"""s: the longest hold window accepted."""
MAX_TOLERANCE = 1.0
"""m: the largest goal tolerance accepted."""
MAX_DWELL = 3600.0
"""s: the longest dwell at rest after the move accepted (the thermal check's cycle)."""


def _joints(name: str, value: object, size: int | None = None) -> np.ndarray:
    if isinstance(value, str | bytes) or value is None:
        raise TaskError(f"{name} must be joint positions (rad or m), got {value!r}")
    try:
        n = int(np.size(value)) if size is None else size
    except Exception:  # anything that is not array-like
        raise TaskError(f"{name} must be joint positions (rad or m), got {value!r}") from None
    arr = vector(name, value, n)
    if arr.size == 0:
        raise TaskError(f"{name} must have at least one joint position")
    big = np.flatnonzero(np.abs(arr) > MAX_JOINT_VALUE)
    if big.size:
        raise TaskError(
            f"{name}[{big[0]}] = {arr[big[0]]:g} is beyond the largest joint value accepted, "
            f"|q| <= {MAX_JOINT_VALUE:g} rad (or m)"
        )
    return arr


class ReferenceKind(StrEnum):
    """The desired motion a closed-loop law follows (:mod:`payload.methods.references`): a step
    to qf (the paper's), the quintic q0 to qf in T, or the straight path's time-optimal timing
    stretched to T."""

    STEP = "step"
    QUINTIC = "quintic"
    PATH = "path"

    @classmethod
    def of(cls, value: object) -> ReferenceKind:
        try:
            return cls(value)
        except ValueError:
            names = ", ".join(k.value for k in cls)
            raise TaskError(f"reference must be one of {names}, got {value!r}") from None


@dataclass(frozen=True, eq=False)
class GivenMotion:
    """The task's motion given as samples: ``t`` (N,) from 0, ``q``, ``v``, ``a`` (N, nv) in
    the arm's joint order, and where it came from (``source``): a user's own trajectory
    (:mod:`payload.problem.motion_file` reads and completes it)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    source: str

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def __repr__(self) -> str:  # its size and where it came from, not its samples
        return (
            f"GivenMotion({self.t.size} samples of {self.q.shape[1]} joints over "
            f"{self.duration:g} s, source={self.source!r})"
        )

    def reference(self) -> Trajectory:
        """The motion as a closed-loop law's desired motion (linear between the samples)."""
        return Trajectory.from_arrays(self.t, self.q, self.v, self.a)

    def path_points(self, count: int) -> np.ndarray:
        """About ``count`` of the samples' positions evenly along the joint-space path (its
        length), ends included: the path the path method times anew."""
        step = np.linalg.norm(np.diff(self.q, axis=0), axis=1)
        share = np.concatenate(([0.0], np.cumsum(step)))
        if share[-1] <= 0.0:
            return self.q[[0, -1]]
        share /= share[-1]
        last = len(share) - 1
        pick = np.searchsorted(share, np.linspace(0.0, 1.0, count)).clip(0, last)
        return self.q[np.unique(np.concatenate(([0], pick, [last])))]

    def to_dict(self) -> dict:
        return {"source": self.source, "samples": int(self.t.size), "duration": self.duration}


@dataclass(frozen=True, eq=False)
class Task:
    """Start at rest at ``q0`` (rad); the desired position is the constant ``qf`` (rad).

    Feasible when the payload frame is within ``tolerance`` (m) of qf's position over the
    whole window [duration, duration + hold] (s).

    ``dwell`` (s) is the rest at qf after the move when the move is repeated as a cycle:
    the motors' RMS torque over the cycle (duration + dwell) is checked against their
    continuous torque (:mod:`payload.problem.thermal`); 0 (the default): the move alone.

    With ``limits`` (the default) the arm's joint limits are part of the task
    (:mod:`payload.problem.limits`): q0 and qf within the position ranges, and every motion within
    the ranges and the velocity limits.

    Bounds, checked on construction: |q| <= :data:`MAX_JOINT_VALUE`, ``duration`` in
    :data:`DURATION_RANGE`, ``hold`` <= :data:`MAX_HOLD`, ``tolerance`` <= :data:`MAX_TOLERANCE`.
    """

    q0: np.ndarray
    qf: np.ndarray
    duration: float
    tolerance: float = TOLERANCE
    hold: float = HOLD
    limits: bool = True
    dwell: float = 0.0
    motion: GivenMotion | None = None
    """The motion when it is given as samples (:mod:`payload.problem.motion_file`: a user's own
    trajectory from q0 to qf in ``duration``), in place of the quintic; None: the quintic."""

    def __init__(
        self,
        q0: object,
        qf: object,
        duration: float,
        tolerance: float = TOLERANCE,
        hold: float = HOLD,
        limits: bool = True,
        dwell: float = 0.0,
        motion: GivenMotion | None = None,
    ) -> None:
        q0a = _joints("q0", q0)
        qfa = _joints("qf", qf, q0a.shape[0])
        lo, hi = DURATION_RANGE
        object.__setattr__(self, "q0", q0a)
        object.__setattr__(self, "qf", qfa)
        object.__setattr__(self, "duration", number("duration", duration, lo, hi, TaskError, "s"))
        object.__setattr__(
            self,
            "tolerance",
            number("tolerance", tolerance, 0.0, MAX_TOLERANCE, TaskError, "m", low_open=True),
        )
        object.__setattr__(self, "hold", number("hold", hold, 0.0, MAX_HOLD, TaskError, "s"))
        if not isinstance(limits, bool):
            raise TaskError(f"limits must be True or False, got {limits!r}")
        object.__setattr__(self, "limits", limits)
        object.__setattr__(self, "dwell", number("dwell", dwell, 0.0, MAX_DWELL, TaskError, "s"))
        if motion is not None:
            if not isinstance(motion, GivenMotion):
                raise TaskError(f"motion must be a GivenMotion, got {type(motion).__name__}")
            same = motion.q.shape[1] == q0a.shape[0] and (
                np.abs(motion.q[[0, -1]] - np.stack((q0a, qfa))).max() <= 1e-12
            )
            if not same or abs(motion.duration - self.duration) > 1e-12 * max(1.0, self.duration):
                raise TaskError("a given motion must run from q0 to qf in the task's duration")
        object.__setattr__(self, "motion", motion)

    @property
    def horizon(self) -> float:
        """Simulated time, duration + hold, s."""
        return self.duration + self.hold

    def check(self, arm: Arm) -> Task:
        """Raise :class:`TaskError` unless q0 and qf fit the arm."""
        if not isinstance(arm, Arm):
            raise TaskError(f"arm must be a robot.Arm, got {type(arm).__name__}")
        if self.q0.shape[0] != arm.nv:
            raise TaskError(
                f"task has {self.q0.shape[0]} joint positions, {arm.name} has {arm.nv} "
                f"({', '.join(arm.joint_names)})"
            )
        if self.limits:
            from .limits import check_within

            check_within(arm, self.q0, "q0")
            check_within(arm, self.qf, "qf")
        return self

    def quintic(self) -> Quintic:
        """The quintic rest-to-rest path from q0 to qf in ``duration``."""
        return Quintic(self.q0, self.qf, self.duration)

    @staticmethod
    def require(task: object) -> Task:
        """``task`` if it is a :class:`Task`, else :class:`TaskError`."""
        if not isinstance(task, Task):
            raise TaskError(f"task must be a payload.Task, got {type(task).__name__}")
        return task

    def to_dict(self) -> dict:
        return {
            "q0": self.q0.tolist(),
            "qf": self.qf.tolist(),
            "duration": self.duration,
            "tolerance": self.tolerance,
            "hold": self.hold,
            "limits": self.limits,
            **({"dwell": self.dwell} if self.dwell else {}),
            **({"trajectory": self.motion.to_dict()} if self.motion is not None else {}),
        }
