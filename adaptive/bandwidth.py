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
- the design payload m*: the largest payload the motors carry along the reference (its
  trajectory capacity at the samples, 0 where none bounds it), and the gains' inertia
  D_i = M_ii(goal, m*), the mass matrix's diagonal with that payload at the payload frame:
  the loop keeps the bandwidth ω_i when it carries what the motors can, and is stiffer when
  it carries less. With the arm's own M_ii instead, a wrist that the payload's inertia
  multiplies (UR10's: m d² at the flange against a light link) was left so soft that the big
  joints' motion threw it past its velocity limit: DCAL carried 15-69 % of the trajectory
  capacity on twenty random UR10 moves, with D a median of 102 % (``docs/random_tasks.py``,
  docs/laws.md);
- Slotine-Li: K = 2 D_i ω_i (on s), Λ = ω_i / 2, so that its feedback K s is the critically
  damped PD Kp = D ω², Kv = 2 D ω;
- DCAL: Kv = 2 D_i ω_i (on r), Λ = ω_i / 4, Kp = D_i ω_i² / 2 (its feedback is then
  Kp + Kv Λ = D ω² on e and 2 D ω on ė), and k_n = min(Kv) / (0.1 rad)²: the nonlinear
  damping doubles at an error of 0.1 rad;
- Γ = :data:`ADAPTATION` ω_min² / (Φ_gᵀ M⁻¹ Φ_g) at the goal, M with the design payload (Γ = 1
  where gravity does not see the payload): the estimate's gain scaled by the payload's
  effect on the accelerations of the loop the gains were made for, so that it is learnt
  within the first part of the motion (with the arm's own M the stiffer design loop, whose
  smaller errors drive the estimate, learnt a UR5's m c to 0.008 kg m, not 0.006). The
  factor was measured: with ω_min² / 2 instead (the quasi-static estimate of a rate
  ω_min / 4) a UR10 carrying 75 % of its trajectory capacity had learnt only 10.7 of 13.5 kg
  at T and ended 29 mm off; with 4 every arm of the README's table ends within 1 mm.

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
    """The rule's bandwidths (rad/s), the gains' inertia D (the mass matrix's diagonal at the
    goal with the design payload, kg m²), Γ, and the design payload m* (kg)."""

    omega: np.ndarray
    inertia: np.ndarray
    gamma: float
    design_payload: float = 0.0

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
        return {"omega": self.omega.tolist(), "gamma": self.gamma,
                "design_payload": self.design_payload}  # fmt: skip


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
"""Γ = ADAPTATION ω_min² / (Φ_gᵀ M(m*)⁻¹ Φ_g) (see the module)."""


def tracking_gains(
    arm: Arm, reference: Reference, duration: float, *, period: float | None = None
) -> TrackingGains:
    """The rule's gains (see the module) for ``reference`` over [0, ``duration``] s;
    ``period``: a sampled controller's (s), which bounds each ω by
    :func:`adaptive.sampling.bandwidth_cap`."""
    motor = arm.require_effort_limit()
    t = np.linspace(0.0, duration, SAMPLES)
    qd, vd, ad = reference.sample(t)
    kappa = arm.torques(qd, vd, ad, 0.0)
    peak = np.abs(kappa).max(axis=0)
    spare = np.maximum(motor - peak, MIN_SPARE * motor)
    goal = qd[-1]
    own = np.diag(arm.mass_matrix(goal, 0.0))
    omega = np.minimum(np.sqrt(spare / (SATURATION_ERROR * own)), MAX_BANDWIDTH)
    design = design_payload(kappa, arm.torques(qd, vd, ad, 1.0) - kappa, motor)
    loaded = np.diag(arm.mass_matrix(goal, design))
    # without the payload the loop is faster by sqrt(D / M_ii): at most MAX_UNLOADED_BANDWIDTH
    inertia = np.minimum(loaded, own * (MAX_UNLOADED_BANDWIDTH / omega) ** 2)
    inertia = np.maximum(inertia, own)
    if period is not None:  # the design payload's stiffening gives way first, then ω
        inertia = sampled_inertia(arm, goal, period, omega, own, inertia)
        omega = bandwidth_cap(arm, goal, period, omega, inertia)
    phi = arm.gravity_regressor(goal)
    weight = float(phi @ np.linalg.solve(arm.mass_matrix(goal, design), phi))
    gamma = float(ADAPTATION * omega.min() ** 2 / weight) if weight > 1e-12 else 1.0
    return TrackingGains(omega, inertia, min(gamma, GAIN_LIMITS["gamma"]), design)


def sampled_inertia(arm: Arm, goal: np.ndarray, period: float, omega: np.ndarray,
                    own: np.ndarray, loaded: np.ndarray) -> np.ndarray:  # fmt: skip
    """The gains' inertia between the arm's own (``own``) and the design payload's
    (``loaded``), own + s (loaded - own) with the largest s in [0, 1] whose fastest pole
    at ``period`` s keeps :data:`adaptive.sampling.POLE_DT` with the bandwidths ``omega``
    (bisected; the pole grows with s): a sampled controller keeps its bandwidths as long as
    it can (s = 0 where even the arm's own inertia needs them lowered)."""

    def within(s: float) -> bool:
        trial = own + s * (loaded - own)
        return np.array_equal(bandwidth_cap(arm, goal, period, omega, trial), omega)

    if within(1.0):
        return loaded
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if within(mid) else (lo, mid)
    return own + lo * (loaded - own)


MAX_UNLOADED_BANDWIDTH = 100.0
"""rad/s: the fastest the design payload's gains make a joint's loop without the payload
(the gains' inertia D_i is at most M_ii (100 / ω_i)²): stiffer would cost the integrator
steps (kinova's wrist reached 275 rad/s, and its search ran out of its step budget)."""
MAX_DESIGN_PAYLOAD = 1000.0
"""kg: the design payload's bound (where the motors barely feel the payload)."""


def design_payload(kappa: np.ndarray, phi: np.ndarray, motor: np.ndarray) -> float:
    """The largest m in [0, :data:`MAX_DESIGN_PAYLOAD`] with |κ + Φ m| <= U at every sample
    (κ, Φ (N, nv): the torque without payload and per kg along the reference); 0 where even
    m = 0 exceeds U, or where no sample's torque depends on the payload."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(phi > 1e-12, (motor - kappa) / phi, np.inf)
        down = np.where(phi < -1e-12, (-motor - kappa) / phi, np.inf)
    m = float(min(np.min(up), np.min(down)))
    return min(max(m, 0.0), MAX_DESIGN_PAYLOAD) if np.isfinite(m) else 0.0
