"""Motor capacity: constant torque bounds, or Korayem's speed-torque line.

A DC motor's torque is bounded by a line in speed: τ_i ∈ [-K1_i - K2_i q̇_i, K1_i - K2_i q̇_i]
(K1 the stall torque in N m, K2 in N m s/rad; K2 = 0 is the constant bound |τ_i| <= U_i).
The bounds are affine in q̇, which keeps the saturated closed loop piecewise smooth with
kinks the simulator can locate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import broadcast
from .exceptions import ModelError


@dataclass(frozen=True, eq=False)
class MotorLimits:
    """τ_i ∈ [-stall_i - slope_i q̇_i, stall_i - slope_i q̇_i] (N m; slope in N m s/rad)."""

    stall: np.ndarray
    slope: np.ndarray

    @classmethod
    def constant(cls, limit: object, nv: int | None = None) -> MotorLimits:
        """|τ_i| <= limit_i (N m)."""
        arr = np.asarray(limit, dtype=float)
        n = int(np.size(arr)) if nv is None else nv
        return cls.speed_torque(broadcast("effort_limit", arr, n), 0.0)

    @classmethod
    def speed_torque(cls, stall: object, slope: object) -> MotorLimits:
        """Korayem's motor line τ <= K1 - K2 q̇ (and τ >= -K1 - K2 q̇)."""
        k1 = np.atleast_1d(np.asarray(stall, dtype=float))
        k2 = broadcast("slope", slope, k1.shape[0])
        if not np.all(np.isfinite(k1)) or np.any(k1 <= 0):
            raise ModelError(f"stall torque K1 must be > 0 N m, got {k1.tolist()}")
        if np.any(k2 < 0):
            raise ModelError(f"speed-torque slope K2 must be >= 0 N m s/rad, got {k2.tolist()}")
        return cls(k1, k2)

    @property
    def nv(self) -> int:
        return self.stall.shape[0]

    @property
    def is_constant(self) -> bool:
        return not np.any(self.slope)

    def bounds(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) torque bounds at joint velocity ``v`` (any leading shape), N m."""
        shift = self.slope * np.asarray(v, dtype=float)
        return -self.stall - shift, self.stall - shift

    def clip(self, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds(v)
        return np.minimum(np.maximum(tau, lo), hi)

    def usage(self, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        """How much of the capacity a torque uses: <= 1 inside the bounds (per entry).

        τ/upper for τ >= 0 and τ/lower for τ < 0; beyond the no-load speed (a bound of the
        wrong sign) the usage is infinite.
        """
        tau = np.asarray(tau, dtype=float)
        lo, hi = self.bounds(v)
        bound = np.where(tau >= 0, hi, lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(tau * bound > 0, tau / bound, np.where(tau == 0, 0.0, np.inf))
        return u

    def describe(self) -> str:
        if self.is_constant:
            return f"|tau| <= {np.round(self.stall, 6).tolist()} N m"
        return (
            f"tau in [-K1 - K2 v, K1 - K2 v], K1 = {np.round(self.stall, 6).tolist()} N m, "
            f"K2 = {np.round(self.slope, 6).tolist()} N m s/rad"
        )
