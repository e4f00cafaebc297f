"""Motor capacity: constant torque bounds, or a DC motor's speed-torque line.

A DC motor's torque falls with its speed along a line, K1 - K2 q̇ (K1 the stall torque in
N m, K2 in N m s/rad; K2 = 0 is the constant bound |τ_i| <= U_i). Two drives are offered:

- ``"current_limited"`` (the default): τ_i ∈ [-K1_i - K2_i min(q̇_i, 0), K1_i - K2_i max(q̇_i, 0)].
  The line bounds the motoring torque; braking never exceeds the stall torque, because a
  real drive limits its current (the torque) in either direction. The torque never exceeds
  K1 in magnitude, so a speed-torque motor never carries more than a constant one of the
  same stall torque.
- ``"line"`` (Korayem et al.): τ_i ∈ [-K1_i - K2_i q̇_i, K1_i - K2_i q̇_i]. The same line in
  braking goes past the stall torque (up to K1 + K2 |q̇|), which lets a fast motion brake
  harder than the motor can hold: it raises the capacity. Kept to compare with the paper.

The bounds are piecewise affine in q̇, which keeps the saturated closed loop piecewise
smooth with kinks the simulator can locate.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .checks import broadcast, vector
from .exceptions import DimensionError, ModelError


class Drive(StrEnum):
    """How a speed-torque motor's limit binds (see the module)."""

    CURRENT_LIMITED = "current_limited"
    LINE = "line"


DRIVES = tuple(d.value for d in Drive)
MAX_STALL = 1e6
"""N m (N): the largest stall torque accepted."""
MAX_SLOPE = 1e4
"""N m s/rad: the largest speed-torque slope accepted."""


@dataclass(frozen=True, eq=False)
class MotorLimits:
    """Torque bounds from the stall torque K1 (N m) and the slope K2 (N m s/rad).

    ``drive`` is ``"current_limited"`` (|τ| <= K1 always) or ``"line"`` (Korayem's); see the
    module's docstring. With K2 = 0 both are the constant bound |τ_i| <= K1_i.
    """

    stall: np.ndarray
    slope: np.ndarray
    drive: str = "current_limited"

    @classmethod
    def constant(cls, limit: object, nv: int | None = None) -> MotorLimits:
        """|τ_i| <= limit_i (N m)."""
        if isinstance(limit, str | bytes) or limit is None:
            raise ModelError(f"effort_limit must be numbers (N m), got {limit!r}")
        try:
            arr = np.asarray(limit, dtype=float)
        except (TypeError, ValueError):
            raise ModelError(f"effort_limit must be numbers (N m), got {limit!r}") from None
        n = int(np.size(arr)) if nv is None else nv
        return cls.speed_torque(broadcast("effort_limit", arr, n), 0.0)

    @classmethod
    def speed_torque(
        cls, stall: object, slope: object, drive: str = "current_limited"
    ) -> MotorLimits:
        """A DC motor's line τ <= K1 - K2 q̇ with the given ``drive`` (see the module)."""
        if drive not in DRIVES:
            raise ModelError(f"drive must be one of {', '.join(DRIVES)}, got {drive!r}")
        if isinstance(stall, str | bytes) or stall is None:
            raise ModelError(f"stall torque K1 must be numbers (N m), got {stall!r}")
        try:
            k1 = np.atleast_1d(np.asarray(stall, dtype=float))
        except (TypeError, ValueError):
            raise ModelError(f"stall torque K1 must be numbers (N m), got {stall!r}") from None
        k1 = vector("stall torque K1", k1, k1.shape[0]) if k1.ndim == 1 else k1
        if k1.ndim != 1 or np.any(k1 <= 0) or np.any(k1 > MAX_STALL):
            raise ModelError(
                f"stall torque K1 must be in (0, {MAX_STALL:g}] N m, got {k1.tolist()}"
            )
        if isinstance(slope, str | bytes) or slope is None:
            raise ModelError(f"speed-torque slope K2 must be numbers, got {slope!r}")
        k2 = broadcast("slope", slope, k1.shape[0])
        if np.any(k2 < 0) or np.any(k2 > MAX_SLOPE):
            raise ModelError(
                f"speed-torque slope K2 must be in [0, {MAX_SLOPE:g}] N m s/rad, got {k2.tolist()}"
            )
        return cls(k1, k2, drive)

    @property
    def nv(self) -> int:
        return self.stall.shape[0]

    @property
    def is_constant(self) -> bool:
        return not np.any(self.slope)

    def bounds(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) torque bounds at joint velocity ``v`` (any leading shape), N m."""
        v = self._velocities(v)
        if self.drive == "line":
            shift = self.slope * v
            return -self.stall - shift, self.stall - shift
        return (
            -self.stall - self.slope * np.minimum(v, 0.0),
            self.stall - self.slope * np.maximum(v, 0.0),
        )

    def bound_slopes(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(d lower / d q̇, d upper / d q̇) at ``v`` (N m s/rad), elementwise."""
        v = self._velocities(v)
        k2 = np.broadcast_to(self.slope, v.shape)
        if self.drive == "line":
            return -k2, -k2
        return np.where(v < 0, -k2, 0.0), np.where(v > 0, -k2, 0.0)

    def _velocities(self, v: object) -> np.ndarray:
        """``v`` as floats whose last axis is the joints', else a DimensionError."""
        v = np.asarray(v, dtype=float)
        if v.shape[-1:] != self.stall.shape:
            raise DimensionError(f"v must have shape (..., {self.nv}), got {v.shape}")
        return v

    def _pair(self, tau: object, v: object) -> tuple[np.ndarray, np.ndarray]:
        """``tau`` and ``v`` as floats of one shape (..., nv), else a DimensionError."""
        tau, v = np.asarray(tau, dtype=float), self._velocities(v)
        if tau.shape != v.shape:
            raise DimensionError(
                f"tau and v must have the same shape, got {tau.shape} and {v.shape}"
            )
        return tau, v

    def clip(self, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        """τ clipped to the bounds at velocity ``v`` (N m; any leading shape)."""
        return self.clipper()(*self._pair(tau, v))

    def clipper(self) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """clip(u, v) as a function with its constants bound: the form of :meth:`clip`
        that the closed loop calls at every evaluation (:mod:`adaptive.plant`)."""
        lo_max, hi_min = np.maximum, np.minimum
        stall, slope = self.stall, self.slope
        neg = -stall
        if self.is_constant:

            def clip_constant(u: np.ndarray, v: np.ndarray) -> np.ndarray:
                return hi_min(lo_max(u, neg), stall)

            return clip_constant
        if self.drive == "line":

            def clip_line(u: np.ndarray, v: np.ndarray) -> np.ndarray:
                shift = slope * v
                return hi_min(lo_max(u, neg - shift), stall - shift)

            return clip_line

        def clip_current_limited(u: np.ndarray, v: np.ndarray) -> np.ndarray:
            lo = neg - slope * hi_min(v, 0.0)
            return hi_min(lo_max(u, lo), stall - slope * lo_max(v, 0.0))

        return clip_current_limited

    def usage(self, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        """How much of the capacity a torque uses: <= 1 inside the bounds (per entry).

        τ/upper for τ >= 0 and τ/lower for τ < 0; beyond the no-load speed (a bound of the
        wrong sign) the usage is infinite.
        """
        tau, v = self._pair(tau, v)
        lo, hi = self.bounds(v)
        bound = np.where(tau >= 0, hi, lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(tau * bound > 0, tau / bound, np.where(tau == 0, 0.0, np.inf))
        return u

    def describe(self, units: Sequence[str] | None = None) -> str:
        """The bounds in words; ``units`` per joint (``arm.effort_units``: 'N m' or 'N')."""
        if units is not None and any(u != "N m" for u in units):
            values = ", ".join(
                f"{x:g} {u}" for x, u in zip(np.round(self.stall, 6), units, strict=True)
            )
            if self.is_constant:
                return f"|tau| <= [{values}]"
            return (
                f"stall K1 = [{values}], slope K2 = {np.round(self.slope, 6).tolist()} per "
                f"rad/s or m/s ({self.drive.replace('_', '-')} drive)"
            )
        if self.is_constant:
            return f"|tau| <= {np.round(self.stall, 6).tolist()} N m"
        form = (
            "tau in [-K1 - K2 v, K1 - K2 v]"
            if self.drive == "line"
            else "|tau| <= K1, tau <= K1 - K2 v for v > 0, tau >= -K1 - K2 v for v < 0"
        )
        return (
            f"{form} ({self.drive.replace('_', '-')} drive), "
            f"K1 = {np.round(self.stall, 6).tolist()} N m, "
            f"K2 = {np.round(self.slope, 6).tolist()} N m s/rad"
        )
