"""Put a payload on any arm: attach a massless payload link to a URDF with yourdfpy."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .exceptions import FrameNotFound, RobotError, URDFNotFound, URDFParseError


def attach_payload_link(
    urdf_path: str | Path,
    parent_link: str,
    offset: Sequence[float] = (0.0, 0.0, 0.0),
    name: str = "payload",
    out_path: str | Path | None = None,
) -> str:
    """Add a massless link ``name`` fixed to ``parent_link`` at ``offset`` (m, parent frame).

    The URDF is loaded with yourdfpy (meshes not loaded), the link and a fixed joint
    ``<name>_joint`` are added, and the result is returned as URDF text; with ``out_path`` it
    is also written there (atomically).
    """
    import yourdfpy

    path = Path(urdf_path)
    if not path.is_file():
        raise URDFNotFound(str(urdf_path))
    xyz = np.asarray(offset, dtype=float)
    if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
        raise RobotError(f"offset must be 3 finite numbers (m), got {offset!r}")
    try:
        urdf = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False
        )
    except Exception as exc:  # yourdfpy raises many kinds
        raise URDFParseError(str(urdf_path), str(exc)) from exc
    links = [link.name for link in urdf.robot.links]
    if parent_link not in links:
        raise FrameNotFound(parent_link, links, kind="link")
    if name in links:
        raise RobotError(f"the URDF already has a link named {name!r}; choose another name")
    origin = np.eye(4)
    origin[:3, 3] = xyz
    urdf.robot.links.append(yourdfpy.Link(name=name))
    urdf.robot.joints.append(
        yourdfpy.Joint(
            name=f"{name}_joint", type="fixed", parent=parent_link, child=name, origin=origin
        )
    )
    text = urdf.write_xml_string()
    if isinstance(text, bytes):
        text = text.decode()
    if out_path is not None:
        from .files import write_text_atomic

        write_text_atomic(out_path, text)
    return text


def continuous_as_revolute(text: str) -> tuple[str, list[str]]:
    """URDF text with every ``continuous`` joint rewritten as ``revolute``; their names.

    Pinocchio models a continuous joint with two coordinates (cos, sin); as a revolute joint
    it has one angle, so a configuration stays a plain vector of angles. The rewritten joint
    gets position limits of ±1e6 rad, which the toolkit never enforces: the arm records the
    joint as unbounded (:attr:`robot.Arm.position_limits` is infinite there).
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    names = []
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        names.append(joint.get("name", "?"))
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", "-1e6")
        limit.set("upper", "1e6")
    if not names:
        return text, []
    return ET.tostring(root, encoding="unicode"), names


GRIPPER_JOINT = re.compile(r"finger|gripper|jaw", re.IGNORECASE)
"""Joint names taken for a gripper's: locked by default on example-robot-data's arms."""


def gripper_joints(text: str) -> dict[str, float]:
    """The moving joints of a URDF that belong to a gripper (by name, or mimic joints and
    the joints they follow), each with the position it is locked at: 0 clipped into its
    limits."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    moving = {j.get("name"): j for j in root.findall("joint") if j.get("type") in _MOVING}
    chosen = set()
    for name, joint in moving.items():
        mimic = joint.find("mimic")
        if GRIPPER_JOINT.search(name or ""):
            chosen.add(name)
        if mimic is not None:
            chosen.update({name, mimic.get("joint")})
    out = {}
    for name in sorted(n for n in chosen if n in moving):
        limit = moving[name].find("limit")
        lower = float(limit.get("lower", "0")) if limit is not None else 0.0
        upper = float(limit.get("upper", "0")) if limit is not None else 0.0
        out[name] = min(max(0.0, lower), upper) if lower <= upper else 0.0
    return out


_MOVING = ("revolute", "continuous", "prismatic")


def distinct_link_names(text: str) -> str:
    """URDF text in which no link has the name of a joint: such a link becomes
    ``<name>_link`` (Pinocchio gives links and joints frames in one namespace, and cannot
    lock a joint whose name a link shares). Joints keep their names."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    joints = {j.get("name") for j in root.findall("joint")}
    links = {link.get("name") for link in root.findall("link")}
    clash = {name for name in links & joints}
    if not clash:
        return text
    renamed = {}
    for name in clash:
        new = f"{name}_link"
        while new in links or new in joints:
            new += "_"
        renamed[name] = new
    for link in root.findall("link"):
        if link.get("name") in renamed:
            link.set("name", renamed[link.get("name")])
    for joint in root.findall("joint"):
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is not None and el.get("link") in renamed:
                el.set("link", renamed[el.get("link")])
    return ET.tostring(root, encoding="unicode")
