"""What a map is: its kind, the arm and task it starts from, its methods and its grid.

A :class:`MapDefinition` is plain data (JSON): the keyword arguments of
:func:`payload.config.setup.from_options` that make the base setup (the scenario by name, a URDF
path with
the hash of its text, or an example-robot-data name), the methods, and the grid of its kind
(:mod:`payload.maps.registry`; the package's in :mod:`payload.maps.kinds`):

- ``workspace``: goal positions of the payload frame on a plane (two axes) or in a box
  (three), the start fixed; each goal's configuration from inverse kinematics;
- ``pairs``: a list of (start, goal) configurations;
- ``duration``: motion times T for one path;
- ``motors``: payloads, for each the motor capacity needed.

Its cells are the grid's points times the methods, numbered in that order. The definition is
written beside a map's data; a store is resumed only with the same definition.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from itertools import product

import numpy as np

from ..exceptions import PayloadError

AXES = {"x": 0, "y": 1, "z": 2}
MAX_CELLS = 1_000_000
"""The most cells one map may have."""
DESCRIPTIONS = ("urdf", "mjcf")
"""The arguments that name a description file: its bytes are hashed into the definition
and sent to the workers."""


def described_file(arguments: dict) -> tuple[str, str] | None:
    """``(key, path)`` of the description file a map's arguments name, or None (a bundled
    or example-robot-data arm)."""
    for key in DESCRIPTIONS:
        if arguments.get(key) is not None:
            return key, str(arguments[key])
    return None


@dataclass(frozen=True)
class MapDefinition:
    """A map (see the module). ``arguments``: :func:`payload.config.setup.from_options`' keyword
    arguments, JSON values, ``scenario`` by name; ``grid``: the kind's grid; ``arm``: the
    arm's name; ``source_sha256``: the hash of its URDF text; ``version``: the toolkit's."""

    kind: str
    arguments: dict
    methods: tuple[str, ...]
    grid: dict
    arm: str
    source_sha256: str
    version: str
    start: list = field(default_factory=list)
    """The base task's q0, qf (rad) and T (s): what the cells change."""

    def __post_init__(self) -> None:
        self.map_kind  # a kind of the registry, or the error naming them  # noqa: B018
        if not self.methods:
            raise PayloadError("a map needs at least one method")
        if self.size > MAX_CELLS:
            raise PayloadError(f"the map has {self.size} cells; at most {MAX_CELLS} are allowed")

    # ------------------------------------------------------------------ the grid
    @property
    def points(self) -> list[dict]:
        """The grid's points (without the method): what each cell changes in the base task
        (its kind's :attr:`~payload.maps.registry.MapKind.points`)."""
        return self.map_kind.points(self.grid)

    @property
    def size(self) -> int:
        return self.map_kind.count(self.grid) * len(self.methods)

    @property
    def map_kind(self):
        """Its kind (:class:`payload.maps.registry.MapKind`)."""
        from .registry import map_kind

        return map_kind(self.kind)

    def cells(self) -> list[dict]:
        """Every cell: ``{"cell": k, "method": ..., **point}``, k from 0 in grid order, the
        methods innermost."""
        return [
            {"cell": k, "method": method, **point}
            for k, (point, method) in enumerate(product(self.points, self.methods))
        ]

    # ------------------------------------------------------------------ identity
    def to_dict(self) -> dict:
        data = asdict(self)
        data["methods"] = list(self.methods)
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, indent=1)

    @property
    def key(self) -> str:
        """A short hash of the definition (names Dask's tasks)."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:12]

    @classmethod
    def from_dict(cls, data: dict) -> MapDefinition:
        data = dict(data)
        data["methods"] = tuple(data["methods"])
        return cls(**data)

    def differences(self, other: MapDefinition) -> list[str]:
        """The fields where ``other`` differs (for the message refusing a store)."""
        mine, theirs = self.to_dict(), other.to_dict()
        out = []
        for key in sorted(set(mine) | set(theirs)):
            if key in ("arguments", "grid"):
                a, b = mine.get(key, {}), theirs.get(key, {})
                out += [f"{key}.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
            elif mine.get(key) != theirs.get(key):
                out.append(key)
        return out


# ---------------------------------------------------------------------- grid text
def parse_shape(text: str) -> list[int]:
    """``41x41`` (a plane) or ``11x11x11`` (a box): points per axis, each 1 to 1000."""
    try:
        shape = [int(x) for x in str(text).lower().split("x")]
    except ValueError:
        raise PayloadError(f"grid must be like 41x41 or 11x11x11, got {text!r}") from None
    if len(shape) not in (2, 3) or any(not 1 <= n <= 1000 for n in shape):
        raise PayloadError(
            f"grid must be two or three counts from 1 to 1000 like 41x41, got {text!r}"
        )
    return shape


def parse_range(text: str, name: str, low: float, high: float, unit: str) -> list[float]:
    """``0.6:3:0.1`` (start:stop:step, stop included when on the step), or ``1,2,5``."""
    text = str(text).strip()
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            count = int(np.floor((stop - start) / step + 1e-9)) + 1
            if count > 100_000:
                raise PayloadError(f"{name} {text!r} has {count} values; at most 100000")
            values = [round(start + k * step, 12) for k in range(count)]
        else:
            values = [float(x) for x in text.split(",")]
    except ValueError:
        raise PayloadError(
            f"{name} must be start:stop:step with step > 0 and stop >= start, or comma-separated "
            f"values, got {text!r}"
        ) from None
    bad = [v for v in values if not (np.isfinite(v) and low <= v <= high)]
    if bad:
        raise PayloadError(f"{name} {bad[0]:g} is outside [{low:g}, {high:g}] {unit}")
    return values
