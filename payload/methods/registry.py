"""The capacity methods by name: the CLI, the maps and the notebooks look them up here.

Each entry is a function ``(problem, options) -> Capacity``: the
:class:`~payload.CapacityProblem` (what is asked) and the method's own options
(how it answers), its answer a :class:`~payload.problem.capacity.Capacity`; with its
description and its column in ``max-payload --all``. Adding a method is a module with such
a function and one entry below: the CLI (``--method``, ``--help``, ``--all``), notebook 3 and
``docs/make_figures.py`` read them from here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, fields
from enum import StrEnum
from functools import partial

from robot import Arm

from ..config.options import (
    ClosedLoopOptions,
    MethodOptions,
    OptimalOptions,
    PathOptions,
    TrajectoryOptions,
)
from ..config.setup import Setup
from ..exceptions import PayloadError
from ..problem.capacity import Capacity
from ..problem.capacity_problem import CapacityProblem, problem_of
from ..problem.task import Task

MethodFunction = Callable[[CapacityProblem, MethodOptions], Capacity]


@dataclass(frozen=True)
class Entry:
    """A registered method: where its function is (``module:name`` in
    :mod:`payload.methods`, with keyword arguments bound), its options class
    (:mod:`payload.config.options`), a line for ``--help``, its column in ``--all`` (None: not a
    column; the sweep takes a thousand simulations). The module is imported when the
    function is asked for, so that listing the methods (``--help``, ``--list``) and running
    one load only what it needs (scipy's optimizers and toppra are not small)."""

    target: str
    options: type[MethodOptions]
    description: str
    column: str | None
    keywords: tuple[tuple[str, object], ...] = ()

    @property
    def function(self) -> MethodFunction:
        module, name = self.target.split(":")
        found = getattr(importlib.import_module(f".{module}", __package__), name)
        return partial(found, **dict(self.keywords)) if self.keywords else found


METHODS: dict[str, Entry] = {
    "bisection": Entry(
        "closed_loop:closed_loop_method",
        ClosedLoopOptions,
        "the closed loop under --law (default the paper's adaptive PD), bisection over simulations",
        "closed loop",
        (("search_method", "bisection"),),
    ),
    "sweep": Entry(
        "closed_loop:closed_loop_method",
        ClosedLoopOptions,
        "the closed loop, Korayem et al.'s sweep m += resolution until infeasible",
        None,
        (("search_method", "sweep"),),
    ),
    "trajectory": Entry(
        "trajectory:trajectory_method",
        TrajectoryOptions,
        "exact capacity along the quintic rest-to-rest path (no simulation)",
        "trajectory",
    ),
    "static": Entry(
        "static:static_method",
        TrajectoryOptions,
        "the largest payload the motors hold at rest at q0 and at qf (closed form; give "
        "only --q0 for one pose)",
        None,  # not a column of --all: the paper's arm has no gravity, so no static load
    ),
    "path": Entry(
        "path:path_method",
        PathOptions,
        "the straight joint-space path with its time-optimal timing (toppra)",
        "path",
    ),
    "optimal": Entry(
        "optimal:optimal_method",
        OptimalOptions,
        "largest payload a torque history within the motors moves rest to rest in T, over "
        "spline motions refined to an estimated 0.25 % of the optimum (IPOPT, or SLSQP)",
        "optimal",
    ),
}

Method = StrEnum("Method", {name.upper(): name for name in METHODS})
"""The registered methods' names as an Enum (``Method.OPTIMAL == "optimal"``)."""


def get_method(name: str) -> MethodFunction:
    """The method registered as ``name``, else :class:`PayloadError` listing them."""
    return _entry(name).function


def _entry(name: str) -> Entry:
    try:
        return METHODS[str(name)]
    except KeyError:
        raise PayloadError(f"no capacity method {name!r}; methods: {', '.join(METHODS)}") from None


def solve(problem: CapacityProblem, method: str = "bisection", **options: object) -> Capacity:
    """The capacity of ``problem`` by the registered ``method``; keyword arguments are the
    method's options (its class in :mod:`payload.config.options`), checked there. An option
    that only other methods take is left out, so that one set serves a loop over the methods;
    one that no method takes is a :class:`PayloadError` naming the method's."""
    entry = _entry(method)
    if not isinstance(problem, CapacityProblem):
        raise PayloadError(
            f"problem must be a payload.CapacityProblem, got {type(problem).__name__}"
        )
    own = {f.name for f in fields(entry.options)}
    others = {f.name for e in METHODS.values() for f in fields(e.options)} - own
    kept = {k: v for k, v in options.items() if k not in others}
    return entry.function(problem, entry.options.of(**kept))


def capacity(arm: Arm, task: Task, method: str = "bisection", **options: object) -> Capacity:
    """The capacity of ``task`` for ``arm`` by ``method``: :func:`solve` of their problem,
    whose other fields (``motor``, ``controller``, ``reference``, ``sampling``:
    :class:`~payload.CapacityProblem`) are taken from the keywords, the rest
    being the method's options."""
    _entry(method)
    problem, rest = problem_of(arm, Task.require(task), options)
    return solve(problem, method, **rest)


def run(setup: Setup, method: str) -> Capacity:
    """The capacity of a :class:`~payload.config.setup.Setup` by ``method``."""
    entry = _entry(method)
    return entry.function(setup.problem, setup.options_for(entry.options))
