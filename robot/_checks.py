"""Input checks shared by the packages: arrays of a given length, finite scalars."""

from __future__ import annotations

import math

import numpy as np

from .exceptions import DimensionError, InvalidPayload


def vector(name: str, value: object, size: int, what: str = "") -> np.ndarray:
    """Return ``value`` as a float array of length ``size`` or raise :class:`DimensionError`.

    A scalar is not broadcast: a state of the wrong length is a mistake worth reporting.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name} must be an array of {size} numbers, got {value!r}") from exc
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        extra = f" ({what})" if what else ""
        raise DimensionError(
            f"{name} has shape {arr.shape}, expected ({size},){extra}; got {value!r}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def broadcast(name: str, value: object, size: int) -> np.ndarray:
    """A scalar broadcast to ``size`` entries, or an array of exactly that length."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    return vector(name, arr, size)


def payload_mass(value: object) -> float:
    """A payload mass in kg: finite and >= 0, else :class:`InvalidPayload`."""
    try:
        m = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidPayload(value) from exc
    if not math.isfinite(m) or m < 0.0:
        raise InvalidPayload(value)
    return m
