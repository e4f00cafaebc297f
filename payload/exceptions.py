"""Exceptions of the :mod:`payload` package (all are :class:`robot.RobotError` too)."""

from __future__ import annotations

from collections.abc import Sequence

from robot.exceptions import RobotError


class PayloadError(RobotError):
    """Base class of the errors raised by the :mod:`payload` package."""


class TaskError(PayloadError, ValueError):
    """A task that is not well formed (lengths, durations, tolerances)."""


class InfeasibleAtZero(PayloadError):
    """The task cannot be done even without payload: there is no capacity to find.
    ``verdict``: the verdict at zero payload, where there is one; ``kind``: what binds (a
    :class:`~payload.problem.capacity.BindingKind`; default the verdict's, else None: other)."""

    def __init__(self, message: str, verdict: object = None, kind: object = None) -> None:
        self.verdict = verdict
        self.kind = kind if kind is not None else getattr(verdict, "kind", None)
        super().__init__(message)


class ScenarioNotFound(PayloadError):
    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.name = name
        self.available = list(available)
        super().__init__(f"no scenario {name!r}; scenarios: {', '.join(self.available)}")


class SearchError(PayloadError, ValueError):
    """Bad search settings (method, bracket, resolution)."""


class StoreWarning(UserWarning):
    """A map store's part was set aside on resume (damaged, or a duplicate); its cells are
    computed again (:class:`payload.maps.store.MapStore`)."""


class MapInterrupted(KeyboardInterrupt):
    """Ctrl-C during a map: what the store kept, and how to go on (the message)."""
