"""Exceptions of the :mod:`robot` package.

Every error the package raises on bad input is a :class:`RobotError`, so that a caller (the CLI,
a notebook) can catch one class. Each subclass keeps the bad value and, where there is one, the
list of valid options.
"""

from __future__ import annotations

from collections.abc import Sequence


class RobotError(Exception):
    """Base class of the errors raised by the :mod:`robot` package (and of
    :mod:`adaptive`'s and :mod:`payload`'s)."""

    def __reduce__(self):
        # pickled as its message and attributes, not by calling the class again: the
        # subclasses' own arguments differ (a map's worker sends its error to the client)
        return _restored, (type(self), self.args, self.__dict__)


def _restored(cls: type, args: tuple, state: dict) -> RobotError:
    """A pickled :class:`RobotError` made again: its class, its args, its attributes."""
    error = cls.__new__(cls)
    error.args = args
    error.__dict__.update(state)
    return error


class URDFNotFound(RobotError):
    """The description's file does not exist (``kind``: URDF, xacro or MJCF)."""

    def __init__(self, path: str, kind: str = "URDF") -> None:
        self.path, self.kind = path, kind
        super().__init__(f"{kind} file not found: {path}")


class ModelError(RobotError, ValueError):
    """The model cannot be used as asked (unsupported joints, missing motor capacity, ...)."""


class URDFParseError(ModelError):
    """The URDF file exists but cannot be parsed into a model (as Pinocchio's parser reads
    it: :mod:`robot.urdf_tree`)."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"cannot parse URDF {path}: {problem}")


class RobotNotFound(RobotError):
    """No robot of that name in example-robot-data."""

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.name = name
        self.available = list(available)
        super().__init__(
            f"example-robot-data has no robot {name!r}; available: {', '.join(self.available)}"
        )


class FrameNotFound(RobotError):
    """A frame or link named by the user is not in the model."""

    def __init__(self, name: str, available: Sequence[str], kind: str = "frame") -> None:
        self.name = name
        self.available = list(available)
        super().__init__(f"no {kind} {name!r} in the model; {kind}s: {', '.join(self.available)}")


class DimensionError(RobotError, ValueError):
    """An array has the wrong length or is not finite."""


class InvalidPayload(RobotError, ValueError):
    """A payload mass that is negative or not finite."""

    def __init__(self, value: object) -> None:
        self.value = value
        super().__init__(f"payload must be a finite mass >= 0 kg, got {value!r}")


class InvalidShape(RobotError, ValueError):
    """A payload shape that is not a physical body (its dimensions, centre or inertia)."""


class ModelWarning(UserWarning):
    """What loading a URDF repaired or let through (:attr:`robot.Arm.warnings`): the model
    loads, and the warning says what was done."""
