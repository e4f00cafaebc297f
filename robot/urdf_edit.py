"""Put a payload on any arm: attach a massless payload link to a URDF with yourdfpy."""

from __future__ import annotations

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
        from ._io import write_text_atomic

        write_text_atomic(out_path, text)
    return text
