"""PD control with adaptive desired gravity compensation and its closed-loop simulation."""

from . import native
from .exceptions import AdaptiveError, GainError, SimulationError
from .gains import GAIN_RULES, Gains, default_gains
from .integrators import RunStatus
from .laws import UPDATE_LAWS, AdaptivePD, BoundLaw, ControlLaw, Estimating, PDGravity
from .native import ENGINES
from .plant import Plant
from .simulate import BLOWUP_BOUND, SimulationResult, simulate
from .trajectory import (
    QUINTIC_PEAK_ACCELERATION,
    Quintic,
    Reference,
    SetPoint,
    SetPoints,
    Trajectory,
    as_reference,
    quintic,
    set_points,
)

__all__ = [
    "BLOWUP_BOUND",
    "ENGINES",
    "GAIN_RULES",
    "QUINTIC_PEAK_ACCELERATION",
    "UPDATE_LAWS",
    "AdaptiveError",
    "AdaptivePD",
    "BoundLaw",
    "ControlLaw",
    "Estimating",
    "GainError",
    "Gains",
    "PDGravity",
    "Plant",
    "Quintic",
    "Reference",
    "RunStatus",
    "SetPoint",
    "SetPoints",
    "SimulationError",
    "SimulationResult",
    "Trajectory",
    "as_reference",
    "default_gains",
    "native",
    "quintic",
    "set_points",
    "simulate",
]
