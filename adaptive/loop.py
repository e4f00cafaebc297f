"""One closed-loop run to integrate, as :func:`adaptive.simulate` checked it: what both
engines (:mod:`adaptive.engines`) take."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot import Arm, MotorLimits

from .integrators import IntegratorSettings
from .laws import BoundLaw
from .sampling import Sampling
from .trajectory import Reference


@dataclass(frozen=True, eq=False)
class Loop:
    """One closed-loop run to integrate (as :func:`adaptive.simulate` checked it); ``motor``
    None: the torque is not saturated."""

    arm: Arm
    law: BoundLaw
    reference: Reference
    payload: float
    motor: MotorLimits | None
    x0: np.ndarray
    duration: float
    dt: float
    integrator: IntegratorSettings
    sampling: Sampling | None = None
    """A sampled controller (:mod:`adaptive.sampling`); None: the law in continuous time."""
