"""Input checks shared by the three packages (public: adaptive and payload use them too):
arrays of a given length, numbers in a range, payload masses. Each raises the caller's own
exception class where it takes one."""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np

from .exceptions import DimensionError, InvalidPayload


def _floats(name: str, value: object, what: str) -> np.ndarray:
    """``value`` as a float array, else :class:`DimensionError` saying it must be ``what``."""
    if isinstance(value, str | bytes) or value is None:
        raise DimensionError(f"{name} must be {what}, got {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name} must be {what}, got {value!r}") from exc


def vector(name: str, value: object, size: int, what: str | Callable[[], str] = "") -> np.ndarray:
    """Return ``value`` as a float array of length ``size`` or raise :class:`DimensionError`.

    A scalar is not broadcast: a state of the wrong length is a mistake worth reporting.
    ``what`` (or a function giving it, called only for the message) says what the length
    is. Called on every state of a simulation: a float array of the right shape takes the
    shortest path.
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == (size,):
        arr = value
    else:
        arr = _floats(name, value, f"an array of {size} numbers")
        if arr.ndim == 0 and size == 1:
            arr = arr.reshape(1)
        if arr.shape != (size,):
            said = what() if callable(what) else what
            extra = f" ({said})" if said else ""
            shown = value.tolist() if isinstance(value, np.ndarray) else value
            raise DimensionError(
                f"{name} has shape {arr.shape}, expected ({size},){extra}; got {shown!r}"
            )
    if not np.isfinite(arr).all():
        raise DimensionError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def broadcast(name: str, value: object, size: int) -> np.ndarray:
    """A scalar broadcast to ``size`` entries, or an array of exactly that length."""
    arr = _floats(name, value, f"a number or {size} numbers")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    return vector(name, arr, size)


def payload_mass(value: object) -> float:
    """A payload mass in kg: finite and >= 0, else :class:`InvalidPayload`."""
    if isinstance(value, str | bytes | bool) or value is None:
        raise InvalidPayload(value)
    try:
        m = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidPayload(value) from exc
    if not math.isfinite(m) or m < 0.0:
        raise InvalidPayload(value)
    return m


def number(
    name: str,
    value: object,
    low: float,
    high: float,
    error: type[Exception],
    unit: str = "",
    *,
    low_open: bool = False,
) -> float:
    """A finite float in [low, high] (or (low, high] with ``low_open``), else ``error``.

    The message names the value and the valid range, with the unit.
    """
    left = "(" if low_open else "["
    where = f"{left}{low:g}, {high:g}]{' ' + unit if unit else ''}"
    if isinstance(value, bool):
        raise error(f"{name} must be a number in {where}, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(f"{name} must be a number in {where}, got {value!r}") from None
    if not (math.isfinite(x) and (low < x if low_open else low <= x) and x <= high):
        raise error(f"{name} must be in {where}, got {value!r}")
    return x


def whole(name: str, value: object, low: int, high: int, error: type[Exception]) -> int:
    """A whole number (int, not bool) in [low, high], else ``error``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise error(f"{name} must be a whole number in [{low}, {high}], got {value!r}")
    if not low <= int(value) <= high:
        raise error(f"{name} must be in [{low}, {high}], got {value!r}")
    return int(value)


F = TypeVar("F", bound=Callable)


def known(what: str, given: object, names: Sequence[str], error: type[Exception]) -> None:
    """Raise ``error`` for the first of the keywords ``given`` not among ``names``, saying
    ``what`` takes and listing the names (settings dataclasses taken as keywords)."""
    unknown = [k for k in given if k not in names]  # type: ignore[attr-defined]
    if unknown:
        raise error(
            f"{what} got an unexpected keyword argument {unknown[0]!r}; its keywords: "
            f"{', '.join(names)}"
        )


def keywords(error: type[Exception]) -> Callable[[F], F]:
    """Decorate a public function so that an unknown or missing argument raises ``error``
    naming it and the arguments there are (instead of Python's ``TypeError``)."""

    def decorate(function: F) -> F:
        signature = inspect.signature(function)

        @functools.wraps(function)
        def checked(*args, **kwargs):
            try:
                signature.bind(*args, **kwargs)
            except TypeError as exc:
                names = ", ".join(signature.parameters)
                raise error(f"{function.__name__}(): {exc}; its arguments: {names}") from None
            return function(*args, **kwargs)

        return checked  # type: ignore[return-value]

    return decorate
