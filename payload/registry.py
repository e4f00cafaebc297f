"""The capacity methods by name: the CLI, the maps and the notebooks look them up here.

Each entry is a function ``(arm, task, options) -> Capacity`` (:mod:`payload.capacity`).
Adding a method is a module with such a function and one line below.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum
from functools import partial

from robot import Arm

from .capacity import Capacity, Options
from .closed_loop import closed_loop_method
from .exceptions import PayloadError
from .optimal import optimal_method
from .path import path_method
from .task import Task
from .trajectory import trajectory_method

MethodFunction = Callable[[Arm, Task, Options], Capacity]

METHODS: dict[str, MethodFunction] = {
    "bisection": partial(closed_loop_method, search_method="bisection"),
    "sweep": partial(closed_loop_method, search_method="sweep"),
    "trajectory": trajectory_method,
    "path": path_method,
    "optimal": optimal_method,
}

Method = StrEnum("Method", {name.upper(): name for name in METHODS})
"""The registered methods' names as an Enum (``Method.OPTIMAL == "optimal"``)."""


def get_method(name: str) -> MethodFunction:
    """The method registered as ``name``, else :class:`PayloadError` listing them."""
    try:
        return METHODS[str(name)]
    except KeyError:
        raise PayloadError(f"no capacity method {name!r}; methods: {', '.join(METHODS)}") from None


def capacity(arm: Arm, task: Task, method: str = "bisection", **options: object) -> Capacity:
    """The capacity of ``task`` for ``arm`` by the registered ``method``; keyword arguments
    are :class:`~payload.capacity.Options`' fields."""
    function = get_method(method)
    Task.require(task).check(arm)
    return function(arm, task, Options(**options))  # type: ignore[arg-type]


def run(setup: object, method: str) -> Capacity:
    """The capacity of a :class:`~payload.setup.Setup` by ``method``."""
    return get_method(method)(setup.arm, setup.task, setup.options)  # type: ignore[attr-defined]
