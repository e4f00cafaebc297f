"""What the arm carries: a point mass (the paper's) or a rigid body of fixed shape.

A payload here is a *shape*: its centre of mass c (m, in the payload frame) and its inertia
about c per kilogram, I₁ (m², the inertia tensor of the body at 1 kg). Its mass m is the
number every capacity method searches: the body of mass m has inertia m I₁ about c, i.e. the
geometry is fixed and the density scales with m. Its ten inertial parameters are then
π = m π₁ (π₁ those of the 1 kg body), so τ = κ + Y π₁ m stays affine in m and every method
(the exact trajectory capacity included) is unchanged.

Build one with :meth:`Payload.point`, :meth:`Payload.box`, :meth:`Payload.cylinder`,
:meth:`Payload.sphere`, :meth:`Payload.rigid` (a mass, a centre of mass and an inertia:
the shape of that body) or :meth:`Payload.from_urdf_link`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .checks import payload_mass
from .exceptions import InvalidShape, ModelError
from .validate import _inertia_problem

MAX_OFFSET = 100.0
"""m: the largest distance of a payload's centre of mass from its frame accepted (a hundred
times a large arm's reach; beyond it the arithmetic of the capacity is no longer finite)."""


@dataclass(frozen=True, eq=False)
class Payload:
    """A payload shape: ``com`` (3,) m and ``gyration`` (3, 3) m², both in the payload frame;
    ``kind`` says what it is ('point', 'box', ...), ``size`` its dimensions (m)."""

    com: np.ndarray
    gyration: np.ndarray
    kind: str = "point"
    size: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        com = np.asarray(self.com, dtype=float)
        gyr = np.asarray(self.gyration, dtype=float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise InvalidShape(f"the centre of mass must be 3 finite numbers (m), got {self.com!r}")
        if float(np.abs(com).max()) > MAX_OFFSET or float(np.linalg.norm(com)) > MAX_OFFSET:
            raise InvalidShape(
                f"the centre of mass {com.tolist()} m is beyond {MAX_OFFSET:g} m from the "
                "payload frame, the farthest accepted"
            )
        if gyr.shape != (3, 3) or not np.allclose(gyr, gyr.T, atol=1e-15):
            raise InvalidShape(f"the inertia per kg must be a symmetric 3 x 3 matrix, got {gyr!r}")
        problem = _inertia_problem(gyr[0, 0], gyr[0, 1], gyr[0, 2], gyr[1, 1], gyr[1, 2], gyr[2, 2])
        if problem:
            raise InvalidShape(f"the payload's inertia tensor {problem}")
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "gyration", gyr)

    @property
    def is_point(self) -> bool:
        return not np.any(self.gyration)

    @property
    def volume(self) -> float | None:
        """m³ of a primitive (None for a point or a given body)."""
        if self.kind == "box":
            return float(np.prod(self.size))
        if self.kind == "cylinder":
            r, h = self.size
            return math.pi * r * r * h
        if self.kind == "sphere":
            return 4.0 / 3.0 * math.pi * self.size[0] ** 3
        return None

    def mass_of(self, density: float) -> float:
        """The mass (kg) of the primitive made of a material of ``density`` kg/m³."""
        if self.volume is None:
            raise InvalidShape(f"a {self.kind} has no volume: give its mass, not a density")
        rho = float(density)
        if not (math.isfinite(rho) and rho > 0):
            raise InvalidShape(f"density must be > 0 kg/m^3, got {density!r}")
        return rho * self.volume

    # ------------------------------------------------------------------ constructors
    @classmethod
    def point(cls, com: Sequence[float] = (0.0, 0.0, 0.0)) -> Payload:
        """A point mass at ``com`` (m, payload frame; default the frame's origin)."""
        return cls(np.asarray(com, dtype=float), np.zeros((3, 3)), "point")

    @classmethod
    def box(cls, a: float, b: float, c: float, com: Sequence[float] | None = None) -> Payload:
        """A solid box of sides a, b, c (m) along the payload frame's x, y, z; its centre at
        ``com`` (default: resting on the frame, centred above it at (0, 0, c/2))."""
        a, b, c = (_length(n, x) for n, x in (("a", a), ("b", b), ("c", c)))
        gyr = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
        return cls(_com(com, c), gyr, "box", (a, b, c))

    @classmethod
    def cylinder(cls, radius: float, height: float, com: Sequence[float] | None = None) -> Payload:
        """A solid cylinder of ``radius`` and ``height`` (m) along the payload frame's z;
        its centre at ``com`` (default (0, 0, height/2))."""
        r, h = _length("radius", radius), _length("height", height)
        side = (3 * r * r + h * h) / 12.0
        return cls(_com(com, h), np.diag([side, side, r * r / 2.0]), "cylinder", (r, h))

    @classmethod
    def sphere(cls, radius: float, com: Sequence[float] | None = None) -> Payload:
        """A solid sphere of ``radius`` (m); its centre at ``com`` (default (0, 0, radius))."""
        r = _length("radius", radius)
        return cls(_com(com, 2 * r), np.eye(3) * (2.0 * r * r / 5.0), "sphere", (r,))

    @classmethod
    def rigid(cls, mass: float, com: Sequence[float], inertia: object) -> Payload:
        """The shape of a given body: ``mass`` (kg), ``com`` (m) and ``inertia`` (3 x 3, kg m²
        about the centre of mass), in the payload frame."""
        m = float(mass)
        if not (math.isfinite(m) and m > 0):
            raise InvalidShape(f"a rigid payload needs a mass > 0 kg, got {mass!r}")
        return cls(np.asarray(com, dtype=float), np.asarray(inertia, dtype=float) / m, "rigid")

    @classmethod
    def from_urdf_link(cls, path: str | Path, link: str) -> Payload:
        """The shape of a URDF link's ``<inertial>`` (its origin's rotation applied)."""
        try:
            return cls._from_urdf_link(path, link)
        except (OSError, ET.ParseError, ValueError, TypeError, AttributeError) as exc:
            if isinstance(exc, ModelError):
                raise
            raise ModelError(
                f"cannot read the <inertial> of link {link!r} of {path}: {exc}"
            ) from None

    @classmethod
    def _from_urdf_link(cls, path: str | Path, link: str) -> Payload:
        root = ET.parse(path).getroot()
        for el in root.findall("link"):
            if el.get("name") != link:
                continue
            inertial = el.find("inertial")
            if inertial is None:
                raise ModelError(f"link {link!r} of {path} has no <inertial>")
            origin = inertial.find("origin")
            xyz = [
                float(x)
                for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()
            ]
            rpy = [
                float(x)
                for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()
            ]
            inertia = inertial.find("inertia")
            keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            ixx, ixy, ixz, iyy, iyz, izz = (float(inertia.get(k, "0")) for k in keys)
            tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            R = pin.rpy.rpyToMatrix(*rpy)
            mass = float(inertial.find("mass").get("value"))
            return cls.rigid(mass, xyz, R @ tensor @ R.T)
        raise ModelError(f"no link {link!r} in {path}")

    # ------------------------------------------------------------------ parameters
    def inertia(self, mass: float) -> pin.Inertia:
        """The body of ``mass`` kg in the payload frame: m, c and m I₁."""
        mass = payload_mass(mass)
        return pin.Inertia(mass, self.com, mass * self.gyration)

    def describe(self) -> str:
        where = f"centre of mass {np.round(self.com, 4).tolist()} m in the payload frame"
        if self.kind == "point":
            return f"point mass at {np.round(self.com, 4).tolist()} m"
        dims = " x ".join(f"{x:g}" for x in self.size)
        return f"{self.kind} {dims} m, {where}" if dims else f"{self.kind}, {where}"


def _length(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidShape(f"{name} must be a length in m, got {value!r}") from None
    if not (math.isfinite(x) and 0 < x <= 100):
        raise InvalidShape(f"{name} must be a length in (0, 100] m, got {value!r}")
    return x


def _com(com: Sequence[float] | None, height: float) -> np.ndarray:
    return np.array([0.0, 0.0, height / 2.0]) if com is None else np.asarray(com, dtype=float)


def parse_shape(text: str) -> Payload:
    """``box:AxBxC``, ``cylinder:RxH``, ``sphere:R`` or ``point`` (m) as a :class:`Payload`."""
    kind, _, dims = text.partition(":")
    try:
        values = [float(x) for x in dims.split("x")] if dims else []
    except ValueError:
        values = None  # type: ignore[assignment]
    shapes = {
        "box": (Payload.box, 3),
        "cylinder": (Payload.cylinder, 2),
        "sphere": (Payload.sphere, 1),
    }
    if kind == "point" and not dims:
        return Payload.point()
    if kind not in shapes or values is None or len(values) != shapes[kind][1]:
        raise InvalidShape(
            f"payload shape must be box:AxBxC, cylinder:RxH, sphere:R or point (m), got {text!r}"
        )
    return shapes[kind][0](*values)
