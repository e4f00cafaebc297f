"""Checks that a URDF describes a physical arm, before any dynamics is computed from it.

A URDF with a negative inertia, a zero mass on a moving link or a zero joint axis loads into
Pinocchio without complaint and gives numbers that look like answers. These checks refuse such
a model on load and name the link or joint and what is wrong with it, and let through, with a
one-line warning, what CAD exports and other simulators' files carry that is harmless:

- the links that cannot move (the root, and the links fixed to it by fixed or locked joints)
  never enter the dynamics: their inertia is not checked (a negative or non-finite mass still
  is refused anywhere);
- a moving link of zero mass with an inertia tensor: the tensor is dropped (it carries no
  mass), with a warning;
- an inertia tensor about the centre of mass that is not positive semi-definite or breaks the
  triangle inequalities (I1 + I2 >= I3 of the principal moments) by at most
  :data:`INERTIA_SLACK` of its largest principal moment (CAD rounding) loads as it is, with a
  warning; beyond it, the refusal names ``repair_inertia=True`` (``--repair-inertia``), which
  balances the principal moments as MuJoCo's ``balanceinertia`` does (all three set to their
  mean) and says by how much each changed;
- a joint with ``lower > upper`` (Bullet's way of saying "no limit") is read as having no
  position limit, with a warning;
- the radius of gyration sqrt(I/m) of a moving link is at most :data:`MAX_GYRATION_RADIUS`;
- every moving joint has a non-zero axis and finite, non-negative effort and velocity limits;
- ``<mimic>`` joints are refused by name unless they and their leader are locked;
- once the model is built, every joint moves some inertia: the diagonal of the mass matrix
  at the neutral configuration is at least :data:`MIN_JOINT_INERTIA` (a moving link of 1e-9 kg,
  or a chain of massless links, would make the dynamics singular).

``strict=True`` keeps the refusals of the first three (every link checked, no repair).
The URDF is read as Pinocchio's parser reads it (:mod:`robot.urdf_tree`), and the model built
from it is compared with what was validated (:mod:`robot.consistency`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .exceptions import ModelError
from .urdf_tree import Link, Tree, read_tree

MIN_JOINT_INERTIA = 1e-8
"""kg m^2 (kg for prismatic joints): the least inertia a joint must move, M_ii at neutral."""

MAX_GYRATION_RADIUS = 100.0
"""m: the largest radius of gyration sqrt(I/m) of a link accepted (catches a wrong mass)."""

INERTIA_SLACK = 0.02
"""How far (a fraction of the largest principal moment) an inertia tensor may break positive
semi-definiteness or the triangle inequalities and still load as it is, with a warning."""

_TRIANGLE_SLACK = 1e-9
"""Relative slack on the triangle inequalities below which nothing is said (rounding)."""

_INERTIA_FLOOR = 1e-7
"""kg m^2: absolute slack on those checks (URDFs round tiny inertias to a few digits)."""

_MOVING = ("revolute", "continuous", "prismatic")
UNLIMITED = 1e6
"""rad or m: the position limits written for a joint read as having none."""


@dataclass(frozen=True)
class Inspection:
    """What :func:`check_urdf` found: the URDF text to build (repairs applied), its links and
    joints as validated, the warnings (one line each) and the joints read as unlimited."""

    text: str
    tree: Tree
    warnings: tuple[str, ...]
    unbounded: tuple[str, ...]


def _inertia_violation(tensor: np.ndarray) -> tuple[str | None, float]:
    """What is unphysical about an inertia tensor about the centre of mass (or None), and by
    how much: the shortfall as a fraction of the largest principal moment."""
    if not np.all(np.isfinite(tensor)):
        return "has a non-finite entry", math.inf
    slack = max(_TRIANGLE_SLACK * float(np.abs(tensor).max()), _INERTIA_FLOOR)
    eig = np.linalg.eigvalsh(tensor)
    scale = max(float(np.abs(eig).max()), _INERTIA_FLOOR)
    shown = np.round(eig, 9).tolist()
    if eig.min() < -slack:
        return f"is not positive semi-definite (eigenvalues {shown} kg m^2)", -eig.min() / scale
    for a, b, c, names in (
        (eig[0], eig[1], eig[2], "I1 + I2 >= I3"),
        (eig[1], eig[2], eig[0], "I2 + I3 >= I1"),
        (eig[0], eig[2], eig[1], "I1 + I3 >= I2"),
    ):
        if a + b < c - slack:
            problem = (
                f"breaks the triangle inequality {names} of its principal moments {shown} kg m^2"
            )
            return problem, (c - a - b) / scale
    return None, 0.0


def inertia_problem(tensor: np.ndarray) -> str | None:
    """What is unphysical about a symmetric inertia tensor (3, 3) about the centre of mass,
    in words ("is not positive semi-definite (eigenvalues ...)", "breaks the triangle
    inequality ..."), or None for a body's (to rounding: 1e-9 of its largest entry, and
    1e-7 kg m^2)."""
    return _inertia_violation(np.asarray(tensor, dtype=float))[0]


def _inertia_problem(ixx, ixy, ixz, iyy, iyz, izz) -> str | None:
    """What is unphysical about an inertia tensor about the centre of mass, or None."""
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    return _inertia_violation(tensor)[0]


def check_urdf(
    text: str,
    source: str = "the URDF",
    locked: Collection[str] = (),
    *,
    strict: bool = False,
    repair_inertia: bool = False,
) -> Inspection:
    """Validate the URDF text; raise :class:`~robot.exceptions.ModelError` if it is not a
    physical arm, else return what to build (:class:`Inspection`).

    ``locked``: joints that will be locked (a mimic joint is accepted when it and the joint it
    follows are both locked: neither then moves; the links they fix to the root are static).
    ``strict``: every link's inertia checked, nothing repaired (the refusals of old).
    ``repair_inertia``: balance inertia tensors that break the triangle inequalities.
    """
    tree = read_tree(text, source)
    locked = set(locked)
    static = set() if strict else tree.static_links(locked)
    notes: list[str] = []
    changed = False
    for link in tree.links.values():
        changed |= _check_link(link, source, link.name in static, strict, repair_inertia, notes)
    unbounded = []
    for joint in tree.joints.values():
        if _check_joint(joint, tree.joints, source, locked, strict, notes):
            unbounded.append(joint.name)
            changed = True
    out = ET.tostring(tree.root_element, encoding="unicode") if changed else text
    return Inspection(out, tree, tuple(notes), tuple(unbounded))


def _check_link(
    link: Link, source: str, static: bool, strict: bool, repair: bool, notes: list[str]
) -> bool:
    """Check one link's inertial (appending warnings); True if its element was changed."""
    if link.mass is None:
        return False
    where = f"link {link.name!r} of {source}"
    mass = link.mass
    if mass < 0:
        raise ModelError(f"{where} has mass {mass!r} kg; a mass must be finite and >= 0")
    if static:
        return False
    tensor = link.tensor
    largest = float(np.abs(tensor).max())
    if mass == 0 and largest > 0:
        if strict:
            raise ModelError(
                f"{where} has an inertia tensor but zero mass; give it its mass, or remove both"
            )
        notes.append(f"{where} has zero mass and an inertia tensor: the tensor is dropped")
        _write_inertia(link, np.zeros((3, 3)))
        return True
    problem, shortfall = _inertia_violation(tensor)
    changed = False
    beyond = "" if strict else f" (more than the {100 * INERTIA_SLACK:g} % loaded as it is)"
    if problem and repair:
        _balance(link, tensor, where, problem, notes)
        changed = True
    elif problem and (strict or shortfall > INERTIA_SLACK):
        raise ModelError(
            f"{where}: the inertia tensor {problem}, {100 * shortfall:.3g} % short of its largest "
            f"moment{beyond}; repair_inertia=True (--repair-inertia) balances its principal moments"
        )
    elif problem:
        notes.append(
            f"{where}: the inertia tensor {problem}, {100 * shortfall:.2g} % short (within "
            f"{100 * INERTIA_SLACK:g} %): loaded as it is"
        )
    if mass > 0 and math.sqrt(largest / mass) > MAX_GYRATION_RADIUS:
        raise ModelError(
            f"{where}: mass {mass:g} kg with inertia up to {largest:g} "
            f"kg m^2 means a radius of gyration of {math.sqrt(largest / mass):.3g} m "
            f"(more than {MAX_GYRATION_RADIUS:g} m): the mass or the inertia is wrong"
        )
    return changed


def _balance(link: Link, tensor: np.ndarray, where: str, problem: str, notes: list[str]) -> None:
    """MuJoCo's ``balanceinertia``: the principal moments all set to their mean."""
    eig = np.linalg.eigvalsh(tensor)
    mean = float(eig.mean())
    if not mean > 0:
        raise ModelError(
            f"{where}: the inertia tensor {problem}; its principal moments sum to {3 * mean:g} "
            "kg m^2, so balancing cannot repair it: give the link a real inertia"
        )
    _write_inertia(link, mean * np.eye(3))
    change = ", ".join(f"{e:.6g} -> {mean:.6g} ({_percent(e, mean)})" for e in eig)
    notes.append(f"{where}: the inertia tensor {problem}; balanced: {change} kg m^2")


def _percent(before: float, after: float) -> str:
    """The change from ``before`` to ``after`` relative to ``before`` (the original value)."""
    if before > 0.0:
        return f"{100 * (after - before) / before:+.3g} %"
    return "from a moment <= 0"


def _write_inertia(link: Link, tensor: np.ndarray) -> None:
    element = link.element.find("inertial/inertia")
    assert element is not None  # a link with a mass has one (urdf_tree)
    values = (tensor[0, 0], tensor[0, 1], tensor[0, 2], tensor[1, 1], tensor[1, 2], tensor[2, 2])
    for key, value in zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), values, strict=True):
        element.set(key, repr(float(value)))
    link.inertia = np.array(values, dtype=float)


def _check_joint(
    joint, joints: Collection[str], source: str, locked: set[str], strict: bool, notes: list[str]
) -> bool:
    """Check one joint (appending warnings); True if it is read as unlimited (rewritten)."""
    name, kind = joint.name, joint.kind
    if kind not in _MOVING:
        return False  # a fixed joint that mimics another does not move either
    where = f"joint {name!r} of {source}"
    mimic = joint.element.find("mimic")
    if mimic is not None and mimic.get("joint") not in joints and not strict:
        notes.append(
            f"{where} mimics {mimic.get('joint')!r}, which is not a joint of the URDF: the "
            "<mimic> is ignored (the joint moves on its own, as in Pinocchio's model)"
        )
    elif mimic is not None:
        leader = mimic.get("joint", "?")
        if not (name in locked and leader in locked):
            raise ModelError(
                f"{where} mimics {leader!r}: mimic joints are not "
                f"supported; lock both (lock={{{leader!r}: 0.0, {name!r}: 0.0}}) "
                "or remove the <mimic> element"
            )
    if np.linalg.norm(joint.axis) < 1e-12:
        xyz = " ".join(f"{x:g}" for x in joint.axis)
        raise ModelError(
            f"{where} has axis {xyz!r}; a joint axis must be a non-zero vector of 3 finite numbers"
        )
    for key in ("effort", "velocity"):
        value = getattr(joint, key)
        if value < 0:
            raise ModelError(f"{where} has {key} limit {value!r}; it must be finite and >= 0")
    _check_dynamics(joint.element.find("dynamics"), where)
    if kind == "continuous" or joint.lower <= joint.upper:
        return False
    if strict or name in locked:
        raise ModelError(
            f"{where} has limits lower = {joint.lower!r} > upper = {joint.upper!r}; "
            "lower must be <= upper"
        )
    notes.append(
        f"{where} has lower = {joint.lower:g} > upper = {joint.upper:g}: read as no position "
        "limit (Bullet's convention)"
    )
    limit = joint.element.find("limit")
    limit.set("lower", repr(-UNLIMITED))
    limit.set("upper", repr(UNLIMITED))
    joint.lower, joint.upper = -UNLIMITED, UNLIMITED
    return True


def _check_dynamics(element: object, where: str) -> None:
    """A joint's ``<dynamics damping friction>``: finite numbers >= 0 (the drives' viscous
    and Coulomb friction, :mod:`robot.drives`), else :class:`ModelError` naming the joint and
    the attribute (a published identified model with friction="-0.39" is refused here, not
    by Pinocchio's message naming no joint)."""
    if element is None:
        return
    for key, unit in (("damping", "N m s/rad"), ("friction", "N m")):
        raw = element.get(key)  # type: ignore[attr-defined]
        if raw is None:
            continue
        try:
            value = float(raw.strip())
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value >= 0.0):
            raise ModelError(
                f'{where} has <dynamics {key}="{raw}">; it must be a finite number >= 0 ({unit})'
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
                f"carries need a real mass and inertia, or lock it (lock={{{joint!r}: 0.0}})"
            )


def _joint_of_index(model: pin.Model, index: int) -> str:
    for j in range(1, model.njoints):
        start = model.joints[j].idx_v
        if start <= index < start + model.joints[j].nv:
            return model.names[j]
    return f"#{index}"
