"""Inverse kinematics of the payload frame: the configuration that puts it at a position.

Damped least squares on Pinocchio's frame Jacobian (the closed-loop inverse kinematics of
Pinocchio's documentation). With ``orientation`` (a rotation matrix, the world frame's) the
frame's full pose is asked for (``pin.log6`` of the error, its Jacobian ``pin.Jlog6``);
without, only its position. The iteration starts from ``seed`` and is deterministic: the
same target and seed give the same configuration, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
import pinocchio as pin

from .arm import Arm
from .checks import vector
from .exceptions import ModelError

TOLERANCE = 1e-10
"""m (and rad with an orientation): the pose error at which the iteration stops."""
MAX_ITERATIONS = 300
DAMPING = 1e-8
"""The damping of the least squares, m^2: small, so that a reachable target is met exactly."""
STALL = 20
"""Iterations without progress after which an iteration has stalled."""
RESTARTS = 8
"""Other seeds tried when the iteration from the given one stalls."""
MAX_STEP = 0.5
"""rad (m): the largest joint step of one iteration."""


@dataclass(frozen=True, eq=False)
class IKResult:
    """A configuration ``q`` (rad or m), whether it meets the target (``success``), the
    remaining pose error (m, rad) and the iterations taken."""

    q: np.ndarray
    success: bool
    error: float
    iterations: int


Attempt = Callable[[np.ndarray, np.ndarray, "np.ndarray | None", float, int], "IKResult"]
"""One iteration from a seed: ``(seed, target, rotation or None, tolerance, max_iterations)``
to an :class:`IKResult` (its ``q`` where the iteration ended)."""


def inverse_kinematics(
    arm: Arm,
    position: object,
    seed: object,
    orientation: object = None,
    *,
    tolerance: float = TOLERANCE,
    max_iterations: int = MAX_ITERATIONS,
    restarts: int = RESTARTS,
    attempt: Attempt | None = None,
) -> IKResult:
    """The configuration putting the payload frame at ``position`` (m, world), from ``seed``.

    With ``orientation`` (3x3) the frame's orientation is asked for too (at least six joints
    are then needed to meet both). Should the iteration from ``seed`` stall (a local minimum
    of the error, e.g. a folded arm pointing away from the target), it restarts from
    ``restarts`` other seeds drawn within the joint ranges (±π about ``seed`` for a joint
    without one) from a fixed random stream: the answer is still deterministic. Joint limits
    are not imposed: check the answer against :attr:`Arm.position_limits`. ``attempt`` is the
    iteration from one seed (:data:`Attempt`), this module's by default; the compiled one
    (:func:`adaptive.native.ik_attempt`) is the same iteration to rounding.
    """
    target = vector("position", position, 3)
    rotation = None
    if orientation is not None:
        rotation = np.asarray(orientation, dtype=float)
        if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-9):
            raise ModelError(f"orientation must be a rotation matrix, got {orientation!r}")
    solve = attempt or partial(_solve, arm)
    centre = arm.check_q(seed, "seed")
    first = solve(centre.copy(), target, rotation, tolerance, max_iterations)
    if first.success or restarts <= 0:
        return IKResult(_near(arm, first.q, seed), first.success, first.error, first.iterations)
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, centre - np.pi)
    upper = np.where(np.isfinite(upper), upper, centre + np.pi)
    rng = np.random.default_rng(0)
    best = first
    for _ in range(restarts):
        other = solve(rng.uniform(lower, upper), target, rotation, tolerance, max_iterations)
        if other.success:
            return IKResult(_near(arm, other.q, centre), True, other.error, other.iterations)
        if other.error < best.error:
            best = other
    return best


def _solve(arm, seed, target, rotation, tolerance, max_iterations) -> IKResult:
    """One damped least squares iteration from ``seed`` (an :data:`Attempt`)."""
    q = np.array(seed, dtype=float)
    model = arm.model
    data = model.createData()
    fid = arm.payload_frame_id
    if rotation is not None:
        desired = pin.SE3(rotation, target)
    size = 3 if rotation is None else 6
    eye = np.eye(size)
    error = best = np.inf
    since = 0
    for k in range(max_iterations + 1):
        pin.forwardKinematics(model, data, q)
        placement = pin.updateFramePlacement(model, data, fid)
        if rotation is None:
            err = placement.translation - target
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        else:
            gap = placement.actInv(desired)
            err = -pin.log6(gap).vector  # the frame's error, local
            jac = pin.Jlog6(gap.inverse()) @ pin.computeFrameJacobian(
                model, data, q, fid, pin.LOCAL
            )
        error = float(np.linalg.norm(err))
        if error <= tolerance or k == max_iterations:
            break
        if error < best * (1 - 1e-6):
            best, since = error, 0
        else:
            since += 1
            if since >= STALL:  # a local minimum: no progress for STALL iterations
                break
        step = -jac.T @ np.linalg.solve(jac @ jac.T + DAMPING * eye, err)
        biggest = float(np.max(np.abs(step)))
        if biggest > MAX_STEP:
            step *= MAX_STEP / biggest
        q = pin.integrate(model, q, step)
    return IKResult(q, error <= tolerance, error, k)


def _near(arm: Arm, q: np.ndarray, seed: object) -> np.ndarray:
    """``q`` with each revolute joint's angle moved by whole turns as near ``seed`` as its
    range allows (the same pose)."""
    seed = np.asarray(seed, dtype=float)
    lower, upper = arm.position_limits
    out = q.copy()
    for i, unit in enumerate(arm.joint_units):
        if unit != "rad":
            continue
        turns = np.round((seed[i] - q[i]) / (2 * np.pi))
        moved = q[i] + 2 * np.pi * turns
        if lower[i] - 1e-12 <= moved <= upper[i] + 1e-12:
            out[i] = moved
    return out
