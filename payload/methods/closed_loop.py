"""The closed-loop capacity: the largest payload m_p the adaptive PD loop carries through the
task (feasible as :mod:`payload.methods.verdict` judges a simulation), by bisection or Korayem's
sweep over simulations (the generic search is :mod:`payload.methods.search`).
"""

from __future__ import annotations

import time

from adaptive import ControlLaw, EngineChoice
from robot import Arm, MotorLimits

from ..config.options import ClosedLoopOptions
from ..exceptions import InfeasibleAtZero, SearchError
from ..problem.capacity import Binding, BindingKind, Capacity, Motion
from ..problem.capacity_problem import CapacityProblem
from ..problem.settings import RESOLUTION, UPPER
from ..problem.status import Status
from ..problem.task import ReferenceKind, Task
from ..progress import ProgressCallback
from .search import Evaluation, SearchResult, search
from .verdict import Judge

__all__ = [
    "Evaluation",
    "SearchResult",
    "closed_loop_method",
    "closed_loop_search",
    "max_payload",
    "search",
]


def max_payload(
    arm: Arm,
    controller: ControlLaw,
    task: Task,
    upper: float = UPPER,
    resolution: float = RESOLUTION,
    method: str = "bisection",
    saturate: bool = True,
    progress: ProgressCallback | bool | None = None,
    *,
    motor: MotorLimits | None = None,
    verify: int = 3,
    max_upper: float | None = None,
    guess: float | None = None,
    **simulate_options: object,
) -> SearchResult:
    """The maximum payload (kg) of ``task`` for ``arm`` under ``controller``.

    Args:
        upper: the first upper bound of the bracket, kg; bisection doubles it while the
            task is feasible there, up to ``max_upper`` (default the larger of ``upper`` and
            :data:`MAX_UPPER`); the sweep stops at ``upper``.
        resolution: the width of the final bracket (bisection) or the step (sweep), kg.
        method: ``"bisection"`` or ``"sweep"`` (Korayem et al.'s incremental algorithm).
        saturate: clip torques at the motor capacity (the default); without, a payload is
            feasible only if |τ_i(t)| <= U_i throughout as well (Korayem's form).
        progress: a function of each :class:`~payload.progress.Step` (True: a line on
            stderr).
        motor: the motor capacity; default the arm's constant effort limits. Pass
            ``MotorLimits.speed_torque(K1, K2)`` for Korayem's speed-torque motors.
        verify: payloads tried after the search to see whether feasibility is monotonic
            (see :func:`search`).
        guess: kg, which sets the bisection's first upper bound (a map's neighbouring
            answers; see :func:`search`).
        simulate_options: :func:`adaptive.simulate`'s (``engine``, the integrator's), and
            ``reference``: the desired motion (:func:`feasibility`; default the controller's
            own: the quintic for a tracking law, the step for the paper's).
    """
    Task.require(task).check(arm)
    if not isinstance(controller, ControlLaw):
        raise SearchError(f"controller must be a ControlLaw, got {type(controller).__name__}")
    if motor is not None and (not isinstance(motor, MotorLimits) or motor.nv != arm.nv):
        raise SearchError(f"motor must be a robot.MotorLimits for {arm.nv} joints, got {motor!r}")
    sampling = simulate_options.pop("sampling", None)
    engine = simulate_options.pop("engine", EngineChoice.AUTO)
    problem = CapacityProblem(arm, task, motor, controller, sampling=sampling)
    options = ClosedLoopOptions(progress=progress, upper=upper, max_upper=max_upper,
                                resolution=resolution, guess=guess, saturate=saturate,
                                engine=engine)  # fmt: skip
    return closed_loop_search(problem, options, method, verify=verify, **simulate_options)


def closed_loop_search(
    problem: CapacityProblem,
    options: ClosedLoopOptions,
    method: str = "bisection",
    *,
    controller: ControlLaw | None = None,
    upper: float | None = None,
    verify: int = 3,
    **integrator: object,
) -> SearchResult:
    """The closed loop's search for ``problem`` (what :func:`max_payload` and the registry's
    method run): the ``controller`` (default the problem's law, :meth:`CapacityProblem.law`),
    from ``upper`` (default the options'), ``integrator`` the simulation's own keywords
    (and a ``reference`` that is not a kind: an :class:`adaptive.Reference` or a q_d)."""
    law = controller if controller is not None else problem.law(options.search_cap)
    integrator.setdefault("reference", problem.reference)
    # the reference made, the simulation's arguments checked and its law bound once, for
    # every simulation of the search
    oracle = Judge(problem.arm, law, problem.task, options.saturate, motor=problem.motors,
                   engine=options.engine, sampling=problem.sampling, **integrator)  # fmt: skip
    start = options.upper if upper is None else upper
    return search(oracle, start, options.resolution, method, options.progress, verify,
                  max_upper=options.max_upper, guess=options.guess)  # fmt: skip


BRACKET_ABOVE = 1.3
"""A tracking law's first upper bound: this times the trajectory capacity (plus two
resolutions), where the default bound is left: the loop carries about what the quintic needs
(0.97-1.06 of it on the six arms' default tasks), so the bisection starts near the answer,
not at 20 kg, whose saturated run is the search's costliest and on long moves can exhaust
the step budget before any verdict."""


def first_upper(
    problem: CapacityProblem, options: ClosedLoopOptions, controller: ControlLaw
) -> float:
    """The bisection's first upper bound: ``options.upper`` as given, or, where it is the
    default and the law follows the quintic (or the task's given motion), :data:`BRACKET_ABOVE`
    times the trajectory capacity of that motion plus two resolutions (doubled as any first
    bound while feasible; the answer does not depend on it wherever feasibility is monotonic)."""

    def along():
        from ..config.options import TrajectoryOptions
        from .trajectory import trajectory_method  # scipy: loaded only where it is needed

        return trajectory_method(problem, TrajectoryOptions())

    return bracket_from(options, controller, along, problem.reference)


def bracket_from(
    options: ClosedLoopOptions, controller: ControlLaw, along, reference: ReferenceKind | None
) -> float:
    """:func:`first_upper`'s rule for any motion: ``along()`` gives the trajectory
    capacity of what the law follows (its ``status`` and ``capacity``), asked only where
    the bound is the default and the law follows the quintic (a move's, a cycle's)."""
    from .references import default_kind

    kind = reference if reference is not None else default_kind(controller)
    if options.upper != UPPER or options.guess is not None or kind != ReferenceKind.QUINTIC:
        return options.upper
    along = along()
    c = along.capacity
    if along.status != Status.FOUND or c is None or not 0.0 < c < options.search_cap:
        return options.upper
    return min(options.search_cap, BRACKET_ABOVE * c + 2.0 * options.resolution)


def closed_loop_method(
    problem: CapacityProblem, options: ClosedLoopOptions, *, search_method: str = "bisection"
) -> Capacity:
    """The registry's closed-loop method (``search_method``: bisection or sweep): the
    maximum payload of the adaptive PD loop, as a :class:`~payload.problem.capacity.Capacity`."""
    name = search_method
    controller = problem.law(options.search_cap)
    start = time.perf_counter()
    try:
        res = closed_loop_search(problem, options, search_method, controller=controller,
                                 upper=first_upper(problem, options, controller))  # fmt: skip
    except InfeasibleAtZero as exc:
        return Capacity.infeasible(name, exc, time.perf_counter() - start)
    above = [e for e in res.evaluations if not e.feasible and e.payload == res.bracket[1]]
    decided = bool(above) and res.status == Status.FOUND
    why = above[0].reason if decided else res.stop_reason
    kind = above[0].kind if decided else BindingKind.OTHER
    verdict = res.capacity_verdict
    motion = None
    if verdict is not None:
        run = verdict.simulation
        motion = Motion(run.t, run.q, run.v, run.tau, verdict.payload, run)
    return Capacity(
        name, res.status, res.capacity, Binding(None, None, why, kind), motion,
        res.wall_time, res.n_simulations, res,
    )  # fmt: skip
