"""Where an arm came from: its file, its URDF text, its mesh folders, its name, what was
locked or left unbounded, and what loading it said. :class:`robot.Arm` keeps it to describe
itself (the CLI's header, the viewer's meshes) and hands it to its copies."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Provenance:
    """``source`` (the URDF's path or the model's name), ``urdf_xml`` (the text the model was
    built from, for the viewer), ``package_dirs`` (where its meshes are), ``label`` (the name
    to show), ``locked`` (joints held fixed: position), ``unbounded`` (joints without position
    limits), ``warnings`` (what loading repaired or let through)."""

    source: str = ""
    urdf_xml: str | None = None
    package_dirs: tuple[str, ...] = ()
    label: str = ""
    locked: Mapping[str, float] = field(default_factory=dict)
    unbounded: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    tip: str = ""
    """The frame whose chain moves, where a tree's other joints were locked (``tip=``)."""
    xacro_args: Mapping[str, str] | None = None
    """A xacro file's arguments as expanded (the given ones and the root's defaults)."""
    actuators: Mapping[str, str] | None = None
    """An MJCF model's: how each joint's effort limit came from its actuators."""
