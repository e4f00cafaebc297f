"""Maps: what an arm can carry over its workspace, its motion time and its motors, in many
capacity computations at once, on worker processes or on Dask.

>>> from payload.maps import workspace_map
>>> result = workspace_map(grid="21x21", store="fig5-workspace")   # the paper's arm, Fig. 5
>>> result.frame.head()                                             # one row per cell

The kinds (:mod:`payload.maps.registry`; the package's four in :mod:`payload.maps.kinds`),
the cells (:mod:`payload.maps.cells`, the same code as one ``max-payload`` run), the run on
workers (:mod:`payload.maps.execute`, :mod:`payload.maps.local`), the store
(:mod:`payload.maps.store`, Parquet) and the figures (:mod:`payload.maps.figures`).
"""

from .definition import MapDefinition
from .execute import run_map
from .kinds import (
    define_duration,
    define_motors,
    define_pairs,
    define_workspace,
    duration_map,
    motors_map,
    pairs_map,
    workspace_map,
)
from .registry import MAP_KINDS, MapKind, register
from .result import MapResult

__all__ = [
    "MAP_KINDS",
    "MapDefinition",
    "MapKind",
    "MapResult",
    "define_duration",
    "define_motors",
    "define_pairs",
    "define_workspace",
    "duration_map",
    "motors_map",
    "pairs_map",
    "register",
    "run_map",
    "workspace_map",
]
