"""Physically consistent inertial parameters: the pseudo-inertia and its log-Cholesky
parametrisation (Wensing, Kim & Slotine 2017; Rucker & Wensing 2022).

A body's ten parameters π = (m, h = m c, I about the frame's origin) (Pinocchio's order:
m, h_x, h_y, h_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) are those of a real body (a density
over space) exactly when its pseudo-inertia

    J = [[Σ, h], [hᵀ, m]],  Σ = ½ tr(I) 1 - I  (the second moments ∫ r rᵀ dm)

is positive semi-definite (positive mass, and the triangle inequalities of the inertia
about the centre of mass). Any J = L Lᵀ with L lower triangular and a positive diagonal is
such, so the unconstrained θ = (log L_ii, L_ij) covers exactly the positive definite ones.
"""

from __future__ import annotations

import numpy as np

_LOWER = np.tril_indices(4)
DIAGONAL = tuple(int(k) for k in np.flatnonzero(_LOWER[0] == _LOWER[1]))
"""Where θ holds the logarithms of L's diagonal."""


def pseudo_inertia(pi: np.ndarray) -> np.ndarray:
    """J (4, 4) of the parameters π (10,)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = np.asarray(pi, dtype=float)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out = np.empty((4, 4))
    out[:3, :3] = sigma
    out[:3, 3] = out[3, :3] = (hx, hy, hz)
    out[3, 3] = m
    return out


def parameters(j: np.ndarray) -> np.ndarray:
    """π (10,) of the pseudo-inertia J (4, 4)."""
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array([j[3, 3], *j[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1],
                     inertia[0, 2], inertia[1, 2], inertia[2, 2]])  # fmt: skip


def is_consistent(pi: np.ndarray, tol: float = 0.0) -> bool:
    """True when π is a real body's (J's smallest eigenvalue at least ``-tol``)."""
    return bool(np.linalg.eigvalsh(pseudo_inertia(pi))[0] >= -tol)


def from_theta(theta: np.ndarray) -> np.ndarray:
    """π of the log-Cholesky coordinates θ (10,)."""
    lower = np.zeros((4, 4))
    lower[_LOWER] = theta
    d = np.diag_indices(4)
    lower[d] = np.exp(lower[d])
    return parameters(lower @ lower.T)


def to_theta(pi: np.ndarray, floor: float = 1e-9) -> np.ndarray:
    """θ of the nearest positive definite pseudo-inertia to π's (its eigenvalues raised to
    ``floor`` times the largest): where a search from π starts."""
    values, vectors = np.linalg.eigh(pseudo_inertia(pi))
    values = np.maximum(values, floor * max(float(values[-1]), 1e-12))
    lower = np.linalg.cholesky(vectors @ np.diag(values) @ vectors.T)
    d = np.diag_indices(4)
    lower[d] = np.log(lower[d])
    return lower[_LOWER]


__all__ = ["from_theta", "is_consistent", "parameters", "pseudo_inertia", "to_theta"]
