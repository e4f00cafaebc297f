"""Multi-body loads from a TOML file (``--load FILE.toml``): a gripper, an adapter, a part.

    [[body]]                      # fixed: enters the arm's own dynamics (κ)
    name = "gripper"
    mass = 0.9                    # kg
    com = [0.0, 0.0, 0.05]        # m, its centre of mass (in its frame)
    inertia = [1e-3, 1e-3, 5e-4, 0, 0, 0]   # kg m², [ixx, iyy, izz, ixy, ixz, iyz] about the com
    frame = { xyz = [0, 0, 0.02], rpy = [0, 0, 0] }   # optional: where its frame sits

    [[body]]                      # the one body whose mass the capacity searches (Φ)
    name = "part"
    mass = "search"
    shape = "box"                 # or "cylinder" (radius, height), "sphere" (radius)
    size = [0.1, 0.05, 0.04]      # m: a, b, c of the box
    com = [0.0, 0.0, 0.12]
    rpy = [0.0, 0.0, 0.3]         # optional: the shape's axes in its frame

A body's ``com``, ``inertia`` (or shape) and ``rpy`` are in its frame, which is the payload
frame unless ``frame`` places it there (a tool changer, a flange adapter). The fixed bodies
combine by the parallel-axis theorem into one rigid body added to the payload frame's link;
the searched body's shape (its centre of mass and inertia per kg) is the payload's. One line
names the table and key of a bad file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot import InvalidShape, Payload
from robot.files import read_toml_bounded
from robot.payloads import MAX_OFFSET
from robot.validate import _inertia_problem

from ..exceptions import PayloadError
from .rigid import Load, inertia_matrix

SHAPES = {"box": 3, "cylinder": 2, "sphere": 1}
KEYS = {"name", "mass", "com", "inertia", "shape", "size", "rpy", "frame"}


class LoadFileError(PayloadError, ValueError):
    """A load file that cannot be read or says something it cannot mean."""


@dataclass(frozen=True, eq=False)
class LoadFile:
    """The file's fixed bodies combined (``fixed``, None when there are none), the searched
    body's shape per kg (``searched``) and the bodies' names."""

    fixed: Load | None
    searched: Payload
    names: tuple[str, ...]
    searched_name: str
    source: str

    def describe(self) -> str:
        fixed = "" if self.fixed is None else f"{self.fixed.mass:g} kg fixed ("
        fixed += ", ".join(n for n in self.names if n != self.searched_name)
        fixed += "), " if self.fixed is not None else ""
        return f"load {Path(self.source).name}: {fixed}searching {self.searched_name}"


MAX_FILE_BYTES = 1_000_000
"""The largest load file read, bytes."""
MIN_MASS, MAX_MASS = 1e-6, 1e4
"""kg: the masses a fixed body may have (a milligram to ten tonnes)."""
MAX_BODIES = 1000
"""The most [[body]] tables a load file may have."""


def read_load_file(path: str | Path) -> LoadFile:
    path = Path(path)
    data = read_toml_bounded(path, MAX_FILE_BYTES, "load file", LoadFileError)
    extra = set(data) - {"body"}
    if extra:
        raise LoadFileError(f"load file {path}: unknown table {sorted(extra)[0]!r} (only [[body]])")
    bodies = data.get("body")
    if not isinstance(bodies, list) or not bodies:
        raise LoadFileError(f"load file {path}: no [[body]] tables")
    if len(bodies) > MAX_BODIES:
        raise LoadFileError(
            f"load file {path}: {len(bodies)} [[body]] tables, more than the {MAX_BODIES} accepted"
        )
    fixed, searched, names = [], [], []
    for k, body in enumerate(bodies):
        where = f"load file {path}: [[body]] {k + 1}"
        if not isinstance(body, dict):
            raise LoadFileError(f"{where}: not a table")
        name = body.get("name", f"body {k + 1}")
        where += f" ({name})" if "name" in body else ""
        unknown = set(body) - KEYS
        if unknown:
            raise LoadFileError(f"{where}: unknown key {sorted(unknown)[0]!r} "
                                f"(keys: {', '.join(sorted(KEYS))})")  # fmt: skip
        names.append(str(name))
        try:
            com, gyration = _body(body, where)
        except InvalidShape as exc:
            raise LoadFileError(f"{where}: {exc}") from None
        if body.get("mass") == "search":
            searched.append((str(name), com, gyration))
        else:
            mass = body.get("mass")
            if (
                isinstance(mass, bool)
                or not isinstance(mass, int | float)
                or not (math.isfinite(mass) and MIN_MASS <= mass <= MAX_MASS)
            ):
                raise LoadFileError(f'{where}: mass must be a number in [{MIN_MASS:g}, '
                                    f'{MAX_MASS:g}] kg or "search", not {mass!r}')  # fmt: skip
            fixed.append(Load(float(mass), com, float(mass) * gyration))
    if len(searched) != 1:
        raise LoadFileError(
            f'load file {path}: exactly one [[body]] needs mass = "search" (the workpiece whose '
            f"mass the capacity is), found {len(searched)}"
        )
    name, com, gyration = searched[0]
    shape = Payload(com, gyration, "rigid")
    return LoadFile(combine(fixed) if fixed else None, shape, tuple(names), name, str(path))


def _vector(body: dict, key: str, n: int, where: str, default=None) -> np.ndarray:
    value = body.get(key, default)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise LoadFileError(f"{where}: {key} must be {n} finite numbers, not {value!r}")
    return arr


def _rotation(rpy: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return np.asarray(pin.rpy.rpyToMatrix(*rpy))


def _body(body: dict, where: str) -> tuple[np.ndarray, np.ndarray]:
    """(com, inertia per kg about the com), both in the payload frame."""
    com = _vector(body, "com", 3, where, [0.0, 0.0, 0.0])
    if float(np.abs(com).max()) > MAX_OFFSET or float(np.linalg.norm(com)) > MAX_OFFSET:
        raise LoadFileError(
            f"{where}: com {com.tolist()} m is beyond {MAX_OFFSET:g} m from its frame, the "
            "farthest accepted"
        )
    has_shape, has_inertia = "shape" in body, "inertia" in body
    if not (has_shape or has_inertia) and body.get("mass") == "search":
        # neither an inertia nor a shape: a point mass at com, as --payload-com makes one
        tensor = np.zeros((3, 3))
        return _placed(body, where, com, tensor)
    if has_shape == has_inertia:
        raise LoadFileError(f"{where}: give either inertia = [...] or a shape (box, cylinder, "
                            "sphere), not " + ("both" if has_shape else "neither"))  # fmt: skip
    if has_inertia:
        if body.get("mass") == "search":
            raise LoadFileError(f"{where}: the searched body needs a shape (its inertia "
                                "scales with the mass searched)")  # fmt: skip
        mass = body.get("mass")
        six = _vector(body, "inertia", 6, where)
        problem = _inertia_problem(six[0], six[3], six[4], six[1], six[5], six[2])
        if problem:
            raise LoadFileError(
                f"{where}: the inertia tensor [ixx, iyy, izz, ixy, ixz, iyz] = {six.tolist()} "
                f"kg m^2 {problem}"
            )
        ok = isinstance(mass, int | float) and not isinstance(mass, bool) and mass > 0
        tensor = inertia_matrix(six) / float(mass) if ok else np.zeros((3, 3))
    else:
        shape = body["shape"]
        if not isinstance(shape, str) or shape not in SHAPES:
            raise LoadFileError(f"{where}: shape must be one of {', '.join(SHAPES)}, not {shape!r}")
        size = _vector(body, "size", SHAPES[shape], where)
        if np.any(size <= 0):
            raise LoadFileError(f"{where}: size must be > 0 m, not {size.tolist()}")
        tensor = _shape_gyration(shape, size)
    rotation = _rotation(_vector(body, "rpy", 3, where, [0.0, 0.0, 0.0]))
    tensor = rotation @ tensor @ rotation.T
    return _placed(body, where, com, tensor)


def _placed(body: dict, where: str, com: np.ndarray, tensor: np.ndarray):
    """(com, tensor) in the payload frame, moved by the body's ``frame`` where it has one."""
    if "frame" in body:
        frame = body["frame"]
        if not isinstance(frame, dict) or set(frame) - {"xyz", "rpy"}:
            raise LoadFileError(f"{where}: frame must be {{ xyz = [x, y, z], rpy = [r, p, y] }}")
        xyz = _vector(frame, "xyz", 3, f"{where}: frame", [0.0, 0.0, 0.0])
        r = _rotation(_vector(frame, "rpy", 3, f"{where}: frame", [0.0, 0.0, 0.0]))
        com, tensor = xyz + r @ com, r @ tensor @ r.T
    return com, tensor


def _shape_gyration(shape: str, size: np.ndarray) -> np.ndarray:
    """Inertia per kg about the centre of a solid box (a, b, c), cylinder (radius, height;
    its axis z) or sphere (radius)."""
    if shape == "box":
        a, b, c = size
        return np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
    if shape == "cylinder":
        r, h = size
        side = (3.0 * r * r + h * h) / 12.0
        return np.diag([side, side, r * r / 2.0])
    return np.eye(3) * (2.0 * size[0] ** 2 / 5.0)


def combine(loads: list[Load]) -> Load:
    """One rigid body of several (the parallel-axis theorem), in their common frame."""
    mass = sum(x.mass for x in loads)
    com = sum(x.mass * x.com for x in loads) / mass
    inertia = np.zeros((3, 3))
    for x in loads:
        d = x.com - com
        inertia += x.inertia + x.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return Load(mass, com, inertia)


__all__ = ["LoadFile", "LoadFileError", "combine", "read_load_file"]
