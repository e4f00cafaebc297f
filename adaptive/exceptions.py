"""Exceptions of the :mod:`adaptive` package (all are :class:`robot.RobotError` too)."""

from __future__ import annotations

import numpy as np

from robot.exceptions import RobotError


class AdaptiveError(RobotError):
    """Base class of the errors raised by the :mod:`adaptive` package."""


class GainError(AdaptiveError, ValueError):
    """A gain that is not positive (definite), or of the wrong size."""

    def __init__(self, name: str, value: object, why: str) -> None:
        self.name = name
        self.value = value
        shown = value.tolist() if isinstance(value, np.ndarray) else value
        super().__init__(f"gain {name} {why}; got {shown!r}")


class SimulationError(AdaptiveError, ValueError):
    """Bad simulation settings (duration, step, tolerances, reference)."""
