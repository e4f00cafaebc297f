"""Friction compensation: a law that adds the joints' nominal friction at the desired
velocity, b q̇_d + f_c tanh(q̇_d / v_s) (:class:`robot.Drives`, the arm's own drive model),
to its torque.

Feedforward on q̇_d, as drives compensate friction in practice (the measured velocity's
noise and the sign flips of Coulomb friction at rest make feedback compensation chatter): a
law along a moving reference (the tracking laws' quintic, or the paper's law along one) then
no longer spends its feedback on friction; along the paper's step q̇_d = 0 and nothing is
added. The rotor inertia needs no option: every law's model includes it (``model.armature``
enters its M). Both engines run it (:class:`~adaptive.laws.LawForm`'s ``friction``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from robot import Arm

from .laws import BoundLaw, ControlLaw, Estimating
from .trajectory import Reference, SetPoint, SetPoints


class FrictionCompensated(ControlLaw):
    """``law`` with the nominal friction at q̇_d added to its torque (see the module). Its
    gains and settings are the wrapped law's (``inner``; attributes are looked up there)."""

    def __init__(self, law: ControlLaw) -> None:
        if not isinstance(law, ControlLaw) or isinstance(law, FrictionCompensated):
            raise TypeError(f"law must be an adaptive.ControlLaw to compensate, got {law!r}")
        self.inner = law

    def __getattr__(self, name: str):
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def __repr__(self) -> str:
        return f"FrictionCompensated({self.inner!r})"

    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        bound = self.inner.bind(arm, reference)
        kind = _EstimatingCompensated if isinstance(bound, Estimating) else _Compensated
        return kind(bound, arm, reference)


def unwrapped(law: ControlLaw | None) -> ControlLaw | None:
    """The law a compensation wraps (the law itself otherwise)."""
    return law.inner if isinstance(law, FrictionCompensated) else law


class _Compensated(BoundLaw):
    def __init__(self, bound: BoundLaw, arm: Arm, reference: Reference) -> None:
        self.bound, self.reference = bound, reference
        self.friction = arm.drives.friction
        self.z0 = bound.z0
        self.moving = not _is_constant(reference)

    def _feedforward(self, t: float) -> np.ndarray:
        return self.friction(self.reference.at(t)[1])

    def torque(self, t, q, v, z):
        u = self.bound.torque(t, q, v, z)
        return u + self._feedforward(t) if self.moving else u

    def torque_batch(self, t, q, v, z):
        u = self.bound.torque_batch(t, q, v, z)
        if not self.moving:
            return u
        return u + self.friction(self.reference.sample(np.asarray(t, dtype=float))[1])

    def rate(self, t, x):
        return self.bound.rate(t, x)

    def affine(self):
        return self.bound.affine() if not self.moving else None

    def projection(self):
        return self.bound.projection()

    def form(self):
        form = self.bound.form()
        return None if form is None else dataclasses.replace(form, friction=True)


class _EstimatingCompensated(Estimating, _Compensated):
    def estimate(self, z: np.ndarray) -> np.ndarray:
        return self.bound.estimate(z)  # type: ignore[attr-defined]


def _is_constant(reference: Reference) -> bool:
    """True for set points (q̇_d = 0 throughout: nothing to compensate)."""
    return isinstance(reference, SetPoint | SetPoints)
