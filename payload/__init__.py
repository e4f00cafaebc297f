"""The maximum payload of a point-to-point task: closed loop, trajectory and optimal capacity.

The names below are imported on first use (PEP 562), so that ``max-payload`` starts, and can
be interrupted, before Pinocchio is loaded.
"""

from __future__ import annotations

import importlib

from . import _moved

_moved.install()  # the modules' old names (payload.setup, ...) with a DeprecationWarning

_WHERE = {
    "CapacityProblem": "problem.capacity_problem",
    "CycleProblem": "cycles.cycle_problem",
    "Evaluation": "methods.search",
    "Identification": "identification",
    "Load": "loads.rigid",
    "MotionLog": "identification",
    "excitation": "identification",
    "identify": "identification",
    "read_log": "identification",
    "InfeasibleAtZero": "exceptions",
    "OptimalCapacity": "methods.optimal",
    "PayloadError": "exceptions",
    "Scenario": "config.scenarios",
    "Setup": "config.setup",
    "build": "config.setup",
    "ScenarioNotFound": "exceptions",
    "SearchError": "exceptions",
    "SearchResult": "methods.search",
    "Status": "problem.status",
    "Task": "problem.task",
    "TaskError": "exceptions",
    "TrajectoryCapacity": "methods.trajectory",
    "Verdict": "methods.verdict",
    "feasibility": "methods.verdict",
    "get_scenario": "config.scenarios",
    "load_scenarios": "config.scenarios",
    "max_payload": "methods.closed_loop",
    "optimal_capacity": "methods.optimal",
    "quintic_capacity": "methods.trajectory",
    "search": "methods.search",
    "solve": "methods.registry",
    "trajectory_capacity": "methods.trajectory",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> object:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'payload' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
