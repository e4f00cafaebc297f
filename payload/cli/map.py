"""``max-payload map workspace|pairs|duration|motors``: many capacities at once, on Dask.

The arm, task, gain and search options are ``max-payload``'s; with none, the paper's arm
from Fig. 5's start with Fig. 5's T. The map's own options are below (``--help``). One line
on a bad input (exit 2); the summary, or with ``--json`` one JSON object with a ``status``
and every cell; exit 0 when every cell was computed (each cell has its own status), 4 when
some cells failed (raised, or lost their worker: see their ``error``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from robot import ModelWarning

from ..exceptions import PayloadError, StoreWarning
from .args import Parser, _options, add_options, name
from .common import run_command, say_warnings, scenario_name, setup_arguments

EXIT_FAILED_CELLS = 4
KINDS = {
    "workspace": "capacity from the start to each goal of a grid of payload positions",
    "pairs": "capacity of each start/goal pair of a file (--pairs)",
    "duration": "capacity against the motion time T (--durations), all methods on one plot",
    "motors": "torque per joint a payload needs (--payloads), and the motor scale that carries it",
}


def build_map_parser() -> argparse.ArgumentParser:
    from ..methods.registry import METHODS

    p = Parser(
        prog="max-payload map",
        description="Maps of the capacity: "
        + "; ".join(f"{k}: {v}" for k, v in KINDS.items())
        + ". Without arm or task options: the paper's arm from Fig. 5's start, Fig. 5's T.",
        epilog="methods: " + ", ".join(METHODS) + ". exit codes: 0 every cell computed (each "
        "has its status); 2 bad input; 4 some cells failed; 130 interrupted (the store keeps "
        "what was done: run again to resume).",
    )
    p.add_argument("kind", choices=list(KINDS))
    p.add_argument(
        "--scenario", type=name, help="a bundled scenario of the paper's arm (default fig5)"
    )
    p.add_argument(
        "--method", type=_methods, action="extend",
        help="methods, comma-separated or repeated (default: bisection; duration: bisection, "
        "trajectory, path, optimal; motors: trajectory, bisection)",
    )  # fmt: skip
    add_options(p, _options("map_options.toml"))
    skip = {"--meshes-anywhere"}  # a map records no motion
    text = "write the figure (map.png), map.json and cells.csv into DIR, as one set"
    options = [
        o if o.flag != "--out" else dataclasses.replace(o, argparse={**o.argparse, "help": text})
        for o in _options()
        if o.flag not in skip
    ]
    add_options(p, options)
    return p


def _methods(text: str) -> list[str]:
    from ..methods.registry import METHODS

    names = [x.strip() for x in text.split(",")]
    bad = [x for x in names if x not in METHODS]
    if bad:
        raise argparse.ArgumentTypeError(f"no method {bad[0]!r}; methods: {', '.join(METHODS)}")
    return names


def main(argv: Sequence[str]) -> int:
    """``max-payload map ...``; returns its exit code (see ``max-payload map --help``)."""
    return run_command(build_map_parser(), list(argv), _run, "max-payload map")


def _definition(args: argparse.Namespace):
    from .. import maps

    arguments = setup_arguments(args)
    arguments["scenario"] = scenario_name(args)
    methods = {} if args.method is None else {"methods": args.method}
    if args.kind != "workspace":
        given = [
            f
            for f, v in (
                ("--axes", args.axes),
                ("--center", args.center),
                ("--extent", args.extent),
                ("--elbow", args.elbow),
            )
            if v
        ]
        if given:
            raise PayloadError(f"{given[0]} is an option of workspace maps, not of {args.kind}")
    if args.kind == "workspace":
        extent = None
        if args.extent is not None:
            if len(args.extent) % 2:
                raise PayloadError(f"--extent takes lo,hi per axis, got {len(args.extent)} values")
            extent = [args.extent[k : k + 2] for k in range(0, len(args.extent), 2)]
        return maps.define_workspace(
            **methods, grid=args.grid, axes=args.axes, center=args.center, extent=extent,
            elbow=args.elbow, orientation=args.orientation, **arguments,
        )  # fmt: skip
    if args.kind == "pairs":
        if args.pairs is None:
            raise PayloadError("a pairs map needs --pairs FILE: a JSON list [[q0, qf], ...]")
        try:
            pairs = json.loads(args.pairs.read_text(encoding="utf-8"))
        except OSError as exc:
            raise PayloadError(f"cannot read --pairs {args.pairs}: {exc.strerror}") from None
        except ValueError as exc:
            raise PayloadError(f"--pairs {args.pairs} is not JSON: {exc}") from None
        return maps.define_pairs(pairs, **methods, **arguments)
    if args.kind == "duration":
        return maps.define_duration(**methods, durations=args.durations, **arguments)
    return maps.define_motors(**methods, payloads=args.payloads, **arguments)


def _run(args: argparse.Namespace) -> int:
    from .output import ResultSet

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ModelWarning)
        definition = _definition(args)
    said = dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, ModelWarning))
    say_warnings(list(said), "max-payload map")
    if args.out is not None:
        ResultSet(args.out).check()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", StoreWarning)
        result = _run_map(args, definition)
    say_warnings([str(w.message) for w in caught if w.category is StoreWarning], "max-payload map")
    return _report(args, definition, result)


def _run_map(args, definition):
    from ..maps import run_map

    return run_map(
        definition, store=args.store, scheduler=args.scheduler, workers=args.workers,
        batch=args.batch, progress=not args.json and sys.stderr.isatty(),
    )  # fmt: skip


def _report(args, definition, result) -> int:
    data = {**result.to_dict(), "store": str(args.store) if args.store else None}
    if args.out is not None:
        _write(args.out, result, data)
    if result.failed:
        print(
            f"max-payload map: {result.failed} of {definition.size} cells failed "
            "(see their 'error'); the others are answers",
            file=sys.stderr,
        )
    if args.json:
        from .report import to_json

        records = result.frame.replace({np.nan: None}).to_dict(orient="records")
        print(to_json({**data, "records": records}))
    else:
        _print_summary(result, data)
    return EXIT_FAILED_CELLS if result.failed else 0


def _write(out: Path, result, data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")  # a command, not a notebook
    from ..maps import figures
    from .output import ResultSet
    from .report import save_figure, save_json

    kind = result.definition.kind
    with ResultSet(out) as target:
        folder = target.path
        save_json(data, folder / "map.json")
        result.frame.to_csv(folder / "cells.csv", index=False)
        fig = None
        if kind == "workspace" and len(result.definition.grid["axes"]) == 2:
            fig = figures.plot_workspace(result)
        elif kind == "duration":
            fig = figures.plot_duration(result)
        elif kind == "motors":
            fig = figures.plot_motors(result)
        if fig is not None:
            save_figure(fig, folder / "map.png")


def _print_summary(result, data: dict) -> None:
    d = result.definition
    frame = result.frame
    print(
        f"{d.kind} map of {d.arm}: {d.size} cells ({', '.join(d.methods)}), "
        f"{len(frame) - result.resumed} computed in {result.wall_time:.1f} s"
        + (f", {result.resumed} resumed from the store" if result.resumed else "")
    )
    counts = ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in sorted(result.counts.items()))
    print(f"cells by status: {counts}")
    if d.kind == "duration":
        table = frame.pivot(index="duration", columns="method", values="capacity")
        status = frame.pivot(index="duration", columns="method", values="status")
        print(f"{'T [s]':>7s} " + " ".join(f"{m:>12s}" for m in d.methods))
        for t in table.index:
            cells = [_cell(table.loc[t, m], status.loc[t, m]) for m in d.methods]
            print(f"{t:7.3f} " + " ".join(f"{c:>12s}" for c in cells))
        for m in d.methods:
            falls = result.decreases(m)
            if falls:
                where = ", ".join(f"{a:g} -> {b:g} s ({x:.2f} -> {y:.2f} kg)"
                                  for a, b, x, y in falls)  # fmt: skip
                print(f"note: the {m} capacity falls as T grows: {where}")
    elif d.kind == "motors":
        print(f"{'payload [kg]':>12s} {'method':>11s} {'scale':>8s}  peak torque per joint")
        for _, row in frame.iterrows():
            torque = "-" if row["torque"] is None else ", ".join(f"{x:.2f}" for x in row["torque"])
            scale = _cell(row["scale"], row["status"])
            print(f"{row['payload']:12g} {row['method']:>11s} {scale:>8s}  {torque}")
    else:
        for m in d.methods:
            rows = frame[frame["method"] == m]
            answered = rows["capacity"].dropna()
            if len(answered):
                print(
                    f"{m}: capacity {answered.min():.2f} to {answered.max():.2f} kg over "
                    f"{len(answered)} cells with an answer"
                )
            else:
                print(f"{m}: no cell has an answer")
    if data.get("store"):
        print(f"store: {data['store']} (pandas.read_parquet reads it)")


def _cell(value: float, status: str) -> str:
    if status == "infeasible_at_zero":
        return "infeasible"
    if value is None or value != value:
        return status.replace("_", " ")
    return f"{'>= ' if status == 'at_least' else ''}{value:.2f}"
