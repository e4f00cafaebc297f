"""Fast checks of a sampled motion, in compiled code where it is built and in numpy (or
Pinocchio's Python) where it is not: the two give the same answer, and the caller never
chooses (the verdict of a closed-loop run, the limits of any motion)."""

from __future__ import annotations

import numpy as np

from robot import Arm

from . import native


def first_limit_violation(
    q: np.ndarray,
    v: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray, np.ndarray],
    tol: float,
    compiled: bool = True,
) -> tuple[int, int, bool] | None:
    """(sample, joint, is_speed) of the first sample (N, n) with a joint out of
    [lower - tol, upper + tol] or with |v| over vmax + tol (a position before a speed in that
    sample, the first joint of each), or None; ``limits = (lower, upper, vmax)``. In compiled
    code where it is built (``compiled=False``: in numpy, the same rule)."""
    lower, upper, vmax = limits
    kernel = native.limit_kernel() if compiled else None
    if kernel is not None:
        k, i, speed = kernel(q, v, lower, upper, vmax, tol)
        return None if k < 0 else (k, i, speed)
    out_q = (q < lower - tol) | (q > upper + tol)
    out_v = np.abs(v) > vmax + tol
    rows = np.flatnonzero(out_q.any(axis=1) | out_v.any(axis=1))
    if not rows.size:
        return None
    k = int(rows[0])
    if out_q[k].any():
        return k, int(np.flatnonzero(out_q[k])[0]), False
    return k, int(np.flatnonzero(out_v[k])[0]), True


def payload_positions(arm: Arm, qs: np.ndarray, compiled: bool = True) -> np.ndarray:
    """The payload frame's positions (N, 3), m, at the configurations ``qs`` (N, nq): in
    compiled code where it can build the arm (``compiled``), else
    :meth:`robot.Arm.payload_positions`."""
    if compiled:
        return native.payload_positions(arm, qs)
    return arm.payload_positions(qs)
