"""Progress of long work, as a callback: a method reports :class:`Step` s to whatever the
caller passes (``progress=``), and :class:`ProgressLine` draws them as a line on stderr
(the CLI's, on a terminal). ``progress=True`` is that line; None or False, nothing."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TextIO


@dataclass(frozen=True)
class Step:
    """One step of long work: ``done`` of about ``total`` under ``label``, with a word on it;
    ``finished`` when the work ended (the line is cleared)."""

    label: str
    done: int
    total: int
    text: str = ""
    finished: bool = False


ProgressCallback = Callable[[Step], None]
"""What ``progress=`` takes: a function of a :class:`Step`."""


class Progress:
    """A line redrawn in place on ``stream``: ``Progress(total, label)``; :meth:`update`
    after each step and :meth:`close` (the maps' own bar is a subclass)."""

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


class ProgressLine:
    """A :data:`ProgressCallback` that draws the steps as one line on ``stream`` (stderr)."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream
        self._line: Progress | None = None

    def __call__(self, step: Step) -> None:
        if step.finished:
            if self._line is not None:
                self._line.close()
            self._line = None
            return
        if self._line is None or self._line.label != step.label:
            self._line = Progress(step.total, step.label, self.stream)
        self._line.total = max(1, step.total)
        self._line.count = step.done - 1
        self._line.update(step.text)


class Tracker:
    """The method's side: counts steps and reports them to the callback."""

    def __init__(self, callback: ProgressCallback, total: int, label: str) -> None:
        self.callback, self.total, self.label, self.done = callback, total, label, 0

    def update(self, text: str = "") -> None:
        self.done += 1
        self.callback(Step(self.label, self.done, self.total, text))

    def close(self) -> None:
        self.callback(Step(self.label, self.done, self.total, finished=True))


def callback(progress: object) -> ProgressCallback | None:
    """``progress=`` as a callback: a function as it is, True the stderr line, None or False
    nothing; anything else is a ``TypeError`` naming it."""
    if progress is None or progress is False:
        return None
    if progress is True:
        return ProgressLine()
    if callable(progress):
        return progress  # type: ignore[return-value]
    raise TypeError(f"progress must be a function of a Step, True or None, got {progress!r}")


def tracker(progress: object, total: int, label: str) -> Tracker | None:
    """A :class:`Tracker` for ``progress=`` (see :func:`callback`), or None."""
    found = callback(progress)
    return None if found is None else Tracker(found, total, label)
