"""The plant: the arm with its true payload, its motors' saturation and its forward dynamics.

A bound law (:class:`~adaptive.laws.BoundLaw`) states its torque demand, the rate of its
state and, optionally, its affine form τ = c + K x. The plant turns that into the closed
loop's right-hand side x' = f(t, x), x = (q, q̇, z): the applied torque is the demand
clipped to the motors' bounds, the accelerations come from Pinocchio's ABA on the model
with the true payload (the correction to eq (41): only the controller sees θ̂). The drives
enter here and only here: the rotor inertia is the model's armature (ABA includes it), and
the joints' friction b q̇ + f_c tanh(q̇ / v_s) (:class:`robot.Drives`) is taken from the
motors' torque before ABA (``net``). Where the
law is affine the demand is c + K x, one product per evaluation; the same form gives the
switching functions whose sign changes mark the saturation's kinks, and the demand reported
on the output grid, so that what is integrated and what is reported come from one place.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from robot import Arm, MotorLimits

from .integrators import LinearSwitch, Switch
from .laws import BoundLaw

Rhs = Callable[[float, np.ndarray], np.ndarray]
Clip = Callable[[np.ndarray, np.ndarray], np.ndarray]


def clipper(motor: MotorLimits | None) -> Clip:
    """clip(u, v): the demand u clipped to the motor's bounds at velocity v (identity
    without a motor): :meth:`robot.MotorLimits.clipper`."""
    return _no_clip if motor is None else motor.clipper()


def _no_clip(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u


def _net(clip: Clip, arm: Arm) -> Clip:
    """net(u, v): the torque that drives the links, the clipped demand less the joints'
    friction at v (the clip itself for frictionless drives: the same bits as without)."""
    drives = arm.drives
    if not drives.has_friction:
        return clip
    friction = drives.friction

    def net(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return clip(u, v) - friction(v)

    return net


class Plant:
    """The arm with a payload (kg) and, when saturating, its motors."""

    def __init__(self, arm: Arm, payload: float, motor: MotorLimits | None) -> None:
        self.arm = arm
        self.nv = arm.nv
        self.model = arm.model_with_payload(payload)
        self.data = self.model.createData()
        self.motor = motor
        self.clip = clipper(motor)
        self.net = _net(self.clip, arm)

    def closed_loop(self, law: BoundLaw) -> Rhs:
        """x' = f(t, x) of the closed loop under ``law``."""
        n, n2 = self.nv, 2 * self.nv
        model, data, clip = self.model, self.data, self.net
        aba, concat, dot = pin.aba, np.concatenate, np.dot
        rate = law.rate
        affine = law.affine()
        stateless = law.z0.shape[0] == 0
        if affine is not None:
            c, K = affine
            if stateless:

                def rhs_affine(t: float, x: np.ndarray) -> np.ndarray:
                    q = x[:n]
                    v = x[n:]
                    return concat((v, aba(model, data, q, v, clip(c + dot(K, x), v))))

                return rhs_affine

            def rhs_affine_state(t: float, x: np.ndarray) -> np.ndarray:
                q = x[:n]
                v = x[n:n2]
                acc = aba(model, data, q, v, clip(c + dot(K, x), v))
                return concat((v, acc, rate(t, x)))

            return rhs_affine_state
        torque = law.torque

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            q = x[:n]
            v = x[n:n2]
            z = x[n2:]
            acc = aba(model, data, q, v, clip(torque(t, q, v, z), v))
            return concat((v, acc, rate(t, x)))

        return rhs

    def switch(self, law: BoundLaw) -> Switch:
        """Functions g of the state whose sign changes where the clipped torque has a kink.

        Korayem's line (and constant motors): g = (upper - τ_d, τ_d - lower), upper and
        lower = ±K1 - K2 q̇. The current-limited drive's bounds are min/max of two lines
        each, upper = min(K1, K1 - K2 q̇), lower = max(-K1, -K1 - K2 q̇): g has both lines
        of each bound and q̇_i itself (where the active line changes). Every piece is
        affine in the state, so g is too when the demand is (a :class:`LinearSwitch`).
        """
        motor, nv = self.motor, self.nv
        assert motor is not None
        limited = motor.drive == "current_limited" and not motor.is_constant
        affine = law.affine()
        if affine is not None:
            c, K = affine
            S = np.zeros_like(K)
            S[:, nv : 2 * nv] = np.diag(motor.slope)
            d = np.concatenate((motor.stall - c, c + motor.stall))
            G = np.vstack((-K - S, K + S))
            if limited:
                moving = np.flatnonzero(motor.slope > 0)
                V = np.zeros((moving.shape[0], K.shape[1]))
                V[np.arange(moving.shape[0]), nv + moving] = 1.0
                d = np.concatenate((d, motor.stall - c, c + motor.stall, np.zeros(moving.size)))
                G = np.vstack((G, -K, K, V))
            return LinearSwitch(d, G)
        concat = np.concatenate
        stall, slope = motor.stall, motor.slope
        torque, n2 = law.torque, 2 * nv

        def g(t: float, x: np.ndarray) -> np.ndarray:
            v = x[nv:n2]
            u = torque(t, x[:nv], v, x[n2:])
            line = slope * v
            if not limited:
                return concat((stall - line - u, u + stall + line))
            return concat((stall - line - u, u + stall + line, stall - u, u + stall, v))

        return g

    def demand(self, law: BoundLaw, t: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The torque demand (N, nv) on the output grid: c + K x where the law is affine
        (the form that was integrated), else the law's own batch form."""
        affine = law.affine()
        if affine is not None:
            c, K = affine
            return x @ K.T + c
        n = self.nv
        return law.torque_batch(t, x[:, :n], x[:, n : 2 * n], x[:, 2 * n :])
