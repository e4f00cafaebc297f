"""``max-payload``: the maximum payload of a point-to-point task (also ``python -m payload``).

Without arguments: the paper's arm on the Fig. 5 scenario, a short table with the paper's
number beside ours. See ``max-payload --help``; the options and their parsing are in
:mod:`payload.cli_args`. Every run prints an answer or says why there is none: a table row
(``>= 60.00`` at the search's bound, ``not converged``, ``out of budget``, ``infeasible``),
with ``--json`` exactly one JSON object with a ``status``, and exits with the code of its
status (:data:`payload.cli_args.EXIT_CODES`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from robot import ModelWarning, RobotError

from .capacity import Capacity
from .cli_args import DRIVES, build_parser, join_negative_values, value_options
from .exceptions import PayloadError
from .output import ResultSet
from .registry import METHODS, run
from .report import prepare_set, save_json, to_json, write_set
from .scenarios import DEFAULT_SCENARIO, Scenario, get_scenario, load_scenarios
from .setup import Setup, build
from .status import Status

EXIT_BAD_INPUT = 2
EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE: the reader of the output went away (as a shell reports it)."""
EXIT_CODES = {
    Status.FOUND: 0,
    Status.AT_LEAST: 0,
    Status.UNBOUNDED: 0,
    Status.UNVERIFIED: 0,
    Status.INFEASIBLE_AT_ZERO: 3,
    Status.NOT_CONVERGED: 4,
    Status.OUT_OF_BUDGET: 5,
}
ALL_METHODS = {name: entry.column for name, entry in METHODS.items() if entry.column}
"""The columns of ``--all``: the registered methods that have one."""


def setup_arguments(args: argparse.Namespace) -> dict:
    """The arm, task, gain and search options as :func:`payload.setup.build` takes them
    (``max-payload`` and ``max-payload map`` share them)."""
    return {
        "urdf": args.urdf,
        "robot": args.robot,
        "payload_frame": args.payload_frame,
        "package_dirs": args.package_dir or (),
        "lock": args.lock,
        "unlock": args.unlock or (),
        "mount": args.mount,
        "strict": args.strict,
        "repair_inertia": args.repair_inertia,
        "payload_shape": args.payload_shape,
        "payload_com": args.payload_com,
        "estimate": args.estimate,
        "gravity": args.gravity,
        "gravity_vector": args.gravity_vector,
        "effort_limit": args.effort_limit,
        "motor_slope": args.motor_slope,
        "motor_drive": DRIVES[args.motor_drive],
        "q0": args.q0,
        "qf": args.qf,
        "duration": args.duration,
        "tolerance": args.tolerance,
        "hold": args.hold,
        "limits": not args.ignore_limits,
        "gains": args.gains.replace("-", "_"),
        "kp": args.kp,
        "kv": args.kv,
        "gamma": args.gamma,
        "eps0": args.eps0,
        "projection": not args.no_projection,
        "upper": args.upper,
        "max_upper": args.max_upper,
        "resolution": args.resolution,
        "saturate": not args.no_saturation,
        "solver": args.solver,
        "optimal_gap": args.optimal_gap,
        "engine": args.engine,
    }


def _setup(args: argparse.Namespace, scenario: Scenario | None) -> Setup:
    """The options as :func:`payload.setup.build` takes them."""
    progress = not args.json and sys.stderr.isatty()
    setup = build(scenario, **setup_arguments(args), progress=progress)
    say_warnings(setup.arm.warnings, "max-payload")
    return setup


def say_warnings(notes: Sequence[str], prog: str) -> None:
    """What loading the URDF repaired or let through: one line each on stderr (the exit code
    does not change; ``--json`` has them under ``warnings``)."""
    for note in notes:
        print(f"{prog}: warning: {note}", file=sys.stderr)


_API_WORDS = [
    (re.compile(r"pass effort_limit=\.\.\."), "give --effort-limit"),
    (re.compile(r"\(--package-dir / package_dirs=\)"), "(--package-dir)"),
    (re.compile(r"\(ignore the limits with limits=False\)"), "(or give --ignore-limits)"),
    (re.compile(r"lock=\{([^}]*)\}"), None),
]


def _cli_words(message: str) -> str:
    """Hints in the API's words (``effort_limit=``, ``lock={...}``) in the CLI's."""
    for pattern, words in _API_WORDS:
        if words is not None:
            message = pattern.sub(words, message)
            continue
        message = pattern.sub(
            lambda m: (
                "--lock "
                + ",".join(
                    f"{k.strip().strip(chr(39))}={v.strip()}"
                    for k, _, v in (p.partition(":") for p in m.group(1).split(","))
                )
            ),
            message,
        )
    return message.replace("\n", " ")


def main(argv: Sequence[str] | None = None) -> int:
    """The command; returns its exit code (see ``max-payload --help``)."""
    raw = list(sys.argv[1:] if argv is None else argv)
    if raw[:1] == ["map"]:
        from .map_cli import main as map_main

        return map_main(raw[1:])
    return run_command(build_parser(), raw, _main, "max-payload")


def run_command(
    parser: argparse.ArgumentParser,
    argv: list[str],
    body: Callable[[argparse.Namespace], int],
    prog: str,
) -> int:
    """Parse ``argv`` and run ``body(args)``: a bad option, a bad input (``RobotError``) or
    a file that cannot be read is one line on stderr (and one JSON object with ``--json``)
    and exit 2. ``max-payload`` and ``max-payload map`` both run through here."""
    parser.wants_json = "--json" in argv  # type: ignore[attr-defined]
    try:
        args = parser.parse_args(join_negative_values(argv, value_options(parser)))
    except SystemExit as stop:  # a bad option (one line printed), --help or --version
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # inputs are checked up front and results carry their status: numerical warnings
        # from inside a failing method would only repeat that, in a traceback's words
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", ModelWarning)  # said once by say_warnings
        try:
            return body(args)
        except BrokenPipeError:  # the reader left (`max-payload ... | head`): stop quietly
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # nothing more to flush at exit
            return EXIT_BROKEN_PIPE
        except (RobotError, OSError) as exc:
            message = _cli_words(str(exc))
            print(f"{prog}: error: {message}", file=sys.stderr)
            if args.json:
                print(json.dumps({"status": "error", "error": message}))
            return EXIT_BAD_INPUT


def _main(args: argparse.Namespace) -> int:
    if args.list:
        scenarios = sorted(load_scenarios().items())
        if args.json:
            listed = [{"name": name, "title": sc.title} for name, sc in scenarios]
            print(to_json({"status": "found", "scenarios": listed}))
            return 0
        for name, sc in scenarios:
            print(f"{name:6s} {sc.title}")
        return 0
    if args.all:
        return _main_all(args)
    return _main_one(args)


def scenario_name(args: argparse.Namespace) -> str | None:
    """The scenario the options ask for (``--scenario``, else the default) for the paper's
    arm; None for ``--urdf`` or ``--robot``, which a scenario cannot go with."""
    custom = args.urdf is not None or args.robot is not None
    if custom and args.scenario:
        raise PayloadError("--scenario is for the paper's arm; give --q0/--qf/--duration instead")
    return None if custom else (args.scenario or DEFAULT_SCENARIO)


def _hint(result: Capacity) -> str:
    if result.status == Status.INFEASIBLE_AT_ZERO:
        if result.method not in ("bisection", "sweep"):  # no controller in these methods
            return "; try a longer --duration or stronger motors (--effort-limit)"
        if "torque demand" in result.binding.reason:
            return "; lower the gains (--kp --kv)"
        return (
            "; try a longer --duration, other gains (--kp --kv --gamma --eps0) "
            "or a larger --tolerance"
        )
    if result.status == Status.OUT_OF_BUDGET:
        return "; lower the gains (--kp --kv --gamma) or --motor-slope"
    return ""


def _main_one(args: argparse.Namespace) -> int:
    name = scenario_name(args)
    setup = _setup(args, None if name is None else get_scenario(name))
    anywhere = args.meshes_anywhere
    out, no_motion = prepare_set(args.out, setup.arm, anywhere) if args.out else (None, None)
    if no_motion:
        print(f"max-payload: note: no motion.html: {no_motion}", file=sys.stderr)
    result = run(setup, args.method)
    data = {"status": result.status.value, **setup.to_dict(), "result": result.to_dict()}
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")  # a command, not a notebook: no display
        record = not no_motion
        written = write_set(out, data, result, setup.arm, setup.motor, record, anywhere)
    if not result.status.is_answer:
        word = "infeasible" if result.status == Status.INFEASIBLE_AT_ZERO else result.cell()
        print(f"max-payload: {word}: {result.binding.reason}{_hint(result)}", file=sys.stderr)
    elif result.status == Status.AT_LEAST:  # an answer, but not the maximum: say why
        print(f"max-payload: at least {result.capacity:.2f} kg: {result.binding.reason}",
              file=sys.stderr)  # fmt: skip
    if args.json:
        print(to_json(data))
        return EXIT_CODES[result.status]
    print(setup.header())
    _print_table([(data["scenario"] or "-", result, data["paper_capacity"])])
    note = getattr(result.result, "non_monotonic_note", "")
    if note:
        print(f"note: {note}")
    if out is not None:
        print(f"wrote {written}")
    return EXIT_CODES[result.status]


def _print_table(rows: list[tuple[str, Capacity, float | None]]) -> None:
    print(
        f"{'scenario':9s} {'method':10s} {'capacity [kg]':>14s} {'paper [kg]':>11s} "
        f"{'simulations':>11s} {'time [s]':>9s}"
    )
    for name, result, paper in rows:
        paper_text = "-" if paper is None else f"{paper:.1f}"
        simulations = result.evaluations if result.method in ("bisection", "sweep") else 0
        print(
            f"{name:9s} {result.method:10s} {result.cell():>14s} {paper_text:>11s} "
            f"{simulations:>11d} {result.wall_time:>9.2f}"
        )


def _main_all(args: argparse.Namespace) -> int:
    if args.urdf is not None or args.robot is not None:
        raise PayloadError("--all runs the bundled scenarios of the paper's arm")
    if args.out is not None:
        ResultSet(args.out).check()
    rows = []
    for _, scenario in sorted(load_scenarios().items()):
        setup = _setup(args, scenario)
        rows.append((scenario, setup, {m: run(setup, m) for m in ALL_METHODS}))
    data = {
        "status": "found",
        "scenarios": [
            {
                **setup.to_dict(),
                "paper_optimal": scenario.paper_optimal,
                **{m: r.to_dict() for m, r in results.items()},
            }
            for scenario, setup, results in rows
        ],
    }
    if args.out:
        with ResultSet(args.out) as out:
            save_json(data, out.path / "all.json")  # type: ignore[operator]
    if args.json:
        print(to_json(data))
        return 0
    print(
        "capacities [kg] on the paper's arm, by method: "
        + "; ".join(f"{column}: {METHODS[m].description}" for m, column in ALL_METHODS.items())
    )
    widths = [max(9, len(column)) for column in ALL_METHODS.values()]
    print(
        f"{'scenario':9s} "
        + " ".join(f"{c:>{w}s}" for c, w in zip(ALL_METHODS.values(), widths, strict=True))
        + f" {'paper':>7s} {'paper opt.':>11s}  task"
    )
    for scenario, _, results in rows:
        paper = "-" if scenario.paper_capacity is None else f"{scenario.paper_capacity:.1f}"
        popt = "-" if scenario.paper_optimal is None else f"{scenario.paper_optimal:.1f}"
        cells = [results[m].cell() for m in ALL_METHODS]
        print(
            f"{scenario.name:9s} "
            + " ".join(f"{c:>{w}s}" for c, w in zip(cells, widths, strict=True))
            + f" {paper:>7s} {popt:>11s}  {scenario.title}"
        )
    print(
        "'infeasible': not feasible even without payload; '>= x': feasible at the search's "
        "bound; 'not converged', 'out of budget': no answer"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
