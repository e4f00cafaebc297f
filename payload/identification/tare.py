"""A tare log: the same excitation run without the load, against the model's error.

The arm's URDF is never the robot (link masses and inertias a few percent off, friction not
modelled). Logged twice along the same excitation, empty and loaded, the difference of the
torques at matched samples is the payload's alone, τ_loaded − τ_empty = Y_p(q, q̇, q̈) π: the
arm's own error and its friction (the same at the same motion) cancel, and the fit needs the
model only for the payload's regressor Y_p (kinematics, which URDFs get right).

The two logs are matched in time by the cross-correlation of their joint velocities (the
shift to a fraction of a sample by a parabola through the peak), the tare resampled onto the
loaded log's samples (linear interpolation), and checked to follow the same motion: the
largest position difference at matched samples is at most :data:`MOTION_TOLERANCE` rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .log import LogError, Prepared


class OtherMotion(LogError):
    """The tare log does not follow the loaded log's motion (then both fit together:
    :mod:`.two_motions`)."""


MOTION_TOLERANCE = 0.01
"""rad (m): the largest difference of positions at matched samples for the two logs to be
the same excitation."""
MAX_SHIFT = 2.0
"""s: the largest time shift looked for between the two logs."""


@dataclass(frozen=True)
class Matched:
    """The tare's torque on the loaded log's samples, the shift (s, the tare's time minus
    the loaded log's at the same point of the motion) and the largest position difference
    (rad) at matched samples."""

    tau: np.ndarray
    shift: float
    gap: float


def match(loaded: Prepared, tare: Prepared, source: str) -> Matched:
    """The tare matched to the loaded log (see the module); :class:`LogError` when the two
    do not follow the same motion."""
    t, q = loaded.t, loaded.q
    if tare.q.shape[1] != q.shape[1]:
        raise LogError(f"{source}: the tare log has {tare.q.shape[1]} joints, the log "
                       f"{q.shape[1]}")  # fmt: skip
    dt = float(np.median(np.diff(t)))
    grid = np.arange(min(t[0], tare.t[0]), max(t[-1], tare.t[-1]) + dt / 2, dt)
    if grid.size > 4_000_000:
        raise LogError(f"{source}: the two logs span too long a time to match")
    a = np.stack([np.interp(grid, t, loaded.v[:, j], 0.0, 0.0) for j in range(q.shape[1])])
    b = np.stack([np.interp(grid, tare.t, tare.v[:, j], 0.0, 0.0) for j in range(q.shape[1])])
    size = 1 << int(np.ceil(np.log2(2 * grid.size)))
    spectrum = np.fft.rfft(b, size) * np.conj(np.fft.rfft(a, size))
    correlation = np.fft.irfft(spectrum.sum(axis=0), size)
    lags = np.concatenate((np.arange(0, size // 2), np.arange(-size // 2, 0)))
    keep = np.abs(lags) * dt <= MAX_SHIFT
    k = int(np.flatnonzero(keep)[np.argmax(correlation[keep])])
    lag = float(lags[k])
    c0, c1, c2 = correlation[k - 1], correlation[k], correlation[(k + 1) % size]
    denominator = c0 - 2 * c1 + c2
    if denominator < 0:
        lag += 0.5 * (c0 - c2) / denominator
    shift = lag * dt
    at = t + shift
    inside = (at >= tare.t[0]) & (at <= tare.t[-1])
    if inside.sum() < 0.9 * t.size:
        raise OtherMotion(
            f"{source}: the tare log covers {100 * inside.mean():.0f} % of the log's motion "
            f"(shifted by {shift:.4g} s); log the same excitation, empty and loaded"
        )
    tare_q = np.stack([np.interp(at, tare.t, tare.q[:, j]) for j in range(q.shape[1])], axis=1)
    gap = float(np.abs(tare_q[inside] - q[inside]).max())
    if gap > MOTION_TOLERANCE:
        row = int(np.argmax(np.abs(tare_q - q).max(axis=1) * inside))
        raise OtherMotion(
            f"{source}: the tare log does not follow the log's motion (positions {gap:.3g} rad "
            f"apart at t = {t[row]:.3f} s, more than {MOTION_TOLERANCE:g}); log the same "
            "excitation (max-payload excite) empty and loaded"
        )
    tau = np.stack([np.interp(at, tare.t, tare.tau[:, j]) for j in range(q.shape[1])], axis=1)
    tau[~inside] = np.nan
    return Matched(tau, shift, gap)
