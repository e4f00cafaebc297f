"""The joints' drives: friction, reflected rotor inertia and the continuous torque.

Per joint i the motor gives (DESIGN.md, Drives)

    τ_motor,i = τ_rigid,i(q, q̇, q̈) + J_a,i q̈_i + b_i q̇_i + f_c,i tanh(q̇_i / v_s)

with J_a the reflected rotor inertia (rotor inertia × gear ratio², kg m²; Pinocchio's
``model.armature``, which its RNEA, ABA and CRBA include), b the viscous friction
(N m s/rad), f_c the Coulomb friction (N m) smoothed by tanh over the stated width v_s
(rad/s, :data:`DEFAULT_WIDTH`), and the continuous torque (N m) that the RMS of τ_motor over
a repeated cycle may not exceed (``inf``: not known, no thermal limit). The peak stays the
motor capacity (the URDF's ``effort``). Friction opposes motion and vanishes at rest: the
motors alone hold a payload still, friction is never counted on (the static and holding
capacities are unchanged by it).

The payload still enters affinely (τ = κ + Φ m with κ now carrying J_a q̈ + b q̇ + f_c σ),
so the trajectory capacity stays exact.

Where each value came from is kept per joint: ``"none"`` (zero, no data), ``"model"`` (the
URDF's ``<dynamics damping friction>``, MJCF's ``damping``, ``frictionloss``,
``armature``), ``"file"`` (``--drives FILE.toml``), ``"option"`` (a command-line option or
an API argument).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .exceptions import DimensionError, ModelError

FIELDS = ("viscous", "coulomb", "armature", "continuous")
"""The per-joint values of a drive, in the order :meth:`Drives.describe` prints them."""
UNITS = {"viscous": "N m s/rad", "coulomb": "N m", "armature": "kg m^2", "continuous": "N m"}
DEFAULT_WIDTH = 0.05
"""rad/s: v_s of the smooth sign tanh(q̇ / v_s) of the Coulomb friction (0.96 of f_c at
2 v_s = 0.1 rad/s). Narrower is closer to a dry friction's sign but stiffer to integrate:
f_c / v_s acts as a viscous friction near rest, and with a light wrist (1e-4 kg m²) at
0.02 rad/s the closed loop's explicit steps fall to microseconds."""
MAX_VALUE = {"viscous": 1e6, "coulomb": 1e6, "armature": 1e4, "continuous": 1e6}
"""The largest value accepted for each field (in its unit)."""
SOURCES = ("none", "model", "file", "option")


@dataclass(frozen=True, eq=False)
class Drives:
    """The drive of every joint (arrays of length nv; see the module).

    ``viscous`` b (N m s/rad), ``coulomb`` f_c (N m), ``armature`` J_a (kg m²),
    ``continuous`` (N m, ``inf`` where not known); ``width`` v_s (rad/s, per joint) of
    tanh(q̇ / v_s);
    ``sources`` per field, per joint, where the value came from.
    """

    viscous: np.ndarray
    coulomb: np.ndarray
    armature: np.ndarray
    continuous: np.ndarray
    width: np.ndarray
    sources: Mapping[str, tuple[str, ...]] | None = None

    def __post_init__(self) -> None:
        """Each field a float array of one value per joint, each value as :func:`check_value`
        and :meth:`with_width` take it (the continuous torque may be ``inf``: not known)."""
        arrays = {}
        for field in (*FIELDS, "width"):
            try:
                arrays[field] = np.asarray(getattr(self, field), dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ModelError(
                    f"drives: {field} must be numbers, one per joint, got {getattr(self, field)!r}"
                ) from None
        nv = arrays["viscous"].shape[0]
        for field, arr in arrays.items():
            if arr.shape[0] != nv:
                raise ModelError(
                    f"drives: {field} has {arr.shape[0]} values, viscous {nv}: one per joint"
                )
            for i, x in enumerate(arr):
                if field == "width":
                    _width(float(x), f"drives: joint {i}")
                elif not (field == "continuous" and x == math.inf):
                    check_value(field, float(x), f"drives: joint {i}")
            object.__setattr__(self, field, arr)

    @classmethod
    def zero(cls, nv: int) -> Drives:
        """No friction, no rotor inertia, no thermal limit: the ideal drives of the paper."""
        z = np.zeros(nv)
        return cls(z, z.copy(), z.copy(), np.full(nv, np.inf), np.full(nv, DEFAULT_WIDTH),
                   {f: ("none",) * nv for f in FIELDS})  # fmt: skip

    @classmethod
    def from_model(cls, model: object) -> Drives:
        """The drive data a Pinocchio model carries: ``damping`` as viscous friction,
        ``friction`` as Coulomb friction, ``armature`` as rotor inertia (URDF's
        ``<dynamics>``, MJCF's ``damping``, ``frictionloss`` and ``armature``)."""
        nv = int(model.nv)  # type: ignore[attr-defined]
        out = cls.zero(nv)
        values = {
            "viscous": np.asarray(model.damping, dtype=float),  # type: ignore[attr-defined]
            "coulomb": np.asarray(model.friction, dtype=float),  # type: ignore[attr-defined]
            "armature": np.asarray(model.armature, dtype=float),  # type: ignore[attr-defined]
        }
        for field, value in values.items():
            given = tuple(i for i in range(nv) if value[i] != 0.0)
            if given:
                out = out.set(field, {i: float(value[i]) for i in given}, "model")
        return out

    @property
    def nv(self) -> int:
        return int(self.viscous.shape[0])

    @property
    def has_friction(self) -> bool:
        return bool(np.any(self.viscous) or np.any(self.coulomb))

    @property
    def has_armature(self) -> bool:
        return bool(np.any(self.armature))

    @property
    def has_thermal(self) -> bool:
        return bool(np.any(np.isfinite(self.continuous)))

    @property
    def is_ideal(self) -> bool:
        """No friction, no rotor inertia and no continuous torque: today's ideal drives."""
        return not (self.has_friction or self.has_armature or self.has_thermal)

    def friction(self, v: np.ndarray) -> np.ndarray:
        """b q̇ + f_c tanh(q̇ / v_s) at velocities ``v`` (any leading shape, nv last), N m."""
        v = np.asarray(v, dtype=float)
        if v.shape[-1:] != self.viscous.shape:
            raise DimensionError(f"v must have shape (..., {self.nv}), got {v.shape}")
        return self.viscous * v + self.coulomb * np.tanh(v / self.width)

    def friction_slope(self, v: np.ndarray) -> np.ndarray:
        """d friction / d q̇ at ``v`` (N m s/rad), elementwise."""
        v = np.asarray(v, dtype=float)
        return self.viscous + self.coulomb / self.width / np.cosh(v / self.width) ** 2

    def friction_curvature(self, v: np.ndarray) -> np.ndarray:
        """d² friction / d q̇² at ``v`` (N m s²/rad²), elementwise: the Coulomb tanh's, the
        viscous part being linear."""
        u = np.tanh(np.asarray(v, dtype=float) / self.width)
        return -2.0 * self.coulomb / self.width**2 * u * (1.0 - u**2)

    def set(self, field: str, values: Mapping[int, float], source: str) -> Drives:
        """A copy with ``field`` set at the joints (index -> value) of ``values``, each
        checked (finite, >= 0 and below :data:`MAX_VALUE`; continuous > 0)."""
        if field not in FIELDS:
            raise ModelError(f"drive field must be one of {', '.join(FIELDS)}, got {field!r}")
        if source not in SOURCES:
            raise ModelError(f"drive source must be one of {', '.join(SOURCES)}, got {source!r}")
        arr = getattr(self, field).copy()
        src = list((self.sources or {}).get(field, ("none",) * self.nv))
        for i, value in values.items():
            arr[i] = check_value(field, value, f"joint {i}")
            src[i] = source
        sources = dict(self.sources or {})
        sources[field] = tuple(src)
        return replace(self, **{field: arr}, sources=sources)

    def with_width(self, width: object, joints: object = None) -> Drives:
        """A copy with the Coulomb friction's smoothing width v_s (rad/s, in (0, 10]): one
        value for every joint, one per joint, or at the joint indices ``joints``."""
        if isinstance(width, bool | str | bytes) or width is None:
            raise ModelError(f"friction width must be numbers in (0, 10] rad/s, got {width!r}")
        try:
            arr = np.asarray(width, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ModelError(
                f"friction width must be numbers in (0, 10] rad/s, got {width!r}"
            ) from None
        if not np.all(np.isfinite(arr) & (arr > 0.0) & (arr <= 10.0)):
            raise ModelError(f"friction width must be in (0, 10] rad/s, got {arr.tolist()}")
        out = self.width.copy()
        if joints is not None:
            out[np.asarray(joints, dtype=int)] = arr
        elif arr.size in (1, self.nv):
            out[:] = arr
        else:
            raise ModelError(
                f"friction width has {arr.size} values; give one, or one per joint ({self.nv})"
            )
        return replace(self, width=out)

    def source(self, field: str, joint: int) -> str:
        return (self.sources or {}).get(field, ("none",) * self.nv)[joint]

    def describe(self, joint_names: Sequence[str]) -> list[str]:
        """One line per joint: each value with its unit and where it came from."""
        lines = []
        for i, name in enumerate(joint_names):
            parts = [f"v_s {self.width[i]:g} rad/s"] if self.coulomb[i] else []
            for field in FIELDS:
                value = float(getattr(self, field)[i])
                shown = "-" if field == "continuous" and not math.isfinite(value) else f"{value:g}"
                parts.append(f"{field} {shown} {UNITS[field]} ({self.source(field, i)})")
            lines.append(f"{name}: " + ", ".join(parts))
        return lines

    def to_dict(self, joint_names: Sequence[str]) -> dict:
        out: dict = {"joints": {}}
        for i, name in enumerate(joint_names):
            row: dict = {"width": float(self.width[i])}
            for field in FIELDS:
                value = float(getattr(self, field)[i])
                row[field] = value if math.isfinite(value) else None
                row[f"{field}_source"] = self.source(field, i)
            out["joints"][name] = row
        return out


def check_value(field: str, value: object, where: str) -> float:
    """One drive value: a finite number >= 0 (> 0 for the continuous torque) at most
    :data:`MAX_VALUE`, else :class:`ModelError` naming ``where`` and the field."""
    unit, top = UNITS[field], MAX_VALUE[field]
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ModelError(f"{where}: {field} must be a number in {unit}, got {value!r}")
    x = float(value)
    low_ok = x > 0.0 if field == "continuous" else x >= 0.0
    if not (math.isfinite(x) and low_ok and x <= top):
        bound = "(0" if field == "continuous" else "[0"
        raise ModelError(f"{where}: {field} must be in {bound}, {top:g}] {unit}, got {value!r}")
    return x


MAX_FILE_BYTES = 1_000_000
"""The largest drives file read, bytes."""
FILE_KEYS = {"viscous", "coulomb", "armature", "continuous", "width"}
TOP_KEYS = {"friction_width"}


def read_drives_file(path: object, joint_names: Sequence[str]) -> tuple[dict, float | None]:
    """A drives file (``--drives FILE.toml``): one table per joint, every key optional,

        friction_width = 0.05        # rad/s, v_s of tanh(q̇ / v_s) for every joint (optional)
        [shoulder_pan_joint]
        viscous = 0.5                # N m s/rad
        coulomb = 1.2                # N m
        width = 0.2                  # rad/s, this joint's v_s
        armature = 0.6               # kg m², reflected rotor inertia
        continuous = 40.0            # N m, the RMS torque the motor can give

    Returns ({field: {joint index: value}} with ``width`` among the fields,
    friction_width or None). A bad file is one :class:`ModelError` line naming the joint and
    the key."""
    from pathlib import Path

    from .files import read_toml_bounded

    p = Path(str(path))
    data = read_toml_bounded(p, MAX_FILE_BYTES, "drives file", ModelError)
    index = {name: i for i, name in enumerate(joint_names)}
    values: dict[str, dict[int, float]] = {f: {} for f in (*FIELDS, "width")}
    width = None
    for key, table in data.items():
        if key in TOP_KEYS:
            width = table
            continue
        if key not in index:
            raise ModelError(
                f"drives file {p}: [{key}] is not a joint of the arm (joints: "
                f"{', '.join(joint_names)}; or the key friction_width)"
            )
        if not isinstance(table, dict):
            raise ModelError(f"drives file {p}: {key} must be a table [{key}] of drive values")
        for field, value in table.items():
            if field not in FILE_KEYS:
                raise ModelError(
                    f"drives file {p}: [{key}] has unknown key {field!r} "
                    f"(keys: {', '.join(sorted(FILE_KEYS))})"
                )
            where = f"drives file {p}: [{key}]"
            if field == "width":
                values[field][index[key]] = _width(value, where)
            else:
                values[field][index[key]] = check_value(field, value, where)
    return values, None if width is None else _width(width, f"drives file {p}")


def _width(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(f"{where}: width must be a number in (0, 10] rad/s, got {value!r}")
    if not (math.isfinite(value) and 0.0 < value <= 10.0):
        raise ModelError(f"{where}: width must be in (0, 10] rad/s, got {value!r}")
    return float(value)


def apply(
    drives: Drives,
    values: Mapping[str, Mapping[int, float]],
    source: str,
    width: object = None,
) -> Drives:
    """``drives`` with ``values`` ({field: {joint index: value}}, ``width`` among them)
    from ``source``; ``width`` (one value, or one per joint) over every joint's first."""
    if width is not None:
        drives = drives.with_width(width)
    for field, given in values.items():
        if given and field == "width":
            drives = drives.with_width(list(given.values()), list(given))
        elif given:
            drives = drives.set(field, given, source)
    return drives
