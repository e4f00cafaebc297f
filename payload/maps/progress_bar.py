"""The progress bar of a map on a terminal: cells done of total, rate, time left."""

from __future__ import annotations

import time
from typing import TextIO

from ..progress import Progress


class MapProgress(Progress):
    """``MapProgress(total, already, label)``; :meth:`update` with the cells just done."""

    width = 100

    def __init__(self, total: int, already: int, label: str, stream: TextIO | None = None) -> None:
        super().__init__(total, label, stream)
        self.done = already
        self.already = already
        self._draw()

    def update(self, cells: int) -> None:  # type: ignore[override]
        self.done += cells
        self._draw()

    def _draw(self) -> None:
        elapsed = time.perf_counter() - self.start
        new = self.done - self.already
        rate = new / elapsed if elapsed > 0 and new else 0.0
        left = (self.total - self.done) / rate if rate else float("nan")
        eta = "--" if left != left else _clock(left)
        self.draw(
            f"map {self.label} [{self.bar(self.done)}] {self.done}/{self.total} cells, "
            f"{rate:.2f} cells/s, {_clock(elapsed)} elapsed, {eta} left"
        )


def _clock(seconds: float) -> str:
    seconds = round(seconds)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
