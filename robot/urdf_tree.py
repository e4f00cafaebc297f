"""A URDF read as Pinocchio's parser (urdfdom) reads it, strictly, with one-line errors.

urdfdom and Python read numbers differently: Python's ``float`` takes ``"29.58 "``, ``"2_9.58"``
and fullwidth digits, urdfdom refuses them and silently drops the whole ``<inertial>`` (the link
then has no mass). And urdfdom's own messages are several lines on stderr ending in "The XML
stream does not contain a valid URDF model". This module reads the links and joints the way
urdfdom does (numbers as C++'s stream reads them: ASCII decimals, no trailing characters) and
refuses in one line what urdfdom would refuse or drop: an unparseable number, an unknown joint
type, a duplicate name, a joint whose parent or child link is missing, a link with two parent
joints (a closed chain), two roots, no links, a revolute or prismatic joint without
``<limit>``, XML entities (urdfdom does not expand them).

The result, :class:`Tree`, is what the physical checks (:mod:`robot.validate`) and the
comparison with the built model (:mod:`robot.consistency`) work on.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from .exceptions import ModelError, URDFParseError

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
"""The joint types urdfdom knows."""
MOVING = ("revolute", "continuous", "prismatic", "floating", "planar")
LIMITED = ("revolute", "prismatic")
"""Joint types urdfdom requires a ``<limit>`` for."""
MAX_LINKS = 1024
"""The most links a URDF may have (a bound on memory and time; robots have tens)."""
MAX_MOVING_JOINTS = 256
"""The most moving joints a URDF may have (the payload regressor is nv x 10 nv)."""

_DECIMAL = re.compile(r"\s*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A number as C++'s ``istream >> double`` reads it whole (leading blanks only; ASCII)."""


def number(text: str | None, what: str, source: str) -> float:
    """``text`` as urdfdom reads a number: else :class:`URDFParseError` naming ``what`` (a
    non-finite one is a :class:`ModelError`: parsed, but not physical)."""
    if text is None:
        raise URDFParseError(source, f"{what} is missing")
    if _DECIMAL.fullmatch(text):
        return float(text)
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is not None and not math.isfinite(value):
        raise ModelError(f"{source}: {what} is {text!r}; it must be a finite number")
    raise URDFParseError(
        source,
        f"{what} is {text!r}, not a number as URDF parsers read it (ASCII digits, '.', an "
        "exponent; no spaces after it, no '_'): Pinocchio's parser would drop it",
    )


def vector(text: str | None, what: str, source: str, default: str = "0 0 0") -> np.ndarray:
    """Three numbers separated by spaces, as urdfdom reads a vector."""
    text = default if text is None else text
    pieces = [p for p in text.split(" ") if p != ""]
    if len(pieces) != 3:
        raise URDFParseError(
            source, f"{what} is {text!r}; it must be 3 numbers separated by spaces"
        )
    return np.array([number(p, what, source) for p in pieces])


@dataclass
class Link:
    """A link's ``<inertial>``: mass (kg), the centre of mass frame (xyz m, rpy rad) in the
    link frame and the inertia about the centre of mass in that frame (kg m^2), or None."""

    name: str
    element: ET.Element
    mass: float | None = None
    xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray | None = None  # (ixx, ixy, ixz, iyy, iyz, izz)

    @property
    def tensor(self) -> np.ndarray:
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia if self.inertia is not None else [0.0] * 6
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass
class Joint:
    """A joint: its type, links, origin (xyz m, rpy rad), unit axis and limits (``None``
    where not given; urdfdom's defaults are 0)."""

    name: str
    kind: str
    parent: str
    child: str
    element: ET.Element
    xyz: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    has_limit: bool = False


@dataclass
class Tree:
    """The links and joints of a URDF, its root link, and the XML they came from."""

    root_element: ET.Element
    links: dict[str, Link]
    joints: dict[str, Joint]
    root: str

    def children(self, link: str) -> list[Joint]:
        return [j for j in self.joints.values() if j.parent == link]

    def static_links(self, locked: set[str]) -> set[str]:
        """The links that cannot move: the root and those fixed to it (by fixed joints or
        joints that will be locked)."""
        out, todo = set(), [self.root]
        while todo:
            link = todo.pop()
            out.add(link)
            for joint in self.children(link):
                if joint.kind == "fixed" or joint.name in locked:
                    todo.append(joint.child)
        return out


def read_tree(text: str, source: str) -> Tree:
    """The URDF's links and joints, or :class:`URDFParseError` (:class:`ModelError` for
    what parses but is not physical or too large) in one line."""
    if re.search(r"<!(DOCTYPE|ENTITY)", text):
        raise URDFParseError(
            source,
            "it declares a DOCTYPE or XML entities, which Pinocchio's URDF parser does not "
            "expand: write the values out",
        )
    root = ET.fromstring(text)
    links: dict[str, Link] = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise URDFParseError(source, "a <link> has no name")
        if name in links:
            raise URDFParseError(source, f"two links are named {name!r}")
        links[name] = _link(element, name, source)
    if not links:
        raise URDFParseError(source, "it has no <link>: a URDF needs at least one")
    if len(links) > MAX_LINKS:
        raise ModelError(f"{source} has {len(links)} links; the toolkit reads at most {MAX_LINKS}")
    joints: dict[str, Joint] = {}
    parent_of: dict[str, str] = {}
    for element in root.findall("joint"):
        joint = _joint(element, links, source)
        if joint.name in joints:
            raise URDFParseError(source, f"two joints are named {joint.name!r}")
        if joint.child in parent_of:
            raise URDFParseError(
                source,
                f"link {joint.child!r} is the child of two joints ({parent_of[joint.child]!r} "
                f"and {joint.name!r}): closed chains are not supported (a URDF is a tree)",
            )
        parent_of[joint.child] = joint.name
        joints[joint.name] = joint
    moving = sum(1 for j in joints.values() if j.kind in MOVING)
    if moving > MAX_MOVING_JOINTS:
        raise ModelError(
            f"{source} has {moving} moving joints; the toolkit reads at most {MAX_MOVING_JOINTS}"
        )
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        shown = ", ".join(roots[:5]) + (", ..." if len(roots) > 5 else "")
        what = (
            "no root link (every link has a parent: a cycle)"
            if not roots
            else f"{len(roots)} root links ({shown}): every link but one must be a joint's child"
        )
        raise URDFParseError(source, f"it has {what}")
    tree = Tree(root, links, joints, roots[0])
    reached = _reached(tree)
    if len(reached) != len(links):  # a cycle detached from the root
        stray = sorted(set(links) - reached)
        raise URDFParseError(source, f"links {', '.join(stray[:5])} form a cycle of joints")
    return tree


def _reached(tree: Tree) -> set[str]:
    out, todo = set(), [tree.root]
    while todo:
        link = todo.pop()
        if link in out:
            continue
        out.add(link)
        todo.extend(j.child for j in tree.children(link))
    return out


def _link(element: ET.Element, name: str, source: str) -> Link:
    link = Link(name, element)
    inertial = element.find("inertial")
    if inertial is None:
        return link
    where = f"link {name!r}"
    mass = inertial.find("mass")
    if mass is None or mass.get("value") is None:
        raise URDFParseError(source, f"{where}: <inertial> has no <mass value=...>")
    link.mass = number(mass.get("value"), f"{where}: mass", source)
    origin = inertial.find("origin")
    if origin is not None:
        link.xyz = vector(origin.get("xyz"), f"{where}: inertial origin xyz", source)
        link.rpy = vector(origin.get("rpy"), f"{where}: inertial origin rpy", source)
    inertia = inertial.find("inertia")
    if inertia is None:
        raise URDFParseError(source, f"{where}: <inertial> has no <inertia>")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    missing = [k for k in keys if inertia.get(k) is None]
    if missing:
        raise URDFParseError(
            source,
            f"{where}: <inertia> has no {', '.join(missing)} (Pinocchio's parser needs all six "
            "and would drop the link's inertial)",
        )
    link.inertia = np.array([number(inertia.get(k), f"{where}: inertia {k}", source) for k in keys])
    return link


def _joint(element: ET.Element, links: dict[str, Link], source: str) -> Joint:
    name, kind = element.get("name"), element.get("type")
    if not name:
        raise URDFParseError(source, "a <joint> has no name")
    where = f"joint {name!r}"
    if kind not in JOINT_TYPES:
        raise URDFParseError(
            source, f"{where} has type {kind!r}; URDF joint types: {', '.join(JOINT_TYPES)}"
        )
    ends = {}
    for tag in ("parent", "child"):
        el = element.find(tag)
        link = el.get("link") if el is not None else None
        if not link:
            raise URDFParseError(source, f"{where} has no <{tag} link=...>")
        if link not in links:
            raise URDFParseError(source, f"{where}: its {tag} link {link!r} is not a <link>")
        ends[tag] = link
    origin = element.find("origin")
    xyz = vector(origin.get("xyz") if origin is not None else None, f"{where}: origin xyz", source)
    rpy = vector(origin.get("rpy") if origin is not None else None, f"{where}: origin rpy", source)
    axis_el = element.find("axis")
    axis = np.array([1.0, 0.0, 0.0])
    if kind in ("revolute", "continuous", "prismatic", "planar") and axis_el is not None:
        axis = vector(axis_el.get("xyz"), f"{where}: axis", source, "1 0 0")
    joint = Joint(name, kind, ends["parent"], ends["child"], element, xyz, rpy, axis)
    limit = element.find("limit")
    if limit is None:
        if kind in LIMITED:
            raise URDFParseError(
                source,
                f"{where} is {kind} without <limit>; a {kind} joint needs <limit lower=... "
                "upper=... effort=... velocity=...>",
            )
        return joint
    joint.has_limit = True
    for key in ("lower", "upper"):
        if limit.get(key) is not None:
            setattr(joint, key, number(limit.get(key), f"{where}: {key} limit", source))
    for key in ("effort", "velocity"):
        if limit.get(key) is None:
            raise URDFParseError(source, f"{where}: <limit> has no {key} (URDF requires it)")
        setattr(joint, key, number(limit.get(key), f"{where}: {key} limit", source))
    return joint
