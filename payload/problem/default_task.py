"""The task an arm gets when none is given: the six-arm table's rule (docs/arms.md).

From the middle of each joint's range (0 where a joint has no limits), the three proximal
joints move by +0.5 (rad, or m for a prismatic joint; -0.5 where +0.5 leaves the range,
halfway to the range's farther end where neither fits) in 3 s. A task given in
part is filled in: q0 alone is a task of holding still at q0 (qf = q0, so that the static
method is the capacity at that pose); qf alone starts from the middle; the duration is 3 s.
"""

from __future__ import annotations

import numpy as np

from robot import Arm

DURATION = 3.0
"""s: the default task's motion time."""
STEP = 0.5
"""rad (or m): how far each of the proximal joints moves."""
MOVING = 3
"""How many joints, from the base, the default task moves."""
RULE = (
    "from the middle of each joint's range, the three proximal joints move by 0.5 rad "
    f"in {DURATION:g} s"
)


def middle(arm: Arm) -> np.ndarray:
    """The middle of each joint's range (0 where it has no finite limits)."""
    lower, upper = arm.position_limits
    finite = np.isfinite(lower) & np.isfinite(upper)
    return np.where(finite, 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)), 0.0)


def chain(arm: Arm) -> list[int]:
    """The velocity indices of the joints from the base to the payload frame, proximal first
    (a serial arm's every joint up to the payload's; on a tree, only its branch)."""
    model = arm.model
    j, joints = arm.payload_joint_id, []
    while j > 0:
        joints.append(j)
        j = int(model.parents[j])
    return sorted(int(model.joints[k].idx_v) for k in joints if model.joints[k].nv == 1)


def goal_from(arm: Arm, q0: np.ndarray) -> np.ndarray:
    """The default goal from ``q0``: the proximal joints of the chain to the payload frame
    moved by :data:`STEP` (on a tree, not another branch's)."""
    lower, upper = arm.position_limits
    goal = np.array(q0, dtype=float)
    for j in chain(arm)[:MOVING]:
        if goal[j] + STEP <= upper[j]:
            goal[j] += STEP
        elif goal[j] - STEP >= lower[j]:
            goal[j] -= STEP
        else:  # a short range: halfway to its farther end
            far = upper[j] if upper[j] - goal[j] >= goal[j] - lower[j] else lower[j]
            goal[j] += 0.5 * (far - goal[j])
    return goal


def fill(
    arm: Arm, q0: list[float] | None, qf: list[float] | None, duration: float | None
) -> tuple[list[float], list[float], object, str]:
    """(q0, qf, duration, what was filled in: "" when nothing was)."""
    filled = []
    if q0 is None and qf is None:
        start = middle(arm)
        q0, qf = start.tolist(), goal_from(arm, start).tolist()
        filled.append(f"default task: {RULE}" if duration is None else "default motion")
    elif qf is None:
        qf = list(q0)  # type: ignore[arg-type]
        filled.append("qf = q0 (holding still)")
    elif q0 is None:
        q0 = middle(arm).tolist()
        filled.append("q0 the middle of the ranges")
    if duration is None:
        duration = DURATION
        if not filled or not filled[0].startswith("default task"):
            filled.append(f"T = {DURATION:g} s")
    return list(q0), list(qf), duration, "; ".join(filled)  # the Task checks the duration


__all__ = ["DURATION", "RULE", "fill", "goal_from", "middle"]
