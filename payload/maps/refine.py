"""A refined workspace map (``max-payload map workspace --refine``; API: :func:`refine_map`):
the grid's corners on a coarse lattice first, then each box of the lattice checked at the
points halfway along its edges, faces and middle (the 3^d lattice of the box less its
corners): where every check point has its corners' status and, for the methods' answers,
the corners' multilinear interpolation within ``tolerance`` kg, the box is a leaf and its
other cells are interpolated; else it is split in 2^d boxes whose corners are now all
computed, down to boxes of one grid step. A box whose corners differ in status is split at
once (its check points are its children's corners).

The cells computed are the uniform map's cells (the same numbers, definition and store):
a refined map resumes from its store as any map (each level's decisions are made again from
the stored answers), and its computed cells are the uniform map's to the search's
resolution where feasibility is monotone in the payload (a cell's search takes its first
bracket from the nearest answered cell before it in its row within its batch, the uniform
map's from the cell just before: where the verdict is not monotone the two brackets can end
on different feasible payloads, docs/maps.md). The result has every cell: the computed ones
as a map has them, the interpolated ones with their box's status, the interpolated capacity and
``refined = "interpolated"`` (``computed`` for the others) and the level (0 for the coarse
lattice) of each computed cell.
"""

from __future__ import annotations

import itertools
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..exceptions import PayloadError
from .definition import MapDefinition
from .result import MapResult

TOLERANCE = 0.025
"""kg: the default largest difference between a check point's capacity and its box's
interpolation for the box to be a leaf: half the 0.05 kg every cell is to be within, since
only the halfway points are checked (measured: within 0.036 kg of the uniform map on a UR5
plane, docs/maps.md)."""
NUMERIC = ("found", "at_least")
"""The statuses whose capacity is interpolated (and compared)."""

Box = tuple[tuple[int, int], ...]


def coarse_stride(shape: tuple[int, ...]) -> int:
    """The coarse lattice's step in grid cells: the largest power of two giving at least
    three points along the shortest axis."""
    shortest = min(shape)
    if shortest < 3:
        raise PayloadError(f"a refined map needs at least 3 points per axis, got {shape}")
    return 2 ** math.floor(math.log2((shortest - 1) / 2))


def _lattice(n: int, stride: int) -> list[int]:
    return sorted(set(range(0, n, stride)) | {n - 1})


def _corners(box: Box) -> list[tuple[int, ...]]:
    return list(itertools.product(*[(a, b) for a, b in box]))


def _checks(box: Box) -> list[tuple[int, ...]]:
    """The box's 3^d lattice less its corners (an axis of one step has no middle)."""
    axes = [sorted({a, (a + b) // 2, b}) for a, b in box]
    ends = [(a, b) for a, b in box]
    return [p for p in itertools.product(*axes)
            if not all(x in e for x, e in zip(p, ends, strict=True))]  # fmt: skip


def _children(box: Box) -> list[Box]:
    halves = [[(a, (a + b) // 2), ((a + b) // 2, b)] if b - a > 1 else [(a, b)] for a, b in box]
    return [tuple(c) for c in itertools.product(*halves)]


def _weights(box: Box, p: tuple[int, ...]) -> np.ndarray:
    """The multilinear weights of the box's corners (in :func:`_corners`' order) at ``p``."""
    share = [(x - a) / (b - a) if b > a else 0.0 for x, (a, b) in zip(p, box, strict=True)]
    return np.array([math.prod(s if c == 1 else 1.0 - s for s, c in zip(share, corner,
                                                                         strict=True))
                     for corner in itertools.product((0, 1), repeat=len(box))])  # fmt: skip


class _Answers:
    """The computed cells' (status, capacity) per grid point and method."""

    def __init__(self, definition: MapDefinition) -> None:
        self.shape = tuple(int(n) for n in definition.grid["shape"])
        self.methods = list(definition.methods)
        self.status: dict[tuple[int, str], str] = {}
        self.capacity: dict[tuple[int, str], float] = {}
        self.level: dict[int, int] = {}

    def cells(self, points: set[tuple[int, ...]]) -> set[int]:
        flat = [int(np.ravel_multi_index(p, self.shape)) for p in points]
        return {k * len(self.methods) + i for k in flat for i in range(len(self.methods))}

    def take(self, frame: pd.DataFrame) -> None:
        for cell, method, status, capacity in zip(frame["cell"], frame["method"],
                                                  frame["status"], frame["capacity"],
                                                  strict=True):  # fmt: skip
            point = int(cell) // len(self.methods)
            self.status[point, method] = str(status)
            self.capacity[point, method] = float(capacity) if capacity is not None else math.nan

    def at(self, p: tuple[int, ...], method: str) -> tuple[str, float]:
        k = int(np.ravel_multi_index(p, self.shape))
        return self.status[k, method], self.capacity[k, method]

    def known(self, p: tuple[int, ...]) -> bool:
        k = int(np.ravel_multi_index(p, self.shape))
        return all((k, m) in self.status for m in self.methods)

    def leaf(self, box: Box, tolerance: float) -> bool:
        """Every check point of ``box`` agrees with its corners (the module)."""
        corners = _corners(box)
        for m in self.methods:
            found = [self.at(c, m) for c in corners]
            status = {s for s, _ in found}
            if len(status) != 1:
                return False
            (only,) = status
            values = np.array([v for _, v in found])
            for p in _checks(box):
                s, v = self.at(p, m)
                if s != only:
                    return False
                if only in NUMERIC and abs(v - float(_weights(box, p) @ values)) > tolerance:
                    return False
        return True


def refine_map(definition: MapDefinition, *, tolerance: float = TOLERANCE,
               store: str | Path | None = None, scheduler: str | None = None,
               workers: int | None = None, batch: int | None = None,
               progress: bool | None = None) -> MapResult:  # fmt: skip
    """The workspace map of ``definition`` refined (the module): its cells computed level
    by level through :func:`payload.maps.execute.run_map` (the same options), the others
    interpolated; ``tolerance`` (kg) the leaves' check."""
    from .execute import run_map

    if definition.kind != "workspace":
        raise PayloadError(f"--refine is for workspace maps, not {definition.kind} maps")
    if not (isinstance(tolerance, int | float) and 0.0 < tolerance <= 1e3):
        raise PayloadError(f"refine tolerance must be in (0, 1000] kg, got {tolerance!r}")
    start = time.perf_counter()
    answers = _Answers(definition)
    stride = coarse_stride(answers.shape)
    cuts = [_lattice(n, stride) for n in answers.shape]
    spans = [list(itertools.pairwise(c)) for c in cuts]
    boxes: list[Box] = [tuple(b) for b in itertools.product(*spans)]
    frames: list[pd.DataFrame] = []
    leaves: list[Box] = []
    resumed = 0

    def compute(points: set, level: int) -> None:
        nonlocal resumed
        for p in points:  # the level a point is first asked for (a resumed one's too)
            answers.level.setdefault(int(np.ravel_multi_index(p, answers.shape)), level)
        todo = {p for p in points if not answers.known(p)}
        if not todo:
            return
        found = run_map(definition, store=store, scheduler=scheduler, workers=workers,
                        batch=batch, progress=progress, only=answers.cells(todo))  # fmt: skip
        frames.append(found.frame)
        answers.take(found.frame)
        resumed = max(resumed, found.resumed)

    compute({c for box in boxes for c in _corners(box)}, 0)
    level = 0
    while boxes:
        leaves.extend(b for b in boxes if all(hi - lo <= 1 for lo, hi in b))
        boxes = [b for b in boxes if not all(hi - lo <= 1 for lo, hi in b)]
        level += 1
        compute({p for box in boxes for p in _checks(box)}, level)
        split = []
        for box in boxes:
            if answers.leaf(box, tolerance):
                leaves.append(box)
            else:
                split.extend(_children(box))
        boxes = split
    computed = _computed(frames, definition)
    frame = _filled(definition, answers, computed, leaves)
    return MapResult(definition, frame, time.perf_counter() - start, resumed)


def _computed(frames: list[pd.DataFrame], definition: MapDefinition) -> pd.DataFrame:
    if not frames:
        return pd.DataFrame(columns=["cell", "method"])
    frame = pd.concat(frames, ignore_index=True)
    return frame.drop_duplicates("cell", keep="last").sort_values("cell")


def _filled(definition: MapDefinition, answers: _Answers, computed: pd.DataFrame,
            leaves: list[Box]) -> pd.DataFrame:  # fmt: skip
    """Every cell: the computed ones with their level, the leaves' other cells
    interpolated."""
    methods = answers.methods
    computed = computed.copy()
    computed["refined"] = "computed"
    computed["level"] = [answers.level.get(int(c) // len(methods), 0) for c in computed["cell"]]
    have = set(int(c) for c in computed["cell"])
    points = definition.points
    rows = []
    for box in leaves:
        corners = _corners(box)
        for p in itertools.product(*[range(a, b + 1) for a, b in box]):
            k = int(np.ravel_multi_index(p, answers.shape))
            weights = None
            for i, m in enumerate(methods):
                cell = k * len(methods) + i
                if cell in have:
                    continue
                have.add(cell)
                found = [answers.at(c, m) for c in corners]
                status = found[0][0]
                value = math.nan
                if status in ("found", "at_least"):
                    weights = _weights(box, p) if weights is None else weights
                    value = float(weights @ np.array([v for _, v in found]))
                x, y, z = points[k]["target"]
                rows.append({"cell": cell, "method": m, "x": x, "y": y, "z": z,
                             "status": status, "capacity": value, "refined": "interpolated",
                             "level": -1})  # fmt: skip
    frame = pd.concat([computed, pd.DataFrame(rows)], ignore_index=True) if rows else computed
    return frame.sort_values("cell").reset_index(drop=True)


__all__ = ["TOLERANCE", "coarse_stride", "refine_map"]
