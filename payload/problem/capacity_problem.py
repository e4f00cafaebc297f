"""What a capacity is of: the arm, its task, its motors and the closed loop that would carry
the payload, as one value every method solves.

A method is ``method(problem, options) -> Capacity`` (:mod:`payload.methods.registry`): the
problem says *what* is asked (the same for every method: the trajectory, path and optimal
methods read its arm, task and motors; the closed loop its controller, reference and
sampling too), the method's options *how* it is answered (its bracket, mesh, solver, engine:
:mod:`payload.config.options`). :func:`payload.config.setup.build` makes one from the specs
(:attr:`~payload.config.setup.Setup.problem`); a map's cell is its base problem with the
cell's task.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from adaptive import ControlLaw, Sampling
from robot import Arm, MotorLimits

from ..exceptions import PayloadError
from .task import ReferenceKind, Task

FIELDS = ("motor", "controller", "reference", "sampling")
"""The problem's fields beside its arm and task (the keywords
:func:`~payload.methods.registry.capacity` takes for the problem, not for the method)."""


class LoopFields:
    """What a problem's motor and sampling give (:class:`CapacityProblem`'s and
    :class:`~payload.CycleProblem`'s)."""

    arm: Arm
    motor: MotorLimits | None
    sampling: Sampling | None

    @property
    def motors(self) -> MotorLimits:
        """The motor capacity that binds: ``motor``, else the arm's effort limits."""
        return self.motor if self.motor is not None else self.arm.motor_limits()

    @property
    def period(self) -> float | None:
        """s: the sampled controller's period, None in continuous time."""
        return self.sampling.period if self.sampling is not None else None


@dataclass(frozen=True, eq=False)
class CapacityProblem(LoopFields):
    """The ``arm`` carrying its payload along the ``task``, within the ``motor`` capacity
    (None: the arm's constant effort limits), under the closed loop's ``controller`` (None:
    the paper's adaptive PD with :func:`adaptive.default_gains`' rule at the task, the
    estimate projected onto [0, the search's cap]; the CLI and
    :func:`~payload.config.setup.build` give an arm other than the paper's a tracking law
    instead) following the ``reference`` (None: the law's own), evaluated continuously or at
    a ``sampling`` rate (None: continuous time). Checked when made: the task fits the arm,
    each field is of its kind."""

    arm: Arm
    task: Task
    motor: MotorLimits | None = None
    controller: ControlLaw | None = None
    reference: ReferenceKind | None = None
    sampling: Sampling | None = None

    def __post_init__(self) -> None:
        Task.require(self.task).check(self.arm)
        check_loop(self)

    def law(self, cap: float) -> ControlLaw:
        """The closed loop's law: :attr:`controller`, else the default gains' rule at the
        task (:func:`adaptive.default_gains`, at the sampling period where there is one) with
        the estimate projected onto [0, ``cap``] kg."""
        if self.controller is not None:
            return self.controller
        from adaptive import default_gains

        task = self.task
        return default_gains(self.arm, task.q0, task.qf, period=self.period).controller((0.0, cap))

    def with_task(self, task: Task) -> CapacityProblem:
        """The same problem along another ``task`` (a map's cell, a cycle's segment)."""
        return dataclasses.replace(self, task=task)


def check_loop(problem: object) -> None:
    """Check a problem's ``motor``, ``controller``, ``reference`` and ``sampling`` (each None
    or of its kind; the reference made a :class:`~payload.problem.task.ReferenceKind`), a
    :class:`~payload.exceptions.PayloadError` naming the one that is not."""
    motor, controller = problem.motor, problem.controller  # type: ignore[attr-defined]
    sampling, reference = problem.sampling, problem.reference  # type: ignore[attr-defined]
    nv = problem.arm.nv  # type: ignore[attr-defined]
    if motor is not None and (not isinstance(motor, MotorLimits) or motor.nv != nv):
        raise PayloadError(f"motor must be a robot.MotorLimits for {nv} joints, got {motor!r}")
    if controller is not None and not isinstance(controller, ControlLaw):
        raise PayloadError(
            f"controller must be an adaptive.ControlLaw, got {type(controller).__name__}"
        )
    if reference is not None:
        object.__setattr__(problem, "reference", ReferenceKind.of(reference))
    if sampling is not None and not isinstance(sampling, Sampling):
        raise PayloadError(f"sampling must be an adaptive.Sampling, got {type(sampling).__name__}")


def problem_of(arm: Arm, task: Task, values: dict) -> tuple[CapacityProblem, dict]:
    """The problem of ``arm`` and ``task`` with the problem's :data:`FIELDS` among ``values``,
    and the rest of ``values`` (the method's options)."""
    mine = {k: v for k, v in values.items() if k in FIELDS}
    rest = {k: v for k, v in values.items() if k not in FIELDS}
    return CapacityProblem(arm, task, **mine), rest  # type: ignore[arg-type]
