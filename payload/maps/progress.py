"""The progress bar of a map on a terminal: cells done of total, rate, time left."""

from __future__ import annotations

import sys
import time
from typing import TextIO

WIDTH = 100


class MapProgress:
    """``MapProgress(total, already, label)``; :meth:`update` with the cells just done."""

    def __init__(self, total: int, already: int, label: str, stream: TextIO | None = None) -> None:
        self.total = max(1, total)
        self.done = already
        self.already = already
        self.label = label
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()
        self._draw()

    def update(self, cells: int) -> None:
        self.done += cells
        self._draw()

    def _draw(self) -> None:
        elapsed = time.perf_counter() - self.start
        new = self.done - self.already
        rate = new / elapsed if elapsed > 0 and new else 0.0
        left = (self.total - self.done) / rate if rate else float("nan")
        frac = min(1.0, self.done / self.total)
        bar = "#" * int(frac * 24) + "-" * (24 - int(frac * 24))
        eta = "--" if left != left else _clock(left)
        line = (
            f"\rmap {self.label} [{bar}] {self.done}/{self.total} cells, "
            f"{rate:.2f} cells/s, {_clock(elapsed)} elapsed, {eta} left"
        )
        self.stream.write(line[:WIDTH].ljust(WIDTH))
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\r" + " " * WIDTH + "\r")
        self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = round(seconds)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
