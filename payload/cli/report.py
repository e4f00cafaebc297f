"""The CLI's records: strict JSON of results, and an ``--out`` set (result.json, capacity.png,
motion.html) written in one step."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from robot.files import write_text_atomic

from ..plots import plot_motion, plot_run, save_figure
from .output import ResultSet


def _default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _finite(obj: object) -> object:
    """Strict JSON has no NaN or Infinity: they become null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    return obj


def to_json(data: object) -> str:
    """Strict JSON (non-finite numbers as null) of results made of dicts, lists and arrays."""
    return json.dumps(_finite(data), indent=2, default=_default, allow_nan=False)


def save_json(data: object, path: str | Path) -> Path:
    return write_text_atomic(path, to_json(data) + "\n")


def prepare_set(
    target: str | Path, arm, meshes_anywhere: bool = False
) -> tuple[ResultSet, str | None]:
    """A :class:`~payload.output.ResultSet` for ``target``, checked before any computation,
    and why there will be no motion.html (meshcat missing), or None. A mesh that cannot be
    found raises :class:`robot.RobotError` here, not after the computation."""
    from robot.viewer import ViewerUnavailable, check_recordable

    out = ResultSet(target)
    out.check()
    try:
        check_recordable(arm, meshes_anywhere=meshes_anywhere)
    except ViewerUnavailable as exc:
        return out, str(exc)
    return out, None


def write_set(
    out: ResultSet,
    data: dict,
    capacity,
    arm,
    motor,
    record: bool = True,
    meshes_anywhere: bool = False,
) -> Path:
    """result.json, a figure of the motion behind the answer (capacity.png) and, with
    ``record``, the motion as motion.html: one set, in place in one step."""
    with out:
        folder = out.path
        assert folder is not None
        save_json(data, folder / "result.json")
        label = f"{data['title']}: {capacity.title()} ({capacity.method})"
        motion = capacity.motion
        if motion is not None and motion.simulation is not None:
            fig = plot_run(motion.simulation, label, task_duration=data["task"]["duration"])
        elif motion is not None:
            bounds = motor.bounds(motion.v)
            fig = plot_motion(
                motion.t, motion.q, motion.v, motion.tau, arm.joint_names, bounds, label
            )
        else:
            fig = None
        if fig is not None:
            save_figure(fig, folder / "capacity.png")
        if motion is not None and record:
            from robot.viewer import record_html

            record_html(
                arm, motion.t, motion.q, folder / "motion.html", payload=motion.payload,
                meshes_anywhere=meshes_anywhere,
            )  # fmt: skip
    return out.target
