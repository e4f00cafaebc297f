"""The ``max-payload`` command line: its options, their help, and values as people type them.

Vectors are comma-separated (``--q0 -1.57,0``; a value that starts with a minus sign is taken
as the option's value, not as an option), or one value for every joint where that makes
sense (``--kp 500``). An empty item (``0.5,,1.9``) or an empty name is an error.
"""

from __future__ import annotations

import argparse
import functools
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..version import version

EXIT_MEANINGS = {
    0: "an answer: found, at least the search's bound, or unbounded",
    2: "bad input (an option, a file, a model)",
    3: "infeasible even without payload",
    4: "not converged: the method failed, there is no answer",
    5: "out of budget: a simulation ran out of its step budget, there is no answer",
    130: "interrupted (Ctrl-C)",
}

_NUMBER_START = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


class _Formatter(argparse.HelpFormatter):
    """argparse's help formatter, the terminal's width asked of ``os`` (argparse asks
    ``shutil``, whose import brings the compression modules: 2.5 ms of every start)."""

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                 width: int | None = None) -> None:  # fmt: skip
        super().__init__(prog, indent_increment, max_help_position,
                         _columns() - 2 if width is None else width)  # fmt: skip


def _columns() -> int:
    """``shutil.get_terminal_size().columns``: $COLUMNS, else the terminal's, else 80."""
    import os
    import sys

    try:
        columns = int(os.environ.get("COLUMNS", "0"))
    except ValueError:
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns  # type: ignore[union-attr]
        except (AttributeError, ValueError, OSError):
            columns = 0
    return columns if columns > 0 else 80


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line (no usage block) and exits 2."""

    wants_json = False
    """Set when ``--json`` was asked for: a bad argument still gives one JSON object."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> None:  # type: ignore[override]
        if self.wants_json:
            import json
            import sys

            print(json.dumps({"status": "error", "error": message}))
            sys.stdout.flush()
        self.exit(2, f"{self.prog}: error: {message}\n")


_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A number as people type it: ASCII digits, a point, an exponent (Python's ``float`` also
takes ``1_2`` as 12 and fullwidth or other Unicode digits; those are refused)."""


def _float(text: str) -> float:
    if not _DECIMAL.fullmatch(text.strip()):
        raise ValueError(text)
    return float(text)


def floats(text: str) -> list[float]:
    """Comma-separated finite numbers (ASCII decimals); no empty item."""
    items = [x.strip() for x in text.split(",")]
    if any(not x for x in items):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r} (an empty value)"
        )
    try:
        values = [_float(x) for x in items]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    if not all(math.isfinite(x) for x in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def number(text: str) -> float:
    """A finite number, ASCII decimals (``12``, ``-0.5``, ``1e-3``)."""
    try:
        x = _float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number, got {text!r} (ASCII digits, e.g. 12 or 1.5e-3)"
        ) from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return x


def name(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a name, got an empty string")
    return text


def names(text: str) -> list[str]:
    """``NAME,NAME``: joint names, none empty."""
    items = [x.strip() for x in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"expected NAME,NAME,..., got {text!r} (an empty name)")
    return items


def locks(text: str) -> dict[str, float]:
    """``NAME=VALUE,NAME=VALUE``: joints held fixed (rad or m)."""
    out: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise argparse.ArgumentTypeError(f"expected NAME=VALUE,..., got {text!r}")
        out[key.strip()] = number(value.strip())
    return out


def mount(text: str) -> str | list[float]:
    """floor, wall, ceiling, or roll,pitch,yaw (rad)."""
    if text in ("floor", "wall", "ceiling"):
        return text
    values = floats(text)
    if len(values) != 3:
        raise argparse.ArgumentTypeError(
            f"expected floor, wall, ceiling or roll,pitch,yaw in rad, got {text!r}"
        )
    return values


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked for (reading the
    distribution's metadata costs every other command 16 ms)."""

    def __init__(self, option_strings: Sequence[str], dest: str, help: str | None = None):
        super().__init__(option_strings, dest=argparse.SUPPRESS, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"{parser.prog} {version()}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    from ..methods.registry import METHODS

    epilog = (
        "methods: "
        + "; ".join(f"{k}: {v.description}" for k, v in METHODS.items())
        + ". exit codes: "
        + "; ".join(f"{k} {v}" for k, v in EXIT_MEANINGS.items())
        + "."
    )
    p = Parser(
        prog="max-payload",
        description="Maximum payload (dynamic load-carrying capacity) of a point-to-point "
        "task under PD control with adaptive desired gravity compensation. Without "
        "options: the paper's arm on Fig. 5's scenario. Vectors are comma-separated, or "
        "one value for every joint. Maps over the workspace, the motion time and the motors, on "
        "Dask: max-payload map workspace|pairs|duration|motors (see max-payload map --help). "
        "The payload from a logged motion: max-payload identify, and the motion to log: "
        "max-payload excite (see their --help).",
        epilog=epilog,
    )
    p.add_argument("--version", action=_Version, help="show the version and exit")
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--scenario", type=name, help="a bundled scenario of the paper's arm (default fig5)"
    )
    which.add_argument("--all", action="store_true", help="every bundled scenario, one table")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument(
        "--describe", action="store_true",
        help="describe the arm (--robot, --urdf, or the paper's): its joints and limits, the "
        "frames a payload can sit on, its mass and reach, what is locked, its default task",
    )  # fmt: skip
    p.add_argument(
        "--method", choices=[*METHODS, "all"], default=None,
        help="one method (default bisection: the closed loop); all: every method side by side "
        "on one arm and task (the closed loop with its law and with the paper's, trajectory, "
        "path, static and optimal), with each one's share of the trajectory capacity; "
        "without --method an arm other than the paper's gets that table but the optimal",
    )  # fmt: skip
    p.add_argument(
        "--fastest", action="store_true",
        help="the inverse question: the shortest duration of the move carrying --payload kg, "
        "by the trajectory method (exact), the path method (toppra) and the closed loop "
        "(a search on T); --method trajectory or path gives one",
    )  # fmt: skip
    p.add_argument("--payload", type=within(number, 0.0, 1e4, "kg"),
                   help="with --fastest (or a cycle's \"fastest\" segments): the payload "
                   "carried, kg")  # fmt: skip
    p.add_argument(
        "--cycle", type=Path,
        help="a cycle file (TOML: [[waypoint]] with q or xyz/rpy, [[segment]] joint or linear "
        "with duration (s, or \"fastest\": timed by --payload), carry, dwell; docs/methods.md): "
        "its capacity by --method trajectory (default here), path, static or optimal, the "
        "smallest over "
        "the carrying segments, or the closed loop along the whole cycle (--method bisection); "
        "its motion is checked for self-collision where the arm has collision geometry",
    )  # fmt: skip
    p.add_argument(
        "--collision-pairs", type=Path, metavar="FILE.srdf",
        help="with --cycle: the pairs of links an SRDF's <disable_collisions> allows to touch "
        "(default: an SRDF beside the URDF naming the same robot; adjacent links always)",
    )  # fmt: skip
    p.add_argument(
        "--no-collision-check", action="store_true",
        help="with --cycle: do not check the motion for self-collision",
    )  # fmt: skip
    add_options(p, _options())
    return p


def add_options(parser: argparse.ArgumentParser, table: Sequence[Option]) -> None:
    """The options of a table on ``parser``, those of one ``exclusive`` name in a mutually
    exclusive group."""
    groups: dict[str, argparse._MutuallyExclusiveGroup] = {}
    for option in table:
        where = parser
        if option.exclusive:
            if option.exclusive not in groups:
                groups[option.exclusive] = parser.add_mutually_exclusive_group()
            where = groups[option.exclusive]
        where.add_argument(option.flag, **_from_registry(option))


def _from_registry(option: Option) -> dict:
    """argparse's keywords of ``option``, with the choices of the registry it names (its
    ``registry``: ``laws``, :data:`adaptive.registry.LAWS`) as they are now, each in its help."""
    if option.registry is None:
        return option.argparse
    from adaptive.registry import LAWS

    kinds = {"laws": LAWS}[option.registry]
    listed = "; ".join(f"{k.flag}: {k.summary}" for k in kinds.values())
    help_text = f"{option.argparse['help']}: {listed}"
    return {**option.argparse, "choices": [k.flag for k in kinds.values()], "help": help_text}


_TYPES = {"floats": floats, "number": number, "name": name, "locks": locks, "mount": mount}
_TYPES["names"] = names
_TYPES["shape"] = name  # parsed with the centre of mass by payload.config.setup
_TYPES["path"] = Path


def count(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


_TYPES["count"] = count


def within(kind: Callable[[str], float], low: float, high: float, unit: str = "") -> Callable:
    """An argparse type: ``kind`` (number or count) of the text, in [low, high] (the message
    names the range), so that no value starts work the run cannot bound."""

    def parse(text: str) -> float:
        x = kind(text)
        if not low <= x <= high:
            raise argparse.ArgumentTypeError(
                f"expected {low:.10g} to {high:.10g}{' ' + unit if unit else ''}, got {text!r}"
            )
        return x

    return parse


@dataclass(frozen=True)
class Option:
    """One entry of an options table: its flag, argparse's keywords, the spec field it fills
    (``group.field`` of :mod:`payload.config.specs`, or None for the CLI's own), whether the flag
    turns that field off (``negate``), its mutually exclusive group, and the registry its
    choices come from."""

    flag: str
    argparse: dict
    spec: str | None = None
    negate: bool = False
    exclusive: str | None = None
    registry: str | None = None

    @property
    def dest(self) -> str:
        """argparse's attribute for it."""
        return self.flag.lstrip("-").replace("-", "_")


@functools.cache
def _options(table: str = "cli_options.toml") -> tuple[Option, ...]:
    """The arm, task, motor, gain, search and output options (``cli_options.toml``; the
    maps' own in ``map_options.toml``), with the defaults of :mod:`payload.problem.settings` in
    their help; read once (a command asks for them twice)."""
    import tomllib

    from ..problem import settings

    text = Path(__file__).with_name(table).read_text(encoding="utf-8")
    defaults = {k: f"{v:g}" for k, v in vars(settings).items() if isinstance(v, float)}
    out = []
    own = ("flag", "spec", "negate", "exclusive", "registry")
    for entry in tomllib.loads(text)["option"]:
        options = {k: v for k, v in entry.items() if k not in own}
        if "type" in options:
            options["type"] = _TYPES[options["type"]]
        options["help"] = options["help"].format(**defaults)
        out.append(
            Option(entry["flag"], options, entry.get("spec"), entry.get("negate", False),
                   entry.get("exclusive"), entry.get("registry"))
        )  # fmt: skip
    return tuple(out)


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The option strings that take a value."""
    return {
        s
        for action in parser._actions  # argparse has no public list of its options
        if action.nargs is None and action.option_strings and action.const is None
        for s in action.option_strings
    }


def join_negative_values(argv: Sequence[str], options: set[str]) -> list[str]:
    """``--q0 -1.57,0`` -> ``--q0=-1.57,0``: argparse would read '-1.57,0' as an option."""
    out: list[str] = []
    args = list(argv)
    k = 0
    while k < len(args):
        token = args[k]
        if token in options and k + 1 < len(args) and _NUMBER_START.match(args[k + 1]):
            out.append(f"{token}={args[k + 1]}")
            k += 2
            continue
        out.append(token)
        k += 1
    return out
