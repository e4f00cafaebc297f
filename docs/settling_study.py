"""The study behind the scenario choices in ``payload/config/scenarios.toml``.

How fast can the saturated PD loop (g = 0, so the adaptive law is plain PD) settle the
paper's arm to 5 mm at zero payload? For a move of joint 1 about the base, at a given reach,
over a grid of gains: kp = U / e0 (the demand reaches the motor capacity at e0 rad of error)
and kv = 2 ζ sqrt(kp M_ii(q_f)) (damping ratio ζ at the goal's inertia).

    python docs/settling_study.py
"""

from __future__ import annotations

import itertools

import numpy as np

from adaptive import PDGravity, simulate
from robot import Arm

L1, L2 = 0.4, 0.25
E0 = (0.02, 0.05, 0.1, 0.2)  # rad
ZETA = (0.5, 0.7, 1.0, 1.4)


def ik(r: float, angle: float) -> np.ndarray:
    """Elbow-up joint angles that put the payload at radius r (m) and polar angle (rad)."""
    q2 = np.arccos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2))
    return np.array([angle - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2)), q2])


def settling_time(arm: Arm, law, q0, qf, horizon: float = 4.0, tol: float = 0.005) -> float:
    """First time after which the payload stays within ``tol`` (m) of the goal."""
    run = simulate(arm, law, q0, qf, horizon)
    err = np.linalg.norm(run.payload_position - arm.payload_position(qf), axis=1)
    outside = np.flatnonzero(err > tol)
    if outside.size == 0:
        return 0.0
    return float(run.t[outside[-1] + 1]) if outside[-1] + 1 < run.t.size else float("inf")


def best(arm: Arm, r: float, start_deg: float, goal_deg: float) -> tuple[float, float, float]:
    q0, qf = ik(r, np.radians(start_deg)), ik(r, np.radians(goal_deg))
    inertia = np.diag(arm.mass_matrix(qf, 0.0))
    results = []
    for e0, zeta in itertools.product(E0, ZETA):
        kp = arm.effort_limit / e0
        kv = 2 * zeta * np.sqrt(kp * inertia)
        results.append((settling_time(arm, PDGravity(kp, kv), q0, qf), e0, zeta))
    return min(results)


def main() -> None:
    arm = Arm.paper()
    print(
        "best settling time to 5 mm at zero payload, over kp = U/e0, e0 in",
        E0,
        "rad, and damping ratio in",
        ZETA,
    )
    print(f"{'move':28s} {'r [m]':>6s} {'best [s]':>9s} {'e0':>6s} {'zeta':>5s}")
    for label, a0, a1 in (
        ("I -> II, 45 -> 135 deg", 45, 135),
        ("I -> III, 67.5 -> 202.5 deg", 67.5, 202.5),
        ("I -> II, 67.5 -> 112.5 deg", 67.5, 112.5),
    ):
        for r in (0.2, 0.3, 0.4, 0.5):
            t, e0, zeta = best(arm, r, a0, a1)
            print(f"{label:28s} {r:6.2f} {t:9.3f} {e0:6.2f} {zeta:5.1f}")


if __name__ == "__main__":
    main()
