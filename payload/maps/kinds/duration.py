"""The duration map: the capacity against the motion time T (s) on the task's path, every
method on one figure."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...exceptions import PayloadError
from ..definition import MapDefinition, parse_range
from ..registry import MapKind, register
from ..result import MapResult
from .common import base, define_and_run, definition

DURATION_METHODS = ("bisection", "trajectory", "path", "optimal")


def define_duration(
    methods: str | Sequence[str] = DURATION_METHODS,
    *,
    durations: str | Sequence[float] | None = None,
    **arguments: object,
) -> MapDefinition:
    """The capacity against the motion time T (s) on the task's path; default T from half
    the task's to 2.5 times it, 21 values."""
    args, setup, text = base(arguments)
    from ...problem.task import DURATION_RANGE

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
    return definition("duration", args, methods, {"durations": values}, setup, text)


def duration_map(methods: str | Sequence[str] = DURATION_METHODS, **kwargs: object) -> MapResult:
    """Define (:func:`define_duration`) and run the capacity against T."""
    return define_and_run(define_duration, methods, **kwargs)


def _figure(result: MapResult):
    from ..figures import plot_duration

    return plot_duration(result)


def _report(result: MapResult) -> list[str]:
    """The capacity per T and method, and where a method's capacity falls as T grows."""
    d, frame = result.definition, result.frame
    table = frame.pivot(index="duration", columns="method", values="capacity")
    status = frame.pivot(index="duration", columns="method", values="status")
    lines = [f"{'T [s]':>7s} " + " ".join(f"{m:>12s}" for m in d.methods)]
    for t in table.index:
        cells = [cell_text(table.loc[t, m], status.loc[t, m]) for m in d.methods]
        lines.append(f"{t:7.3f} " + " ".join(f"{c:>12s}" for c in cells))
    for m in d.methods:
        falls = result.decreases(m)
        if falls:
            where = ", ".join(f"{a:g} -> {b:g} s ({x:.2f} -> {y:.2f} kg)" for a, b, x, y in falls)
            lines.append(f"note: the {m} capacity falls as T grows: {where}")
    return lines


def cell_text(value: float, status: str) -> str:
    """A cell as a table shows it: its capacity, or its status."""
    if status == "infeasible_at_zero":
        return "infeasible"
    if value is None or value != value:
        return status.replace("_", " ")
    return f"{'>= ' if status == 'at_least' else ''}{value:.2f}"


register(MapKind(
    "duration", "capacity against the motion time T (--durations), all methods on one plot",
    define_duration, lambda grid: [{"duration": float(t)} for t in grid["durations"]],
    lambda grid: len(grid["durations"]), default_methods=DURATION_METHODS,
    options=(("--durations", {"help": "T values, start:stop:step or comma-separated, s "
                              "(default 0.5 T to 2.5 T, 21 values)"}),),
    figure=_figure, report=_report,
))  # fmt: skip
