"""The kinds of map by name: what ``max-payload map KIND``, :class:`MapDefinition` and a map's
cells read of a kind.

A kind is a :class:`MapKind` registered with :func:`register` in the module that defines it
(the package's four, ``workspace``, ``pairs``, ``duration`` and ``motors``, in
:mod:`payload.maps.kinds`). It states how its definition is made (``define``), the grid's
points and how many there are, what a point makes of the base problem (``vary``: a cell is
the base problem along the cell's task, run by the cell's method), and, optionally, a record
of its own instead of a capacity (``record``), its own command-line options, its figure and
its summary. A kind of one's own is registered the same way (``tests/test_registries.py``
does it in the test file only) and runs through ``max-payload map NAME`` and
:func:`~payload.maps.run_map`.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..exceptions import PayloadError


def change_of(base: Any, cell: dict, record: dict) -> Any:
    """The default :attr:`MapKind.vary`: the base problem along the point's own ``q0``,
    ``qf`` and ``duration``."""
    return base.moved(**{k: cell[k] for k in ("q0", "qf", "duration") if k in cell})


@dataclass(frozen=True)
class MapKind:
    """One kind of map.

    ``name`` (as ``max-payload map NAME`` takes it) and a one-line ``summary``;
    ``define(methods, **options, **arguments) -> MapDefinition`` (its options as the API
    takes them, the arm and task as :func:`payload.config.setup.from_options` does), with
    ``methods`` defaulting to ``default_methods``; ``points(grid) -> [dict]``: what each of
    the grid's points changes (keys among the store's columns: ``q0``, ``qf``,
    ``duration``, ``payload``, or ``target`` for x, y, z), in order, and ``count(grid)`` how
    many, without building them; ``vary(base, cell, record) -> setup``: the cell's problem,
    the map's base (:class:`~payload.maps.cells.MapBase`) moved to the cell's task
    (``base.moved(q0=..., qf=..., duration=...)``, whose ``.problem`` every method solves),
    or None when the cell is decided already (its ``record`` then holds its status);
    ``record(setup, cell, definition) -> dict``: a cell's columns when it is not a capacity
    (the motors map), None: the cell's method runs. For the command line: ``options``, its
    own flags as
    ``(flag, argparse keywords)`` pairs (their ``type`` may name one of the CLI's number
    parsers: ``"floats"``, ``"name"``, ``"path"``, ...), and ``from_cli(values) -> dict``
    the keywords of ``define`` from their values by argparse's names (default: each under
    its own name); ``figure(result)`` the figure ``--out`` writes (None: none); ``report(result)
    -> [lines]`` the summary's table (None: each method's range of capacities); ``row(grid)``
    cells per row of the grid that a batch never splits (None: any split)."""

    name: str
    summary: str
    define: Callable[..., Any]
    points: Callable[[dict], list[dict]]
    count: Callable[[dict], int]
    default_methods: tuple[str, ...] = ("bisection",)
    vary: Callable[..., Any] = change_of
    record: Callable[..., dict] | None = None
    options: tuple[tuple[str, dict], ...] = ()
    from_cli: Callable[[dict], dict] | None = None
    figure: Callable[[Any], Any] | None = None
    report: Callable[[Any], list[str]] | None = None
    row: Callable[[dict], int] | None = None

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[a-z][a-z0-9_-]{0,40}", self.name):
            raise PayloadError(
                f"a map kind's name must be a lower-case word (letters, digits, _ or -), got "
                f"{self.name!r}"
            )

    @property
    def dests(self) -> tuple[str, ...]:
        """argparse's names of its options."""
        return tuple(flag.lstrip("-").replace("-", "_") for flag, _ in self.options)

    def cli_keywords(self, values: dict) -> dict:
        """The keywords of :attr:`define` from its options' values (by argparse's names; an
        option not given takes its ``default`` here: kinds may share a flag, each with its
        own default)."""
        defaults = {
            d: kw.get("default") for d, (_, kw) in zip(self.dests, self.options, strict=True)
        }
        mine = {k: values.get(k) if values.get(k) is not None else defaults[k] for k in self.dests}
        if self.from_cli is not None:
            return self.from_cli(mine)
        return {k: v for k, v in mine.items() if v is not None}


MAP_KINDS: dict[str, MapKind] = {}
"""The registered kinds by name, in the order registered (the package's own first: they
are registered when :mod:`payload.maps` is imported, before any of its modules)."""


def register(kind: MapKind) -> MapKind:
    """Add ``kind`` to :data:`MAP_KINDS` (replacing one of the same name)."""
    MAP_KINDS[kind.name] = kind
    return kind


def map_kind(name: str) -> MapKind:
    """The kind called ``name``; a :class:`~payload.exceptions.PayloadError` naming the
    kinds there are otherwise."""
    if name not in MAP_KINDS:
        raise PayloadError(f"map kind must be one of {', '.join(MAP_KINDS)}, got {name!r}")
    return MAP_KINDS[name]


__all__ = ["MAP_KINDS", "MapKind", "change_of", "map_kind", "register"]
