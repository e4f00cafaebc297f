"""One shape for every capacity method: what it is called with, and what it answers.

A method is a function ``method(arm, task, options) -> Capacity``, registered by name in
:mod:`payload.methods.registry`. Its answer, :class:`Capacity`, is the same for all: the capacity in
kg (None when there is none), its :class:`~payload.status.Status`, what binds (joint, time,
reason), the motion behind it, the wall time, and the method's own detailed result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from adaptive import ControlLaw, SimulationResult
from robot import MotorLimits
from robot.checks import number, whole

from . import settings
from .status import Status

SOLVERS = ("ipopt", "slsqp")
"""The optimal program's NLP solvers (:mod:`payload.methods.optimal`)."""


@dataclass(frozen=True)
class Options:
    """Settings of the capacity methods; each method reads the ones it needs.

    ``controller`` (closed loop; default: :func:`adaptive.default_gains`' rule with the
    estimate projected onto [0, max_upper]); ``motor`` (default the arm's constant effort
    limits); ``upper``, ``max_upper``, ``resolution`` (kg, the searches); ``saturate``
    (False: Korayem's |τ| <= U throughout); ``progress`` (a progress line on stderr);
    ``knots``, ``optimal_gap`` and ``solver`` (the optimal program's first mesh, the
    estimated gap to the optimum at which its refinement stops, and its NLP solver:
    ``slsqp`` or ``ipopt``); ``engine`` (the closed loop's simulator: ``auto``,
    ``compiled`` or ``python``, :func:`adaptive.simulate`).
    """

    controller: ControlLaw | None = None
    motor: MotorLimits | None = None
    upper: float = settings.UPPER
    max_upper: float | None = None
    resolution: float = settings.RESOLUTION
    saturate: bool = True
    progress: bool = False
    knots: int = 20
    optimal_gap: float = settings.OPTIMAL_GAP
    solver: str = "ipopt"
    engine: str = "auto"

    def __post_init__(self) -> None:
        from .exceptions import PayloadError

        for name in ("upper", "resolution") + (("max_upper",) if self.max_upper else ()):
            value = getattr(self, name)
            number(name, value, 0.0, settings.MAX_PAYLOAD, PayloadError, "kg", low_open=True)
        whole("knots", self.knots, 3, 400, PayloadError)
        number("optimal_gap", self.optimal_gap, 0.0, 0.5, PayloadError)
        if self.solver not in SOLVERS:
            raise PayloadError(f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        for name in ("saturate", "progress"):
            if not isinstance(getattr(self, name), bool):
                raise PayloadError(f"{name} must be True or False, got {getattr(self, name)!r}")

    @classmethod
    def of(cls, **options: object) -> Options:
        """Options from keywords; an unknown one is a :class:`PayloadError` naming the
        fields."""
        from .exceptions import PayloadError

        known = [f.name for f in fields(cls)]
        unknown = [k for k in options if k not in known]
        if unknown:
            raise PayloadError(f"no option {unknown[0]!r}; options: {', '.join(known)}")
        return cls(**options)  # type: ignore[arg-type]

    @property
    def search_cap(self) -> float:
        """kg: the largest payload a method may report (the grown bracket's cap)."""
        return self.max_upper if self.max_upper is not None else max(self.upper, settings.MAX_UPPER)


@dataclass(frozen=True)
class Binding:
    """What sets the capacity: a joint and a time (s) where known, and why, in words."""

    joint: str | None
    time: float | None
    reason: str

    def to_dict(self) -> dict:
        return {"joint": self.joint, "time": self.time, "reason": self.reason}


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

    @classmethod
    def infeasible(cls, method: str, reason: str, wall_time: float) -> Capacity:
        """The answer of a task that cannot be done even without payload."""
        return cls(
            method, Status.INFEASIBLE_AT_ZERO, None, Binding(None, None, reason), None,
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
