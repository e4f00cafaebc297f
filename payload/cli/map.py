"""``max-payload map KIND`` (workspace, pairs, duration, motors, or a kind registered in
:mod:`payload.maps.registry`): many capacities at once, on Dask.

The arm, task, gain and search options are ``max-payload``'s; with none, the paper's arm
from Fig. 5's start with Fig. 5's T. The map's own options are below (``--help``). One line
on a bad input (exit 2); the summary, or with ``--json`` one JSON object with a ``status``
and every cell; exit 0 when every cell was computed (each cell has its own status), 4 when
some cells failed (raised, or lost their worker: see their ``error``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from robot import ModelWarning

from ..exceptions import PayloadError, StoreWarning
from .args import _TYPES, Parser, _options, add_options, name
from .common import run_command, say_warnings, scenario_name, setup_arguments

EXIT_FAILED_CELLS = 4


def build_map_parser() -> argparse.ArgumentParser:
    from ..maps.registry import MAP_KINDS as known
    from ..methods.registry import METHODS

    p = Parser(
        prog="max-payload map",
        description="Maps of the capacity: "
        + "; ".join(f"{k}: {v.summary}" for k, v in known.items())
        + ". Without arm or task options: the paper's arm from Fig. 5's start, Fig. 5's T.",
        epilog="methods: " + ", ".join(METHODS) + ". exit codes: 0 every cell computed (each "
        "has its status); 2 bad input; 4 some cells failed; 130 interrupted (the store keeps "
        "what was done: run again to resume).",
    )
    p.add_argument("kind", choices=list(known))
    p.add_argument(
        "--scenario", type=name, help="a bundled scenario of the paper's arm (default fig5)"
    )
    p.add_argument(
        "--method", type=_methods, action="extend",
        help="methods, comma-separated or repeated (default: "
        + "; ".join(f"{k}: {', '.join(v.default_methods)}" for k, v in known.items()) + ")",
    )  # fmt: skip
    _kind_options(p, known)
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


def _kind_options(p: argparse.ArgumentParser, known: dict) -> None:
    """Each kind's own options, once per flag (kinds may share one: its help names each
    kind's meaning); no argparse default: a kind takes its own where the flag is not given
    (:meth:`payload.maps.registry.MapKind.cli_keywords`)."""
    flags: dict[str, tuple[dict, list[str]]] = {}
    for kind in known.values():
        for flag, keywords in kind.options:
            entry = flags.setdefault(flag, (dict(keywords), []))
            entry[1].append(f"{kind.name}: {keywords['help']}")
    for flag, (keywords, helps) in flags.items():
        keywords.pop("default", None)
        if isinstance(keywords.get("type"), str):
            keywords["type"] = _TYPES[keywords["type"]]
        p.add_argument(flag, **{**keywords, "help": "; ".join(helps)})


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
    """The map's definition from the command line: the arm and task, the kind's own options
    (another kind's refused by name), its methods."""
    from ..maps.registry import MAP_KINDS

    arguments = setup_arguments(args)
    arguments["scenario"] = scenario_name(args)
    methods = {} if args.method is None else {"methods": args.method}
    kind = MAP_KINDS[args.kind]
    values = vars(args)
    for other in MAP_KINDS.values():
        if other is kind:
            continue
        for (flag, _), dest in zip(other.options, other.dests, strict=True):
            if dest not in kind.dests and values.get(dest) is not None:
                raise PayloadError(f"{flag} is an option of {other.name} maps, not of {kind.name}")
    return kind.define(**methods, **kind.cli_keywords(values), **arguments)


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

    where = {"store": args.store, "scheduler": args.scheduler, "workers": args.workers,
             "batch": args.batch, "progress": not args.json and sys.stderr.isatty()}  # fmt: skip
    if args.refine_tolerance is not None and not args.refine:
        raise PayloadError("--refine-tolerance is for a refined map (--refine)")
    if args.refine:
        from ..maps.refine import TOLERANCE, refine_map

        tolerance = TOLERANCE if args.refine_tolerance is None else args.refine_tolerance
        return refine_map(definition, tolerance=tolerance, **where)
    return run_map(definition, **where)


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
        from .result_files import to_json

        records = result.frame.replace({np.nan: None}).to_dict(orient="records")
        print(to_json({**data, "records": records}))
    else:
        _print_summary(result, data)
    return EXIT_FAILED_CELLS if result.failed else 0


def _write(out: Path, result, data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")  # a command, not a notebook
    from .output import ResultSet
    from .result_files import save_figure, save_json

    figure = result.definition.map_kind.figure
    with ResultSet(out) as target:
        folder = target.path
        save_json(data, folder / "map.json")
        result.frame.to_csv(folder / "cells.csv", index=False)
        fig = figure(result) if figure is not None else None
        if fig is not None:
            save_figure(fig, folder / "map.png")


def _print_summary(result, data: dict) -> None:
    d = result.definition
    frame = result.frame
    if "refined" in frame:  # a refined map: its computed cells, the others interpolated
        computed = int((frame["refined"] == "computed").sum())
        done = (f"{computed - result.resumed} computed and {len(frame) - computed} "
                f"interpolated (--refine) in {result.wall_time:.1f} s")  # fmt: skip
    else:
        done = f"{len(frame) - result.resumed} computed in {result.wall_time:.1f} s"
    print(
        f"{d.kind} map of {d.arm}: {d.size} cells ({', '.join(d.methods)}), {done}"
        + (f", {result.resumed} resumed from the store" if result.resumed else "")
    )
    counts = ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in sorted(result.counts.items()))
    print(f"cells by status: {counts}")
    report = d.map_kind.report
    if report is not None:
        for line in report(result):
            print(line)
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
