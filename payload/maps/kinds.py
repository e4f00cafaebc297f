"""The four kinds of map, defined from an arm and a task as :func:`payload.setup.from_options` takes
them, and run (:func:`payload.maps.execute.run_map`).

With no arm and no task the paper's arm on Fig. 5's scenario is mapped (its start, its T).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..exceptions import PayloadError
from ..methods.registry import METHODS, get_method
from ..scenarios import DEFAULT_SCENARIO, Scenario, get_scenario
from ..setup import Setup, from_options
from .definition import AXES, MapDefinition, parse_range, parse_shape
from .execute import run_map
from .motors import MAX_SCALE, SCALE_TOLERANCE
from .result import MapResult

WORKSPACE_METHODS = ("bisection",)
DURATION_METHODS = ("bisection", "trajectory", "path", "optimal")
MOTOR_METHODS = ("trajectory", "bisection")
RUN_OPTIONS = ("store", "scheduler", "workers", "batch", "progress")


def base(arguments: dict) -> tuple[dict, Setup, str | None]:
    """The map's base setup from :func:`payload.setup.from_options`' keyword arguments (checked
    here, before any cluster starts), the arguments as JSON values, and the URDF's text."""
    args = {k: v for k, v in arguments.items() if v is not None}
    scenario = args.pop("scenario", None)
    if isinstance(scenario, Scenario):
        scenario = scenario.name
    if scenario is None and not {"urdf", "mjcf", "robot"} & set(args):
        scenario = DEFAULT_SCENARIO
    if "payload_shape" in args and not isinstance(args["payload_shape"], str):
        raise PayloadError("payload_shape must be given as text for a map (e.g. 'box:0.1x0.1x0.1')")
    if "progress" in args:
        raise PayloadError("progress is an option of the map's run, not of its cells")
    if "trajectory" in args:
        raise PayloadError("a map varies the move from q0 to qf; a trajectory file fixes it "
                           "(its capacity: max-payload --trajectory FILE)")  # fmt: skip
    setup = from_options(get_scenario(scenario) if scenario else None, **args)
    text = None
    if "urdf" in args:
        args["urdf"] = str(Path(args["urdf"]).resolve())
        text = Path(args["urdf"]).read_bytes()  # its bytes: hashed and sent as they are
    if "mjcf" in args:  # read where the cells run (the same machine's file)
        args["mjcf"] = str(Path(args["mjcf"]).resolve())
    json_args = {"scenario": scenario, **{k: _plain(v) for k, v in args.items()}}
    return json_args, setup, text


def _plain(value: object) -> object:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def _methods(methods: str | Sequence[str]) -> tuple[str, ...]:
    names = (methods,) if isinstance(methods, str) else tuple(methods)
    if not names:
        raise PayloadError(f"no capacity method '(none given)'; methods: {', '.join(METHODS)}")
    for name in names:
        get_method(name)  # an unknown name is refused there, the methods listed
    if len(set(names)) != len(names):
        raise PayloadError(f"a method is given twice: {', '.join(names)}")
    return names


def _definition(kind, arguments, methods, grid, setup, urdf_text) -> MapDefinition:
    from ..version import version

    arm = setup.arm
    source = urdf_text if urdf_text is not None else (arm.urdf_xml or "").encode()
    task = setup.task
    return MapDefinition(
        kind=kind,
        arguments=arguments,
        methods=_methods(methods),
        grid=grid,
        arm=arm.name,
        source_sha256=hashlib.sha256(source).hexdigest(),
        version=version(),
        start=[task.q0.tolist(), task.qf.tolist(), task.duration],
    )


# ---------------------------------------------------------------------- workspace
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
        arguments: the arm and task, as :func:`payload.setup.from_options` takes them.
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
    extent = [[float(lo), float(hi)] for lo, hi in extent]
    if len(extent) != len(axes) or any(not (np.isfinite(lo) and lo <= hi) for lo, hi in extent):
        raise PayloadError(f"extent must be one (low, high) in m per axis, got {extent!r}")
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
    return _definition("workspace", args, methods, spec, setup, text)


def define_pairs(
    pairs: Sequence[tuple[Sequence[float], Sequence[float]]],
    methods: str | Sequence[str] = WORKSPACE_METHODS,
    **arguments: object,
) -> MapDefinition:
    """A map over given (start, goal) configurations (rad), the task's T for each."""
    args, setup, text = base(arguments)
    n = setup.arm.nv
    try:
        listed = [[[float(x) for x in a], [float(x) for x in b]] for a, b in pairs]
    except (TypeError, ValueError):
        raise PayloadError("pairs must be a list of (q0, qf) configurations") from None
    bad = [k for k, (a, b) in enumerate(listed) if len(a) != n or len(b) != n]
    if not listed or bad:
        raise PayloadError(
            f"pairs must be (q0, qf) of {n} joint positions each; "
            f"pair {bad[0] if bad else 0} is not"
        )
    return _definition("pairs", args, methods, {"pairs": listed}, setup, text)


def define_duration(
    methods: str | Sequence[str] = DURATION_METHODS,
    *,
    durations: str | Sequence[float] | None = None,
    **arguments: object,
) -> MapDefinition:
    """The capacity against the motion time T (s) on the task's path; default T from half
    the task's to 2.5 times it, 21 values."""
    args, setup, text = base(arguments)
    from ..task import DURATION_RANGE

    if durations is None:
        t = setup.task.duration
        values = np.linspace(0.5 * t, 2.5 * t, 21).round(12).tolist()
    elif isinstance(durations, str):
        values = parse_range(durations, "duration", *DURATION_RANGE, "s")
    else:
        values = [float(x) for x in durations]
        bad = [x for x in values if not DURATION_RANGE[0] <= x <= DURATION_RANGE[1]]
        if bad:
            raise PayloadError(f"duration {bad[0]:g} s is outside [0.001, 100] s")
    if not values:
        raise PayloadError("durations must hold at least one motion time")
    return _definition("duration", args, methods, {"durations": values}, setup, text)


def define_motors(
    methods: str | Sequence[str] = MOTOR_METHODS,
    *,
    payloads: str | Sequence[float] = (5.0,),
    scale_tolerance: float = SCALE_TOLERANCE,
    max_scale: float = MAX_SCALE,
    **arguments: object,
) -> MapDefinition:
    """For each payload (kg): the torque per joint it needs and the smallest uniform scale of
    the motor capacity that carries it (:mod:`payload.maps.motors`)."""
    args, setup, text = base(arguments)
    if isinstance(payloads, str):
        values = parse_range(payloads, "payload", 0.0, 1e6, "kg")
    else:
        values = [float(x) for x in np.atleast_1d(payloads)]
        if any(not (np.isfinite(x) and x >= 0) for x in values):
            raise PayloadError(f"payloads must be masses >= 0 kg, got {payloads!r}")
    if not 1e-9 <= scale_tolerance <= 0.5 or not 1.0 <= max_scale <= 1e4:
        raise PayloadError(
            f"scale_tolerance must be in [1e-9, 0.5] and max_scale in [1, 1e4], got "
            f"{scale_tolerance!r} and {max_scale!r}"
        )
    spec = {"payloads": values, "search": {"tolerance": scale_tolerance, "max_scale": max_scale}}
    return _definition("motors", args, methods, spec, setup, text)


# ---------------------------------------------------------------------- define and run
def _run(definition: MapDefinition, options: dict) -> MapResult:
    return run_map(definition, **options)


def _split(kwargs: dict) -> tuple[dict, dict]:
    run_options = {k: kwargs.pop(k) for k in RUN_OPTIONS if k in kwargs}
    return run_options, kwargs


def workspace_map(methods: str | Sequence[str] = WORKSPACE_METHODS, **kwargs: object) -> MapResult:
    """Define (:func:`define_workspace`) and run a workspace map; ``store``, ``scheduler``,
    ``workers``, ``batch``, ``progress`` go to :func:`~payload.maps.execute.run_map`."""
    options, rest = _split(kwargs)
    return _run(define_workspace(methods, **rest), options)


def pairs_map(
    pairs: Sequence, methods: str | Sequence[str] = WORKSPACE_METHODS, **kwargs: object
) -> MapResult:
    """Define (:func:`define_pairs`) and run a map over start/goal pairs."""
    options, rest = _split(kwargs)
    return _run(define_pairs(pairs, methods, **rest), options)


def duration_map(methods: str | Sequence[str] = DURATION_METHODS, **kwargs: object) -> MapResult:
    """Define (:func:`define_duration`) and run the capacity against T."""
    options, rest = _split(kwargs)
    return _run(define_duration(methods, **rest), options)


def motors_map(methods: str | Sequence[str] = MOTOR_METHODS, **kwargs: object) -> MapResult:
    """Define (:func:`define_motors`) and run the motors needed for given payloads."""
    options, rest = _split(kwargs)
    return _run(define_motors(methods, **rest), options)
