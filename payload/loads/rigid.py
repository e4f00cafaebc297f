"""A rigid load as robot controllers take it: KUKA's LOAD_DATA and Universal Robots'
``set_target_payload``.

A load is its mass m (kg), its centre of gravity c (m) and its inertia I_c (kg m², about
the centre of gravity), both in the payload frame (the tool flange when the payload frame is
the flange, as ``tool0`` is on UR arms). The inertia is the tensor: its off-diagonal entries
are the tensor's, ``I_xy = -∫ x y dm``.

- KUKA (KUKA.Load, ``$LOAD``): ``M`` kg; ``X, Y, Z`` mm, the centre of gravity; ``A, B, C``
  deg, the orientation of the principal axes of inertia (rotations about Z, then the new Y,
  then the new X: R = Rz(A) Ry(B) Rx(C), whose columns are the principal axes); ``JX, JY,
  JZ`` kg m², the principal moments about those axes. Of the principal frames, the one
  nearest the payload frame is given (angles 0 for an inertia already diagonal).
- UR (URScript, current since PolyScope 5.10; ``set_payload(m, cog)`` is deprecated):
  ``set_target_payload(m, [cx, cy, cz], [ixx, iyy, izz, ixy, ixz, iyz])``, m kg, the centre
  of gravity in m from the flange, the inertia about it along the flange's axes.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from robot.validate import inertia_problem

from ..exceptions import PayloadError


@dataclass(frozen=True)
class Load:
    """A rigid load: ``mass`` kg, ``com`` (3,) m and ``inertia`` (3, 3) kg m² about the
    centre of gravity, in the payload frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        mass = float(self.mass)
        com = np.asarray(self.com, dtype=float).reshape(-1)
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape == (6,):
            inertia = inertia_matrix(inertia)
        if not (math.isfinite(mass) and mass >= 0.0):
            raise PayloadError(f"load mass must be a finite number >= 0 kg, not {self.mass!r}")
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise PayloadError(f"load com must be three finite numbers in m, not {self.com!r}")
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise PayloadError(
                "load inertia must be [ixx, iyy, izz, ixy, ixz, iyz] or a 3x3 matrix, "
                f"finite, in kg m^2, not {self.inertia!r}"
            )
        inertia = 0.5 * (inertia + inertia.T)
        problem = inertia_problem(inertia)
        if problem:
            raise PayloadError(f"load inertia must be a body's: it {problem}")
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "inertia", inertia)

    @property
    def inertia6(self) -> list[float]:
        """[ixx, iyy, izz, ixy, ixz, iyz] kg m² about the centre of gravity."""
        return inertia_vector(self.inertia)

    def kuka(self) -> dict:
        """KUKA LOAD_DATA: ``{"M", "X", "Y", "Z", "A", "B", "C", "JX", "JY", "JZ"}``."""
        moments, axes = principal_axes(self.inertia)
        a, b, c = zyx_angles(axes)
        x, y, z = (1000.0 * self.com).tolist()
        jx, jy, jz = moments.tolist()
        return {"M": self.mass, "X": x, "Y": y, "Z": z, "A": a, "B": b, "C": c,
                "JX": jx, "JY": jy, "JZ": jz}  # fmt: skip

    def kuka_line(self) -> str:
        """The load as a KRL assignment to ``$LOAD``."""
        k = self.kuka()
        return (
            f"$LOAD = {{M {k['M']:.4f}, CM {{X {k['X']:.2f}, Y {k['Y']:.2f}, Z {k['Z']:.2f}, "
            f"A {k['A']:.2f}, B {k['B']:.2f}, C {k['C']:.2f}}}, "
            f"J {{X {k['JX']:.6f}, Y {k['JY']:.6f}, Z {k['JZ']:.6f}}}}}"
        )

    def ur(self) -> str:
        """The URScript line ``set_target_payload(m, cog, inertia)``."""
        cog = ", ".join(f"{x:.6f}" for x in self.com)
        inertia = ", ".join(f"{x:.6f}" for x in self.inertia6)
        return f"set_target_payload({self.mass:.4f}, [{cog}], [{inertia}])"

    def payload(self):
        """The load's shape as a :class:`robot.Payload` (its COM and inertia per kg), for the
        capacity methods: the largest mass of this shape an arm carries."""
        from robot import Payload

        return Payload.rigid(self.mass, self.com, self.inertia)

    def to_dict(self) -> dict:
        return {
            "mass": self.mass,
            "com": self.com.tolist(),
            "inertia": self.inertia6,
            "load_data": {"kuka": self.kuka(), "kuka_line": self.kuka_line(), "ur": self.ur()},
        }


def inertia_matrix(six: object) -> np.ndarray:
    """The 3x3 tensor from [ixx, iyy, izz, ixy, ixz, iyz]."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in np.asarray(six, dtype=float).reshape(6))
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def inertia_vector(matrix: np.ndarray) -> list[float]:
    """[ixx, iyy, izz, ixy, ixz, iyz] of a 3x3 tensor."""
    m = np.asarray(matrix, dtype=float)
    return [m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]]


ISOTROPIC = 1e-9
"""Relative spread of the principal moments below which an inertia is isotropic (every
axis principal, the identity chosen: R diag(0.02, 0.02, 0.02) Rᵀ gave C = 5.12° by rounding)."""


def principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(moments (3,), R (3, 3)): I = R diag(moments) Rᵀ with R a rotation whose columns are
    the principal axes, chosen nearest the identity (largest trace) among the 24 that
    diagonalise I (each eigenvector's order and sign)."""
    values, vectors = np.linalg.eigh(np.asarray(inertia, dtype=float))
    if float(values.max() - values.min()) <= ISOTROPIC * max(float(np.abs(values).max()), 1e-300):
        return values, np.eye(3)  # every axis is principal: A = B = C = 0, as the docs say
    best, best_trace = None, -math.inf
    for order in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            r = vectors[:, order] * np.array(signs)
            if np.linalg.det(r) < 0.0:
                continue
            trace = float(np.trace(r))
            if trace > best_trace + 1e-12:
                best, best_trace = (values[list(order)], r), trace
    assert best is not None
    return best


def zyx_angles(r: np.ndarray) -> tuple[float, float, float]:
    """(A, B, C) deg with R = Rz(A) Ry(B) Rx(C) (KUKA's convention)."""
    b = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
    if abs(math.cos(b)) > 1e-9:
        a = math.atan2(float(r[1, 0]), float(r[0, 0]))
        c = math.atan2(float(r[2, 1]), float(r[2, 2]))
    else:  # gimbal lock: A and C turn about the same axis; C = 0
        a = math.atan2(-float(r[0, 1]), float(r[1, 1]))
        c = 0.0
    return math.degrees(a) + 0.0, math.degrees(b) + 0.0, math.degrees(c) + 0.0  # no -0.0


def rotation_zyx(a: float, b: float, c: float) -> np.ndarray:
    """Rz(A) Ry(B) Rx(C), angles in deg."""
    a, b, c = (math.radians(x) for x in (a, b, c))
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rx = np.array([[1, 0, 0], [0, math.cos(c), -math.sin(c)], [0, math.sin(c), math.cos(c)]])
    return rz @ ry @ rx


__all__ = ["Load", "inertia_matrix", "inertia_vector", "principal_axes", "rotation_zyx"]
