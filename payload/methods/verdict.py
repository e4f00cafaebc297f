"""Is a payload feasible on a task under a controller? The verdict and its margin."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adaptive import ControlLaw, RunStatus, SimulationResult, simulate
from adaptive.kernels import payload_positions
from robot import Arm, MotorLimits

from ..limits import first_violation
from ..task import Task
from .references import reference_for


@dataclass(frozen=True)
class Verdict:
    """The verdict on one payload.

    ``margin`` is the largest distance (m) of the payload frame from qf's position over
    [T, T + hold]; feasible needs margin <= tolerance. Without saturation ``torque_ratio``
    is the worst |τ_i| / U_i over the run (usage of the speed-torque bound in general), and
    feasible needs it <= 1 too.
    """

    payload: float
    feasible: bool
    margin: float
    torque_ratio: float | None
    reason: str
    simulation: SimulationResult = field(repr=False, compare=False)

    @property
    def conclusive(self) -> bool:
        """False when the simulation could not say (out of its step budget, or the
        integrator failed): the verdict "infeasible" is then no verdict at all."""
        return self.simulation is None or RunStatus(self.simulation.status).conclusive

    def to_dict(self) -> dict:
        return {
            "payload": self.payload,
            "feasible": self.feasible,
            "margin": self.margin,
            "torque_ratio": self.torque_ratio,
            "reason": self.reason,
            "conclusive": self.conclusive,
        }


def feasibility(
    arm: Arm,
    controller: ControlLaw,
    task: Task,
    payload: float,
    saturate: bool = True,
    *,
    motor: MotorLimits | None = None,
    reference: object = None,
    **simulate_options: object,
) -> Verdict:
    """Simulate the task with ``payload`` (kg) and judge it (see :class:`Verdict`).

    ``reference``: the desired motion (a :class:`~payload.task.ReferenceKind` or its name, a
    :class:`adaptive.Reference` or a constant q_d); default the controller's own: the
    quintic for a tracking law (:mod:`adaptive.tracking`), the step to qf for the paper's.
    The verdict is the same for every law and reference: the payload frame within the
    tolerance of qf's position over [T, T + hold], and the motors able to hold the payload at
    rest at q0 (where the task starts at rest) and at qf (where it ends)."""
    Task.require(task).check(arm)
    motor = motor if motor is not None else arm.motor_limits()
    if reference is None or isinstance(reference, str):
        reference = reference_for(arm, task, reference, controller)
    run = simulate(
        arm,
        controller,
        task.q0,
        reference,
        task.horizon,
        payload=payload,
        saturate=saturate,
        motor=motor,
        **simulate_options,  # type: ignore[arg-type]
    )
    target = arm.payload_position(task.qf)
    window = run.t >= task.duration - 1e-12
    usage = None if saturate else motor.usage(run.tau, run.v)
    ratio = None if usage is None else float(np.max(usage))
    if not run.completed or not window.any():
        return Verdict(float(payload), False, float("inf"), ratio, run.message or run.status, run)
    # the same forward kinematics, without a Python loop after a compiled run
    positions = payload_positions(arm, run.q[window], compiled=run.engine == "compiled")
    margin = float(np.max(np.linalg.norm(positions - target, axis=1)))
    reasons = []
    unheld = _unheld(arm, task, motor, payload)
    if unheld:
        reasons.append(unheld)
    if task.limits:
        broken = first_violation(arm, run.t, run.q, run.v)
        if broken:
            reasons.append(broken)
    if margin > task.tolerance:
        reasons.append(
            f"payload frame {margin * 1e3:.2f} mm from the goal after T "
            f"(tolerance {task.tolerance * 1e3:g} mm)"
        )
    if ratio is not None and ratio > 1.0:
        k, i = np.unravel_index(np.argmax(usage), usage.shape)
        reasons.append(
            f"torque demand {ratio:.3f} x the motor capacity "
            f"({arm.joint_names[i]} at t = {run.t[k]:.3f} s)"
        )
    feasible = not reasons
    return Verdict(
        float(payload), feasible, margin, ratio, "; ".join(reasons) if reasons else "ok", run
    )


def _unheld(arm: Arm, task: Task, motor: MotorLimits, payload: float) -> str | None:
    """Why the motors cannot hold ``payload`` at rest at q0 or qf, or None: the task starts
    and ends at rest, so a loop that lets the arm sag at the start (a tracking law carrying
    more than the holding capacity) does not do the task."""
    rest = np.zeros((1, arm.nv))
    for end, q in (("q0", task.q0), ("qf", task.qf)):
        usage = motor.usage(arm.gravity_torque(q, payload)[None, :], rest)[0]
        i = int(np.argmax(usage))
        if usage[i] > 1.0 + 1e-12:
            return (
                f"the motors cannot hold {payload:.4g} kg at rest at {end} (joint "
                f"{arm.joint_names[i]} needs {usage[i]:.3f} x its capacity)"
            )
    return None
