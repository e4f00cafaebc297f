"""Bounds on where an arm's payload frame can be: a shell around its chain's first joint.

The chain from the base to the payload frame is a sequence of segments of fixed length (the
offsets between consecutive joints' origins, and the payload frame's from its joint) turned
by revolute joints about their origins; a prismatic joint adds its stroke. Whatever the
joints, the payload frame is then within the sum of the lengths of the first joint's origin
(fixed in the base frame), and, where no joint is prismatic, no nearer than the longest
segment less all the others (the triangle inequality): the paper's arm's annulus,
|L1 - L2| <= r <= L1 + L2. A point outside that shell is not reachable, with no inverse
kinematics needed to say so.
"""

from __future__ import annotations

import weakref

import numpy as np
import pinocchio as pin


def chain_segments(arm) -> tuple[np.ndarray, list[float], float]:
    """(the first joint's origin in the base frame, the segments' lengths along the chain,
    the prismatic strokes' sum)."""
    model = arm.model
    frame = model.frames[arm.payload_frame_id]
    lengths = [float(np.linalg.norm(frame.placement.translation))]
    stroke = 0.0
    lower, upper = arm.position_limits
    j = int(frame.parentJoint)
    first = j
    while j > 0:
        if arm.joint_units[model.joints[j].idx_v] == "m":
            k = model.joints[j].idx_v
            travel = max(abs(lower[k]), abs(upper[k]))
            stroke += travel if np.isfinite(travel) else np.inf
        parent = int(model.parents[j])
        if parent > 0:
            lengths.append(float(np.linalg.norm(model.jointPlacements[j].translation)))
        first = j
        j = parent
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    origin = np.asarray(data.oMi[first].translation, dtype=float).copy()
    return origin, lengths, stroke


_SHELLS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def reach_shell(arm) -> tuple[np.ndarray, float, float]:
    """(centre, inner, outer) m: the payload frame is within [inner, outer] of the centre
    (computed once per arm: a map asks it of every cell)."""
    found = _SHELLS.get(arm)
    if found is None:
        found = _SHELLS[arm] = _shell(arm)
    centre, inner, outer = found
    return centre.copy(), inner, outer


def _shell(arm) -> tuple[np.ndarray, float, float]:
    origin, lengths, stroke = chain_segments(arm)
    outer = float(sum(lengths) + stroke)
    inner = 0.0
    if stroke == 0.0 and lengths:
        longest = max(lengths)
        inner = max(0.0, 2.0 * longest - sum(lengths))
    return origin, inner, outer


def outside_reach(arm, target: np.ndarray, margin: float = 1e-6) -> str:
    """Why ``target`` (m, base frame) is out of reach, or "" when it may be reachable."""
    centre, inner, outer = reach_shell(arm)
    d = float(np.linalg.norm(np.asarray(target, dtype=float) - centre))
    if d > outer + margin:
        return f"beyond the arm's reach ({d:.3f} m from its first joint, reach {outer:.3f} m)"
    if d < inner - margin:
        return f"inside the arm's inner reach ({d:.3f} m from its first joint, {inner:.3f} m)"
    return ""


_WRISTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _wrist(arm) -> tuple[pin.SE3, np.ndarray, float, float] | None:
    """(the payload frame's placement on its joint, and the shell of that joint's origin:
    centre, inner, outer), or None where that joint is not revolute (its origin then moves
    with it). Computed once per arm."""
    if arm in _WRISTS:
        return _WRISTS[arm]
    model = arm.model
    frame = model.frames[arm.payload_frame_id]
    joint = model.joints[int(frame.parentJoint)]
    found = None
    if joint.nv == 1 and arm.joint_units[joint.idx_v] == "rad":
        origin, lengths, stroke = chain_segments(arm)
        rest = lengths[1:]  # the segments up to the joint's origin (the frame's is the first)
        outer = float(sum(rest) + stroke)
        inner = max(0.0, 2.0 * max(rest) - sum(rest)) if rest and stroke == 0.0 else 0.0
        found = (pin.SE3(frame.placement), origin, inner, outer)
    _WRISTS[arm] = found
    return found


def outside_pose_reach(arm, target: np.ndarray, rotation: np.ndarray,
                       margin: float = 1e-6) -> str:  # fmt: skip
    """Why the pose (``rotation``, ``target``) of the payload frame is out of reach, or ""
    when it may be reachable. The pose fixes the frame of the payload frame's joint, and
    where that joint is revolute its origin (which the joint's own turn does not move): that
    point must lie in the shell of the chain up to it (:func:`outside_reach`'s argument, one
    segment shorter)."""
    wrist = _wrist(arm)
    if wrist is None:
        return ""
    placement, centre, inner, outer = wrist
    pose = pin.SE3(np.asarray(rotation, dtype=float), np.asarray(target, dtype=float))
    point = (pose * placement.inverse()).translation
    d = float(np.linalg.norm(point - centre))
    if d > outer + margin:
        return (f"beyond the arm's reach with this orientation (its last joint {d:.3f} m from "
                f"its first, reach {outer:.3f} m)")  # fmt: skip
    if d < inner - margin:
        return (f"inside the arm's inner reach with this orientation (its last joint {d:.3f} "
                f"m from its first, {inner:.3f} m)")  # fmt: skip
    return ""


__all__ = ["chain_segments", "outside_pose_reach", "outside_reach", "reach_shell"]
