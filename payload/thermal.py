"""The motors' heat: each joint's RMS torque over the repeated cycle, against its continuous
torque (:class:`robot.Drives`).

A cycle is the motion (t from its first to its last sample) followed by ``dwell`` s at rest
at its last position, repeated. At rest the motors alone hold the payload (friction is zero
at rest), so the dwell's torque is the gravity torque G(q_end, m). The RMS over the cycle is

    rms_i = sqrt((∫ τ_i² dt + dwell G_i(q_end, m)²) / (t_end - t_0 + dwell)),

the integral by the trapezoidal rule on the motion's samples. Along a fixed trajectory τ is
affine in the payload, τ = κ + Φ m, so rms_i² is a quadratic in m and the thermal capacity
is the larger root of rms_i²(m) = continuous_i², exact (:func:`thermal_capacity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot import Arm


def _weights(t: np.ndarray) -> np.ndarray:
    """Trapezoidal weights of the samples t (N,), s."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return np.zeros(t.size)
    dt = np.diff(t)
    w = np.zeros(t.size)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    return w


def rms_torque(arm: Arm, t: np.ndarray, q: np.ndarray, tau: np.ndarray, payload: float,
               dwell: float = 0.0) -> np.ndarray:  # fmt: skip
    """Each joint's RMS torque (nv,) over the cycle of the motion (t, q, tau) and ``dwell``
    s at rest at its last position with ``payload`` kg, N m (see the module)."""
    w = _weights(t)
    energy = w @ (np.asarray(tau, dtype=float) ** 2)
    span = float(t[-1] - t[0]) + dwell
    if dwell > 0.0:
        energy = energy + dwell * arm.gravity_torque(q[-1], payload) ** 2
    if span <= 0.0:
        return np.abs(np.asarray(tau, dtype=float)[-1])
    return np.sqrt(energy / span)


def hottest(arm: Arm, rms: np.ndarray) -> tuple[float, int]:
    """(the largest RMS over continuous torque, its joint's index): 0 where no joint has a
    continuous torque."""
    continuous = arm.drives.continuous
    finite = np.isfinite(continuous)
    ratio = np.where(finite, rms / np.where(finite, continuous, 1.0), 0.0)
    i = int(np.argmax(ratio))
    return float(ratio[i]), i


@dataclass(frozen=True)
class ThermalCapacity:
    """The largest payload (kg) whose RMS torque over the cycle is within every joint's
    continuous torque (``inf`` when no joint's limit binds), the joint that binds (None),
    and ``lower`` (kg), the smallest such payload (> 0 only when the motion needs one)."""

    capacity: float
    lower: float
    joint: str | None


def thermal_capacity(arm: Arm, t: np.ndarray, q: np.ndarray, kappa: np.ndarray,
                     phi: np.ndarray, dwell: float = 0.0) -> ThermalCapacity:  # fmt: skip
    """The thermal capacity of a fixed motion with τ = κ + Φ m (κ, Φ of shape (N, nv)):
    per joint the roots of A m² + B m + C = continuous² (see the module); exact."""
    cont = arm.drives.continuous
    w = _weights(t)
    span = float(t[-1] - t[0]) + dwell
    A = w @ (phi * phi)
    B = 2.0 * (w @ (kappa * phi))
    C = w @ (kappa * kappa)
    if dwell > 0.0:
        phi_g, g0 = arm.gravity_terms(q[-1])
        A, B, C = A + dwell * phi_g**2, B + 2.0 * dwell * g0 * phi_g, C + dwell * g0**2
    best, lower, joint = math.inf, 0.0, None
    for i in np.flatnonzero(np.isfinite(cont)):
        c = C[i] - cont[i] ** 2 * span
        a, b = A[i], B[i]
        if a <= 0.0:  # the payload does not load this joint
            if c > 0.0:
                return ThermalCapacity(-math.inf, math.inf, arm.joint_names[i])
            continue
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return ThermalCapacity(-math.inf, math.inf, arm.joint_names[i])
        root = math.sqrt(disc)
        hi, lo = (-b + root) / (2.0 * a), (-b - root) / (2.0 * a)
        lower = max(lower, lo)
        if hi < best:
            best, joint = hi, arm.joint_names[i]
    return ThermalCapacity(best, max(0.0, lower), joint)


def thermal_report(arm: Arm, t: np.ndarray, q: np.ndarray, tau: np.ndarray, payload: float,
                   dwell: float = 0.0) -> dict:  # fmt: skip
    """Each joint's RMS torque over the cycle, its continuous torque (None where not known)
    and their ratio, for ``--json`` and the text output."""
    rms = rms_torque(arm, t, q, tau, payload, dwell)
    cont = arm.drives.continuous
    joints = {}
    for i, name in enumerate(arm.joint_names):
        known = bool(np.isfinite(cont[i]))
        joints[name] = {
            "rms": float(rms[i]),
            "continuous": float(cont[i]) if known else None,
            "ratio": float(rms[i] / cont[i]) if known else None,
        }
    over = [n for n, j in joints.items() if j["ratio"] is not None and j["ratio"] > 1.0 + 1e-9]
    return {"dwell": dwell, "cycle": float(t[-1] - t[0]) + dwell, "joints": joints,
            "over": over}  # fmt: skip
