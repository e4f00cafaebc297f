"""The Hessian of the optimal program's Lagrangian, for IPOPT on programs with the heat's rows.

IPOPT's limited-memory Hessian does not converge where the motors' heat binds on six joints
(:mod:`payload.methods.optimal_heat`: its rows are dense, and most of the program's curvature
is in them); with the Lagrangian's own Hessian it does. Each torque at a point k is a function
of z_k = (q_k, q̇_k, q̈_k) and m, and z_k is linear in the program's variables (the B-spline's
basis at t_k), so the Hessian is the sum over points of T_kᵀ H_k T_k, with H_k the weighted sum
Σ_i μ_ki ∇²τ_ki over (z, m) at that point (μ: the constraints' multipliers, and for the heat
its Gauss-Newton part 2 w ∇τ ∇τᵀ besides). ∇²τ comes from Pinocchio's first derivatives:

- along q̇ exactly (∂τ/∂q̇ is linear in q̇: one difference of a unit step);
- along q by forward differences (:data:`STEP` rad; the q-q block symmetrised);
- the payload's column exactly (τ is affine in m: the derivatives at m + 1 less those at m);
- q̈ only through M(q) (τ is linear in q̈), and the friction's curvature in closed form.

Each point's support is the cubic B-spline's four basis functions, so the Hessian is banded
(control points at most three apart) but for the payload's row and column.
"""

from __future__ import annotations

import numpy as np

from robot import Arm

STEP = 1e-6
"""The forward difference's step along each joint angle, rad (its error about this relative,
and the rounding's 1e-16 / STEP)."""
NEGLIGIBLE = 1e-9
"""A point's weights below this share of the largest count as zero (:func:`point_hessians`)."""
SUPPORT = 4
"""The basis functions nonzero at a point: the cubic B-spline's degree + 1."""


def point_hessians(arm: Arm, q: np.ndarray, v: np.ndarray, a: np.ndarray, m: float,
                   mu: np.ndarray, here: tuple | None = None) -> np.ndarray:  # fmt: skip
    """Σ_i μ_ki ∇²τ_ki over (q, q̇, q̈, m) at each of N points: (N, 3n + 1, 3n + 1), τ the motors'
    torque (:meth:`robot.Arm.motor_torques`) at payload m; ``here``: Pinocchio's derivatives
    at the points, where the caller has them (:func:`torque_gradients`' third). Points whose
    weights are all below :data:`NEGLIGIBLE` of the largest are left out (zero): an inactive
    bound's multiplier is the barrier's size, and its curvature that much of the active ones'."""
    n, N = arm.nv, q.shape[0]
    H = np.zeros((N, 3 * n + 1, 3 * n + 1))
    size = np.abs(mu).max(axis=1)
    keep = np.flatnonzero(size > NEGLIGIBLE * size.max(initial=0.0))
    if keep.size < N:
        if keep.size:
            some = None if here is None else tuple(d[keep] for d in here)
            H[keep] = point_hessians(arm, q[keep], v[keep], a[keep], m, mu[keep], some)
        return H
    Q, V, A = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)
    here = dq, dv, M = arm.torque_derivatives(q, v, a, m) if here is None else here
    for j in range(n):
        e = np.zeros(n)
        e[j] = STEP
        plus = arm.torque_derivatives(q + e, v, a, m)
        for block, p, s in zip((Q, V, A), plus, here, strict=True):
            # ∂/∂q_j of Σ_i μ_i ∂τ_i/∂(block): column j of the (block, q) part
            H[:, block, j] = np.einsum("ki,kic->kc", mu, p - s) / STEP
        e[j] = 1.0
        unit = arm.torque_derivatives(q, v + e, a, m)[1]
        H[:, V, n + j] = np.einsum("ki,kic->kc", mu, unit - dv)
    qq = H[:, Q, Q]
    H[:, Q, Q] = 0.5 * (qq + np.swapaxes(qq, 1, 2))
    H[:, Q, V] = np.swapaxes(H[:, V, Q], 1, 2)
    H[:, Q, A] = np.swapaxes(H[:, A, Q], 1, 2)
    vv = H[:, V, V]
    H[:, V, V] = 0.5 * (vv + np.swapaxes(vv, 1, 2))
    drives = arm.drives
    if drives.has_friction:
        idx = np.arange(n) + n
        H[:, idx, idx] += mu * drives.friction_curvature(v)
    ones = arm.torque_derivatives(q, v, a, m + 1.0)
    for block, p, s in zip((Q, V, A), ones, (dq, dv, M), strict=True):
        H[:, block, 3 * n] = np.einsum("ki,kic->kc", mu, p - s)
        H[:, 3 * n, block] = H[:, block, 3 * n]
    return H


def torque_gradients(arm: Arm, q: np.ndarray, v: np.ndarray, a: np.ndarray, m: float):
    """(τ, ∇τ, Pinocchio's derivatives) at N points: the motors' torque (N, n), its gradient
    over (q, q̇, q̈, m) (N, n, 3n + 1; the friction's slope and the payload's Φ in it) and
    (∂τ/∂q, ∂τ/∂q̇, M) of the rigid body (for :func:`point_hessians`)."""
    here = arm.torque_derivatives(q, v, a, m)
    tau0, phi = arm.torque_parts(q, v, a)  # two RNEA passes: half the regressor's time
    dv = here[1].copy()
    if arm.drives.has_friction:
        idx = np.arange(arm.nv)
        dv[:, idx, idx] += arm.drives.friction_slope(v)
    G = np.concatenate((here[0], dv, here[2], phi[:, :, None]), axis=2)
    return arm.plus_friction(tau0 + m * phi, v), G, here


class Lift:
    """The map from points' Hessians over (z, m) to one over the program's variables, for one
    set of times on one spline (the basis there fixed)."""

    def __init__(self, spline, t: np.ndarray) -> None:
        self.spline = spline
        B = np.stack(spline.matrices(t))[:, :, 2 : 2 + spline.n_free]  # (3, N, nf)
        nonzero = np.any(B != 0, axis=0)
        first = np.where(nonzero.any(axis=1), nonzero.argmax(axis=1), 0)
        self.first = np.minimum(first, max(spline.n_free - SUPPORT, 0))
        width = min(SUPPORT, spline.n_free)
        self.local = self.first[:, None] + np.arange(width)  # (N, width): free points
        self.B = np.take_along_axis(B, self.local[None], axis=2)  # (3, N, width)
        if np.count_nonzero(B) != np.count_nonzero(self.B):  # the support assumed above
            raise AssertionError("a point's basis reaches beyond four control points")  # a bug

    def lift(self, H: np.ndarray) -> np.ndarray:
        """Σ_k T_kᵀ H_k T_k over the free control points and m: dense (nf n + 1) squared, or
        over (σ, m) on a straight path."""
        spline, n = self.spline, self.spline.nv
        N, width = self.local.shape
        size = spline.n_free * n + 1
        Hz = H[:, : 3 * n, : 3 * n].reshape(N, 3, n, 3, n)
        local = np.einsum("skj,kscte,tkl->kjcle", self.B, Hz, self.B, optimize=True)
        index = (self.local[:, :, None] * n + np.arange(n)).reshape(N, -1)  # (N, w n)
        rows = np.broadcast_to(index[:, :, None], (N, width * n, width * n))
        cols = np.swapaxes(rows, 1, 2)
        flat = (rows * size + cols).ravel()
        out = np.bincount(flat, local.reshape(-1), minlength=size * size).reshape(size, size)
        zm = np.einsum("skj,ksc->kjc", self.B, H[:, : 3 * n, 3 * n].reshape(N, 3, n))
        column = np.bincount(index.ravel(), zm.reshape(-1), minlength=size)
        out[:, -1] += column
        out[-1, :] += column
        out[-1, -1] += H[:, 3 * n, 3 * n].sum()
        if spline.D is not None:  # over (σ, m)
            D = spline.D
            inner = D.T @ out[:-1, :-1] @ D
            side = D.T @ out[:-1, -1]
            out = np.block([[inner, side[:, None]], [side[None, :], out[-1:, -1:]]])
        return out


def band(spline) -> tuple[np.ndarray, np.ndarray]:
    """The upper triangle's structure (rows, cols) of the Lagrangian's Hessian over the
    program's variables: control points at most SUPPORT - 1 apart, all joints (or their σ),
    and the payload's row."""
    n = spline.nv if spline.D is None else 1
    nf = spline.n_free
    point = np.arange(nf * n) // n
    r, c = np.triu_indices(nf * n)
    near = np.abs(point[r] - point[c]) <= SUPPORT - 1
    size = nf * n
    rows = np.concatenate((r[near], np.arange(size + 1)))
    cols = np.concatenate((c[near], np.full(size + 1, size)))
    return rows, cols


__all__ = ["STEP", "Lift", "band", "point_hessians", "torque_gradients"]
