"""The arm's model with a payload, for the dynamics calls that take one.

The payload is never baked into the arm: each call takes its payload as an argument. To
avoid a model copy per call, :class:`LoadedModel` keeps one working copy of the model whose
payload-carrying body is set, before every use, to the arm's own inertia plus the point mass
of that call. The body is written whenever the mass differs from the one it holds, so a call
never sees another call's payload; nothing else of the copy ever changes.
"""

from __future__ import annotations

import pinocchio as pin

from .payloads import Payload


class LoadedModel:
    """``at(m)``: (model, data) with the payload ``shape`` of m kg at ``placement`` (the
    payload frame in the frame of joint ``joint_id``); m = 0 is the arm's own model."""

    def __init__(
        self,
        model: pin.Model,
        data: pin.Data,
        joint_id: int,
        placement: pin.SE3,
        shape: Payload,
    ) -> None:
        self._model, self._data = model, data
        self._joint_id = joint_id
        self._placement = placement.copy()
        self._shape = shape
        self._nominal = model.inertias[joint_id].copy()
        self._work = model.copy()
        self._work_data = self._work.createData()
        self._mass = 0.0  # the payload the working copy holds now

    def unit(self) -> pin.Inertia:
        """The 1 kg payload in the frame of its joint."""
        return self._placement.act(self._shape.inertia(1.0))

    def inertia(self, m: float) -> pin.Inertia:
        """The payload body's inertia with the payload of m kg, in its joint's frame."""
        return self._nominal + self._placement.act(self._shape.inertia(m))

    def at(self, m: float) -> tuple[pin.Model, pin.Data]:
        if m == 0.0:
            return self._model, self._data
        if m != self._mass:
            self._work.inertias[self._joint_id] = self.inertia(m)
            self._mass = m
        return self._work, self._work_data

    def copy_with(self, m: float) -> pin.Model:
        """A new, independent model carrying m kg."""
        model = self._model.copy()
        model.inertias[self._joint_id] = self.inertia(m)
        return model
