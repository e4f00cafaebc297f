"""Checks that a URDF describes a physical arm, before any dynamics is computed from it.

A URDF with a negative inertia, a zero mass on a moving link or a zero joint axis loads into
Pinocchio without complaint and gives numbers that look like answers. These checks refuse such
a model on load and name the link or joint and what is wrong with it:

- every ``<inertial>`` has a finite mass >= 0 and an inertia tensor about its centre of mass
  that is positive semi-definite and satisfies the triangle inequalities
  (I_xx + I_yy >= I_zz and its permutations), all entries finite; a zero mass carries no
  inertia, and the radius of gyration sqrt(I/m) is at most :data:`MAX_GYRATION_RADIUS`;
- every moving joint has a non-zero axis and, when limited, ``lower <= upper`` and finite,
  non-negative effort and velocity limits;
- ``<mimic>`` joints are refused by name (the toolkit has no coupled joints);
- once the model is built, every joint moves some inertia: the diagonal of the mass matrix
  at the neutral configuration is at least :data:`MIN_JOINT_INERTIA` (a moving link of 1e-9 kg,
  or a chain of massless links, would make the dynamics singular).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Collection

import numpy as np
import pinocchio as pin

from .exceptions import ModelError

MIN_JOINT_INERTIA = 1e-8
"""kg m^2 (kg for prismatic joints): the least inertia a joint must move, M_ii at neutral."""

MAX_GYRATION_RADIUS = 100.0
"""m: the largest radius of gyration sqrt(I/m) of a link accepted (catches a wrong mass)."""

_TRIANGLE_SLACK = 1e-9
"""Relative slack on the triangle inequalities (URDFs round their inertias)."""

_INERTIA_FLOOR = 1e-7
"""kg m^2: absolute slack on those checks (URDFs round tiny inertias to a few digits)."""

_MOVING = ("revolute", "continuous", "prismatic")


def _float(text: str | None, what: str) -> float:
    try:
        return float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ModelError(f"{what} is not a number: {text!r}") from None


def _inertia_problem(ixx, ixy, ixz, iyy, iyz, izz) -> str | None:
    """What is unphysical about an inertia tensor about the centre of mass, or None."""
    values = (ixx, ixy, ixz, iyy, iyz, izz)
    if not all(math.isfinite(x) for x in values):
        return "has a non-finite entry"
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    slack = max(_TRIANGLE_SLACK * float(np.abs(tensor).max()), _INERTIA_FLOOR)
    eig = np.linalg.eigvalsh(tensor)
    if eig.min() < -slack:
        return f"is not positive semi-definite (eigenvalues {np.round(eig, 9).tolist()} kg m^2)"
    for a, b, c, names in (
        (eig[0], eig[1], eig[2], "I1 + I2 >= I3"),
        (eig[1], eig[2], eig[0], "I2 + I3 >= I1"),
        (eig[0], eig[2], eig[1], "I1 + I3 >= I2"),
    ):
        if a + b < c - slack:
            return (
                f"breaks the triangle inequality {names} of its principal moments "
                f"{np.round(eig, 9).tolist()} kg m^2"
            )
    return None


def check_urdf(text: str, source: str = "the URDF", locked: Collection[str] = ()) -> None:
    """Raise :class:`~robot.exceptions.ModelError` if the URDF text is not a physical arm.

    ``locked``: joints that will be locked (a mimic joint is accepted when it and the joint it
    follows are both locked: neither then moves).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:  # the caller has parsed it already; be safe
        raise ModelError(f"{source} is not well-formed XML ({exc})") from exc
    for link in root.findall("link"):
        name = link.get("name", "?")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        if mass_el is None or mass_el.get("value") is None:
            raise ModelError(f"link {name!r} of {source}: <inertial> has no <mass value=...>")
        mass = _float(mass_el.get("value"), f"link {name!r} of {source}: mass")
        if not math.isfinite(mass) or mass < 0:
            raise ModelError(
                f"link {name!r} of {source} has mass {mass!r} kg; a mass must be finite and >= 0"
            )
        inertia = inertial.find("inertia")
        if inertia is None:
            raise ModelError(f"link {name!r} of {source}: <inertial> has no <inertia>")
        entries = [
            _float(inertia.get(k, "0"), f"link {name!r} of {source}: inertia {k}")
            for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        ]
        problem = _inertia_problem(*entries)
        if problem:
            raise ModelError(f"link {name!r} of {source}: the inertia tensor {problem}")
        largest = max(abs(x) for x in entries)
        if mass == 0 and largest > 0:
            raise ModelError(
                f"link {name!r} of {source} has an inertia tensor but zero mass; "
                "give it its mass, or remove both"
            )
        if mass > 0 and math.sqrt(largest / mass) > MAX_GYRATION_RADIUS:
            raise ModelError(
                f"link {name!r} of {source}: mass {mass:g} kg with inertia up to {largest:g} "
                f"kg m^2 means a radius of gyration of {math.sqrt(largest / mass):.3g} m "
                f"(more than {MAX_GYRATION_RADIUS:g} m): the mass or the inertia is wrong"
            )
    for joint in root.findall("joint"):
        name, kind = joint.get("name", "?"), joint.get("type", "?")
        if kind not in _MOVING:
            continue  # a fixed joint that mimics another does not move either
        mimic = joint.find("mimic")
        if mimic is not None:
            leader = mimic.get("joint", "?")
            if not (name in locked and leader in locked):
                raise ModelError(
                    f"joint {name!r} of {source} mimics {leader!r}: mimic joints are not "
                    f"supported; lock both (lock={{{leader!r}: 0.0, {name!r}: 0.0}}) "
                    "or remove the <mimic> element"
                )
        axis = joint.find("axis")
        xyz = (axis.get("xyz") if axis is not None else None) or "1 0 0"
        try:
            vec = np.array([float(x) for x in xyz.split()])
        except ValueError:
            raise ModelError(f"joint {name!r} of {source}: axis {xyz!r} is not 3 numbers") from None
        if vec.shape != (3,) or not np.all(np.isfinite(vec)) or np.linalg.norm(vec) < 1e-12:
            raise ModelError(
                f"joint {name!r} of {source} has axis {xyz!r}; a joint axis must be a non-zero "
                "vector of 3 finite numbers"
            )
        limit = joint.find("limit")
        if limit is None:
            continue
        for key in ("effort", "velocity"):
            if limit.get(key) is not None:
                value = _float(limit.get(key), f"joint {name!r} of {source}: {key} limit")
                if not math.isfinite(value) or value < 0:
                    raise ModelError(
                        f"joint {name!r} of {source} has {key} limit {value!r}; "
                        "it must be finite and >= 0"
                    )
        if kind == "continuous":
            continue
        lower = _float(limit.get("lower", "0"), f"joint {name!r} of {source}: lower limit")
        upper = _float(limit.get("upper", "0"), f"joint {name!r} of {source}: upper limit")
        if math.isnan(lower) or math.isnan(upper) or lower > upper:
            raise ModelError(
                f"joint {name!r} of {source} has limits lower = {lower!r} > upper = {upper!r}; "
                "lower must be <= upper"
            )


def check_model(model: pin.Model, source: str = "the model") -> None:
    """Raise :class:`~robot.exceptions.ModelError` unless every joint moves some inertia."""
    data = model.createData()
    q = pin.neutral(model)
    mass_matrix = pin.crba(model, data, q)
    diagonal = np.diag(mass_matrix)
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if not (math.isfinite(inertia.mass) and np.all(np.isfinite(inertia.inertia))):
            raise ModelError(
                f"joint {model.names[j]!r} of {source}: its body's inertia is not finite"
            )
    for i, value in enumerate(diagonal):
        if not (math.isfinite(value) and value >= MIN_JOINT_INERTIA):
            joint = _joint_of_index(model, i)
            raise ModelError(
                f"joint {joint!r} of {source} moves almost no inertia (M[{i}, {i}] = {value:.3g} "
                f"at the neutral configuration, below {MIN_JOINT_INERTIA:g}): the links it "
                "carries need a real mass and inertia"
            )


def _joint_of_index(model: pin.Model, index: int) -> str:
    for j in range(1, model.njoints):
        start = model.joints[j].idx_v
        if start <= index < start + model.joints[j].nv:
            return model.names[j]
    return f"#{index}"
