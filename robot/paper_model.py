"""The paper's closed-form dynamics of the pay-loaded 2-link arm, eqs (7)-(18).

Written from the paper's equations alone (no Pinocchio), with Lc = L/2 as in the bundled
URDF: the reference that :class:`robot.Arm` is checked against (tests, notebook 1). Inputs
are q (rad), q̇ (rad/s), q̈ (rad/s²), the payload mp (kg) and gravity g (m/s²).
"""

from __future__ import annotations

import numpy as np

L1, L2 = 0.4, 0.25
M1, M2 = 29.58, 15.0
I1, I2 = 0.416739, 0.205625
LC1, LC2 = L1 / 2, L2 / 2
U = np.array([25.0, 9.0])


def a_params(mp: float) -> np.ndarray:
    """a1..a5 of eq (9)."""
    return np.array(
        [
            I1 + M1 * LC1**2 + (M2 + mp) * L1**2,
            I2 + M2 * LC2**2 + mp * L2**2,
            L1 * (M2 * LC2 + mp * L2),
            M1 * LC1 + (M2 + mp) * L1,
            M2 * LC2 + mp * L2,
        ]
    )


def mass_matrix(q, mp):
    a1, a2, a3, _, _ = a_params(mp)
    c2 = np.cos(q[1])
    return np.array([[a1 + a2 + 2 * a3 * c2, a2 + a3 * c2], [a2 + a3 * c2, a2]])  # eq (10)


def coriolis(q, v, mp):
    a3 = a_params(mp)[2]
    s2 = np.sin(q[1])
    return np.array([-a3 * s2 * (2 * v[0] * v[1] + v[1] ** 2), a3 * s2 * v[0] ** 2])  # eq (11)


def gravity(q, mp, g):
    a4, a5 = a_params(mp)[3:]
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([g * (a4 * c1 + a5 * c12), g * a5 * c12])  # eq (12)


def torque(q, v, a, mp, g):
    """eqs (7)-(8)."""
    a1, a2, a3, a4, a5 = a_params(mp)
    c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[0] + q[1])
    t1 = (
        a1 * a[0]
        + a2 * a[0]
        + 2 * a3 * a[0] * c2
        + a2 * a[1]
        + a3 * a[1] * c2
        - 2 * a3 * v[0] * v[1] * s2
        - a3 * v[1] ** 2 * s2
        + g * a4 * c1
        + g * a5 * c12
    )
    t2 = a2 * a[0] + a3 * a[0] * c2 + a2 * a[1] + a3 * s2 * v[0] ** 2 + g * a5 * c12
    return np.array([t1, t2])


def base_regressor(q, v, a, g):
    """The 2 x 5 regressor of eqs (13)-(15): tau = Y(q, v, a) [a1 .. a5]."""
    c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[0] + q[1])
    return np.array(
        [
            [
                a[0],
                a[0] + a[1],
                2 * a[0] * c2 + a[1] * c2 - 2 * v[0] * v[1] * s2 - v[1] ** 2 * s2,
                g * c1,
                g * c12,
            ],
            [0.0, a[0] + a[1], a[0] * c2 + s2 * v[0] ** 2, 0.0, g * c12],
        ]
    )


def payload_regressor(q, v, a, g):
    """Phi of eq (17)."""
    c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[0] + q[1])
    p1 = (
        (L2**2 + L1**2 + 2 * L1 * L2 * c2) * a[0]
        + (L2**2 + L1 * L2 * c2) * a[1]
        - L1 * L2 * s2 * (2 * v[0] * v[1] + v[1] ** 2)
        + g * L1 * c1
        + g * L2 * c12
    )
    p2 = (L2**2 + L1 * L2 * c2) * a[0] + L2**2 * a[1] + L1 * L2 * s2 * v[0] ** 2 + g * L2 * c12
    return np.array([p1, p2])


def nominal(q, v, a, g):
    """kappa = M0 a + C0 + G0 of eq (18)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    m011 = I1 + M1 * LC1**2 + M2 * L1**2 + 2 * L1 * M2 * LC2 * c2 + I2 + M2 * LC2**2
    m012 = I2 + M2 * LC2**2 + L1 * M2 * LC2 * c2
    m022 = I2 + M2 * LC2**2
    c011 = -L1 * LC2 * M2 * (2 * v[0] * v[1] + v[1] ** 2) * s2
    c021 = L1 * LC2 * M2 * v[0] ** 2 * s2
    g011 = g * (M1 * LC1 + M2 * L1) * c1 + g * M2 * LC2 * c12
    g021 = g * M2 * LC2 * c12
    M0 = np.array([[m011, m012], [m012, m022]])
    return M0 @ a + np.array([c011 + g011, c021 + g021])


def tip(q):
    return np.array(
        [
            L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]),
            0.0,
            L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]),
        ]
    )
