"""The desired motion a closed-loop law follows on a task: a step to qf (the paper's), the
quintic from q0 to qf in T (the tracking laws' default), or the straight path's time-optimal
timing (toppra, at zero payload) stretched to T."""

from __future__ import annotations

import numpy as np

from adaptive import ControlLaw, Reference, Trajectory
from adaptive.registry import kind_of
from robot import Arm

from ..exceptions import InfeasibleAtZero
from ..problem.task import ReferenceKind, Task

PATH_DT = 1e-3
"""s: the sampling of the stretched path's timing (linear between samples)."""


def default_kind(controller: ControlLaw | None) -> ReferenceKind:
    """What the law follows by default (:attr:`adaptive.registry.LawKind.follows`: the
    quintic for the tracking laws, the step for the paper's law, and for any law no entry
    names)."""
    from adaptive.compensation import unwrapped

    kind = kind_of(unwrapped(controller))
    if kind is not None and kind.follows == "quintic":
        return ReferenceKind.QUINTIC
    return ReferenceKind.STEP


def reference_for(
    arm: Arm, task: Task, kind: object = None, controller: ControlLaw | None = None
) -> Reference | np.ndarray:
    """The desired motion of ``kind`` (:class:`~payload.problem.task.ReferenceKind`; None: the
    controller's default) on ``task``: qf itself for the step. A task with a given motion
    (:mod:`payload.problem.motion_file`) is followed as given, whatever the law (the path kind: its
    path, timed anew)."""
    kind = default_kind(controller) if kind is None else ReferenceKind.of(kind)
    if task.motion is not None and kind != ReferenceKind.PATH:
        return task.motion.reference()  # a user's own motion: the law follows it
    if kind == ReferenceKind.STEP:
        return task.qf
    if kind == ReferenceKind.QUINTIC:
        return task.quintic()
    return stretched_path(arm, task)


def stretched_path(arm: Arm, task: Task) -> Trajectory:
    """The straight joint-space path's fastest timing at zero payload (toppra, the arm's
    motors and velocity limits), stretched to last T: q_d(t) = p(t t_min / T), q̇_d and q̈_d
    scaled by t_min / T and its square. Raises :class:`InfeasibleAtZero` when even the
    fastest timing takes longer than T."""
    from .timing import PathTiming, path_points

    path = PathTiming(arm, task, path_points(arm, task, None), arm.motor_limits(), 400)
    timed = path.timed(0.0)
    if timed is None or float(timed.duration) > task.duration:
        took = "no timing" if timed is None else f"{float(timed.duration):.4g} s"
        raise InfeasibleAtZero(
            f"the path's fastest timing at zero payload takes {took}, more than "
            f"T = {task.duration:g} s: no reference along it"
        )
    ratio = float(timed.duration) / task.duration
    t = np.linspace(0.0, task.duration, max(2, round(task.duration / PATH_DT) + 1))
    s = t * ratio
    n = arm.nv
    q, v, a = (np.asarray(timed(s, order)).reshape(t.size, n) for order in (0, 1, 2))
    return Trajectory.from_arrays(t, q, v * ratio, a * ratio**2)
