"""PD control with adaptive desired gravity compensation and its closed-loop simulation."""

from . import native, registry, tracking  # tracking: its laws join the registry
from .engines import ENGINES, CompiledEngine, Engine, EngineChoice, PythonEngine, resolve
from .exceptions import AdaptiveError, GainError, SimulationError
from .gains import GAIN_RULES, Gains, default_gains
from .integrators import IntegratorSettings, RunStatus
from .laws import UPDATE_LAWS, AdaptivePD, BoundLaw, ControlLaw, Estimating, PDGravity
from .plant import Plant
from .sampling import Sampling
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
    "CompiledEngine",
    "ControlLaw",
    "Engine",
    "EngineChoice",
    "Estimating",
    "GainError",
    "Gains",
    "IntegratorSettings",
    "PDGravity",
    "Plant",
    "PythonEngine",
    "Quintic",
    "Reference",
    "RunStatus",
    "Sampling",
    "SetPoint",
    "SetPoints",
    "SimulationError",
    "SimulationResult",
    "Trajectory",
    "as_reference",
    "default_gains",
    "native",
    "quintic",
    "registry",
    "resolve",
    "set_points",
    "simulate",
    "tracking",
]
