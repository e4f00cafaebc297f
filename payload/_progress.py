"""A small progress line on stderr for long searches (no dependency)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``Progress(total, label)``; call :meth:`update` after each step and :meth:`close`."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None) -> None:
        self.total = max(1, total)
        self.label = label
        self.stream = stream or sys.stderr
        self.count = 0
        self.start = time.perf_counter()

    def update(self, text: str = "") -> None:
        self.count += 1
        frac = min(1.0, self.count / self.total)
        width = 24
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        elapsed = time.perf_counter() - self.start
        line = f"\r{self.label} [{bar}] {self.count}/~{self.total} {elapsed:5.1f} s {text}"
        self.stream.write(line[:110].ljust(110))
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\r" + " " * 110 + "\r")
        self.stream.flush()
