"""The workspace map: the capacity of the move from the task's start to each goal of a grid
of payload-frame positions, on a plane (two axes) or in a box (three); each goal's
configuration from inverse kinematics, seeded by the start."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import product

import numpy as np
import pinocchio as pin

from adaptive import native
from robot import Arm
from robot.ik import inverse_kinematics
from robot.reach import outside_pose_reach, outside_reach

from ...config.setup import Setup
from ...exceptions import PayloadError, TaskError
from ...problem.limits import check_within
from ..cells import MapBase
from ..definition import AXES, MapDefinition, parse_shape
from ..registry import MapKind, register
from ..result import MapResult
from .common import base, define_and_run, definition

WORKSPACE_METHODS = ("bisection",)


def plane_axes(setup: Setup) -> str:
    """The plane a planar arm moves in (``xz`` for the paper's arm), else ``xz``."""
    jac = setup.arm.payload_jacobian(setup.task.q0)
    if np.linalg.matrix_rank(jac, 1e-9) >= 3:
        return "xz"
    normal = np.abs(np.linalg.svd(jac)[0][:, -1])
    return "".join(a for a in "xyz" if a != "xyz"[int(np.argmax(normal))])


def reach(setup: Setup) -> tuple[np.ndarray, float]:
    """The first joint's origin (m) and the longest the payload frame can be from it
    (:func:`robot.reach.reach_shell`)."""
    from robot.reach import reach_shell

    centre, _, outer = reach_shell(setup.arm)
    return centre, outer


def define_workspace(
    methods: str | Sequence[str] = WORKSPACE_METHODS,
    *,
    grid: str | Sequence[int] = "21x21",
    axes: str | None = None,
    center: Sequence[float] | None = None,
    extent: Sequence[Sequence[float]] | None = None,
    elbow: str | None = None,
    orientation: str | None = None,
    **arguments: object,
) -> MapDefinition:
    """A workspace map: the capacity of the move from the task's start to each goal of a
    grid of payload-frame positions.

    Args:
        grid: points per axis, ``"41x41"`` on a plane or ``"11x11x11"`` in a box.
        axes: the plane's (or box's) axes of the world, e.g. ``"xz"``; default the plane a
            planar arm moves in (``xz`` for the paper's), else ``xz`` (``xyz`` for a box).
        center: a point of the plane (m); default the start's payload position.
        extent: (low, high) per axis, m; default the base ± the arm's reach.
        elbow: ``"up"`` (second joint > 0) or ``"down"``, for a 2-joint arm; default the
            start's branch.
        orientation: ``"kept"`` (the start's orientation of the payload frame, the default
            with 6 joints or more) or ``"free"`` (position only, the default below 6).
        arguments: the arm and task, as :func:`payload.config.setup.from_options` takes them.
    """
    args, setup, text = base(arguments)
    shape = parse_shape(grid) if isinstance(grid, str) else [int(n) for n in grid]
    if len(shape) not in (2, 3) or any(not 1 <= n <= 1000 for n in shape):
        raise PayloadError(f"grid must be two or three counts from 1 to 1000, got {grid!r}")
    if axes is None:
        axes = plane_axes(setup) if len(shape) == 2 else "xyz"
    if len(axes) != len(shape) or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
        raise PayloadError(
            f"axes must be {len(shape)} distinct letters of x, y, z for a {len(shape)}-axis grid, "
            f"got {axes!r}"
        )
    start_position = setup.arm.payload_position(setup.task.q0)
    point = start_position if center is None else np.asarray(center, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise PayloadError(f"center must be x,y,z in m, got {center!r}")
    if extent is None:
        origin, radius = reach(setup)
        extent = [[origin[AXES[a]] - 1.05 * radius, origin[AXES[a]] + 1.05 * radius] for a in axes]
    extent = _extent(extent, axes)
    if elbow not in (None, "up", "down"):
        raise PayloadError(f"elbow must be 'up' or 'down', got {elbow!r}")
    if elbow is not None and setup.arm.nv != 2:
        raise PayloadError(f"elbow is for a 2-joint arm; {setup.arm.name} has {setup.arm.nv}")
    if orientation is None:
        orientation = "kept" if setup.arm.nv >= 6 else "free"
    if orientation not in ("kept", "free"):
        raise PayloadError(f"orientation must be 'kept' or 'free', got {orientation!r}")
    spec = {
        "axes": axes,
        "shape": shape,
        "extent": extent,
        "center": point.tolist(),
        "start_position": start_position.tolist(),
        "elbow": elbow,
        "orientation": orientation,
    }
    return definition("workspace", args, methods, spec, setup, text)


def _extent(extent: object, axes: str) -> list[list[float]]:
    """``extent`` as [[low, high] per axis] in m, checked: a :class:`PayloadError` naming
    the axis whose range is not two finite numbers, low <= high."""
    try:
        rows = [[float(x) for x in row] for row in extent]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        rows = None
    if rows is None or len(rows) != len(axes):
        raise PayloadError(
            f"extent must be one (low, high) in m per axis of {axes!r}, got {extent!r}"
        )
    for axis, row in zip(axes, rows, strict=True):
        if len(row) != 2 or not np.all(np.isfinite(row)) or row[0] > row[1]:
            raise PayloadError(
                f"extent along {axis} must be (low, high) in m, two finite numbers with low <= "
                f"high, got {row!r}"
            )
    return rows


def workspace_map(methods: str | Sequence[str] = WORKSPACE_METHODS, **kwargs: object) -> MapResult:
    """Define (:func:`define_workspace`) and run a workspace map; ``store``, ``scheduler``,
    ``workers``, ``batch``, ``progress`` go to :func:`~payload.maps.execute.run_map`."""
    return define_and_run(define_workspace, methods, **kwargs)


def _points(grid: dict) -> list[dict]:
    extent, shape = grid["extent"], grid["shape"]
    axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(extent, shape, strict=True)]
    out = []
    for values in product(*axes):
        target = list(grid["center"])
        for name, value in zip(grid["axes"], values, strict=True):
            target[AXES[name]] = float(value)
        out.append({"target": target})
    return out


def goal_configuration(
    definition: MapDefinition, arm: Arm, target: list[float]
) -> tuple[np.ndarray | None, str, str]:
    """The goal configuration of a workspace cell by inverse kinematics: (q, status, why);
    status ``ok``, ``unreachable`` or ``outside_limits``."""
    grid = definition.grid
    q0 = np.asarray(definition.start[0], dtype=float)
    seed = q0.copy()
    elbow = grid.get("elbow")
    if elbow is not None:  # the 2-joint arm's branch: the sign of its second joint
        seed[1] = abs(seed[1]) if elbow == "up" else -abs(seed[1])
        if seed[1] == 0.0:
            seed[1] = 0.5 if elbow == "up" else -0.5
    orientation = None
    if grid.get("orientation") == "kept":
        model = arm.model
        data = model.createData()
        pin.forwardKinematics(model, data, q0)
        orientation = pin.updateFramePlacement(model, data, arm.payload_frame_id).rotation
    beyond = outside_reach(arm, np.asarray(target, dtype=float))
    if not beyond and orientation is not None:
        beyond = outside_pose_reach(arm, np.asarray(target, dtype=float), orientation)
    if beyond:  # no inverse kinematics for a goal outside the chain's shell
        return None, "unreachable", beyond
    ik = inverse_kinematics(arm, target, seed, orientation, attempt=native.ik_attempt(arm))
    if not ik.success:
        what = "position and orientation" if orientation is not None else "position"
        why = f"no configuration reaches this {what} (IK error {ik.error:.2e})"
        return None, "unreachable", why
    if elbow is not None and (np.sin(ik.q[1]) > 0) != (elbow == "up"):
        other = "down" if elbow == "up" else "up"
        return None, "unreachable", f"reachable only with the elbow {other}"
    if definition.arguments.get("limits", True):
        try:
            check_within(arm, ik.q, "qf")
        except TaskError as exc:
            return ik.q, "outside_limits", str(exc)
    return ik.q, "ok", ""


def _vary(base: MapBase, cell: dict, record: dict) -> Setup | None:
    """The base problem to the goal's configuration by inverse kinematics; a goal it cannot
    reach (or only outside the joints' ranges) is decided here."""
    definition = base.definition
    record["q0"], record["duration"] = list(definition.start[0]), definition.start[2]
    q, status, why = goal_configuration(definition, base.arm, cell["target"])
    if q is not None:
        record["qf"] = q.tolist()
    if status != "ok":
        record.update(status=status, binding_reason=why)
        return None
    return base.moved(qf=q.tolist())


def _from_cli(values: dict) -> dict:
    extent = values.get("extent")
    if extent is not None:
        if len(extent) % 2:
            raise PayloadError(f"--extent takes lo,hi per axis, got {len(extent)} values")
        values = {**values, "extent": [extent[k : k + 2] for k in range(0, len(extent), 2)]}
    return {k: v for k, v in values.items() if v is not None}


def _figure(result: MapResult):
    if len(result.definition.grid["axes"]) != 2:
        return None
    from ..figures import plot_workspace

    return plot_workspace(result)


OPTIONS = (
    ("--grid", {"default": "21x21", "help": "points per axis, 41x41 (a plane) or 11x11x11 "
                "(a box); default 21x21"}),
    ("--axes", {"type": "name", "help": "the plane's world axes, e.g. xz (default the plane a "
                "planar arm moves in, else xz)"}),
    ("--center", {"type": "floats", "help": "a point x,y,z of the plane, m (default the "
                  "start's payload position)"}),
    ("--extent", {"type": "floats", "help": "lo,hi per axis, m (default the base +- the arm's "
                  "reach)"}),
    ("--elbow", {"choices": ["up", "down"], "help": "2-joint arm: the IK branch, the second "
                 "joint's sign (default the start's)"}),
    ("--orientation", {"choices": ["kept", "free"], "help": "keep the start's orientation of "
                       "the payload frame (the default with 6 joints or more) or the position "
                       "only"}),
)  # fmt: skip

register(MapKind(
    "workspace", "capacity from the start to each goal of a grid of payload positions",
    define_workspace, _points, lambda grid: int(np.prod(grid["shape"])),
    default_methods=WORKSPACE_METHODS, vary=_vary, options=OPTIONS, from_cli=_from_cli,
    figure=_figure, row=lambda grid: int(grid["shape"][-1]),
))  # fmt: skip
