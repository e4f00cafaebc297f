"""Gains for any arm and move: the rules behind the defaults of the CLI and the notebooks.

Two rules, by name (:data:`GAIN_RULES`):

``"velocity_limited"`` (the default). Each joint i gets the stiffest critically damped PD
whose step response respects the joint's limits:

- ω_i = min(√(U_i / (0.05 M_ii)), 0.8 e v_max,i / |Δ_i|)  (rad/s),
  the first term full motor torque at 0.05 rad of error, the second a peak speed of
  ω Δ / e (a critically damped step from rest) at 80 % of the velocity limit;
- Kp_i = M_ii ω_i², Kv_i = 2 M_ii ω_i, with M_ii the mass matrix at the goal (no payload);
- then the step is simulated (PD with gravity compensation, zero payload): the joints are
  coupled and gravity changes along the move, so where a joint still runs faster than 90 %
  of its limit every moving joint's ω is lowered by the same factor (at most three times, by
  at most half each time, and only while that lowers the peak);
- ε0 = ω_min / 2: over a critically damped step ∫ q̃ dt = 2Δ/ω, so the update's ε0 ∫ q̃
  balances its ∫ q̃̇ = -Δ and the estimate does not drift during the move;
- Γ = 0.005 ω_min Kp_min / (ε0 ‖Φ_g(q_f)‖²): the estimate's integral action
  (Γ ε0 ‖Φ_g‖² N m/(rad s)) 200 times slower than the PD, so that the transient of a
  large move does not push the estimate away from the payload;
- last, the condition of PD with desired gravity compensation: the goal is a stable
  equilibrium only where Kp + ∂G/∂q ≻ 0 (at q = q_d + δ, M δ̈ ≈ -(Kp + ∂G/∂q) δ - Kv δ̇).
  ∂G/∂q (Pinocchio's ``computeGeneralizedGravityDerivatives``, symmetric: the Hessian of the
  potential) is evaluated along the straight path from q0 to qf; where λmin(Kp + ∂G/∂q)
  falls below :data:`STABILITY_MARGIN` times the smallest Kp, every Kp is raised by the
  same amount until it does not, and Kv set again for critical damping. On a light arm
  with soft, velocity-limited gains (Kinova's Kp of 2.5-8.5 N m/rad against ∂G/∂q down to
  -8) the goal is otherwise unstable at zero payload. The condition holds along the
  straight path only: a step can still swing the arm far from it (Kinova's issue move ends
  at another equilibrium, 1 rad away), and Kelly's global condition λmin(Kp) > max ‖∂G/∂q‖
  (23.5 N m/rad there) makes the step break the velocity limits; such arms want a tracking
  law (:mod:`adaptive.tracking`) or the paper's law along a quintic.

With it a 1 rad move of each of the three proximal joints in 2 s from mid-range is feasible
at zero payload on example-robot-data's ur5, ur10, panda and xarm7 with their velocity
limits (tested). The price of the velocity limit is a soft loop: such moves carry little
payload under this controller.

``"stiff"`` (the bundled scenarios' rule): Kp = U / 0.05 rad and Kv for critical damping at
the goal with a 5 kg payload, Γ = 20, ε0 = 2. It ignores velocity limits: on the paper's arm
(no limits that bind) it is the better loop.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import StrEnum

import numpy as np
import pinocchio as pin

from robot import Arm
from robot.checks import number

from .exceptions import GainError, SimulationError
from .laws import GAIN_LIMITS, AdaptivePD
from .sampling import bandwidth_cap


class GainRule(StrEnum):
    """The gain rules of :func:`default_gains`."""

    VELOCITY_LIMITED = "velocity_limited"
    STIFF = "stiff"


GAIN_RULES = tuple(r.value for r in GainRule)
SATURATION_ERROR = 0.05
"""rad: the error at which a stiffest joint's demand reaches its motor capacity."""
SPEED_MARGIN = 0.8
"""The fraction of a velocity limit that a step response may reach."""
CALIBRATIONS = 4
"""How many times the bandwidths are lowered after simulating the zero-payload step."""
CALIBRATION_MARGIN = 0.9
"""The fraction of a velocity limit the simulated step may reach after calibration."""
ADAPTATION_RATIO = 0.005
"""The estimate's integral action as a fraction of the PD's bandwidth."""
STABILITY_MARGIN = 0.5
"""λmin(Kp + ∂G/∂q) along the move is kept at least this times the smallest Kp."""
STABILITY_SAMPLES = 11
"""Points of the straight path from q0 to qf where ∂G/∂q is evaluated."""


@dataclass(frozen=True)
class Gains:
    """Kp (N m/rad), Kv (N m s/rad) as diagonals, Γ, ε0, and the rule that gave them."""

    kp: np.ndarray
    kv: np.ndarray
    gamma: float
    eps0: float
    rule: str

    def to_dict(self) -> dict:
        return {**asdict(self), "kp": self.kp.tolist(), "kv": self.kv.tolist()}

    def controller(
        self, bounds: tuple[float, float] | None = None, estimate: str = "mass"
    ) -> AdaptivePD:
        """The adaptive PD with these gains (``bounds``: the estimate's projection, kg)."""
        return AdaptivePD(self.kp, self.kv, self.gamma, self.eps0, bounds=bounds, estimate=estimate)


def default_gains(
    arm: Arm, q0: object, qf: object, rule: str = "velocity_limited", *, period: float | None = None
) -> Gains:
    """The gains of ``rule`` (see the module) for the move from ``q0`` to ``qf`` (rad).
    ``period``: a sampled controller's (s): the velocity-limited rule keeps each joint's
    fastest pole within
    :func:`adaptive.sampling.bandwidth_cap`."""
    if rule not in GAIN_RULES:
        raise GainError("rule", rule, f"must be one of {', '.join(GAIN_RULES)}")
    if period is not None:  # a sampled controller's, as adaptive.Sampling makes it
        number("period", period, 0.0, 1e5, SimulationError, "s", low_open=True)
    start, goal = arm.check_q(q0, "q0"), arm.check_q(qf, "qf")
    motor = arm.require_effort_limit()
    if rule == "stiff":
        kp = motor / SATURATION_ERROR
        kv = 2.0 * np.sqrt(kp * np.diag(arm.mass_matrix(goal, 5.0)))
        return Gains(_capped("kp", kp), _capped("kv", kv), 20.0, 2.0, rule)
    return _stable(arm, start, goal, _velocity_limited(arm, start, goal, motor, period))


def stability_margin(arm: Arm, kp: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """min over the straight path from ``start`` to ``goal`` of λmin(Kp + ∂G/∂q) (N m/rad):
    positive where PD with desired gravity compensation holds the goal (see the module)."""
    model = arm.model
    data = model.createData()
    gain = np.diag(kp) if np.ndim(kp) == 1 else np.asarray(kp, dtype=float)
    worst = np.inf
    for s in np.linspace(0.0, 1.0, STABILITY_SAMPLES):
        q = start + s * (goal - start)
        hessian = np.asarray(pin.computeGeneralizedGravityDerivatives(model, data, q))
        worst = min(worst, float(np.linalg.eigvalsh(gain + 0.5 * (hessian + hessian.T))[0]))
    return worst


def _stable(arm: Arm, start: np.ndarray, goal: np.ndarray, gains: Gains) -> Gains:
    """The gains with every Kp raised by δ where λmin(Kp + ∂G/∂q) < c min(Kp), c the
    STABILITY_MARGIN: adding δ to each Kp adds δ to both sides' λmin and min, so
    δ = (c min(Kp) - λmin) / (1 - c) meets the margin with the raised gains."""
    c = STABILITY_MARGIN
    margin = stability_margin(arm, gains.kp, start, goal)
    if margin >= c * float(gains.kp.min()):
        return gains
    kp = _capped("kp", gains.kp + (c * float(gains.kp.min()) - margin) / (1.0 - c))
    inertia = np.diag(arm.mass_matrix(goal, 0.0))
    kv = _capped("kv", 2.0 * np.sqrt(kp * inertia))
    return Gains(kp, kv, gains.gamma, gains.eps0, gains.rule)


def _velocity_limited(
    arm: Arm, start: np.ndarray, goal: np.ndarray, motor: np.ndarray, period: float | None = None
) -> Gains:
    """The velocity-limited rule's gains (see the module), before the stability margin."""
    rule = "velocity_limited"
    inertia = np.diag(arm.mass_matrix(goal, 0.0))
    step = np.abs(goal - start)
    vmax = arm.velocity_limits
    stiff = np.sqrt(motor / (SATURATION_ERROR * inertia))
    if period is not None:
        stiff = bandwidth_cap(arm, goal, period, stiff)
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(step > 0, SPEED_MARGIN * np.e * vmax / step, np.inf)
    omega = np.minimum(stiff, speed)
    moving = step > 0
    worst = _overspeed(arm, start, goal, inertia, omega, vmax)
    for _ in range(CALIBRATIONS):
        # the joints are coupled and gravity changes along the move: where the PD's own
        # zero-payload step runs faster than the margin, slow the whole move (every moving
        # joint's bandwidth by the same factor: a softer joint alone would only be swung
        # further by the others), by at most half at a time, and only while it helps (a
        # loop too soft to hold against gravity runs faster, not slower)
        if worst <= 1.0 or not moving.any():
            break
        trial = np.where(moving, omega * max(0.5, 1.0 / worst), omega)
        again = _overspeed(arm, start, goal, inertia, trial, vmax)
        if again >= worst:
            break
        omega, worst = trial, again
    kp = _capped("kp", inertia * omega**2)
    kv = _capped("kv", 2.0 * inertia * omega)
    eps0 = float(min(0.5 * omega.min(), GAIN_LIMITS["eps0"]))
    phig = arm.gravity_regressor(goal)
    norm2 = float(phig @ phig)
    gamma = ADAPTATION_RATIO * omega.min() * kp.min() / (eps0 * norm2) if norm2 > 0 else 20.0
    return Gains(kp, kv, float(min(gamma, GAIN_LIMITS["gamma"])), eps0, rule)


def _overspeed(arm, start, goal, inertia, omega, vmax) -> float:
    """The simulated step's worst peak speed over CALIBRATION_MARGIN times its limit."""
    peak = _peak_speed(arm, start, goal, inertia, omega)
    return float(np.max(peak / (CALIBRATION_MARGIN * vmax)))


def _peak_speed(
    arm: Arm, start: np.ndarray, goal: np.ndarray, inertia: np.ndarray, omega: np.ndarray
) -> np.ndarray:
    """Per joint, the largest |q̇| of the PD's move at zero payload (rad/s), simulated over
    the first 4 / ω_min s (the peak of a critically damped step is at 1 / ω) of the moving
    joints, the others held (0 for them)."""
    from .laws import PDGravity
    from .simulate import simulate

    moving = start != goal
    kp, kv = _capped("kp", inertia * omega**2), _capped("kv", 2.0 * inertia * omega)
    if moving.any() and not moving.all():
        # the joints the move leaves still held where they are (their stiff PD holds them;
        # a tree robot's fingers and other arm simulated stiff cost tiago 23 s of 24)
        arm, start, goal = arm.with_joints_held(start, ~moving), start[moving], goal[moving]
        kp, kv, omega = kp[moving], kv[moving], omega[moving]
    horizon = float(min(5.0, 4.0 / omega.min()))
    run = simulate(arm, PDGravity(kp, kv), start, goal, horizon, dt=min(1e-3, horizon / 10))
    peak = np.zeros(moving.shape)
    peak[moving if not moving.all() and moving.any() else slice(None)] = np.abs(run.v).max(axis=0)
    return peak


def _capped(name: str, gain: np.ndarray) -> np.ndarray:
    return np.minimum(gain, GAIN_LIMITS[name])
