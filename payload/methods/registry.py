"""The capacity methods by name: the CLI, the maps and the notebooks look them up here.

Each entry is a function ``(arm, task, options) -> Capacity`` (:mod:`payload.capacity`) with
its description and its column in ``max-payload --all``. Adding a method is a module with such
a function and one entry below: the CLI (``--method``, ``--help``, ``--all``), notebook 3 and
``docs/make_figures.py`` read them from here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from functools import partial

from robot import Arm

from ..capacity import Capacity, Options
from ..exceptions import PayloadError
from ..task import Task

MethodFunction = Callable[[Arm, Task, Options], Capacity]


@dataclass(frozen=True)
class Entry:
    """A registered method: where its function is (``module:name`` in :mod:`payload`, with
    keyword arguments bound), a line for ``--help``, its column in ``--all`` (None: not a
    column; the sweep takes a thousand simulations). The module is imported when the
    function is asked for, so that listing the methods (``--help``, ``--list``) and running
    one load only what it needs (scipy's optimizers and toppra are not small)."""

    target: str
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
        "the adaptive PD closed loop, bisection over simulations (the paper's)",
        "closed loop",
        (("search_method", "bisection"),),
    ),
    "sweep": Entry(
        "closed_loop:closed_loop_method",
        "the closed loop, Korayem et al.'s sweep m += resolution until infeasible",
        None,
        (("search_method", "sweep"),),
    ),
    "trajectory": Entry(
        "trajectory:trajectory_method",
        "exact capacity along the quintic rest-to-rest path (no simulation)",
        "trajectory",
    ),
    "path": Entry(
        "path:path_method",
        "the straight joint-space path with its time-optimal timing (toppra)",
        "path",
    ),
    "optimal": Entry(
        "optimal:optimal_method",
        "largest payload a torque history within the motors moves rest to rest in T, over "
        "spline motions refined to an estimated 0.25 % of the optimum (IPOPT, or SLSQP)",
        "optimal",
    ),
}

Method = StrEnum("Method", {name.upper(): name for name in METHODS})
"""The registered methods' names as an Enum (``Method.OPTIMAL == "optimal"``)."""


def get_method(name: str) -> MethodFunction:
    """The method registered as ``name``, else :class:`PayloadError` listing them."""
    try:
        return METHODS[str(name)].function
    except KeyError:
        raise PayloadError(f"no capacity method {name!r}; methods: {', '.join(METHODS)}") from None


def capacity(arm: Arm, task: Task, method: str = "bisection", **options: object) -> Capacity:
    """The capacity of ``task`` for ``arm`` by the registered ``method``; keyword arguments
    are :class:`~payload.capacity.Options`' fields."""
    function = get_method(method)
    Task.require(task).check(arm)
    return function(arm, task, Options.of(**options))


def run(setup: object, method: str) -> Capacity:
    """The capacity of a :class:`~payload.setup.Setup` by ``method``."""
    return get_method(method)(setup.arm, setup.task, setup.options)  # type: ignore[attr-defined]
