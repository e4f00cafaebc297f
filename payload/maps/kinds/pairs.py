"""The pairs map: the capacity of each (start, goal) configuration of a list, the base
task's T for each."""

from __future__ import annotations

import json
from collections.abc import Sequence

from ...exceptions import PayloadError
from ..definition import MapDefinition
from ..registry import MapKind, register
from ..result import MapResult
from .common import base, define_and_run, definition
from .workspace import WORKSPACE_METHODS


def define_pairs(
    pairs: Sequence[tuple[Sequence[float], Sequence[float]]],
    methods: str | Sequence[str] = WORKSPACE_METHODS,
    **arguments: object,
) -> MapDefinition:
    """A map over given (start, goal) configurations (rad), the task's T for each."""
    args, setup, text = base(arguments)
    n = setup.arm.nv
    try:
        listed = [[[float(x) for x in a], [float(x) for x in b]] for a, b in pairs]
    except (TypeError, ValueError):
        raise PayloadError("pairs must be a list of (q0, qf) configurations") from None
    bad = [k for k, (a, b) in enumerate(listed) if len(a) != n or len(b) != n]
    if not listed or bad:
        raise PayloadError(
            f"pairs must be (q0, qf) of {n} joint positions each; "
            f"pair {bad[0] if bad else 0} is not"
        )
    return definition("pairs", args, methods, {"pairs": listed}, setup, text)


def pairs_map(
    pairs: Sequence, methods: str | Sequence[str] = WORKSPACE_METHODS, **kwargs: object
) -> MapResult:
    """Define (:func:`define_pairs`) and run a map over start/goal pairs."""
    return define_and_run(define_pairs, pairs, methods, **kwargs)


def _from_cli(values: dict) -> dict:
    path = values.get("pairs")
    if path is None:
        raise PayloadError("a pairs map needs --pairs FILE: a JSON list [[q0, qf], ...]")
    try:
        pairs = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise PayloadError(f"cannot read --pairs {path}: {exc.strerror}") from None
    except ValueError as exc:
        raise PayloadError(f"--pairs {path} is not JSON: {exc}") from None
    return {"pairs": pairs}


register(MapKind(
    "pairs", "capacity of each start/goal pair of a file (--pairs)", define_pairs,
    lambda grid: [{"q0": list(a), "qf": list(b)} for a, b in grid["pairs"]],
    lambda grid: len(grid["pairs"]),
    options=(("--pairs", {"type": "path", "help": "a JSON file [[q0, qf], ...] (rad)"}),),
    from_cli=_from_cli,
))  # fmt: skip
