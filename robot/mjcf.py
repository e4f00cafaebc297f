"""MJCF models (MuJoCo's XML): an arm through Pinocchio's MJCF parser, with the motors'
effort limits taken from the model's actuators.

Pinocchio (``buildModelFromMJCF``) reads the bodies, joints, ranges, ``damping``,
``frictionloss`` and ``armature`` (the drive model's viscous and Coulomb friction and rotor
inertia: :class:`robot.Drives`), and sites as frames (a payload frame may name a site or a
body). The effort limits live on the actuators, which Pinocchio does not read: here each
joint's limit is the force its actuators can give both ways,

- ``motor`` (and ``general`` without a bias): ``gear`` x ``ctrlrange`` (x ``gainprm[0]``),
  clipped by ``forcerange`` where the actuator is force-limited;
- ``position``, ``velocity`` and the other state-dependent kinds, and ``general`` with a
  bias: their ``forcerange`` (their force has no other bound), else refused naming the joint;

with the default classes (``<default class>``, ``childclass``) applied as MuJoCo applies them.
What the toolkit does not model is refused by name: tendons, equality constraints, free and
ball joints, a body with several joints, actuators on tendons or sites.

``<include file="...">`` (as the Menagerie's and robosuite's models split theirs) is
followed here, since Pinocchio's parser does not: each is replaced by the children of the
included file's ``<mujoco>``, nested includes too, the file found as MuJoCo (4.2) finds it
(relative to the main model's folder, else to the including file's), each file at most once
(MuJoCo refuses a second include of a file, and so does this), within the main model's
folder (a file elsewhere is refused, as a mesh outside is), at most :data:`MAX_INCLUDES`
files and :data:`MAX_FILE_BYTES` in all. Pinocchio then reads the whole model from one
flattened file, its compiler's mesh and texture folders made absolute.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import ModelError

MAX_FILE_BYTES = 16 * 1024 * 1024
"""The largest MJCF file read (and the most bytes of a model and the files it includes)."""
MAX_INCLUDES = 64
"""The most files one MJCF model may include, nested ones counted."""
_DIRS = ("meshdir", "texturedir", "assetdir")

ACTUATORS = ("general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder",
             "muscle", "adhesion")  # fmt: skip
"""MJCF's actuator elements; their defaults are one (MuJoCo: the shortcuts set ``general``'s)."""
_LINEAR = ("motor", "general")


class MJCFError(ModelError):
    """An MJCF file that cannot be read into an arm; names the file and the cause."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"cannot load MJCF {path}: {problem}")


def is_mjcf_text(text: str) -> bool:
    """True when the XML text's root element is ``<mujoco>``."""
    head = text.lstrip("\ufeff \t\r\n")
    while head.startswith("<?") or head.startswith("<!--"):
        end = head.find("?>" if head.startswith("<?") else "-->")
        if end < 0:
            return False
        head = head[end + (2 if head.startswith("<?") else 3) :].lstrip()
    return head.startswith("<mujoco") and (len(head) < 8 or not head[7].isalnum())


def read_mjcf(path: str | Path) -> ET.Element:
    """The root of the MJCF file ``path``, read bounded and refused when it declares
    entities or a DOCTYPE (XML bombs) or is not an MJCF model."""
    from .files import read_text_bounded

    text = read_text_bounded(path, MAX_FILE_BYTES, "MJCF file", ModelError)
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise MJCFError(str(path), "it declares a DOCTYPE or entities (MJCF needs neither)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise MJCFError(str(path), f"not well-formed XML ({exc})") from None
    if root.tag != "mujoco":
        raise MJCFError(str(path), f"root element is <{root.tag}>, expected <mujoco>")
    return root


def expand_includes(root: ET.Element, path: str | Path) -> int:
    """Replace each ``<include file>`` under ``root`` (read from ``path``), in place, by
    the children of the ``<mujoco>`` of the file it names (the module's rules); the number
    of files included. An :class:`MJCFError` names the include that cannot be followed."""
    main = Path(path).resolve()
    folder = main.parent
    seen = {main}
    size = [main.stat().st_size]
    _expand(root, main, folder, seen, size, str(path))
    return len(seen) - 1


def _expand(node: ET.Element, here: Path, folder: Path, seen: set, size: list,
            source: str) -> None:  # fmt: skip
    children = list(node)
    if not any(child.tag == "include" for child in children):
        for child in children:
            _expand(child, here, folder, seen, size, source)
        return
    kept: list[ET.Element] = []
    for child in children:
        if child.tag != "include":
            _expand(child, here, folder, seen, size, source)
            kept.append(child)
            continue
        target = _included(child.get("file"), here, folder, seen, source)
        seen.add(target)
        size[0] += target.stat().st_size
        if len(seen) - 1 > MAX_INCLUDES or size[0] > MAX_FILE_BYTES:
            too_many = f"more than {MAX_INCLUDES} files or {MAX_FILE_BYTES} bytes in all"
            raise MJCFError(source, f"it includes {too_many} (at {target.name})")
        sub = read_mjcf(target)
        _expand(sub, target, folder, seen, size, source)
        kept.extend(sub)
    for child in children:
        node.remove(child)
    node.extend(kept)


def _included(name: str | None, here: Path, folder: Path, seen: set, source: str) -> Path:
    """The file an ``<include file=name>`` in ``here`` names, checked."""
    if not name:
        raise MJCFError(source, f"an <include> in {here.name} has no file")
    candidates = [(folder / name).resolve(), (here.parent / name).resolve()]
    target = next((c for c in candidates if c.is_file()), None)
    if target is None:
        raise MJCFError(source, f"<include file={name!r}> (in {here.name}): no such file in "
                                f"{folder} or {here.parent}")  # fmt: skip
    if not target.is_relative_to(folder):
        raise MJCFError(source, f"<include file={name!r}> (in {here.name}) is outside the "
                                f"model's folder {folder}")  # fmt: skip
    if target in seen:
        raise MJCFError(source, f"<include file={name!r}> (in {here.name}): {target.name} is "
                                "already included (MuJoCo includes a file once)")  # fmt: skip
    return target


def read_model(path: str | Path) -> tuple[ET.Element, int]:
    """The root of the MJCF model ``path`` with its includes followed
    (:func:`expand_includes`), and how many files it included."""
    root = read_mjcf(path)
    return root, expand_includes(root, path)


def flattened_text(root: ET.Element, path: str | Path) -> str:
    """The model of ``root`` (read from ``path``, its includes followed) as one MJCF text
    that reads the same from anywhere: its compiler's mesh and texture folders absolute."""
    folder = Path(path).resolve().parent
    flat = ET.fromstring(ET.tostring(root))
    compilers = flat.findall("compiler")
    if not compilers:
        compilers = [ET.Element("compiler")]
        flat.insert(0, compilers[0])
    asset = next((c.get("assetdir") for c in compilers if c.get("assetdir")), "")
    for attr in ("meshdir", "texturedir"):
        given = next((c.get(attr) for c in compilers if c.get(attr)), asset)
        for c in compilers:
            c.attrib.pop(attr, None)
        compilers[0].set(attr, str(folder / given) if given else str(folder))
    for c in compilers:
        c.attrib.pop("assetdir", None)
    return ET.tostring(flat, encoding="unicode")


@contextmanager
def parser_file(path: str | Path, model: tuple[ET.Element, int] | None = None) -> Iterator[str]:
    """A path Pinocchio's MJCF parser reads the model ``path`` from: the file itself, or,
    where it includes others, one flattened file (:func:`flattened_text`) in a private
    temporary folder removed after. ``model``: :func:`read_model`'s answer, if read."""
    import tempfile  # not at start-up (tests/test_startup.py)

    root, included = read_model(path) if model is None else model
    if not included:
        yield str(Path(path).resolve())
        return
    with tempfile.TemporaryDirectory(prefix="payload-mjcf-") as tmp:
        flat = Path(tmp) / Path(path).name
        flat.write_text(flattened_text(root, path), encoding="utf-8")
        yield str(flat)


def description_bytes(path: str | Path) -> bytes:
    """The bytes that describe the model ``path``: the file's own, or for an MJCF model
    that includes others the flattened model (what a map hashes and sends its workers)."""
    data = Path(path).read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return data
    if not is_mjcf_text(text) or "<include" not in text:
        return data
    root, included = read_model(path)
    return flattened_text(root, path).encode("utf-8") if included else data


class Defaults:
    """MJCF's default classes: the attributes an element of a tag gets from its class."""

    def __init__(self, root: ET.Element, source: str) -> None:
        self.source = source
        self.classes: dict[str, dict[str, dict[str, str]]] = {}
        for top in root.findall("default"):
            self._collect(top, "main", {})

    def _collect(self, node: ET.Element, name: str, inherited: dict) -> None:
        here = {tag: dict(attrs) for tag, attrs in inherited.items()}
        for child in node:
            if child.tag == "default":
                continue
            tag = "actuator" if child.tag in ACTUATORS else child.tag
            here.setdefault(tag, {}).update(child.attrib)
        self.classes[node.get("class", name)] = here
        for child in node.findall("default"):
            self._collect(child, child.get("class", ""), here)

    def resolve(self, element: ET.Element, childclass: str | None = None) -> dict[str, str]:
        """The element's attributes over its class's defaults (``class``, else the
        enclosing ``childclass``, else ``main``)."""
        tag = "actuator" if element.tag in ACTUATORS else element.tag
        name = element.get("class") or childclass or "main"
        if name not in self.classes and name != "main":
            known = ", ".join(sorted(self.classes)) or "none"
            raise MJCFError(
                self.source, f"<{element.tag} name={element.get('name', '')!r}> is of class "
                f"{name!r}, which no <default> defines (classes: {known})"
            )  # fmt: skip
        out = dict(self.classes.get(name, {}).get(tag, {}))
        out.update(element.attrib)
        return out


def _numbers(text: str | None, what: str, source: str) -> list[float]:
    try:
        values = [float(x) for x in (text or "").split()]
    except ValueError:
        raise MJCFError(source, f"{what} {text!r} is not a list of numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise MJCFError(source, f"{what} {text!r} is not finite")
    return values


def _limited(value: str | None, given: bool) -> bool:
    """MJCF's ``ctrllimited``/``forcelimited``: true, false, or auto (limited if a range is
    given: MuJoCo's default since 2.3)."""
    return given if value in (None, "auto") else value == "true"


@dataclass(frozen=True)
class Actuation:
    """The joints' effort limits from the actuators (joint: N m or N), and how each was had."""

    limits: Mapping[str, float]
    how: Mapping[str, str]


def _bodies(node: ET.Element, childclass: str | None):
    for body in node.findall("body"):
        cls = body.get("childclass", childclass)
        yield body, cls
        yield from _bodies(body, cls)


def check_supported(root: ET.Element, source: str) -> None:
    """Refuse, by name, what the toolkit does not model (the module docstring's list)."""
    if root.find(".//include") is not None:  # read_model follows them
        name = root.find(".//include").get("file")  # type: ignore[union-attr]
        raise MJCFError(source, f"<include file={name!r}> not followed (robot.mjcf.read_model)")
    for tendon in root.iter("tendon"):
        for child in tendon:
            raise MJCFError(
                source, f"tendon {child.get('name', child.tag)!r} couples joints: the toolkit "
                "models joints driven one by one (remove the tendon, or its joints)"
            )  # fmt: skip
    for equality in root.iter("equality"):
        for child in equality:
            raise MJCFError(
                source, f"equality constraint <{child.tag}> {child.get('name', '')!r}: "
                "constraints between bodies or joints are not modelled"
            )  # fmt: skip
    defaults = Defaults(root, source)
    world = root.find("worldbody")
    if world is None:
        raise MJCFError(source, "it has no <worldbody>")
    for body, cls in _bodies(world, None):
        name = body.get("name", "(unnamed)")
        if body.find("freejoint") is not None:
            raise MJCFError(source, f"body {name!r} has a free joint: a floating body is not "
                                    "an arm's link (fix the base)")  # fmt: skip
        joints = body.findall("joint")
        for joint in joints:
            kind = defaults.resolve(joint, cls).get("type", "hinge")
            if kind not in ("hinge", "slide"):
                raise MJCFError(
                    source, f"joint {joint.get('name', '(unnamed)')!r} of body {name!r} is a "
                    f"{kind} joint: only hinge and slide joints are modelled"
                )  # fmt: skip
        if len(joints) > 1:
            names = ", ".join(repr(j.get("name", "(unnamed)")) for j in joints)
            raise MJCFError(
                source, f"body {name!r} has {len(joints)} joints ({names}): give each joint "
                "its own body"
            )  # fmt: skip


def actuation(root: ET.Element, source: str) -> Actuation:
    """The effort limit of each actuated joint (module docstring)."""
    defaults = Defaults(root, source)
    limits: dict[str, float] = {}
    how: dict[str, str] = {}
    for block in root.findall("actuator"):
        for element in block:
            if element.tag not in ACTUATORS:
                continue
            a = defaults.resolve(element)
            name = a.get("name") or f"<{element.tag}> #{len(how) + 1}"
            joint = a.get("joint") or a.get("jointinparent")
            if joint is None:
                target = next((k for k in ("tendon", "site", "body", "cranksite") if k in a), "?")
                raise MJCFError(
                    source, f"actuator {name!r} drives a {target} ({a.get(target)!r}): only "
                    "actuators on joints are modelled"
                )  # fmt: skip
            gear = (_numbers(a.get("gear"), f"gear of actuator {name!r}", source) or [1.0])[0]
            low, high = -math.inf, math.inf
            linear = element.tag == "motor" or (
                element.tag == "general" and a.get("biastype", "none") == "none"
            )
            ctrl = _numbers(a.get("ctrlrange"), f"ctrlrange of actuator {name!r}", source)
            if linear and _limited(a.get("ctrllimited"), len(ctrl) == 2 and ctrl != [0.0, 0.0]):
                gain = 1.0
                if element.tag == "general":
                    gains = _numbers(a.get("gainprm"), f"gainprm of actuator {name!r}", source)
                    gain = gains[0] if gains else 1.0
                ends = sorted((gear * gain * ctrl[0], gear * gain * ctrl[1]))
                low, high = ends
                what = f"{element.tag} {name!r}: gear {gear:g} x ctrlrange "
                what += f"[{ctrl[0]:g}, {ctrl[1]:g}]"
            else:
                what = f"{element.tag} {name!r}"
            force = _numbers(a.get("forcerange"), f"forcerange of actuator {name!r}", source)
            if _limited(a.get("forcelimited"), len(force) == 2 and force != [0.0, 0.0]):
                low, high = max(low, force[0]), min(high, force[1])
                what += f", forcerange [{force[0]:g}, {force[1]:g}]"
            if not (math.isfinite(low) and math.isfinite(high)):
                raise MJCFError(
                    source, f"actuator {name!r} on joint {joint!r} has no force bound (a "
                    f"{element.tag} actuator's force follows the state): give it a forcerange, "
                    "or the joint's --effort-limit"
                )  # fmt: skip
            capacity = min(-low, high)
            if not capacity > 0.0:
                raise MJCFError(
                    source, f"actuator {name!r} on joint {joint!r} pushes one way only (force "
                    f"range [{low:g}, {high:g}]); the toolkit's motor limit is symmetric"
                )  # fmt: skip
            limits[joint] = limits.get(joint, 0.0) + capacity
            how[joint] = f"{how[joint]} + {what}" if joint in how else what
    return Actuation(limits, how)


def check_inertias(model, source: str) -> None:
    """Each moving body's mass and inertia physical: finite, mass >= 0, the principal
    moments >= 0 and meeting the triangle inequality (as a URDF's are checked)."""
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        mass, tensor = float(inertia.mass), np.asarray(inertia.inertia, dtype=float)
        if not (math.isfinite(mass) and mass >= 0.0 and np.all(np.isfinite(tensor))):
            raise MJCFError(source, f"the body of joint {model.names[j]!r} has mass {mass:g} "
                                    "and a non-finite or negative inertia")  # fmt: skip
        moments = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))
        scale = max(1e-12, float(np.max(np.abs(moments))))
        a, b, c = moments
        if a < -1e-9 * scale or a + b < c - 1e-9 * scale:
            raise MJCFError(
                source, f"the body of joint {model.names[j]!r} has principal moments "
                f"{a:.6g}, {b:.6g}, {c:.6g} kg m^2, which no rigid body has (each must be "
                "at most the sum of the other two)"
            )  # fmt: skip


def build_model(path: str | Path):
    """The Pinocchio model of the MJCF file ``path`` (checked), its effort limits set from
    the actuators (0, no motor capacity, for a joint none drives: the arm then asks for
    ``effort_limit``), and the actuation."""
    import pinocchio as pin

    source = str(path)
    root, included = read_model(path)
    check_supported(root, source)
    acts = actuation(root, source)
    try:
        with parser_file(path, (root, included)) as file:
            model = pin.buildModelFromMJCF(file)
    except MJCFError:
        raise
    except Exception as exc:  # the C++ parser's failures arrive as several Python types
        first = str(exc).strip().splitlines()
        raise MJCFError(source, f"Pinocchio's parser says {first[-1] if first else exc}") from None
    names = [model.names[j] for j in range(1, model.njoints)]
    for joint in acts.limits:
        if joint not in names:
            raise MJCFError(source, f"an actuator drives joint {joint!r}, which the model does "
                                    f"not have (joints: {', '.join(names)})")  # fmt: skip
    effort = np.zeros(model.nv)
    for j in range(1, model.njoints):
        if model.names[j] in acts.limits:
            effort[model.joints[j].idx_v] = acts.limits[model.names[j]]
    model.effortLimit = effort
    check_inertias(model, source)
    return model, acts
