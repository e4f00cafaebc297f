"""The maximum payload of a point-to-point task: closed loop, trajectory and optimal capacity."""

from .exceptions import (
    InfeasibleAtZero,
    PayloadError,
    ScenarioNotFound,
    SearchError,
    TaskError,
)
from .feasibility import Verdict, feasibility
from .optimal import OptimalCapacity, optimal_capacity
from .scenarios import Scenario, get_scenario, load_scenarios
from .search import Evaluation, SearchResult, max_payload, search
from .status import Status
from .task import Task
from .trajectory_capacity import TrajectoryCapacity, quintic_capacity, trajectory_capacity

__all__ = [
    "Evaluation",
    "InfeasibleAtZero",
    "OptimalCapacity",
    "PayloadError",
    "Scenario",
    "ScenarioNotFound",
    "SearchError",
    "SearchResult",
    "Status",
    "Task",
    "TaskError",
    "TrajectoryCapacity",
    "Verdict",
    "feasibility",
    "get_scenario",
    "load_scenarios",
    "max_payload",
    "optimal_capacity",
    "quintic_capacity",
    "search",
    "trajectory_capacity",
]
