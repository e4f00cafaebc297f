"""Gravity in the arm's base frame, from its magnitude and the base's mounting.

Gravity is along -z of the world. A floor-mounted arm's base frame is the world's; a wall- or
ceiling-mounted arm's base is rotated, and the dynamics see gravity rotated into the base:
g_base = R^T (0, 0, -g), R the base's orientation in the world. A gravity vector can also be
given directly, in the base frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .exceptions import ModelError

MAX_GRAVITY = 1e3
"""m/s^2: the largest gravity magnitude accepted (about 100 g)."""

MOUNTS = {
    "floor": np.eye(3),
    # the base's z axis along the world's +x (the arm sticks out of a wall facing +x)
    "wall": pin.rpy.rpyToMatrix(0.0, math.pi / 2, 0.0),
    # upside down: the base's z axis along the world's -z
    "ceiling": pin.rpy.rpyToMatrix(math.pi, 0.0, 0.0),
}


def mount_rotation(mount: object) -> np.ndarray:
    """The base's orientation R (3x3) in the world: a name of :data:`MOUNTS`, a
    (roll, pitch, yaw) in rad (URDF's convention), or a rotation matrix."""
    if mount is None:
        return np.eye(3)
    if isinstance(mount, str):
        if mount not in MOUNTS:
            raise ModelError(
                f"mount must be one of {', '.join(MOUNTS)}, (roll, pitch, yaw) in rad or a "
                f"rotation matrix, got {mount!r}"
            )
        return MOUNTS[mount].copy()
    try:
        arr = np.asarray(mount, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"mount must be a name, an rpy or a rotation, got {mount!r}") from None
    if arr.shape == (3,) and np.all(np.isfinite(arr)):
        return pin.rpy.rpyToMatrix(*arr)
    if arr.shape == (3, 3) and np.allclose(arr @ arr.T, np.eye(3), atol=1e-9):
        if np.linalg.det(arr) > 0:
            return arr
    raise ModelError(f"mount must be (roll, pitch, yaw) in rad or a rotation matrix, got {mount!r}")


def gravity_in_base(
    gravity: float | Sequence[float] | np.ndarray, mount: object = None
) -> np.ndarray:
    """The gravity vector (3,) in the base frame, m/s^2.

    ``gravity``: a magnitude along the world's -z (with ``mount``), or a vector already in
    the base frame (then ``mount`` must be None).
    """
    if isinstance(gravity, str | bytes | bool) or gravity is None:
        raise ModelError(f"gravity must be a magnitude in m/s^2 or a vector, got {gravity!r}")
    try:
        arr = np.asarray(gravity, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"gravity must be a magnitude in m/s^2, got {gravity!r}") from None
    if arr.ndim == 0:
        g = float(arr)
        if not math.isfinite(g) or g < 0.0 or g > MAX_GRAVITY:
            raise ModelError(
                f"gravity must be a magnitude in [0, {MAX_GRAVITY:g}] m/s^2, got {gravity!r}"
            )
        return mount_rotation(mount).T @ np.array([0.0, 0.0, -g])
    if mount is not None:
        raise ModelError("give a gravity magnitude with mount=, or a gravity vector, not both")
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.linalg.norm(arr) > MAX_GRAVITY:
        raise ModelError(
            f"a gravity vector must be 3 finite numbers (m/s^2, base frame) of magnitude at "
            f"most {MAX_GRAVITY:g}, got {gravity!r}"
        )
    return arr.copy()
