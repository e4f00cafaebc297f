"""A tare log of another motion: the arm's own parameter errors fitted from both logs, the
payload from the loaded one.

With the same excitation the difference of the two logs' torques is the payload's alone
(:mod:`.tare`). When the empty run followed another motion (another excitation, the cell's
own program), the two logs are stacked instead:

    τ_empty  - τ̂(empty)  = Y_b(empty) δβ
    τ_loaded - τ̂(loaded) = Y_b(loaded) δβ + Y_p(loaded) π

τ̂ the arm's model (its drives with it), Y Pinocchio's joint torque regressor of the arm's
links (ten parameters each) reduced to its base parameters: the columns QR with column
pivoting finds independent over both logs' rows (:func:`base_columns`; the others' torque is
a combination of theirs, so their error is carried by these), δβ their corrections to the
URDF, π the payload's ten parameters. The payload's columns lie in the span of the last
link's: only the empty log tells them apart, so its motion must excite the arm as the loaded
one does; where it does not, the fit's σ of the payload says so. The drives' friction, where
``--friction`` asks for it, is shared by the two logs (the base parameters are then the
links' columns independent of the friction terms too)."""

from __future__ import annotations

import numpy as np

from robot import Arm

from .log import Prepared

BASE_TOLERANCE = 1e-7
"""A column of the scaled regressor is a base parameter while its pivot in R is above this
share of the first."""


def base_columns(y: np.ndarray) -> np.ndarray:
    """The indices (sorted) of the columns of ``y`` (rows, p) that are independent: QR with
    column pivoting on the columns scaled to unit norm, the pivots above
    :data:`BASE_TOLERANCE` of the first."""
    from scipy.linalg import qr

    norms = np.linalg.norm(y, axis=0)
    moving = np.flatnonzero(norms > 1e-12 * max(float(norms.max(initial=0.0)), 1e-300))
    if moving.size == 0:
        return moving
    r, pivots = qr(y[:, moving] / norms[moving], mode="r", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > BASE_TOLERANCE * diagonal[0]))
    return np.sort(moving[pivots[:rank]])


def friction_columns(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Each joint's viscous, Coulomb and rotor-inertia columns, (N n, 3 n)."""
    samples, n = v.shape
    rows = np.zeros((samples, n, 3 * n))
    for j in range(n):
        rows[:, j, 3 * j] = v[:, j]
        rows[:, j, 3 * j + 1] = np.sign(v[:, j])
        rows[:, j, 3 * j + 2] = a[:, j]
    return rows.reshape(samples * n, 3 * n)


def two_motion_system(arm: Arm, loaded: Prepared, empty: Prepared, friction: bool):
    """(A, b, the number of base parameters): A's columns the payload's ten, each joint's
    three friction terms (with ``friction``), then the arm's base parameters; its rows the
    empty log's samples and joints, then the loaded log's (the module)."""
    n = arm.nv
    logs = (empty, loaded)
    ys = [arm.parameter_regressors(p.q, p.v, p.a).reshape(-1, 10 * (arm.model.njoints - 1))
          for p in logs]  # fmt: skip
    stacked = np.vstack(ys)
    frictions = np.vstack([friction_columns(p.v, p.a) for p in logs]) if friction else None
    if frictions is not None:  # the links' columns beyond what the friction terms give
        # (the first joint's rotor inertia is its link's inertia about the axis)
        q_f = np.linalg.qr(frictions)[0]
        stacked = stacked - q_f @ (q_f.T @ stacked)
    base = base_columns(stacked)
    b = np.concatenate([(p.tau - arm.motor_torques(p.q, p.v, p.a, 0.0)).reshape(-1)
                        for p in logs])  # fmt: skip
    payload = arm.payload_block(ys[1])  # the loaded log's, from its regressor
    blocks = [np.vstack((np.zeros((empty.q.shape[0] * n, 10)), payload))]
    if frictions is not None:
        blocks.append(frictions)
    blocks.append(np.vstack([y[:, base] for y in ys]))
    return np.hstack(blocks), b, int(base.size)


__all__ = ["BASE_TOLERANCE", "base_columns", "friction_columns", "two_motion_system"]
