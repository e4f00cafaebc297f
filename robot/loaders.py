"""Loading an arm: a URDF file (checked, repaired where asked, joints locked, a payload frame
added) or an example-robot-data robot by name (its gripper locked), into a :class:`robot.Arm`.

:func:`load_urdf` and :func:`load_example_robot_data` are what :meth:`robot.Arm.from_urdf` and
:meth:`robot.Arm.from_example_robot_data` run; their keyword options are
:class:`URDFOptions`' fields, checked when made.
"""

from __future__ import annotations

import functools
import math
import os
import warnings as _warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import pinocchio as pin

from .checks import known
from .consistency import compare_model
from .exceptions import (
    FrameNotFound,
    ModelError,
    ModelWarning,
    RobotNotFound,
    URDFNotFound,
    URDFParseError,
)
from .frames import frame_id, moving_frames
from .mjcf import build_model, is_mjcf_text
from .payloads import Payload
from .provenance import Provenance
from .urdf_edit import continuous_as_revolute, distinct_link_names, gripper_joints
from .validate import check_urdf
from .xacro_files import expand_xacro, is_xacro, parse_packages

_BUNDLED = "two_link_payload.urdf"


@dataclass(frozen=True)
class URDFOptions:
    """How a URDF is loaded.

    ``attach_to``: if given, a frame named as the payload frame is added to the model
    (``pinocchio.Model.addFrame``), fixed to this link at ``offset`` (m, in the link's
    frame): a massless payload point needs no URDF edit
    (:func:`robot.urdf_edit.attach_payload_link` writes one, with yourdfpy).
    ``package_dirs``: where ``package://`` meshes are looked for (viewer only), and, for a
    xacro file, where ``$(find PKG)`` looks: folders holding packages, or ``PKG=PATH`` for one
    package's own folder (:mod:`robot.xacro_files`).
    ``xacro_args``: a ``.xacro`` file's arguments, ``NAME:=VALUE`` strings or a mapping
    (``["ur_type:=ur5e"]``); the file is expanded by the PyPI ``xacro`` package and its URDF
    checked as any URDF's.
    ``lock``: joints held fixed at the given positions (rad or m), e.g. a gripper's fingers:
    ``{"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}``; the arm is Pinocchio's
    reduced model without them.
    ``mount``: the base's orientation in the world: ``"floor"`` (default), ``"wall"`` (the
    base's z along the world's +x), ``"ceiling"``, (roll, pitch, yaw) in rad, or a rotation
    matrix; gravity is rotated into the base frame.
    ``label``: the name to show for the arm (default the URDF's robot name).
    ``payload``: the payload's shape (:class:`robot.payloads.Payload`; default a point mass
    at the payload frame's origin); every payload argument of the dynamics is then the mass
    of that shape, kg.
    ``strict``: refuse what is otherwise loaded with a warning (:mod:`robot.validate`): a
    massless moving link with an inertia tensor, an inertia tensor that breaks the triangle
    inequality by CAD rounding, ``lower > upper``; every link checked.
    ``repair_inertia``: balance inertia tensors that break the triangle inequalities
    (MuJoCo's ``balanceinertia``: the principal moments set to their mean).
    ``tip``: for a tree (Baxter, Tiago, Talos: several chains), the frame whose chain from
    the base moves; every other joint is locked at its neutral position (0, or the nearest
    end of its range) unless ``lock`` holds it elsewhere. The payload frame defaults to it.
    """

    attach_to: str | None = None
    offset: Sequence[float] = (0.0, 0.0, 0.0)
    package_dirs: Sequence[str] = ()
    lock: Mapping[str, float] | None = None
    mount: object = None
    label: str = ""
    payload: Payload | None = None
    strict: bool = False
    repair_inertia: bool = False
    tip: str | None = None
    xacro_args: object = None
    locked: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.lock is not None and not isinstance(self.lock, Mapping):
            raise ModelError(f"lock must map joint names to positions, got {self.lock!r}")
        dirs = self.package_dirs
        if isinstance(dirs, str) or not all(isinstance(d, str) for d in dirs):
            raise ModelError(f"package_dirs must be a list of folders, got {dirs!r}")
        object.__setattr__(self, "locked", dict(self.lock or {}))

    @classmethod
    def of(cls, options: Mapping[str, object]) -> URDFOptions:
        """The options from keywords; an unknown one is a :class:`ModelError` naming them."""
        known("from_urdf()", options, [f.name for f in fields(cls) if f.init], ModelError)
        return cls(**options)  # type: ignore[arg-type]


def load_urdf(cls, path, payload_frame=None, gravity=9.81, effort_limit=None, **options):
    """An arm of class ``cls`` (:class:`robot.Arm`) from the URDF file ``path``.

    ``payload_frame``: the frame whose origin carries the payload (any frame of the model: a
    link, a fixed joint's child such as ``tool0``); default the tip of the chain
    (:func:`robot.frames.tip_frame`). ``gravity``: its magnitude along -z of the world,
    m/s^2, or a gravity vector in the base frame (3 numbers). ``effort_limit``: the motor
    capacity per joint (N m or N), a scalar or one value per joint; overrides the URDF's
    ``effort`` limits (needed when they are 0). ``options``: :class:`URDFOptions`' fields.

    What was repaired or let through is said once as a :class:`robot.ModelWarning` each and
    kept in :attr:`robot.Arm.warnings`. Continuous joints become revolute joints without
    position limits (one angle each); a link that has a joint's name is renamed
    ``<name>_link`` (:func:`robot.urdf_edit.distinct_link_names`).
    """
    if payload_frame is not None and (not isinstance(payload_frame, str) or not payload_frame):
        raise ModelError(
            f"payload_frame must be the name of a frame (e.g. 'tool0'), got {payload_frame!r}"
        )
    opts = URDFOptions.of(options)
    if opts.attach_to is not None and payload_frame is None:
        payload_frame = "payload"
    if opts.tip is not None and payload_frame is None:
        payload_frame = opts.tip
    if not isinstance(path, str | Path):
        raise URDFNotFound(repr(path))
    locked = opts.locked
    expansion = None
    dirs = list(opts.package_dirs)
    if not is_xacro(path) and _is_mjcf_file(path):
        return load_mjcf(cls, path, payload_frame, gravity, effort_limit, **options)
    if is_xacro(path):
        named, dirs = parse_packages(dirs)
        expansion = expand_xacro(path, opts.xacro_args, named, dirs)
        text = _read_urdf(path, expansion.text)
        dirs += [str(Path(f).parent) for k, f in expansion.packages.items() if Path(f).name == k]
    elif opts.xacro_args:
        raise ModelError(f"xacro arguments are for a .xacro file; {path} is not one")
    else:
        text = _read_urdf(path)
    inspection = check_urdf(
        text, str(path), locked=set(locked), strict=opts.strict,
        repair_inertia=opts.repair_inertia,
    )  # fmt: skip
    text, continuous = continuous_as_revolute(distinct_link_names(inspection.text))
    from .parser_output import build_model_from_xml

    model = build_model_from_xml(text, str(path))
    compare_model(model, inspection.tree, str(path))
    for note in inspection.warnings:
        _warnings.warn(note, ModelWarning, stacklevel=3)
    if opts.tip is not None:
        locked = {**_off_the_chain(model, opts.tip, str(path)), **locked}
        if payload_frame == opts.tip and not model.existFrame(payload_frame):
            payload_frame = f"{opts.tip}_link"
    if locked:
        model = _reduced(model, locked, str(path))
    if opts.attach_to is not None:
        _add_payload_frame(model, payload_frame, opts.attach_to, opts.offset)
    about = Provenance(
        source=str(path), urdf_xml=text,
        package_dirs=tuple(dirs) or (str(Path(path).resolve().parent),),
        label=opts.label, locked=locked,
        unbounded=tuple(n for n in (*continuous, *inspection.unbounded) if n not in locked),
        warnings=tuple(inspection.warnings), tip=opts.tip or "",
        xacro_args=dict(expansion.args) if expansion is not None else None,
    )  # fmt: skip
    return cls(
        model, payload_frame, gravity=gravity, effort_limit=effort_limit, mount=opts.mount,
        payload=opts.payload, provenance=about,
    )  # fmt: skip


def _is_mjcf_file(path: str | Path) -> bool:
    """True for a regular file whose root element is ``<mujoco>`` (its first 4 kB read; a
    FIFO or device is never opened here)."""
    if not Path(path).is_file():
        return False
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    return is_mjcf_text(head)


def load_mjcf(cls, path, payload_frame=None, gravity=9.81, effort_limit=None, **options):
    """An arm of class ``cls`` from the MJCF file ``path`` (:mod:`robot.mjcf`): the effort
    limits from its actuators (``effort_limit`` overrides them), its joints' damping,
    frictionloss and armature as the drives. The other arguments are :func:`load_urdf`'s
    (``strict`` and ``repair_inertia`` are for URDF text and do nothing here)."""
    if payload_frame is not None and (not isinstance(payload_frame, str) or not payload_frame):
        raise ModelError(
            f"payload_frame must be the name of a frame (a site or a body), got {payload_frame!r}"
        )
    opts = URDFOptions.of(options)
    if opts.xacro_args:
        raise ModelError(f"xacro arguments are for a .xacro file; {path} is MJCF")
    if not isinstance(path, str | Path):
        raise URDFNotFound(repr(path), "MJCF")
    if not Path(path).is_file():
        raise URDFNotFound(str(path), "MJCF")
    if opts.attach_to is not None and payload_frame is None:
        payload_frame = "payload"
    if opts.tip is not None and payload_frame is None:
        payload_frame = opts.tip
    model, acts = build_model(path)
    locked = opts.locked
    if opts.tip is not None:
        locked = {**_off_the_chain(model, opts.tip, str(path)), **locked}
    if locked:
        model = _reduced(model, locked, str(path))
    if opts.attach_to is not None:
        _add_payload_frame(model, payload_frame, opts.attach_to, opts.offset)
    unbounded = tuple(
        model.names[j] for j in range(1, model.njoints)
        if not np.all(np.isfinite(model.upperPositionLimit[model.joints[j].idx_q]))
        or model.upperPositionLimit[model.joints[j].idx_q] >= 1e10
    )  # fmt: skip
    about = Provenance(
        source=str(path), urdf_xml=None, package_dirs=(str(Path(path).resolve().parent),),
        label=opts.label or model.name, locked=locked, unbounded=unbounded, tip=opts.tip or "",
        actuators=dict(acts.how),
    )  # fmt: skip
    return cls(
        model, payload_frame, gravity=gravity, effort_limit=effort_limit, mount=opts.mount,
        payload=opts.payload, provenance=about,
    )  # fmt: skip


def load_example_robot_data(
    cls, name, payload_frame=None, gravity=9.81, effort_limit=None, *, unlock=(), **kwargs
):
    """An arm of example-robot-data by name (e.g. ``"ur5"``; payload at ``tool0``).

    The model is built with a fixed base from the robot's URDF. A gripper's joints (named
    ``finger``, ``gripper`` or ``jaw``, and mimic joints) are locked
    (:func:`robot.urdf_edit.gripper_joints`; the arm's :attr:`~robot.Arm.locked` says which);
    ``lock`` adds joints to those (or holds them at other values) and ``unlock`` names
    automatic ones to leave free. Other keyword arguments are :class:`URDFOptions`' fields.
    """
    if not isinstance(name, str):
        raise RobotNotFound(repr(name), [])
    urdf, model_path = _example_robot_data_paths(name)
    dirs = list(kwargs.pop("package_dirs", None) or ())  # type: ignore[call-overload]
    automatic = gripper_joints(_read_urdf(urdf))
    if isinstance(unlock, str) or not all(isinstance(u, str) for u in unlock):
        raise ModelError(f"unlock must be a list of joint names, got {unlock!r}")
    for joint in unlock:
        if joint not in automatic:
            raise ModelError(
                f"cannot unlock {joint!r}: {name}'s automatic locks are "
                f"{', '.join(automatic) or 'none'}"
            )
    given = kwargs.get("lock")
    if given is not None and not isinstance(given, Mapping):
        raise ModelError(f"lock must map joint names to positions, got {given!r}")
    kept = {k: v for k, v in automatic.items() if k not in set(unlock)}
    kwargs["lock"] = {**kept, **dict(given or {})}
    kwargs.setdefault("label", name)
    arm = load_urdf(
        cls, urdf, payload_frame, gravity, effort_limit,
        package_dirs=dirs or [str(model_path.parent.parent)], **kwargs,
    )  # fmt: skip
    if loads_another_model(name, urdf):
        note = (
            f"example-robot-data's {name!r} loads {Path(urdf).name}, a model named for "
            "another robot (upstream's choice): the numbers are that model's"
        )
        _warnings.warn(note, ModelWarning, stacklevel=3)
        arm._warnings = (*arm._warnings, note)
    return arm


def bundled_urdf_path() -> Path:
    """Path of the paper's arm, ``urdf/two_link_payload.urdf`` (in the wheel: ``robot/urdf``)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "urdf" / _BUNDLED, here.parent / "urdf" / _BUNDLED):
        if candidate.is_file():
            return candidate
    raise URDFNotFound(str(here / "urdf" / _BUNDLED))


def _read_urdf(path: str | Path, text: str | None = None) -> str:
    """The URDF text of the file ``path`` (or ``text``, its expansion), with a <robot> root."""
    p = Path(path)
    if text is None and not p.is_file():
        raise URDFNotFound(str(path))
    if text is None:
        text = p.read_text(encoding="utf-8", errors="replace")
    text = text.lstrip("\ufeff \t\r\n")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFParseError(str(path), f"not well-formed XML ({exc})") from exc
    if root.tag != "robot":
        raise URDFParseError(str(path), f"root element is <{root.tag}>, expected <robot>")
    return text


def _off_the_chain(model: pin.Model, tip: str, source: str) -> dict[str, float]:
    """The joints off the chain from the base to the frame ``tip``, each at its neutral
    position (0 clipped into its range)."""
    if isinstance(tip, str) and not model.existFrame(tip) and model.existFrame(f"{tip}_link"):
        tip = f"{tip}_link"  # a link named as a joint is renamed (distinct_link_names)
    if not isinstance(tip, str) or not model.existFrame(tip):
        names = moving_frames(model)
        raise ModelError(
            f"tip {tip!r} is not a frame of {source} (frames on moving links: "
            f"{', '.join(names[:12])}{', ...' if len(names) > 12 else ''})"
        )
    chain, j = set(), int(model.frames[model.getFrameId(tip)].parentJoint)
    while j > 0:
        chain.add(j)
        j = int(model.parents[j])
    out = {}
    for j in range(1, model.njoints):
        if j in chain or model.joints[j].nq == 0:
            continue
        k = model.joints[j].idx_q
        low, high = model.lowerPositionLimit[k], model.upperPositionLimit[k]
        out[model.names[j]] = float(min(max(0.0, low), high)) if low <= high else 0.0
    return out


def _reduced(model: pin.Model, lock: Mapping[str, float], source: str) -> pin.Model:
    """Pinocchio's reduced model with the joints of ``lock`` held at their values."""
    names = [model.names[j] for j in range(1, model.njoints)]
    q_ref = pin.neutral(model)
    ids = []
    for name, value in lock.items():
        if name not in names:
            raise FrameNotFound(name, names, kind="joint")
        j = model.getJointId(name)
        joint = model.joints[j]
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ModelError(f"lock value of {name!r} must be a number, got {value!r}") from None
        lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
        if joint.nq != 1 or not math.isfinite(x) or not lo <= x <= hi:
            raise ModelError(
                f"cannot lock joint {name!r} of {source} at {value!r}: the value must be within "
                f"its limits [{lo:g}, {hi:g}]"
            )
        q_ref[joint.idx_q] = x
        ids.append(j)
    try:
        return pin.buildReducedModel(model, sorted(ids), q_ref)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(
            f"cannot lock {', '.join(lock)} of {source}: Pinocchio says {str(exc).strip()} "
            "(pass lock={} to keep every joint)"
        ) from exc


@functools.lru_cache(maxsize=64)
def _example_robot_data_paths(name: str) -> tuple[Path, Path]:
    """The URDF and the model folder that example-robot-data's loader reports for ``name``.

    A loader that keeps ``RobotLoader``'s own constructor builds its paths from its class
    attributes exactly as that constructor does, without building the robot (which loads
    every mesh: 0.5-1.7 s, z1 the slowest); one with a constructor of its own is built once.
    Cached per name."""
    from example_robot_data import robots_loader as rl

    if name not in rl.ROBOTS:
        raise RobotNotFound(name, sorted(rl.ROBOTS))
    loader = rl.ROBOTS[name]
    if loader.__init__ is rl.RobotLoader.__init__:
        if not loader.urdf_filename:
            raise ModelError(f"example-robot-data's {name!r} has no URDF (only SDF)")
        relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
        try:
            model_path = loader.model_path or rl.getModelPath(relative)
        except OSError as exc:
            raise ModelError(f"example-robot-data cannot load {name!r}: {exc}") from exc
        return Path(model_path, relative), Path(model_path)
    try:
        loaded = loader()
    except Exception as exc:  # the loader's own failures (missing files, SDF-only robots)
        raise ModelError(f"example-robot-data cannot load {name!r}: {exc}") from exc
    if not getattr(loaded, "df_path", None) or not str(loaded.df_path).endswith(".urdf"):
        raise ModelError(f"example-robot-data's {name!r} has no URDF (only SDF)")
    return Path(loaded.df_path), Path(loaded.model_path)


def loads_another_model(name: str, urdf: str | Path) -> bool:
    """True when example-robot-data's robot ``name`` loads a URDF named for another robot
    (its ``ur3`` loads ``ur5_robot.urdf``, upstream's choice): the family and size in the
    name's first word are not in the file's name."""
    return name.split("_")[0].lower() not in Path(urdf).name.lower()


def _add_payload_frame(model: pin.Model, name: str, link: str, offset: Sequence[float]) -> None:
    """Add frame ``name`` fixed to ``link`` at ``offset`` (m, in the link's frame)."""
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    if link not in links:
        raise FrameNotFound(link, links, kind="link")
    if model.existFrame(name):
        raise ModelError(f"the model already has a frame named {name!r}; choose another name")
    xyz = np.asarray(offset, dtype=float)
    if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
        raise ModelError(f"offset must be 3 finite numbers (m), got {offset!r}")
    parent = frame_id(model, link)
    body = model.frames[parent]
    placement = body.placement * pin.SE3(np.eye(3), xyz)
    model.addFrame(pin.Frame(name, body.parentJoint, parent, placement, pin.FrameType.OP_FRAME))
