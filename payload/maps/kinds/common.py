"""What the kinds of map share: the base setup from the arm and task as
:func:`payload.config.setup.from_options` takes them, the definition, and define-and-run."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from robot.mjcf import description_bytes

from ...config.scenarios import DEFAULT_SCENARIO, Scenario, get_scenario
from ...config.setup import Setup, from_options
from ...exceptions import PayloadError
from ...methods.registry import METHODS, get_method
from ..definition import MapDefinition, described_file, parse_range
from ..execute import run_map
from ..result import MapResult

RUN_OPTIONS = ("store", "scheduler", "workers", "batch", "progress")


def base(arguments: dict) -> tuple[dict, Setup, str | None]:
    """The map's base setup from :func:`payload.config.setup.from_options`' keyword arguments
    (checked here, before any cluster starts), the arguments as JSON values, and the URDF's text."""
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
    described = described_file(args)
    if described is not None:  # its bytes (an MJCF's includes in them) hashed and sent
        key, path = described
        args[key] = str(Path(path).resolve())
        text = description_bytes(args[key])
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


def payload_values(payloads: str | Sequence[float]) -> list[float]:
    """A map's payloads (kg): ``start:stop:step`` or comma-separated text, or numbers, each
    a finite mass >= 0."""
    if isinstance(payloads, str):
        return parse_range(payloads, "payload", 0.0, 1e6, "kg")
    values = [float(x) for x in np.atleast_1d(payloads)]
    if any(not (np.isfinite(x) and x >= 0) for x in values):
        raise PayloadError(f"payloads must be masses >= 0 kg, got {payloads!r}")
    return values


def definition(kind, arguments, methods, grid, setup, urdf_text) -> MapDefinition:
    """The map's definition: its kind, the base's arguments, its methods and grid, the arm's
    name, the hash of its description and the base task's start."""
    from ...version import version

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


# ---------------------------------------------------------------------- define and run
def define_and_run(define, *args: object, **kwargs: object) -> MapResult:
    """``define(*args, **kwargs)`` and :func:`~payload.maps.execute.run_map` of it, the run's
    own options (``store``, ``scheduler``, ``workers``, ``batch``, ``progress``) split off."""
    run_options = {k: kwargs.pop(k) for k in RUN_OPTIONS if k in kwargs}
    return run_map(define(*args, **kwargs), **run_options)
