"""The package's kinds of map, one module each, registered in :mod:`payload.maps.registry`:
``workspace`` (:mod:`.workspace`), ``pairs`` (:mod:`.pairs`), ``duration`` (:mod:`.duration`)
and ``motors`` (:mod:`.motors`); what they share (the base setup from the arm and task,
the definition) in :mod:`.common`.

With no arm and no task the paper's arm on Fig. 5's scenario is mapped (its start, its T).
"""

# isort: off
from . import workspace, pairs, duration, motors, cycle_time  # noqa: F401  (in this order)

# isort: on
from .common import base
from .cycle_time import CYCLE_TIME_METHODS, cycle_time_map, define_cycle_time
from .duration import DURATION_METHODS, define_duration, duration_map
from .motors import MOTOR_METHODS, define_motors, motors_map
from .pairs import define_pairs, pairs_map
from .workspace import WORKSPACE_METHODS, define_workspace, plane_axes, reach, workspace_map

__all__ = [
    "CYCLE_TIME_METHODS",
    "DURATION_METHODS",
    "MOTOR_METHODS",
    "WORKSPACE_METHODS",
    "base",
    "cycle_time_map",
    "define_cycle_time",
    "define_duration",
    "define_motors",
    "define_pairs",
    "define_workspace",
    "duration_map",
    "motors_map",
    "pairs_map",
    "plane_axes",
    "reach",
    "workspace_map",
]
