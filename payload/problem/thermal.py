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

THERMAL_TOL = 1e-4
"""An RMS torque counts as over its continuous torque beyond 1 + this times it: the same
motion's integral by another quadrature (the optimal program's Gauss points against the
output grid's trapezoids) differs by about 2e-6 of it."""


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
    return cycle_thermal_capacity(arm, [Piece(t, q, kappa, phi, dwell)])


@dataclass(frozen=True, eq=False)
class Piece:
    """One stretch of a cycle: a fixed motion with τ = κ + Φ m on its samples ``t`` (N,)
    (κ, Φ (N, nv); Φ = 0 where the payload is not held), then ``dwell`` s at rest at its last
    position ``q[-1]``, holding the payload when ``carry``."""

    t: np.ndarray
    q: np.ndarray
    kappa: np.ndarray
    phi: np.ndarray
    dwell: float = 0.0
    carry: bool = True


def _energy(arm: Arm, piece: Piece) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """∫ τ² dt over the piece as A m² + B m + C per joint (nv,), and its span (s)."""
    w = _weights(piece.t)
    span = float(piece.t[-1] - piece.t[0]) + piece.dwell
    A = w @ (piece.phi * piece.phi)
    B = 2.0 * (w @ (piece.kappa * piece.phi))
    C = w @ (piece.kappa * piece.kappa)
    if piece.dwell > 0.0:
        phi_g, g0 = arm.gravity_terms(piece.q[-1])
        phi_g = phi_g if piece.carry else np.zeros_like(phi_g)
        A = A + piece.dwell * phi_g**2
        B = B + 2.0 * piece.dwell * g0 * phi_g
        C = C + piece.dwell * g0**2
    return A, B, C, span


def _cycle_energy(arm: Arm, pieces: list[Piece]):
    """:func:`_energy` summed over the cycle's pieces: A, B, C (nv,) and the period (s)."""
    parts = [_energy(arm, p) for p in pieces]
    A, B, C = (sum(x[k] for x in parts) for k in range(3))
    return A, B, C, sum(x[3] for x in parts)


def cycle_thermal_capacity(arm: Arm, pieces: list[Piece]) -> ThermalCapacity:
    """The thermal capacity of a cycle of ``pieces`` repeated: the RMS of each joint's torque
    over all of them within its continuous torque; exact (the module's quadratic, summed
    over the pieces)."""
    cont = arm.drives.continuous
    A, B, C, span = _cycle_energy(arm, pieces)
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


def cooling_rest(arm: Arm, pieces: list[Piece], payload: float) -> tuple[float, str | None]:
    """The shortest rest (s) at the end of the cycle (at the last piece's last position,
    holding what it holds) that brings every joint's RMS within its continuous torque at
    ``payload`` kg, and the joint that sets it; ``inf`` when resting cannot cool a joint
    (its holding torque there is at or above its continuous torque). Closed form: with E
    the cycle's ∫ τ² dt, P its period and G the holding torque, (E + r G²) / (P + r) <= c²
    gives r >= (E - c² P) / (c² - G²)."""
    cont = arm.drives.continuous
    A, B, C, span = _cycle_energy(arm, pieces)
    energy = A * payload**2 + B * payload + C
    last = pieces[-1]
    hold = np.abs(arm.gravity_torque(last.q[-1], payload if last.carry else 0.0))
    rest, joint = 0.0, None
    for i in np.flatnonzero(np.isfinite(cont)):
        excess = energy[i] - cont[i] ** 2 * span
        if excess <= 0.0:
            continue
        room = cont[i] ** 2 - hold[i] ** 2
        need = math.inf if room <= 0.0 else excess / room
        if need > rest:
            rest, joint = need, arm.joint_names[i]
    return rest, joint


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
    over = [n for n, j in joints.items()
            if j["ratio"] is not None and j["ratio"] > 1.0 + THERMAL_TOL]  # fmt: skip
    return {"dwell": dwell, "cycle": float(t[-1] - t[0]) + dwell, "joints": joints,
            "over": over}  # fmt: skip
