"""What an arm is, as ``max-payload --describe`` tells it: its joints and their limits, the
frames a payload can sit on, its mass and reach, what is locked, and its default task."""

from __future__ import annotations

import numpy as np

from robot import Arm
from robot.frames import moving_frames

from ..problem import default_task


def payload_frames(arm: Arm) -> list[str]:
    """The frames on a moving link (a payload can sit on any of them), in model order."""
    return moving_frames(arm.model)


def reach(arm: Arm) -> float:
    """m: the longest the chain from its first joint to the payload frame can be
    (:func:`robot.reach.reach_shell`)."""
    from robot.reach import reach_shell

    return reach_shell(arm)[2]


def describe(arm: Arm) -> dict:
    """The arm as a dict (``max-payload --describe --json``)."""
    lower, upper = arm.position_limits
    joints = []
    for i, name in enumerate(arm.joint_names):
        kind = arm.model.joints[i + 1].shortname()
        joints.append({
            "name": name,
            "type": "prismatic" if arm.joint_units[i] == "m" else "revolute",
            "pinocchio_type": kind,
            "lower": float(lower[i]) if np.isfinite(lower[i]) else None,
            "upper": float(upper[i]) if np.isfinite(upper[i]) else None,
            "velocity": float(arm.velocity_limits[i]) if np.isfinite(arm.velocity_limits[i])
            else None,
            "effort": float(arm.effort_limit[i]),
            "units": {"position": arm.joint_units[i], "velocity": arm.joint_units[i] + "/s",
                      "effort": arm.effort_units[i]},
        })  # fmt: skip
    q0, qf, duration, _ = default_task.fill(arm, None, None, None)
    mass = float(sum(arm.model.inertias[j].mass for j in range(1, arm.model.njoints)))
    return {
        "name": arm.name,
        "source": arm.source,
        "xacro_args": arm.provenance.xacro_args,
        "joints": joints,
        "payload_frames": payload_frames(arm),
        "payload_frame": arm.payload_frame,
        "mass": mass,
        "reach": reach(arm),
        "gravity_vector": arm.gravity_vector.tolist(),
        "locked": arm.locked,
        "locked_why": (
            "a gripper's joints (named finger, gripper or jaw, and mimic joints) are locked "
            "by default for an example-robot-data robot (--unlock frees them); --lock adds"
            if arm.locked
            else None
        ),
        "default_task": {"q0": q0, "qf": qf, "duration": duration, "rule": default_task.RULE},
        "drives": arm.drives.to_dict(arm.joint_names),
        "warnings": list(arm.warnings),
    }


def effort_limit_is_the_models(arm: Arm) -> bool:
    """True when the arm's motor capacity is its model's own (not given by the caller)."""
    return bool(np.array_equal(arm.effort_limit, arm.model.effortLimit))


def describe_text(arm: Arm) -> list[str]:
    """The same as lines of text."""
    d = describe(arm)

    def num(x, unit=""):
        return "-" if x is None else f"{x:g}{unit}"

    lines = [f"{d['name']} ({arm.origin or 'built in'})",
             f"mass {d['mass']:.3g} kg (the links, without payload); reach {d['reach']:.3g} m "
             f"to {d['payload_frame']}"]  # fmt: skip
    width = max(len(j["name"]) for j in d["joints"])
    lines.append(f"{'joint':<{width}s}  {'type':9s} {'lower':>9s} {'upper':>9s} "
                 f"{'velocity':>9s} {'effort':>9s}")  # fmt: skip
    for j in d["joints"]:
        u = j["units"]
        lines.append(
            f"{j['name']:<{width}s}  {j['type']:9s} {num(j['lower']):>9s} {num(j['upper']):>9s} "
            f"{num(j['velocity']):>9s} {num(j['effort']):>9s}  ({u['position']}, "
            f"{u['velocity']}, {u['effort']})"
        )
    if d["locked"]:
        locked = ", ".join(f"{k} = {v:g}" for k, v in d["locked"].items())
        lines.append(f"locked: {locked} ({d['locked_why']})")
    frames = d["payload_frames"]
    shown = ", ".join(frames[-8:]) + (f" (and {len(frames) - 8} more)" if len(frames) > 8 else "")
    lines.append(f"payload frames (--payload-frame): {shown}; default {d['payload_frame']}")
    actuators = arm.provenance.actuators
    if actuators is not None and effort_limit_is_the_models(arm):
        lines.append("effort limits from the MJCF actuators:")
        lines.extend(f"  {joint}: {how}" for joint, how in actuators.items())
    drives = arm.drives
    if drives.is_ideal:
        lines.append("drives: ideal (no friction, rotor inertia or continuous torque given)")
    else:
        lines.append("drives (friction b v + f_c tanh(v / v_s), v_s per joint):")
        lines.extend("  " + line for line in drives.describe(arm.joint_names))
    task = d["default_task"]
    lines.append(
        "default task: " + ",".join(f"{x:.4g}" for x in task["q0"]) + " to "
        + ",".join(f"{x:.4g}" for x in task["qf"]) + f" in {task['duration']:g} s ("
        + task["rule"] + ")"
    )  # fmt: skip
    return lines


__all__ = ["describe", "describe_text", "payload_frames", "reach"]
