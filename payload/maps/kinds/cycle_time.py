"""The cycle-time map: the shortest cycle of a cycle file (``--cycle FILE.toml``,
:mod:`payload.cycles.cycle`) against the payload its carrying segments hold, by the trajectory
method (each segment's quintic at its shortest, exact), the path method (each segment's
geometric path timed optimally, toppra) and the closed loop (``bisection``: each segment's
shortest in turn, :mod:`payload.methods.cycle_loop_times`): ``max-payload map cycle-time
--cycle F --payloads 0:20:1``. The file's ``"fastest"`` segments and every other are at
their shortest (:func:`payload.methods.cycle_capacity.cycle_fastest`). The cycle's text
travels in the definition (a worker needs no file); a cell's ``duration`` is the cycle time
(s), its status ``found`` or ``infeasible`` (no duration carries that payload: the reason
says which segment)."""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from pathlib import Path

from ...cycles.cycle import MAX_FILE_BYTES, CycleError, cycle_from_text
from ...exceptions import PayloadError
from ..definition import MapDefinition
from ..registry import MapKind, register
from ..result import MapResult
from .common import base, define_and_run, definition, payload_values
from .duration import cell_text

CYCLE_TIME_METHODS = ("trajectory", "path", "bisection")


def define_cycle_time(
    methods: str | Sequence[str] = CYCLE_TIME_METHODS,
    *,
    cycle: str | Path | None = None,
    payloads: str | Sequence[float] = "0:10:1",
    **arguments: object,
) -> MapDefinition:
    """The shortest cycle of the file ``cycle`` for each payload (kg), by ``methods``
    (trajectory, path, bisection)."""
    from robot.files import read_text_bounded

    names = (methods,) if isinstance(methods, str) else tuple(methods)
    bad = [m for m in names if m not in CYCLE_TIME_METHODS]
    if bad:
        raise PayloadError(
            f"a cycle-time map is by {', '.join(CYCLE_TIME_METHODS)}, got {bad[0]!r}"
        )
    if cycle is None:
        raise PayloadError("a cycle-time map needs --cycle FILE.toml (docs/methods.md)")
    args, setup, text = base(arguments)
    source = str(Path(cycle).resolve())
    content = read_text_bounded(source, MAX_FILE_BYTES, "cycle", CycleError)
    cycle_from_text(content, setup.arm, source)  # checked here, before any worker starts
    grid = {"payloads": payload_values(payloads), "cycle": content, "cycle_source": source}
    return definition("cycle-time", args, names, grid, setup, text)


def cycle_time_map(
    methods: str | Sequence[str] = CYCLE_TIME_METHODS, **kwargs: object
) -> MapResult:
    """Define (:func:`define_cycle_time`) and run the cycle time against the payload."""
    return define_and_run(define_cycle_time, methods, **kwargs)


_CYCLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Each arm's parsed cycles by their text: a cell parses its map's cycle (the linear
segments' IK, about a second on a UR5's pick cycle) once per process, not once per cell."""


def _cycle(arm, grid: dict):
    known = _CYCLES.setdefault(arm, {})
    if grid["cycle"] not in known:
        known[grid["cycle"]] = cycle_from_text(grid["cycle"], arm, grid["cycle_source"])
    return known[grid["cycle"]]


def _record(setup, cell: dict, definition: MapDefinition) -> dict:
    """A cell: the cycle's shortest time carrying the cell's payload by its method."""
    from ...methods.cycle_capacity import cycle_fastest

    cycle = _cycle(setup.arm, definition.grid)
    m, limits = cell["payload"], setup.task.limits
    if cell["method"] == "bisection":
        rows, period = _closed_loop(setup, cycle, m, definition)
    else:
        rows, period = cycle_fastest(setup.arm, cycle, m, motor=setup.motor, limits=limits,
                                     method=cell["method"])  # fmt: skip
    evaluations = sum(f.evaluations for _, f in rows)
    if period is None:
        seg, bad = next((s, f) for s, f in rows if f.duration is None)
        return {"status": "infeasible", "duration": None, "binding_reason": f"segment {seg.name}: "
                f"{bad.binding.reason}", "evaluations": evaluations}  # fmt: skip
    return {"status": "found", "duration": period, "evaluations": evaluations,
            "binding_reason": "every segment at its shortest"}  # fmt: skip


def _closed_loop(setup, cycle, m: float, definition: MapDefinition):
    """The closed loop's rows and cycle time (:mod:`payload.methods.cycle_loop_times`), its
    law's gains the map's setup rule for the quickest carrying segment (as the CLI's)."""
    from ...methods.cycle_loop_times import loop_times_by_rule
    from ..cells import setup_for

    def rule(seg):
        return setup_for(definition, setup.arm, q0=list(seg.q0), qf=list(seg.qf),
                         duration=seg.duration)  # fmt: skip

    found, _, _ = loop_times_by_rule(setup.arm, cycle, m, rule, motor=setup.motor,
                                     limits=setup.task.limits)  # fmt: skip
    return list(found.rows), found.period


def _figure(result: MapResult):
    from ..figures import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for m in result.definition.methods:
        rows = result.method(m).sort_values("payload")
        ok = rows[rows["status"] == "found"]
        ax.plot(ok["payload"], ok["duration"], marker="o", label=m)
    ax.set_xlabel("payload [kg]")
    ax.set_ylabel("shortest cycle [s]")
    ax.set_title(
        f"{result.definition.arm}: cycle {Path(result.definition.grid['cycle_source']).name}"
    )
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def _report(result: MapResult) -> list[str]:
    """The shortest cycle per payload and method."""
    d, frame = result.definition, result.frame
    lines = [f"{'payload [kg]':>12s} " + " ".join(f"{m + ' [s]':>14s}" for m in d.methods)]
    for m_kg in sorted(frame["payload"].unique()):
        rows = frame[frame["payload"] == m_kg].set_index("method")
        cells = [cell_text(rows.loc[m, "duration"], rows.loc[m, "status"]) for m in d.methods]
        lines.append(f"{m_kg:12g} " + " ".join(f"{c:>14s}" for c in cells))
    return lines


register(MapKind(
    "cycle-time", "the shortest cycle of --cycle FILE against the payload (--payloads)",
    define_cycle_time, lambda grid: [{"payload": float(m)} for m in grid["payloads"]],
    lambda grid: len(grid["payloads"]), default_methods=CYCLE_TIME_METHODS, record=_record,
    options=(("--cycle", {"type": "path", "help": "a cycle file (TOML; docs/methods.md)"}),
             ("--payloads", {"default": "0:10:1", "help": "payloads, kg, start:stop:step or "
                             "comma-separated (default 0:10:1)"})),
    figure=_figure, report=_report,
))  # fmt: skip
