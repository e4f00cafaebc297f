"""What ``max-payload`` and ``max-payload map`` share: running a command so that a bad input
is one line and an exit code, the arm/task/gain/search options as the setup takes them, the
scenario asked for, and the model's warnings."""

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

from ..config.scenarios import DEFAULT_SCENARIO
from ..config.specs import split_options
from ..exceptions import PayloadError
from ..problem.status import Status
from .args import _options, join_negative_values, value_options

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


def setup_arguments(args: argparse.Namespace, group: str | None = None) -> dict:
    """The spec fields the options give (``cli_options.toml``'s ``spec`` keys), as flat
    keywords (:func:`payload.config.setup.from_options`; ``max-payload map`` hands them to the map):
    a flag that turns a field off is negated, a choice's hyphens become underscores, an
    option not given is left out. ``group``: only that spec's (``"arm"``)."""
    out = {}
    for option in _options():
        if option.spec is None or (group and not option.spec.startswith(group + ".")):
            continue
        value = getattr(args, option.dest)
        if option.negate:
            value = not value
        elif isinstance(value, str) and "choices" in option.argparse:
            value = value.replace("-", "_")
        if value is not None:
            out[option.spec.partition(".")[2]] = value
    return out


def arm_of(args: argparse.Namespace, scenario, prog: str):
    """The arm the arm options give (``--robot``, ``--urdf``, ...; with neither, the
    ``scenario``'s), its model's warnings said on stderr."""
    from ..config.setup import make_arm

    arm = make_arm(scenario, split_options(setup_arguments(args, "arm"))["arm"])
    say_warnings(arm.warnings, prog)
    return arm


def setup_specs(args: argparse.Namespace) -> dict:
    """The specs the options give, by group (:func:`payload.config.setup.build`'s keywords)."""
    return split_options(setup_arguments(args))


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


def scenario_name(args: argparse.Namespace) -> str | None:
    """The scenario the options ask for (``--scenario``, else the default) for the paper's
    arm; None for ``--urdf`` or ``--robot``, which a scenario cannot go with."""
    custom = any(x is not None for x in (args.urdf, args.mjcf, args.robot))
    if custom and args.scenario:
        raise PayloadError("--scenario is for the paper's arm; give --q0/--qf/--duration instead")
    return None if custom else (args.scenario or DEFAULT_SCENARIO)
