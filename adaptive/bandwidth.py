"""The tracking laws' gain rule: a bandwidth per joint from the motors, the reference's demand
and the arm's inertia (:class:`~adaptive.tracking.SlotineLi`,
:class:`~adaptive.tracking.DesiredCompensation`).

Along a reference q_d(t) the feedforward carries the arm's own dynamics, so the feedback is
left only the tracking error and the payload the estimate has not learnt yet. For joint i:

- the demand: the peak |κ_i(q_d, q̇_d, q̈_d)| of the arm without payload along the reference,
  sampled; the spare torque U_i - peak (at least :data:`MIN_SPARE` U_i);
- ω_i = min(√(spare_i / (e_sat M_ii)), :data:`MAX_BANDWIDTH`) (rad/s), M_ii the mass matrix
  at the goal: the spare torque reached at an error of e_sat = 0.05 rad, capped where an
  explicit integrator (and a real drive's servo rate) would have to follow too fast a loop;
- Slotine-Li: K = 2 M_ii ω_i (on s), Λ = ω_i / 2, so that its feedback K s is the critically
  damped PD Kp = M ω², Kv = 2 M ω;
- DCAL: Kv = 2 M_ii ω_i (on r), Λ = ω_i / 4, Kp = M_ii ω_i² / 2 (its feedback is then
  Kp + Kv Λ = M ω² on e and 2 M ω on ė), and k_n = min(Kv) / (0.1 rad)²: the nonlinear
  damping doubles at an error of 0.1 rad;
- Γ = :data:`ADAPTATION` ω_min² / (Φ_gᵀ M⁻¹ Φ_g) at the goal (Γ = 1 where gravity does not
  see the payload): the estimate's gain scaled by the payload's effect on the accelerations,
  so that it is learnt within the first part of the motion. The factor was measured: with
  ω_min² / 2 instead (the quasi-static estimate of a rate ω_min / 4) a UR10 carrying 75 % of
  its trajectory capacity had learnt only 10.7 of 13.5 kg at T and ended 29 mm off; with 4
  every arm of the README's table ends within 1 mm.

The velocity limits bind the reference itself (a quintic's peak speed is 1.875 Δ / T); the
loop that follows it closely adds little to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot import Arm

from .laws import GAIN_LIMITS
from .sampling import bandwidth_cap
from .tracking import DesiredCompensation, SlotineLi
from .trajectory import Reference


@dataclass(frozen=True)
class TrackingGains:
    """The rule's bandwidths (rad/s), the mass matrix's diagonal at the goal (kg m²) and Γ."""

    omega: np.ndarray
    inertia: np.ndarray
    gamma: float

    def slotine_li(self, bounds=None, estimate: str = "mass") -> SlotineLi:
        k = np.minimum(2.0 * self.inertia * self.omega, GAIN_LIMITS["kv"])
        return SlotineLi(k, 0.5 * self.omega, self.gamma, bounds=bounds, estimate=estimate)

    def dcal(self, bounds=None, estimate: str = "mass") -> DesiredCompensation:
        kv = np.minimum(2.0 * self.inertia * self.omega, GAIN_LIMITS["kv"])
        kp = np.minimum(0.5 * self.inertia * self.omega**2, GAIN_LIMITS["kp"])
        kn = float(kv.min()) / NONLINEAR_ERROR**2
        return DesiredCompensation(
            kp, kv, 0.25 * self.omega, self.gamma, kn=min(kn, 1e8), bounds=bounds,
            estimate=estimate,
        )  # fmt: skip

    def to_dict(self) -> dict:
        return {"omega": self.omega.tolist(), "gamma": self.gamma}


SATURATION_ERROR = 0.05
"""rad: the error at which a joint's feedback reaches its spare torque."""
MAX_BANDWIDTH = 30.0
"""rad/s: the fastest loop the rule gives."""
MIN_SPARE = 0.2
"""The spare torque is at least this fraction of the motor's."""
NONLINEAR_ERROR = 0.1
"""rad: the error at which DCAL's nonlinear damping equals its linear damping."""
SAMPLES = 201
"""Points of the reference where its demand is evaluated."""
ADAPTATION = 4.0
"""Γ = ADAPTATION ω_min² / (Φ_gᵀ M⁻¹ Φ_g) (see the module)."""


def tracking_gains(
    arm: Arm, reference: Reference, duration: float, *, period: float | None = None
) -> TrackingGains:
    """The rule's gains (see the module) for ``reference`` over [0, ``duration``] s;
    ``period``: a sampled controller's (s), which bounds each ω by
    :func:`adaptive.sampling.bandwidth_cap`."""
    motor = arm.require_effort_limit()
    t = np.linspace(0.0, duration, SAMPLES)
    qd, vd, ad = reference.sample(t)
    peak = np.abs(arm.torques(qd, vd, ad, 0.0)).max(axis=0)
    spare = np.maximum(motor - peak, MIN_SPARE * motor)
    goal = qd[-1]
    inertia = np.diag(arm.mass_matrix(goal, 0.0))
    omega = np.minimum(np.sqrt(spare / (SATURATION_ERROR * inertia)), MAX_BANDWIDTH)
    if period is not None:
        omega = bandwidth_cap(arm, goal, period, omega)
    phi = arm.gravity_regressor(goal)
    weight = float(phi @ np.linalg.solve(arm.mass_matrix(goal, 0.0), phi))
    gamma = float(ADAPTATION * omega.min() ** 2 / weight) if weight > 1e-12 else 1.0
    return TrackingGains(omega, inertia, min(gamma, GAIN_LIMITS["gamma"]))
