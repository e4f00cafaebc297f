"""A small progress line on stderr for long work (no dependency): the searches' and, with
its own text, the maps' (:class:`payload.maps.progress.MapProgress`)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``Progress(total, label)``; call :meth:`update` after each step and :meth:`close`."""

    width = 110
    """characters of the line (it is redrawn in place)"""

    def __init__(self, total: int, label: str, stream: TextIO | None = None) -> None:
        self.total = max(1, total)
        self.label = label
        self.stream = stream or sys.stderr
        self.count = 0
        self.start = time.perf_counter()

    def update(self, text: str = "") -> None:
        self.count += 1
        elapsed = time.perf_counter() - self.start
        self.draw(
            f"{self.label} [{self.bar(self.count)}] {self.count}/~{self.total} "
            f"{elapsed:5.1f} s {text}"
        )

    def bar(self, done: int, width: int = 24) -> str:
        """``####----``: ``done`` of the total."""
        filled = int(min(1.0, done / self.total) * width)
        return "#" * filled + "-" * (width - filled)

    def draw(self, line: str) -> None:
        """Redraw the line in place."""
        self.stream.write("\r" + line[: self.width].ljust(self.width))
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\r" + " " * self.width + "\r")
        self.stream.flush()
