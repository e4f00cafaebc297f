"""The static capacity: the largest payload the motors hold at rest at a pose.

At rest τ = G(q) + Φ_g(q) m, affine in m, so the capacity at q is a closed form (Robotics
Toolbox's ``paycap``, PAL's static analysis): the smallest, over the joints that the payload
loads, of the room between the arm's own gravity torque and the motor's bound at rest, per
newton metre a kilogram adds. The task's two poses are both held (q0 at t = 0, qf at
t = T; give qf = q0, or only ``--q0``, for one pose): the smaller answer is the capacity,
the joint and the pose that bind with it, and each joint's utilisation |τ| / τ_max there.
"""

from __future__ import annotations

import time

from ..config.options import TrajectoryOptions
from ..exceptions import InfeasibleAtZero
from ..problem.capacity import Binding, BindingKind, Capacity, Motion
from ..problem.capacity_problem import CapacityProblem
from ..problem.status import Status
from .holding import at_rest


def static_method(problem: CapacityProblem, options: TrajectoryOptions) -> Capacity:
    """The registry's static method (see the module)."""
    start = time.perf_counter()
    try:
        found = at_rest(problem.arm, problem.task, problem.motor)  # q0, qf checked: in range
    except InfeasibleAtZero as exc:
        return Capacity.infeasible("static", exc, time.perf_counter() - start)
    unbounded = found.status == Status.UNBOUNDED
    pose = "q0" if found.binding_time == 0.0 else "qf"
    binding = Binding(
        None if unbounded else found.binding_joint,
        None if unbounded else found.binding_time,
        "no payload loads the motors at rest" if unbounded
        else f"holding the payload at rest at {pose} (the motor at rest)",
        BindingKind.OTHER if unbounded else BindingKind.HOLDING,
    )  # fmt: skip
    carried = found.lower if unbounded else found.capacity
    motion = Motion(found.t, found.q, found.v, found.kappa + found.phi * carried, carried)
    return Capacity(
        "static", found.status, None if unbounded else found.capacity, binding, motion,
        time.perf_counter() - start, 0, found,
    )  # fmt: skip
