"""The toolkit's defaults, in one place: the task's feasibility criterion and the searches.

Every module that needs one of these numbers imports it from here (the task, the searches,
the scenarios' loader, the CLI).
"""

from __future__ import annotations

TOLERANCE = 0.005
"""m: the payload frame must be within this distance of the goal after T."""
HOLD = 0.3
"""s: ... over the window [T, T + HOLD]."""
UPPER = 20.0
"""kg: the first upper bound of a payload search (bisection grows it)."""
MAX_UPPER = 1000.0
"""kg: the cap to which bisection grows its upper bound."""
MAX_PAYLOAD = 1e5
"""kg: the largest ``upper`` or ``max_upper`` accepted."""
RESOLUTION = 0.01
"""kg: the width of a search's final bracket (bisection) or its step (sweep)."""
MIN_RESOLUTION = 1e-6
"""kg: the finest resolution accepted."""
OPTIMAL_UPPER = 1000.0
"""kg: the optimal program's default bound on the payload."""
OPTIMAL_GAP = 2.5e-3
"""The optimal program refines its mesh until the estimated gap to the optimum (relative)
is below this (:func:`payload.methods.optimal.optimal_capacity`); 0 solves one mesh."""
