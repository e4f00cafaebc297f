"""An exciting motion for identifying the payload: a finite Fourier series per joint,
windowed to start and end at rest, chosen for the condition number of the payload's
regressor within the arm's position, velocity and torque limits.

    q_j(t) = c_j + w(t) Σ_k [a_jk sin(k ω t) + b_jk cos(k ω t)],  ω = 2π / T,
    w(t) = sin⁴(π t / T)   (q̇ = q̈ = 0 at both ends)

The coefficients are searched at random (``candidates`` draws, then ``refinements`` random
perturbations of the best kept when they improve it); each draw is scaled to the largest
amplitude within the limits (positions inside their range with a margin, speeds and the
torques with ``payload_guess`` kg at the payload frame within ``usage`` of their limits).
The condition number is that of the payload's ten regressor columns scaled to unit norm,
over ``grid`` samples of the motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot import Arm

from ..exceptions import PayloadError

USAGE = 0.8
"""The share of the velocity and effort limits an excitation may use."""
MARGIN = 0.05
"""rad (or m): kept from each position limit."""
MAX_AMPLITUDE = 1.0
"""rad (or m): the largest excursion from the centre."""


@dataclass(frozen=True, eq=False)
class Excitation:
    """A windowed Fourier motion: ``center`` (nv,), ``coefficients`` (nv, K, 2) (sine,
    cosine), over ``duration`` s; ``condition`` of the payload regressor along it."""

    center: np.ndarray
    coefficients: np.ndarray
    duration: float
    condition: float

    def __repr__(self) -> str:  # its size and quality, not the coefficients
        n, k = self.coefficients.shape[:2]
        return (
            f"Excitation({n} joints, {k} harmonics over {self.duration:g} s, "
            f"condition={self.condition:.4g})"
        )

    def sample(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) (N, nv) at the times t (N,)."""
        t = np.asarray(t, dtype=float).reshape(-1, 1)
        return _motion(self.center, self.coefficients, self.duration, t)

    def times(self, rate: float) -> np.ndarray:
        """Sample times at ``rate`` Hz over the duration."""
        return np.linspace(0.0, self.duration, round(self.duration * rate) + 1)


def _motion(center, coefficients, duration, t):
    k = np.arange(1, coefficients.shape[1] + 1)[None, :]
    w0 = 2.0 * math.pi / duration
    phase = w0 * k * t  # (N, K)
    s, c = np.sin(phase), np.cos(phase)
    a, b = coefficients[:, :, 0].T, coefficients[:, :, 1].T  # (K, nv)
    f = s @ a + c @ b
    df = (w0 * k * c) @ a - (w0 * k * s) @ b
    ddf = -((w0 * k) ** 2 * s) @ a - ((w0 * k) ** 2 * c) @ b
    x = math.pi * t / duration
    sx, cx = np.sin(x), np.cos(x)
    dx = math.pi / duration
    w = sx**4
    dw = 4.0 * sx**3 * cx * dx
    ddw = (12.0 * sx**2 * cx**2 - 4.0 * sx**4) * dx**2
    q = center[None, :] + w * f
    return q, dw * f + w * df, ddw * f + 2.0 * dw * df + w * ddf


MAX_DURATION = 3600.0
"""s: the longest excitation made (an hour of logging at 500 Hz is 1.8 million samples)."""


def excitation(
    arm: Arm,
    duration: float = 20.0,
    *,
    center: object = None,
    harmonics: int = 4,
    payload_guess: float = 0.0,
    candidates: int = 40,
    refinements: int = 60,
    grid: int = 120,
    seed: int = 0,
) -> Excitation:
    """An exciting motion for ``arm`` over ``duration`` s (see the module). ``center``
    (default: the middle of each joint's range, 0 where it has none) is where it swings."""
    from robot.checks import whole

    if not isinstance(arm, Arm):
        raise PayloadError(f"arm must be a robot.Arm, got {type(arm).__name__}")
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise PayloadError(f"duration must be a positive number of seconds, not {duration!r}")
    if duration > MAX_DURATION:
        raise PayloadError(f"duration must be at most {MAX_DURATION:g} s, not {duration!r}")
    if not (isinstance(harmonics, int) and 1 <= harmonics <= 12):
        raise PayloadError(f"harmonics must be an integer in 1..12, not {harmonics!r}")
    whole("candidates", candidates, 1, 10_000, PayloadError)
    whole("refinements", refinements, 0, 10_000, PayloadError)
    whole("grid", grid, 8, 100_000, PayloadError)
    whole("seed", seed, 0, 2**32 - 1, PayloadError)
    n = arm.nv
    lower, upper = arm.position_limits
    if center is None:
        mid = 0.5 * (np.nan_to_num(lower, neginf=0.0) + np.nan_to_num(upper, posinf=0.0))
        center = np.where(np.isfinite(lower) & np.isfinite(upper), mid, 0.0)
    center = arm.check_q(center, "center")
    lo, hi = lower + MARGIN, upper - MARGIN
    if np.any(center < lo) or np.any(center > hi):
        j = int(np.argmax((center < lo) | (center > hi)))
        raise PayloadError(
            f"center: joint {arm.joint_names[j]} at {center[j]:g} is within {MARGIN} of its "
            f"limits [{lower[j]:g}, {upper[j]:g}]"
        )
    t = np.linspace(0.0, duration, grid)[:, None]
    rng = np.random.default_rng(seed)
    room = np.minimum(np.minimum(center - lo, hi - center), MAX_AMPLITUDE)
    limits = _Limits(arm, center, room, duration, t, payload_guess)

    def draw() -> np.ndarray:
        # amplitudes falling with the harmonic, so that speeds stay in bounds
        decay = 1.0 / np.arange(1, harmonics + 1)[None, :, None]
        return rng.normal(size=(n, harmonics, 2)) * decay * room[:, None, None]

    best, best_cond = None, math.inf
    for _ in range(candidates):
        c = limits.scaled(draw())
        k = limits.condition(c)
        if k < best_cond:
            best, best_cond = c, k
    if best is None:
        raise PayloadError(f"no excitation of {arm.name} fits its limits over {duration:g} s")
    for _ in range(refinements):
        c = limits.scaled(best + 0.3 * draw())
        k = limits.condition(c)
        if k < best_cond:
            best, best_cond = c, k
    return Excitation(center, best, float(duration), best_cond)


class _Limits:
    """A draw scaled into the arm's limits, and its condition number, on a time grid."""

    def __init__(self, arm, center, room, duration, t, payload_guess) -> None:
        self.arm, self.center, self.room, self.duration, self.t = arm, center, room, duration, t
        self.payload_guess = payload_guess

    def fits(self, coefficients: np.ndarray) -> bool:
        arm = self.arm
        q, v, a = _motion(self.center, coefficients, self.duration, self.t)
        if np.any(np.abs(q - self.center) > self.room):
            return False
        if np.any(np.abs(v) > USAGE * arm.velocity_limits):
            return False
        tau = arm.torques(q, v, a, self.payload_guess)
        return bool(np.all(np.abs(tau) <= USAGE * arm.effort_limit))

    def scaled(self, coefficients: np.ndarray) -> np.ndarray:
        """The draw at the largest amplitude within the limits (bisection on a scale)."""
        low, high = 0.0, 1.0
        while self.fits(coefficients * high) and high < 1e3:
            low, high = high, 2.0 * high
        for _ in range(20):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if self.fits(coefficients * mid) else (low, mid)
        return coefficients * low

    def condition(self, coefficients: np.ndarray) -> float:
        """The condition number of the payload's regressor, its columns scaled to 1."""
        q, v, a = _motion(self.center, coefficients, self.duration, self.t)
        y = self.arm.payload_parameter_regressors(q, v, a).reshape(-1, 10)
        norms = np.linalg.norm(y, axis=0)
        if np.any(norms == 0.0):
            return math.inf
        s = np.linalg.svd(y / norms, compute_uv=False)
        return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


__all__ = ["Excitation", "excitation"]
