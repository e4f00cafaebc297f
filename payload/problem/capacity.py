"""One shape for every capacity method: what it is called with, and what it answers.

A method is a function ``method(problem, options) -> Capacity`` (the
:class:`~payload.CapacityProblem`, and its options, its own dataclass of
:mod:`payload.config.options`), registered by name in :mod:`payload.methods.registry`.
Its answer, :class:`Capacity`, is the same for all: the capacity in kg (None when there is
none), its :class:`~payload.problem.status.Status`, what binds (joint, time, reason), the motion
behind it, the wall time, and the method's own detailed result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from adaptive import SimulationResult

from .status import Status


class Solver(StrEnum):
    """The optimal program's NLP solvers (:mod:`payload.methods.optimal`)."""

    IPOPT = "ipopt"
    SLSQP = "slsqp"


SOLVERS = tuple(s.value for s in Solver)


class BindingKind(StrEnum):
    """What binds, in a word or two, set where the verdict is made: the motors' torque
    (``motor``), a joint's ``velocity limit`` or ``position limit``, the motors' ``holding at
    rest`` at an end, the ``tolerance`` (the closed loop misses the goal), ``thermal`` (the
    RMS torque over the cycle at a continuous torque), or ``other`` (a run that stopped, a
    search's bound)."""

    MOTOR = "motor"
    VELOCITY = "velocity limit"
    POSITION = "position limit"
    HOLDING = "holding at rest"
    TOLERANCE = "tolerance"
    THERMAL = "thermal"
    OTHER = "other"


@dataclass(frozen=True)
class Binding:
    """What sets the capacity: a joint and a time (s) where known, why in words, and its
    :class:`BindingKind`."""

    joint: str | None
    time: float | None
    reason: str
    kind: BindingKind = BindingKind.OTHER

    def short(self) -> str:
        """For a table: ``joint at t s: kind`` (as much of it as is known)."""
        where = self.joint or ""
        if self.time is not None:
            where += f" at {self.time:.2f} s"
        return f"{where}: {self.kind}" if where else self.kind

    def to_dict(self) -> dict:
        return {"joint": self.joint, "time": self.time, "reason": self.reason,
                "kind": self.kind.value}  # fmt: skip


@dataclass(frozen=True, eq=False)
class Motion:
    """The motion behind an answer: t (N,) s, q and v (N, nv), tau (N, nv) N m, with the
    payload (kg) it carries; ``simulation`` when it is a closed-loop run."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    payload: float
    simulation: SimulationResult | None = None


@dataclass(frozen=True, eq=False)
class Capacity:
    """A capacity method's answer (see the module)."""

    method: str
    status: Status
    capacity: float | None
    binding: Binding
    motion: Motion | None
    wall_time: float
    evaluations: int
    result: object = field(default=None, repr=False)

    def __repr__(self) -> str:  # the answer and its binding, not the motion's arrays
        return (
            f"Capacity(method={self.method!r}, status={self.status.value!r}, "
            f"capacity={self.capacity!r}, binding={self.binding.kind.value!r}, "
            + "".join(
                f"{name}={value!r}, "
                for name, value in (("joint", self.binding.joint), ("time", self.binding.time))
                if value is not None
            )
            + f"reason={self.binding.reason!r}, evaluations={self.evaluations}, "
            f"wall_time={self.wall_time:.3g})"
        )

    @classmethod
    def infeasible(cls, method: str, reason: str | Exception, wall_time: float) -> Capacity:
        """The answer of a task that cannot be done even without payload: why, in words, or
        the :class:`~payload.exceptions.InfeasibleAtZero` that says it (and its kind)."""
        kind = getattr(reason, "kind", None) or BindingKind.OTHER
        return cls(
            method, Status.INFEASIBLE_AT_ZERO, None, Binding(None, None, str(reason), kind), None,
            wall_time, 0,
        )  # fmt: skip

    @property
    def at_least(self) -> bool:
        return self.status == Status.AT_LEAST

    def cell(self) -> str:
        """How a table shows it: ``12.11``, ``>= 60.00``, ``not converged``, ..."""
        if self.status == Status.INFEASIBLE_AT_ZERO:
            return "infeasible"
        if self.status == Status.UNBOUNDED:
            return "unbounded"
        if self.capacity is None:
            return self.status.label
        return f"{'>= ' if self.at_least else ''}{self.capacity:.2f}"

    def title(self) -> str:
        """How a figure's title says it: ``capacity >= 5.00 kg``, ``not converged``."""
        if self.capacity is None or not math.isfinite(self.capacity):
            return self.cell()
        return f"capacity {'>= ' if self.at_least else ''}{self.capacity:.2f} kg"

    def utilisation(self, motor: object, joints: list[str]) -> dict[str, float] | None:
        """Each joint's peak |τ| / τ_max (the motor's bound at the joint's speed) along the
        motion at the capacity; None without one."""
        if self.motion is None or self.motion.tau.size == 0:
            return None
        usage = np.asarray(motor.usage(self.motion.tau, self.motion.v))  # type: ignore[attr-defined]
        peak = np.max(np.abs(usage), axis=0)
        return {j: float(u) for j, u in zip(joints, peak, strict=True)}

    def to_dict(self) -> dict:
        details = self.result.to_dict() if hasattr(self.result, "to_dict") else {}
        return {
            "method": self.method,
            "status": self.status.value,
            "capacity": self.capacity,
            "at_least": self.at_least,
            "binding": self.binding.to_dict(),
            "evaluations": self.evaluations,
            "wall_time": self.wall_time,
            "details": details,
        }
