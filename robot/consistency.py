"""The model Pinocchio built is the URDF that was validated.

urdfdom drops what it cannot parse without failing (an ``<inertial>`` whose mass it cannot read
becomes no inertial: the arm gets lighter and the capacity larger). After the build, every
moving joint's body (its child link and the links fixed below it, merged), its placement in its
parent's frame, its type, axis and limits are computed again from the validated URDF, here with
Pinocchio's ``SE3`` and ``Inertia`` algebra but not its parser, and compared with the model; a
difference is refused in one line naming the joint, the links merged into it and the values.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .exceptions import ModelError
from .urdf_tree import Joint, Tree

_RELATIVE = 1e-9
"""Relative tolerance of the comparison (the parser and the merge round differently)."""
_KINDS = {
    "revolute": ("Revolute", "JointModelR"),
    "continuous": ("Revolute", "JointModelR"),
    "prismatic": ("Prismatic", "JointModelP"),
    "floating": ("FreeFlyer",),
    "planar": ("Planar",),
}


def _pose(xyz: np.ndarray, rpy: np.ndarray) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(xyz, dtype=float))


def _close(a, b, scale: float = 1.0) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(np.abs(a - b) <= _RELATIVE * max(scale, float(np.abs(b).max(initial=0)))))


class _Bodies:
    """The URDF's links grouped as Pinocchio merges them: each link's moving joint (the
    nearest above it, None for the world) and its placement in that joint's frame."""

    def __init__(self, tree: Tree) -> None:
        self.owner: dict[str, str | None] = {}
        self.placement: dict[str, pin.SE3] = {}
        todo = [(tree.root, None, pin.SE3.Identity())]
        while todo:
            link, owner, placement = todo.pop()
            self.owner[link], self.placement[link] = owner, placement
            for joint in tree.children(link):
                here = placement * _pose(joint.xyz, joint.rpy)
                if joint.kind == "fixed":
                    todo.append((joint.child, owner, here))
                else:
                    todo.append((joint.child, joint.name, pin.SE3.Identity()))

    def members(self, joint: str) -> list[str]:
        return [link for link, owner in self.owner.items() if owner == joint]


def compare_model(model: pin.Model, tree: Tree, source: str) -> None:
    """Raise :class:`ModelError` if ``model`` (built from the URDF of ``tree``, before any
    joint is locked) differs from ``tree``: its joints, their bodies and their limits."""
    bodies = _Bodies(tree)
    moving = [j for j in tree.joints.values() if j.kind != "fixed"]
    built = {model.names[j] for j in range(1, model.njoints)}
    missing = sorted({j.name for j in moving} - built)
    if missing:
        raise ModelError(
            f"Pinocchio's model of {source} has no joint {', '.join(map(repr, missing))}: its "
            "parser dropped it"
        )
    data = model.createData()
    for joint in moving:
        j = model.getJointId(joint.name)
        where = f"joint {joint.name!r} of {source}"
        _compare_kind(model.joints[j], joint, where)
        _compare_body(model.inertias[j], tree, bodies, joint, where)
        expected = bodies.placement[joint.parent] * _pose(joint.xyz, joint.rpy)
        if not (
            _close(model.jointPlacements[j].homogeneous, expected.homogeneous)
            and model.names[model.parents[j]] == (bodies.owner[joint.parent] or "universe")
        ):
            built = np.round(model.jointPlacements[j].translation, 9)
            raise ModelError(
                f"{where}: Pinocchio placed it at {built} m, the URDF at "
                f"{np.round(expected.translation, 9)} m: its parser read the URDF differently"
            )
        if joint.kind in ("revolute", "prismatic", "continuous"):
            _compare_axis_and_limits(model, data, j, joint, where)


def _compare_kind(built: pin.JointModel, joint: Joint, where: str) -> None:
    name = built.shortname()
    if not any(name.startswith(prefix) or prefix in name for prefix in _KINDS[joint.kind]):
        raise ModelError(f"{where} is {joint.kind} in the URDF but {name} in Pinocchio's model")


def _compare_body(inertia: pin.Inertia, tree: Tree, bodies: _Bodies, joint: Joint, where: str):
    members = bodies.members(joint.name)
    total = np.zeros(10)  # [m, m c, I about the joint origin] as toDynamicParameters
    for name in members:
        link = tree.links[name]
        if link.mass is not None:
            total += _parameters(link, bodies.placement[name])
    built = np.asarray(inertia.toDynamicParameters(), dtype=float)
    if not _close(built, total, 1e-12):
        raise ModelError(
            f"{where}: its body in Pinocchio's model weighs {inertia.mass:.9g} kg, the links "
            f"{', '.join(map(repr, members))} of the URDF {total[0]:.9g} kg (or their centre "
            "of mass or inertia differ): Pinocchio's parser read an <inertial> differently"
        )


def _parameters(link, placement: pin.SE3) -> np.ndarray:
    """A link's dynamic parameters about the origin of the frame at ``placement`` (numpy, not
    ``pin.Inertia``, which refuses a tensor that is not positive)."""
    com_frame = placement * _pose(link.xyz, link.rpy)
    rotation, c = com_frame.rotation, com_frame.translation
    m = link.mass
    about_com = rotation @ link.tensor @ rotation.T
    about_origin = about_com + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    i = about_origin
    return np.array([m, *(m * c), i[0, 0], i[0, 1], i[1, 1], i[0, 2], i[1, 2], i[2, 2]])


def _compare_axis_and_limits(model, data, j: int, joint: Joint, where: str) -> None:
    idx_q, idx_v = model.joints[j].idx_q, model.joints[j].idx_v
    v = np.zeros(model.nv)
    v[idx_v] = 1.0
    pin.forwardKinematics(model, data, pin.neutral(model), v)
    motion = data.v[j]
    built_axis = motion.linear if joint.kind == "prismatic" else motion.angular
    axis = joint.axis / np.linalg.norm(joint.axis)
    if not _close(built_axis, axis):
        raise ModelError(
            f"{where}: its axis in Pinocchio's model is {np.round(built_axis, 9).tolist()}, "
            f"the URDF's {np.round(axis, 9).tolist()}"
        )
    pairs = [("effort", model.effortLimit[idx_v]), ("velocity", model.velocityLimit[idx_v])]
    if joint.kind != "continuous":
        pairs += [("lower", model.lowerPositionLimit[idx_q])]
        pairs += [("upper", model.upperPositionLimit[idx_q])]
    for key, value in pairs:
        if joint.has_limit and not _close(value, getattr(joint, key)):
            raise ModelError(
                f"{where}: its {key} limit in Pinocchio's model is {value:g}, the URDF's "
                f"{getattr(joint, key):g}"
            )
