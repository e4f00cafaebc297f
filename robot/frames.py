"""Frames of a model: the default payload frame (the tip of the kinematic chain), a frame
by name, the frames a payload can sit on."""

from __future__ import annotations

import re

import pinocchio as pin

TIP_NAMES = [
    re.compile(p, re.IGNORECASE)
    for p in (r"^payload$", r"tool0", r"tcp", r"(^|_)ee($|_)|end_?effector|eef", r"flange")
]
"""Names preferred for the tip, in order: a frame named like a tool frame wins."""


def tip_frame(model: pin.Model) -> str:
    """The payload frame when none is named: among the frames fixed to the last moving joint
    (the deepest of a serial chain), the first link (or, after the links, MJCF site) whose
    name matches :data:`TIP_NAMES`, else the last link in the model's order (the deepest)."""
    last = model.njoints - 1
    frames = [
        f.name
        for f in model.frames
        if f.parentJoint == last and f.type in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)
    ]
    bodies = [
        f.name for f in model.frames if f.parentJoint == last and f.type == pin.FrameType.BODY
    ]
    sites = [
        f.name for f in model.frames if f.parentJoint == last and f.type == pin.FrameType.OP_FRAME
    ]
    for pattern in TIP_NAMES:
        for name in bodies + sites:
            if pattern.search(name):
                return name
    return bodies[-1] if bodies else frames[-1]


def frame_id(model: pin.Model, name: str) -> int:
    """The frame of that name; a link's (BODY) frame where a joint has the same name."""
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


def moving_frames(model: pin.Model) -> list[str]:
    """The frames on a moving link (a payload can sit on any of them), in model order."""
    return [f.name for f in model.frames if int(f.parentJoint) > 0]
