"""The payload regressor Phi from Pinocchio's joint torque regressor.

``pinocchio.computeJointTorqueRegressor`` gives Y (nv x 10 (njoints - 1)) with
tau = Y pi, where pi stacks for each joint's body the ten parameters
``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` (inertia about the joint
origin, in the joint frame). A point mass m_p at position p of joint j's frame adds
m_p * pi_unit(p) to that body's block, so its torque is ``Y[:, block j] @ pi_unit(p) * m_p``:
that is Phi of eq (16), and the rest of Y pi is kappa.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def point_mass_parameters(position: np.ndarray) -> np.ndarray:
    """The 10 dynamic parameters of a 1 kg point mass at ``position`` (m, joint frame)."""
    inertia = pin.Inertia(1.0, np.asarray(position, dtype=float), np.zeros((3, 3)))
    return np.asarray(inertia.toDynamicParameters(), dtype=float).copy()


def reduce_regressor(
    full: np.ndarray, nv: int, joint_id: int, unit_params: np.ndarray
) -> np.ndarray:
    """Phi (nv,) from the full joint torque regressor and the unit point-mass parameters.

    For a one-joint model Pinocchio returns the regressor as a 1-D array of 10; it is
    reshaped to (nv, 10) first.
    """
    y = np.asarray(full).reshape(nv, -1)
    start = 10 * (joint_id - 1)
    return y[:, start : start + 10] @ unit_params
