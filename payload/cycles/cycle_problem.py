"""What a cycle's closed-loop capacity is of: the arm along the cycle, its motors, the closed
loop's law, and the cycle's criterion, as one value (the cycle's counterpart of
:class:`~payload.CapacityProblem`; :mod:`payload.methods.cycle_loop` and
:mod:`payload.methods.cycle_loop_times` solve it)."""

from __future__ import annotations

from dataclasses import dataclass

from adaptive import ControlLaw, Sampling
from robot import Arm, MotorLimits

from ..exceptions import PayloadError
from ..problem.capacity_problem import CapacityProblem, LoopFields, check_loop
from ..problem.task import HOLD, TOLERANCE, ReferenceKind
from .cycle import Cycle


@dataclass(frozen=True, eq=False)
class CycleProblem(LoopFields):
    """The ``arm`` along the ``cycle`` within the ``motor`` capacity (None: the arm's
    constant effort limits), under the ``controller`` (None: the arm's default law with its
    gain rule for the segment that binds, :func:`~payload.methods.cycle_loop.loop_controller`)
    following the ``reference`` (None: the law's own) at a ``sampling`` rate (None:
    continuous); each segment judged with the joint ``limits`` (or not), its end within the
    ``tolerance`` (m) over the ``hold`` (s)."""

    arm: Arm
    cycle: Cycle
    motor: MotorLimits | None = None
    controller: ControlLaw | None = None
    reference: ReferenceKind | None = None
    sampling: Sampling | None = None
    limits: bool = True
    hold: float = HOLD
    tolerance: float = TOLERANCE

    def __post_init__(self) -> None:
        if not isinstance(self.arm, Arm):
            raise PayloadError(f"arm must be a robot.Arm, got {type(self.arm).__name__}")
        if not isinstance(self.cycle, Cycle):
            raise PayloadError(
                f"cycle must be a payload.cycles.cycle.Cycle (read_cycle), got "
                f"{type(self.cycle).__name__}"
            )
        check_loop(self)

    @classmethod
    def along(cls, problem: CapacityProblem, cycle: Cycle) -> CycleProblem:
        """``cycle`` for ``problem``'s arm, motor and closed loop, with its task's criterion
        (limits, hold, tolerance)."""
        task = problem.task
        return cls(problem.arm, cycle, problem.motor, problem.controller, problem.reference,
                   problem.sampling, task.limits, task.hold, task.tolerance)  # fmt: skip
