"""A computed map: every cell's record as a pandas DataFrame, with its definition."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pyarrow as pa

from .definition import MapDefinition
from .store import read_definition, read_table, to_table

FAILED = ("error", "lost")
"""Cell statuses that are a failure of the computation (not an answer about the task)."""


@dataclass(frozen=True, eq=False)
class MapResult:
    """``frame``: one row per cell (the columns of :data:`payload.maps.store.SCHEMA`), by
    cell; ``resumed``: the cells found in the store already; ``wall_time``: this run's, s."""

    definition: MapDefinition
    frame: pd.DataFrame = field(repr=False)
    wall_time: float = 0.0
    resumed: int = 0

    def __repr__(self) -> str:  # what was mapped and how it came out, not the definition
        d = self.definition
        shape = "x".join(str(n) for n in d.grid["shape"]) if "shape" in d.grid else d.size
        counts = ", ".join(f"{n} {status}" for status, n in sorted(self.counts.items()))
        return (
            f"MapResult({d.kind} {shape}, methods={list(d.methods)}, {len(self.frame)} of "
            f"{d.size} cells: {counts or 'none'}; {self.status}, {self.wall_time:.3g} s)"
        )

    @classmethod
    def of(
        cls,
        definition: MapDefinition,
        records: list[dict],
        table: pa.Table | None,
        wall_time: float,
        resumed: int,
    ) -> MapResult:
        table = table if table is not None else to_table(records).sort_by("cell")
        return cls(definition, table.to_pandas(), wall_time, resumed)

    @classmethod
    def read(cls, store: str) -> MapResult:
        """The map in the store folder ``store`` (complete or not)."""
        return cls(read_definition(store), read_table(store).to_pandas())

    @property
    def complete(self) -> bool:
        """Every cell of the definition is here."""
        return len(self.frame) == self.definition.size

    @property
    def counts(self) -> dict[str, int]:
        return dict(Counter(self.frame["status"]))

    @property
    def failed(self) -> int:
        return int(self.frame["status"].isin(FAILED).sum())

    @property
    def status(self) -> str:
        """``complete``, ``complete_with_failures`` (cells that raised or lost their
        worker: see their ``error``) or ``incomplete``."""
        if not self.complete:
            return "incomplete"
        return "complete_with_failures" if self.failed else "complete"

    def method(self, name: str) -> pd.DataFrame:
        """The rows of one method."""
        return self.frame[self.frame["method"] == name]

    def plane(self, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A workspace map on a plane as arrays for a figure: the two axes' coordinates
        (m), the capacity (kg; NaN without one) and the status, shape (n_second, n_first)."""
        grid = self.definition.grid
        if self.definition.kind != "workspace" or len(grid["axes"]) != 2:
            raise ValueError("plane() is for a workspace map on a plane (two axes)")
        (lo0, hi0), (lo1, hi1) = grid["extent"]
        n0, n1 = grid["shape"]
        rows = self.method(method).set_index("cell")
        k = len(self.definition.methods)
        index = self.definition.methods.index(method)
        cells = np.arange(n0 * n1) * k + index
        capacity = rows["capacity"].reindex(cells).to_numpy(dtype=float)
        status = rows["status"].reindex(cells).fillna("missing").to_numpy(dtype=object)
        shape = (n0, n1)
        return (
            np.linspace(lo0, hi0, n0),
            np.linspace(lo1, hi1, n1),
            capacity.reshape(shape).T,
            status.reshape(shape).T,
        )

    def decreases(self, method: str, rtol: float = 1e-9) -> list[tuple[float, float, float, float]]:
        """Where a duration map's capacity falls as T grows: (T1, T2, capacity at T1, at T2)
        for consecutive answered T1 < T2 with capacity(T2) < capacity(T1) (1 - rtol). The
        trajectory and optimal capacities should have none (see the README); the closed
        loop's are reported, not hidden."""
        if self.definition.kind != "duration":
            raise ValueError("decreases() is for a duration map")
        rows = self.method(method).sort_values("duration")
        rows = rows[rows["capacity"].notna()]
        t, c = rows["duration"].to_numpy(float), rows["capacity"].to_numpy(float)
        return [
            (float(t[k]), float(t[k + 1]), float(c[k]), float(c[k + 1]))
            for k in range(len(t) - 1)
            if c[k + 1] < c[k] * (1 - rtol)
        ]

    def to_dict(self) -> dict:
        rate = (len(self.frame) - self.resumed) / self.wall_time if self.wall_time > 0 else None
        return {
            "status": self.status,
            "kind": self.definition.kind,
            "arm": self.definition.arm,
            "methods": list(self.definition.methods),
            "cells": self.definition.size,
            "recorded": len(self.frame),
            "resumed": self.resumed,
            "counts": self.counts,
            "wall_time": self.wall_time,
            "cells_per_second": rate,
            "decreasing_in_T": (
                {m: self.decreases(m) for m in self.definition.methods}
                if self.definition.kind == "duration"
                else None
            ),
            "definition": self.definition.to_dict(),
        }
