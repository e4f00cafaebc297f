"""The maximum payload of a point-to-point task: closed loop, trajectory and optimal capacity.

The names below are imported on first use (PEP 562), so that ``max-payload`` starts, and can
be interrupted, before Pinocchio is loaded.
"""

from __future__ import annotations

import importlib

_WHERE = {
    "Evaluation": "closed_loop",
    "InfeasibleAtZero": "exceptions",
    "OptimalCapacity": "optimal",
    "PayloadError": "exceptions",
    "Scenario": "scenarios",
    "ScenarioNotFound": "exceptions",
    "SearchError": "exceptions",
    "SearchResult": "closed_loop",
    "Status": "status",
    "Task": "task",
    "TaskError": "exceptions",
    "TrajectoryCapacity": "trajectory",
    "Verdict": "verdict",
    "feasibility": "verdict",
    "get_scenario": "scenarios",
    "load_scenarios": "scenarios",
    "max_payload": "closed_loop",
    "optimal_capacity": "optimal",
    "quintic_capacity": "trajectory",
    "search": "closed_loop",
    "trajectory_capacity": "trajectory",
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
