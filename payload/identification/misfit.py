"""A fit that knows when it is wrong: what a log shows that the arm's model (or the log's
units) cannot explain.

The noise floor is measured from the log itself: its torques' high band, above the fit's
filter (τ less its low-passed self), is the sensors' noise alone (a motion's torque is slow);
the white noise's share inside the filter's band (its variance through the zero-phase
filter's gain |H|², integrated: about 2 f_c / f_s), is the residual a perfect model leaves.
A residual well above it per joint is torque the model does not explain: the arm is not its
URDF (link masses, friction, a sensor's offset), the log belongs to another
arm, its signs or units are wrong. That and the other checks below give ``model_mismatch``
(never ``identified`` with a wrong number), or ``partial`` for a log too short to bound the
fit; each says what was seen and what would fix it.

Checks: the residual against the floor (beyond the spread the floor's own estimate has on
this many independent samples); positions outside the joint ranges (with a hint at degrees);
a sampling rate below 1 Hz (a hint at milliseconds); a joint whose torque is constant (all
zeros: the torque column missing); a centre of mass beyond the arm's reach; a negative or
zero mass; fewer than :data:`SAMPLES_PER_PARAMETER` samples per fitted parameter.
"""

from __future__ import annotations

import math

import numpy as np

from robot import Arm

from .log import MotionLog, Prepared

FLOOR_MARGIN = 0.3
"""The residual's variance may exceed the floor's by this share (or by five of the floor
estimate's standard deviations, if more) before the model is said to miss torque."""
SAMPLES_PER_PARAMETER = 10
"""Fewer samples than this per fitted parameter leave the fit unbounded: ``partial``."""
SLOW_RATE = 1.0
"""Hz: a log sampled slower than this is taken for one whose t is not in seconds."""


def noise_floor(log: MotionLog, prepared: Prepared) -> tuple[np.ndarray, float]:
    """(the residual per joint a perfect model would leave, N m; the independent samples
    behind that estimate)."""
    from scipy.integrate import trapezoid
    from scipy.signal import butter, sosfiltfilt, sosfreqz

    rate = log.rate
    cutoff = prepared.cutoff if prepared.cutoff is not None else min(10.0, rate / 10.0)
    sos = butter(4, cutoff, fs=rate, output="sos")
    high = log.tau - sosfiltfilt(sos, log.tau, axis=0)
    # white noise's variance through the zero-phase filter (gain |H|²) and its complement,
    # as shares of the whole: exact for the filter, not a brick wall's 2 f_c / f_s
    f, h = sosfreqz(sos, worN=1 << 14, fs=rate)
    gain = np.abs(h) ** 2
    share = float(trapezoid(gain**2, f)) / (rate / 2.0)
    rest = float(trapezoid((1.0 - gain) ** 2, f)) / (rate / 2.0)
    white = high.std(axis=0) / math.sqrt(rest)
    # the fit's torque was filtered at the cut-off (only its band's noise is left), or not
    inside = white * math.sqrt(share) if prepared.cutoff is not None else white
    independent = prepared.t.shape[0] * (share if prepared.cutoff is not None else 1.0)
    return inside, max(independent, 1.0)


def diagnose(arm: Arm, log: MotionLog, prepared: Prepared, residual_rms: np.ndarray,
             mass: float | None, com: np.ndarray | None, parameters: int,
             tare: bool = False, remedy: str | None = None,
             floor: tuple[np.ndarray, float] | None = None,
             ) -> tuple[list[str], list[str]]:  # fmt: skip
    """(mismatches, limits): what the log shows the model cannot explain, and what leaves
    the fit partial, one sentence each with its remedy (``remedy``: the unexplained
    torque's, in place of the tare log's)."""
    names = arm.joint_names
    mismatch: list[str] = []
    limits: list[str] = []
    rate = log.rate
    if rate < SLOW_RATE:
        mismatch.append(
            f"the log is sampled at {rate:.3g} Hz: is t in milliseconds? (t must be in s)"
        )
    lower, upper = arm.position_limits
    out = (log.q < lower - 1e-6) | (log.q > upper + 1e-6)
    if out.any():
        j = int(np.argmax(out.any(axis=0)))
        worst = float(np.abs(log.q[:, j]).max())
        hint = ""
        degrees = log.q * math.pi / 180.0
        if not ((degrees < lower - 1e-6) | (degrees > upper + 1e-6)).any():
            hint = "; in degrees they would fit: give radians"
        mismatch.append(
            f"positions outside the joint ranges ({names[j]} reaches {worst:.4g}, range "
            f"[{lower[j]:g}, {upper[j]:g}]){hint}"
        )
    still = [names[j] for j in range(arm.nv) if float(np.ptp(log.tau[:, j])) == 0.0]
    if still:
        value = float(log.tau[0, names.index(still[0])])
        mismatch.append(
            f"the torque of {', '.join(still)} is constant ({value:g} N m) throughout: no "
            "torque logged? (the tau_<joint> columns)"
        )
    floor, independent = noise_floor(log, prepared) if floor is None else floor
    if tare:  # the difference of two logs: both logs' noise
        floor = floor * math.sqrt(2.0)
    spread = 5.0 * math.sqrt(2.0 / independent)
    allowed = math.sqrt(1.0 + max(FLOOR_MARGIN, spread))
    scale = np.maximum(floor, 1e-9 * np.maximum(arm.effort_limit, 1.0))
    ratio = residual_rms / scale
    over = np.flatnonzero(ratio > allowed)
    if over.size and not still:
        j = int(over[np.argmax(ratio[over])])
        mismatch.append(
            f"the model leaves {residual_rms[j]:.3g} N m of {names[j]}'s torque unexplained, "
            f"{ratio[j]:.3g} x the log's noise floor {floor[j]:.3g} N m: the arm is not its "
            "model (its links, friction, a sensor offset) or the log is another arm's, or "
            "its signs or units are off; "
            + (remedy or "a tare log of the same motion without the load (--tare) cancels "
               "the model's error")
        )  # fmt: skip
    if mass is not None and mass <= 0.0:
        mismatch.append(f"the fit's mass is {mass:.4g} kg: no real load")
    if com is not None:
        from robot.reach import reach_shell

        far, longest = float(np.linalg.norm(com)), reach_shell(arm)[2]
        if far > longest:
            mismatch.append(
                f"the centre of mass is {far:.3g} m from the payload frame, beyond the arm's "
                f"reach {longest:.3g} m"
            )
    need = SAMPLES_PER_PARAMETER * parameters
    if prepared.t.shape[0] < need:
        limits.append(
            f"{prepared.t.shape[0]} samples for {parameters} parameters: too few to bound the "
            f"fit (at least {need}; a longer log)"
        )
    return mismatch, limits
