"""Self-collision: the arm's collision geometry (its URDF's ``<collision>`` elements, meshes
through coal) checked at a motion's samples (:meth:`SelfCollision.first`), no two checked
samples more than :data:`STEP` apart in any joint (:func:`thinned`).

The pairs checked are every two geometries of the arm, less those on one joint's body or on
bodies a joint connects (adjacent links touch by design), less the pairs an SRDF's
``<disable_collisions>`` allows: the one given (``srdf=``), else an SRDF beside the URDF
(its folder or ``../srdf``) whose ``<robot name>`` is the URDF's, as example-robot-data and
ROS description packages keep them. An arm without collision geometry, an MJCF model, or one
whose meshes are not found has no check (:func:`self_collision` says why).
"""

from __future__ import annotations

import re
import threading
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import ModelError

STEP = 0.01
"""rad (m): the largest joint step between two checked samples of a motion."""
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class Contact:
    """Two of the arm's collision geometries touching: their links and the sample's index."""

    index: int
    first: str
    second: str


class SelfCollision:
    """The arm's collision model and the pairs it checks (the module)."""

    def __init__(self, model: pin.Model, geometry: pin.GeometryModel, pairs_from: str) -> None:
        self.model, self.geometry, self.pairs_from = model, geometry, pairs_from
        self._local = threading.local()  # Pinocchio's data per thread (an arm is shared)

    def _data(self) -> tuple[pin.Data, pin.GeometryData]:
        local = self._local
        if not hasattr(local, "data"):
            local.data = (self.model.createData(), self.geometry.createData())
        return local.data

    @property
    def pairs(self) -> int:
        return len(self.geometry.collisionPairs)

    def first(self, q: np.ndarray) -> Contact | None:
        """The first sample of ``q`` (N, nq) at which two checked geometries touch, or None."""
        model, geometry = self.model, self.geometry
        data, gdata = self._data()
        for k, config in enumerate(np.atleast_2d(np.asarray(q, dtype=float))):
            if pin.computeCollisions(model, data, geometry, gdata, config, True):
                for i, pair in enumerate(geometry.collisionPairs):
                    if gdata.collisionResults[i].isCollision():
                        objects = geometry.geometryObjects
                        return Contact(k, _link(model, objects[pair.first]),
                                       _link(model, objects[pair.second]))  # fmt: skip
        return None


def thinned(q: np.ndarray) -> np.ndarray:
    """The indices of the samples of ``q`` (N, nq) to check: the first, the last, and enough
    between that no joint moves more than :data:`STEP` from one checked sample to the next
    (every sample where the motion's own step is larger)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    keep, last = [0], q[0]
    for k in range(1, q.shape[0] - 1):
        if np.abs(q[k + 1] - last).max() > STEP:
            keep.append(k)
            last = q[k]
    if q.shape[0] > 1:
        keep.append(q.shape[0] - 1)
    return np.asarray(keep)


def _link(model: pin.Model, obj: pin.GeometryObject) -> str:
    frame = obj.parentFrame
    if 0 <= frame < len(model.frames):
        return model.frames[frame].name
    return obj.name


def _adjacent(model: pin.Model, a: int, b: int) -> bool:
    return a == b or model.parents[a] == b or model.parents[b] == a


def _srdf_beside(urdf: Path, urdf_xml: str) -> Path | None:
    """An SRDF beside the URDF (its folder, or ``../srdf``) naming the same robot (of
    several, the one named as the robot or the URDF file)."""
    name = re.search(r"<robot\b[^>]*\bname\s*=\s*[\"']([^\"']+)", urdf_xml)
    if name is None:
        return None
    found = []
    for folder in (urdf.parent, urdf.parent.parent / "srdf"):
        if folder.is_dir():
            for path in sorted(folder.glob("*.srdf")):
                if not path.is_file():  # a FIFO or a device would block or never end
                    continue
                with path.open(errors="replace") as file:
                    head = file.read(4000)  # the robot's name is in its first lines
                other = re.search(r"<robot\b[^>]*\bname\s*=\s*[\"']([^\"']+)", head)
                if other is not None and other.group(1) == name.group(1):
                    found.append(path)
    if len(found) > 1:  # several for this robot (with a gripper, limited): its own name's
        found = [p for p in found if p.stem in (name.group(1), urdf.stem)]
    return found[0] if len(found) == 1 else None


def build(arm, srdf: str | Path | None = None) -> SelfCollision:
    """The arm's :class:`SelfCollision`; a :class:`ModelError` saying why there is none."""
    from .files import read_text_bounded

    if arm.urdf_xml is None:
        raise ModelError("no collision check: the arm was not built from a URDF")
    try:
        geometry = pin.buildGeomFromUrdfString(arm.model, arm.urdf_xml, pin.GeometryType.COLLISION,
                                               package_dirs=list(arm.package_dirs))  # fmt: skip
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()
        raise ModelError(f"no collision check: its collision geometry does not load "
                         f"({first[-1] if first else exc})") from None  # fmt: skip
    if geometry.ngeoms < 2:
        raise ModelError("no collision check: the URDF has no collision geometry")
    model = arm.model
    geometry.addAllCollisionPairs()
    for pair in list(geometry.collisionPairs):
        a = geometry.geometryObjects[pair.first].parentJoint
        b = geometry.geometryObjects[pair.second].parentJoint
        if _adjacent(model, a, b):
            geometry.removeCollisionPair(pair)
    given = srdf is not None
    if srdf is None and arm.source:
        srdf = _srdf_beside(Path(arm.source), arm.urdf_xml)
    where = "adjacent links skipped"
    if srdf is not None:
        text = read_text_bounded(srdf, 4_000_000, "SRDF file", ModelError)
        try:
            pin.removeCollisionPairsFromXML(model, geometry, text)
        except (RuntimeError, ValueError) as exc:
            if given:
                raise ModelError(f"cannot read the SRDF {srdf}: {exc}") from None
        where += f", the pairs {Path(srdf).name} disables too"
    return SelfCollision(model, geometry, where)


def self_collision(arm, srdf: str | Path | None = None) -> tuple[SelfCollision | None, str]:
    """(the arm's check or None, why not / which pairs): cached per arm when ``srdf`` is
    the default."""
    if srdf is None and arm in _CACHE:
        return _CACHE[arm]
    try:
        found = build(arm, srdf)
        out = (found, f"{found.pairs} pairs ({found.pairs_from})")
    except ModelError as exc:
        if srdf is not None:
            raise
        out = (None, str(exc))
    if srdf is None:
        _CACHE[arm] = out
    return out


__all__ = ["STEP", "Contact", "SelfCollision", "build", "self_collision", "thinned"]
