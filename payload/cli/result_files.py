"""The CLI's records: strict JSON of results, and an ``--out`` set (result.json, capacity.png,
motion.html) written in one step."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from robot.files import write_text_atomic

from ..report.time_plots import plot_motion, plot_run, save_figure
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


def _planned(data: dict, capacity, arm, motor):
    """Where an answer has no motion (infeasible even without payload, no answer): the
    planned motion, the task's quintic at zero payload, with the bounds, and what failed
    marked (a line at its time, its joint and reason in the title)."""
    import numpy as np

    from adaptive import quintic

    task = data["task"]
    q0, qf, duration = np.array(task["q0"]), np.array(task["qf"]), float(task["duration"])
    t = np.linspace(0.0, duration, max(2, round(duration / 1e-3) + 1))
    q, v, a = quintic(q0, qf, duration).sample(t)
    tau = arm.torques(q, v, a, 0.0)
    binding = capacity.binding
    import textwrap

    what = textwrap.fill(f"{capacity.cell()}: {binding.reason}", 90)
    label = f"{data['title']}: the planned motion at 0 kg\n{what}"
    fig = plot_motion(t, q, v, tau, arm.joint_names, motor.bounds(v), label)
    if len(fig.axes) >= 2:  # the velocity limits, where one binds
        for limit in np.unique(arm.velocity_limits[np.isfinite(arm.velocity_limits)]):
            for sign in (1.0, -1.0):
                fig.axes[1].axhline(sign * limit, color="0.4", ls=":", lw=0.8)
    when = binding.time
    if when is None:  # a limit's message says when: "... at t = 0.079 s"
        import re

        found = re.search(r"at t = ([0-9.eE+-]+) s", binding.reason)
        when = float(found.group(1)) if found else None
    for ax in fig.axes:
        if when is not None:
            ax.axvline(when, color="r", ls="--", lw=1.2)
    if binding.joint is not None and fig.axes:
        fig.axes[0].annotate(f"{binding.joint}", xy=(0.01, 0.95), xycoords="axes fraction",
                             color="r", va="top")  # fmt: skip
    return fig


def write_set(
    out: ResultSet,
    data: dict,
    capacity,
    arm,
    motor,
    record: bool = True,
    meshes_anywhere: bool = False,
) -> Path:
    """result.json, a figure of the motion behind the answer (capacity.png; without one, the
    planned motion at zero payload with what failed marked) and, with ``record``, the motion
    as motion.html: one set, in place in one step."""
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
            fig = _planned(data, capacity, arm, motor)
        if fig is not None:
            save_figure(fig, folder / "capacity.png")
        if motion is not None and record:
            from robot.viewer import record_html

            record_html(
                arm, motion.t, motion.q, folder / "motion.html", payload=motion.payload,
                meshes_anywhere=meshes_anywhere,
            )  # fmt: skip
    return out.target
