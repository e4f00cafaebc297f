"""The maximum payload: bisection over the closed loop, or Korayem's incremental sweep.

The maximum payload of a task is the largest m_p in [0, upper] for which the task is
feasible (see :mod:`payload.feasibility`), to a stated resolution. The bracket is checked
first: infeasible at m_p = 0 is an error; feasible at ``upper`` is reported as "at least
upper". Feasibility need not be monotonic in m_p; the result says when the verdicts seen are
not.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from adaptive import ControlLaw
from robot import Arm, MotorLimits

from ._progress import Progress
from .exceptions import InfeasibleAtZero, SearchError
from .feasibility import Verdict, feasibility
from .task import Task

METHODS = ("bisection", "sweep")
MAX_EVALUATIONS = 100_000
"""Hard cap on the number of simulations of one search."""

Oracle = Callable[[float], Verdict]


@dataclass(frozen=True)
class Evaluation:
    """One payload tried: its verdict and margin (m), and the torque ratio if unsaturated."""

    payload: float
    feasible: bool
    margin: float
    torque_ratio: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SearchResult:
    """The maximum payload of a task, kg, and how it was found.

    ``bracket = (lo, hi)``: lo feasible (the reported capacity), hi infeasible (or ``upper``
    when even that was feasible, ``at_least`` then True).
    """

    max_payload: float
    bracket: tuple[float, float]
    evaluations: tuple[Evaluation, ...]
    method: str
    stop_reason: str
    n_simulations: int
    wall_time: float
    resolution: float
    upper: float
    at_least: bool
    capacity_verdict: Verdict | None = field(default=None, repr=False, compare=False)

    @property
    def monotonic(self) -> bool:
        """False when a feasible payload was seen above an infeasible one."""
        feasible = [e.payload for e in self.evaluations if e.feasible]
        infeasible = [e.payload for e in self.evaluations if not e.feasible]
        return not (feasible and infeasible and max(feasible) > min(infeasible))

    @property
    def non_monotonic_note(self) -> str:
        if self.monotonic:
            return ""
        lowest_bad = min(e.payload for e in self.evaluations if not e.feasible)
        above = sorted(e.payload for e in self.evaluations if e.feasible and e.payload > lowest_bad)
        return (
            f"feasibility is not monotonic in the payload: infeasible at {lowest_bad:g} kg "
            f"but feasible at {', '.join(f'{m:g}' for m in above[:5])} kg"
        )

    def summary(self) -> str:
        sign = ">= " if self.at_least else ""
        return (
            f"max payload {sign}{self.max_payload:.4g} kg ({self.method}, "
            f"{self.n_simulations} simulations, {self.wall_time:.2f} s; {self.stop_reason})"
        )

    def to_dict(self) -> dict:
        return {
            "max_payload": self.max_payload,
            "at_least": self.at_least,
            "bracket": list(self.bracket),
            "method": self.method,
            "stop_reason": self.stop_reason,
            "n_simulations": self.n_simulations,
            "wall_time": self.wall_time,
            "resolution": self.resolution,
            "upper": self.upper,
            "monotonic": self.monotonic,
            "non_monotonic_note": self.non_monotonic_note,
            "evaluations": [e.to_dict() for e in self.evaluations],
        }


def _check_settings(upper: float, resolution: float, method: str) -> None:
    if method not in METHODS:
        raise SearchError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (math.isfinite(upper) and upper > 0):
        raise SearchError(f"upper must be a payload > 0 kg, got {upper!r}")
    if not (math.isfinite(resolution) and 0 < resolution <= upper):
        raise SearchError(f"resolution must be in (0, upper = {upper:g}] kg, got {resolution!r}")
    if upper / resolution > MAX_EVALUATIONS:
        raise SearchError(
            f"upper / resolution = {upper / resolution:.3g} exceeds {MAX_EVALUATIONS} steps"
        )


def search(
    oracle: Oracle,
    upper: float = 20.0,
    resolution: float = 0.01,
    method: str = "bisection",
    progress: bool | Progress = False,
    verify: int = 3,
) -> SearchResult:
    """The largest feasible payload for any ``oracle(m) -> Verdict`` (kg).

    ``"bisection"`` halves [feasible, infeasible] until it is narrower than ``resolution``;
    ``"sweep"`` is Korayem et al.'s algorithm: m += resolution from 0 until infeasible.
    Then ``verify`` more payloads are tried on the side the method did not explore (evenly
    below the bisection's answer; evenly between the sweep's stop and ``upper``), so that a
    feasibility that is not monotonic in the payload is seen and reported
    (:attr:`SearchResult.monotonic`); they do not change the answer.
    """
    _check_settings(upper, resolution, method)
    start = time.perf_counter()
    evaluations: list[Evaluation] = []
    best: list[Verdict | None] = [None]
    if not (isinstance(verify, int) and verify >= 0):
        raise SearchError(f"verify must be a whole number >= 0, got {verify!r}")
    if method == "bisection":
        total = 2 + math.ceil(math.log2(upper / resolution)) + verify
    else:
        total = math.ceil(upper / resolution) + 1
    bar = (
        progress
        if isinstance(progress, Progress)
        else (Progress(total, f"max payload ({method})") if progress else None)
    )

    def judge(m: float, verifying: bool = False) -> Verdict:
        verdict = oracle(m)
        evaluations.append(
            Evaluation(float(m), verdict.feasible, verdict.margin, verdict.torque_ratio)
        )
        # the verdict at the answer (kept for its simulation); verifications never are it
        if verdict.feasible and not verifying and (best[0] is None or m >= best[0].payload):
            best[0] = verdict
        if bar is not None:
            bar.update(f"m = {m:.4g} kg {'feasible' if verdict.feasible else 'infeasible'}")
        return verdict

    def done(lo: float, hi: float, reason: str, at_least: bool = False) -> SearchResult:
        return SearchResult(
            max_payload=lo,
            bracket=(lo, hi),
            evaluations=tuple(evaluations),
            method=method,
            stop_reason=reason,
            n_simulations=len(evaluations),
            wall_time=time.perf_counter() - start,
            resolution=resolution,
            upper=upper,
            at_least=at_least,
            capacity_verdict=best[0],
        )

    try:
        zero = judge(0.0)
        if not zero.feasible:
            raise InfeasibleAtZero(
                f"the task is infeasible even without payload: {zero.reason}", zero
            )
        if method == "bisection":
            if judge(upper).feasible:
                return done(upper, upper, f"feasible at the upper bound {upper:g} kg", True)
            lo, hi = 0.0, upper
            for _ in range(MAX_EVALUATIONS):
                if hi - lo <= resolution:
                    break
                mid = 0.5 * (lo + hi)
                if judge(mid).feasible:
                    lo = mid
                else:
                    hi = mid
            for k in range(1, verify + 1):
                judge(lo * k / (verify + 1), verifying=True)
            return done(lo, hi, f"bracket narrower than the resolution {resolution:g} kg")
        # Korayem's sweep
        n_steps = math.floor(upper / resolution + 1e-9)
        last = 0.0
        for k in range(1, n_steps + 1):
            m = round(k * resolution, 12)
            if not judge(m).feasible:
                for j in range(1, verify + 1):
                    judge(m + (upper - m) * j / (verify + 1), verifying=True)
                return done(last, m, f"first infeasible payload at step {k}")
            last = m
        if last < upper and not judge(upper).feasible:  # upper is not a whole number of steps
            return done(last, upper, "first infeasible payload at the upper bound")
        return done(upper, upper, f"feasible up to the upper bound {upper:g} kg", True)
    finally:
        if bar is not None and not isinstance(progress, Progress):
            bar.close()


def max_payload(
    arm: Arm,
    controller: ControlLaw,
    task: Task,
    upper: float = 20.0,
    resolution: float = 0.01,
    method: str = "bisection",
    saturate: bool = True,
    progress: bool = False,
    *,
    motor: MotorLimits | None = None,
    verify: int = 3,
    **simulate_options: object,
) -> SearchResult:
    """The maximum payload (kg) of ``task`` for ``arm`` under ``controller``.

    Args:
        upper: the largest payload considered, kg.
        resolution: the width of the final bracket (bisection) or the step (sweep), kg.
        method: ``"bisection"`` or ``"sweep"`` (Korayem et al.'s incremental algorithm).
        saturate: clip torques at the motor capacity (the default); without, a payload is
            feasible only if |τ_i(t)| <= U_i throughout as well (Korayem's form).
        progress: print a progress line on stderr.
        motor: the motor capacity; default the arm's constant effort limits. Pass
            ``MotorLimits.speed_torque(K1, K2)`` for Korayem's speed-torque motors.
        verify: payloads tried after the search to see whether feasibility is monotonic
            (see :func:`search`).
    """
    task.check(arm)
    motor = motor if motor is not None else arm.motor_limits()

    def oracle(m: float) -> Verdict:
        return feasibility(arm, controller, task, m, saturate, motor=motor, **simulate_options)

    return search(
        oracle, upper=upper, resolution=resolution, method=method, progress=progress, verify=verify
    )
