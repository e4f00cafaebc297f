"""Is a payload feasible on a task under a controller? The verdict and its margin."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from adaptive import ControlLaw, RunStatus, SimulationResult
from adaptive.kernels import payload_positions
from adaptive.simulate import prepare
from robot import Arm, MotorLimits
from robot.checks import payload_mass

from ..problem.capacity import BindingKind
from ..problem.limits import first_violation
from ..problem.task import Task
from .references import reference_for


@dataclass(frozen=True)
class Verdict:
    """The verdict on one payload.

    ``margin`` is the largest distance (m) of the payload frame from qf's position over
    [T, T + hold]; feasible needs margin <= tolerance. Without saturation ``torque_ratio``
    is the worst |τ_i| / U_i over the run (usage of the speed-torque bound in general), and
    feasible needs it <= 1 too.

    ``excess`` says how far the payload is from the verdict's turning: :func:`excess` of the
    largest of the criteria's ratios to their bounds (margin / tolerance, the torque ratio,
    the holding usage), <= 0 when those hold; None when the verdict has no such measure (a
    run that did not finish, a joint limit broken). The search places its steps by it
    (:func:`payload.methods.search.search`); it decides nothing.
    """

    payload: float
    feasible: bool
    margin: float
    torque_ratio: float | None
    reason: str
    simulation: SimulationResult = field(repr=False, compare=False)
    excess: float | None = field(default=None, compare=False)
    kind: BindingKind = field(default=BindingKind.OTHER, compare=False)
    """What the first reason is (:class:`~payload.problem.capacity.BindingKind`; ``other`` when
    feasible, or when the run stopped undecided)."""
    joint: str | None = field(default=None, compare=False)
    """The joint the first reason names, where it names one."""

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
            "kind": self.kind.value,
            "conclusive": self.conclusive,
        }


def excess(ratio: float) -> float:
    """A verdict's :attr:`Verdict.excess` from its largest ratio to a bound (1 on the
    bound): sqrt(ratio) - 1. Past the capacity the tracking margin grows faster than the
    payload (5.0, 7.3, 12.3, 26.3 mm at 1, 1.1, 1.25 and 1.5 times it on a cell of the paper's
    workspace map); of the transforms tried there (the ratio less 1, its logarithm, its 0.3,
    0.5 and 0.7 powers), the square root and the 0.3 power left the search the fewest
    simulations (390 and 385 over the map's 55 answers, against 401 and 494 for the
    logarithm and the ratio itself)."""
    return math.sqrt(max(ratio, 0.0)) - 1.0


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

    ``reference``: the desired motion (a :class:`~payload.problem.task.ReferenceKind` or its name, a
    :class:`adaptive.Reference` or a constant q_d); default the controller's own: the
    quintic for a tracking law (:mod:`adaptive.tracking`), the step to qf for the paper's.
    The verdict is the same for every law and reference: the payload frame within the
    tolerance of qf's position over [T, T + hold], and the motors able to hold the payload at
    rest at q0 (where the task starts at rest) and at qf (where it ends)."""
    judge = Judge(arm, controller, task, saturate, motor=motor, reference=reference,
                  **simulate_options)  # fmt: skip
    return judge(payload)


class Judge:
    """:func:`feasibility` of one task for any payload, with what does not depend on the
    payload done once (a search calls it 15-20 times): the task checked, the reference
    made, the simulation's arguments checked and its law bound (:func:`adaptive.prepare`),
    the goal's position, and the gravity terms at q0 and qf for the holding check."""

    def __init__(
        self,
        arm: Arm,
        controller: ControlLaw,
        task: Task,
        saturate: bool = True,
        *,
        motor: MotorLimits | None = None,
        reference: object = None,
        **simulate_options: object,
    ) -> None:
        Task.require(task).check(arm)
        self.arm, self.task, self.saturate = arm, task, saturate
        self.motor = motor if motor is not None else arm.motor_limits()
        if reference is None or isinstance(reference, str):
            reference = reference_for(arm, task, reference, controller)
        self.prepared = prepare(arm, controller, task.q0, reference, task.horizon,
                                saturate=saturate, motor=self.motor,
                                **simulate_options)  # type: ignore[arg-type]  # fmt: skip
        self.target = arm.payload_position(task.qf)
        # G(q, m) = G0(q) + Φ_g(q) m at the two ends (eq 32), for the holding check
        self.ends = [(end, *arm.gravity_terms(q)) for end, q in (("q0", task.q0), ("qf", task.qf))]

    def __call__(self, payload: float) -> Verdict:
        arm, task, motor = self.arm, self.task, self.motor
        payload = payload_mass(payload)  # an InvalidPayload for a mass < 0, NaN or not a number
        held, unheld = self._held(payload)
        if unheld:
            # decided without a simulation: the motors cannot hold the payload at rest at an
            # end, which every verdict requires (an overloaded run would be integrated to
            # its end, or out of its step budget, to say the same)
            return Verdict(float(payload), False, float("inf"), None, unheld[0], None,
                           excess(held), BindingKind.HOLDING, unheld[1])  # fmt: skip
        run = self.prepared.run(payload)
        window = run.t >= task.duration - 1e-12
        usage = None if self.saturate else motor.usage(run.tau, run.v)
        ratio = None if usage is None else float(np.max(usage))
        if not run.completed or not window.any():
            broken = first_violation(arm, run.t, run.q, run.v) if task.limits else None
            if broken and run.t.size:  # decided before the run stopped: whatever followed
                stopped = run.message or run.status
                return Verdict(float(payload), False, float("inf"), ratio,
                               f"{broken} (the run then stopped: {stopped})", None,
                               kind=broken.kind, joint=broken.joint)  # fmt: skip
            return Verdict(float(payload), False, float("inf"), ratio, run.message or run.status,
                           run)  # fmt: skip
        # the same forward kinematics, without a Python loop after a compiled run
        positions = payload_positions(arm, run.q[window], compiled=run.engine == "compiled")
        margin = float(np.max(np.linalg.norm(positions - self.target, axis=1)))
        reasons: list[tuple[BindingKind, str | None, str]] = []  # (kind, joint, words)
        broken = first_violation(arm, run.t, run.q, run.v) if task.limits else None
        if broken:
            reasons.append((broken.kind, broken.joint, broken.text))
        if margin > task.tolerance:
            reasons.append((BindingKind.TOLERANCE, None,
                            f"payload frame {margin * 1e3:.2f} mm from the goal after T "
                            f"(tolerance {task.tolerance * 1e3:g} mm)"))  # fmt: skip
        if ratio is not None and ratio > 1.0:
            k, i = np.unravel_index(np.argmax(usage), usage.shape)
            reasons.append((BindingKind.MOTOR, arm.joint_names[i],
                            f"torque demand {ratio:.3f} x the motor capacity "
                            f"({arm.joint_names[i]} at t = {run.t[k]:.3f} s)"))  # fmt: skip
        heat, hot = self._heat(run, float(payload))
        if hot:
            reasons.append((BindingKind.THERMAL, *hot))
        feasible = not reasons
        worst = max(margin / task.tolerance, held, 0.0 if ratio is None else ratio, heat)
        kind, joint = (reasons[0][0], reasons[0][1]) if reasons else (BindingKind.OTHER, None)
        return Verdict(
            float(payload), feasible, margin, ratio,
            "; ".join(r[2] for r in reasons) if reasons else "ok",
            run, None if broken else excess(worst), kind, joint,
        )  # fmt: skip

    def _heat(self, run, payload: float) -> tuple[float, tuple[str, str] | None]:
        """The largest RMS over continuous torque of the move (to T) repeated with the task's
        dwell at rest (:mod:`payload.problem.thermal`), and (the joint, why) it is too hot (None
        when it is not, or no joint has a continuous torque)."""
        arm, task = self.arm, self.task
        continuous = arm.drives.continuous
        if not np.any(np.isfinite(continuous)):
            return 0.0, None
        from ..problem.thermal import hottest, rms_torque

        k = int(np.searchsorted(run.t, task.duration + 1e-12))
        rms = rms_torque(arm, run.t[:k], run.q[:k], run.tau[:k], payload, task.dwell)
        ratio, i = hottest(arm, rms)
        if ratio <= 1.0 + 1e-9:
            return ratio, None
        return ratio, (arm.joint_names[i], (
            f"joint {arm.joint_names[i]}'s RMS torque over the {task.duration + task.dwell:g} s "
            f"cycle, {rms[i]:.4g} N m, exceeds its continuous torque {continuous[i]:.4g} N m"
        ))  # fmt: skip

    def _held(self, payload: float) -> tuple[float, tuple[str, str] | None]:
        """The motors' largest usage holding ``payload`` at rest at q0 and qf, and (why, the
        joint) they cannot (None when they can): the task starts and ends at rest, so a loop
        that lets
        the arm sag at the start (a tracking law carrying more than the holding capacity)
        does not do the task."""
        return holding_usage(self.arm, self.motor, self.ends, payload)


def holding_usage(arm: Arm, motor: MotorLimits, ends, payload: float):
    """The motors' largest usage holding ``payload`` at rest at each of ``ends`` ((where,
    Φ_g, G0): G(q, m) = G0 + Φ_g m there), and (why, the joint) they cannot at the first
    where they cannot (None when they can)."""
    taus = np.array([g0 + payload * phi for _, phi, g0 in ends])
    usages = motor.usage(taus, np.zeros_like(taus))  # the ends in one call
    most, why = 0.0, None
    for (end, _, _), usage in zip(ends, usages, strict=True):
        i = int(np.argmax(usage))
        if usage[i] > 1.0 + 1e-12 and why is None:
            why = (
                f"the motors cannot hold {payload:.4g} kg at rest at {end} (joint "
                f"{arm.joint_names[i]} needs {usage[i]:.3f} x its capacity)",
                arm.joint_names[i],
            )
        most = max(most, float(usage[i]))
    return most, why
