"""What the compiled closed loop (``adaptive.native``) reads of an arm to build its twin:
the payload's body and the maps from the joint torque regressor to the gravity terms. A mixin
of :class:`robot.Arm`, apart from its model and dynamics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from . import checks as _checks
from .exceptions import DimensionError


class TwinParameters:
    """The arm's parameters as the compiled loop takes them (mixed into :class:`robot.Arm`,
    whose ``_params``, ``_unit_params``, ``_moments``, ``_to_joint``, ``_joint_id`` and
    ``_loaded`` they read)."""

    def gravity_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, P4, π): with Y the joint torque regressor at (q, 0, 0), Φ_g = Y P (per kg of
        the payload's shape, P (10 (njoints - 1), 1)), Φ_g4 = Y P4 (per (m, m c) in the
        payload frame) and G0 = Y π (the arm's own parameters): :meth:`gravity_terms` as
        matrices (the compiled closed loop evaluates them)."""
        rows = self._params.shape[0]
        start = 10 * (self._joint_id - 1)
        mass = np.zeros((rows, 1))
        mass[start : start + 10, 0] = self._unit_params
        moments = np.zeros((rows, 4))
        moments[start : start + 4] = self._moments
        return mass, moments, self._params.copy()

    def parameter_map(self, k: int) -> np.ndarray:
        """P (10 (njoints - 1), k): with Y the joint torque regressor, Y P is the torque per
        each of the payload's first ``k`` inertial parameters in its frame
        (:meth:`~robot.Arm.payload_parameter_regressor`'s first k columns)."""
        k = _checks.whole("k", k, 1, 10, DimensionError)
        out = np.zeros((self._params.shape[0], k))
        start = 10 * (self._joint_id - 1)
        out[start : start + 10] = self._to_joint[:, :k]
        return out

    def payload_unit_inertia(self) -> pin.Inertia:
        """The payload's shape at 1 kg, in the frame of the joint that carries it."""
        return self._loaded.unit()

    def payload_body_inertia(self, payload: float) -> pin.Inertia:
        """The payload joint's body with m kg of payload, in that joint's frame."""
        return self._loaded.inertia(_checks.payload_mass(payload))
