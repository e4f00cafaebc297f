"""The generic payload search: the largest m for which ``oracle(m)`` is feasible.

Bisection (the bracket grown while feasible at its top, then halved) or Korayem et al.'s
incremental sweep, over any oracle ``m -> Verdict``: the closed loop's simulations
(:mod:`payload.methods.closed_loop`) and the path's timing (:mod:`payload.methods.path`) use it.
The bracket is checked first: infeasible at m = 0 is :class:`InfeasibleAtZero`; feasible at the
largest bound is reported as "at least" that bound (:attr:`Status.AT_LEAST`). A verdict that is
not conclusive ends the search without an answer (:attr:`Status.OUT_OF_BUDGET`). Feasibility
need not be monotonic in m; the result says when the verdicts seen are not.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from adaptive import RunStatus
from robot.checks import number, whole

from .._progress import ProgressCallback, tracker
from ..exceptions import InfeasibleAtZero, SearchError
from ..settings import MAX_PAYLOAD, MAX_UPPER, MIN_RESOLUTION, RESOLUTION, UPPER
from ..status import Status
from .verdict import Verdict

METHODS = ("bisection", "sweep")
MAX_EVALUATIONS = 10_000
"""Hard cap on the number of simulations of one search (a sweep's upper / resolution)."""


Oracle = Callable[[float], Verdict]


@dataclass(frozen=True)
class Evaluation:
    """One payload tried: its verdict and margin (m), and the torque ratio if unsaturated."""

    payload: float
    feasible: bool
    margin: float
    torque_ratio: float | None = None
    reason: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SearchResult:
    """The maximum payload of a task, kg, and how it was found.

    ``bracket = (lo, hi)``: lo feasible (the reported capacity), hi infeasible (or ``upper``
    when even that was feasible, ``at_least`` then True). ``status`` says what the number
    is (:class:`~payload.status.Status`): ``FOUND``; ``AT_LEAST`` (feasible at the last upper
    bound); ``OUT_OF_BUDGET`` or ``NOT_CONVERGED`` when a simulation could not decide, and
    then :attr:`capacity` is None (``max_payload`` is the largest payload seen feasible).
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
    status: Status = Status.FOUND

    @property
    def capacity(self) -> float | None:
        """The capacity in kg (a lower bound when ``AT_LEAST``), or None without an answer."""
        return self.max_payload if self.status.is_answer else None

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
        if not self.status.is_answer:
            return (
                f"max payload: {self.status.label} ({self.method}, {self.n_simulations} "
                f"simulations, {self.wall_time:.2f} s; {self.stop_reason})"
            )
        sign = ">= " if self.at_least else ""
        return (
            f"max payload {sign}{self.max_payload:.4g} kg ({self.method}, "
            f"{self.n_simulations} simulations, {self.wall_time:.2f} s; {self.stop_reason})"
        )

    def to_dict(self) -> dict:
        return {
            "status": self.status.value,
            "capacity": self.capacity,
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


def _check_settings(
    upper: object, resolution: object, method: str, max_upper: object
) -> tuple[float, float, float]:
    if method not in METHODS:
        raise SearchError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    up = number("upper", upper, 0.0, MAX_PAYLOAD, SearchError, "kg", low_open=True)
    res = number("resolution", resolution, MIN_RESOLUTION, up, SearchError, "kg (upper)")
    cap = number("max_upper", max(up, MAX_UPPER) if max_upper is None else max_upper,
                 up, MAX_PAYLOAD, SearchError, "kg")  # fmt: skip
    if method == "sweep" and up / res > MAX_EVALUATIONS:
        raise SearchError(
            f"upper / resolution = {up / res:.3g} sweep steps exceeds {MAX_EVALUATIONS}; "
            "use a coarser resolution or bisection"
        )
    return up, res, cap


class _Undecided(Exception):
    """A verdict that is no verdict (a simulation out of budget): the search stops."""

    def __init__(self, verdict: Verdict) -> None:
        self.verdict = verdict


def search(
    oracle: Oracle,
    upper: float = UPPER,
    resolution: float = RESOLUTION,
    method: str = "bisection",
    progress: ProgressCallback | bool | None = None,
    verify: int = 3,
    *,
    max_upper: float | None = None,
    guess: float | None = None,
) -> SearchResult:
    """The largest feasible payload for any ``oracle(m) -> Verdict`` (kg).

    ``"bisection"`` first doubles ``upper`` while the task is feasible there, up to
    ``max_upper`` (default the larger of ``upper`` and :data:`MAX_UPPER`; pass
    ``max_upper=upper`` for a fixed bracket), then halves [feasible, infeasible] until it is
    narrower than ``resolution``; ``"sweep"`` is Korayem et al.'s algorithm: m += resolution
    from 0 until infeasible, up to ``upper``.
    Then ``verify`` more payloads are tried on the side the method did not explore (evenly
    below the bisection's answer; evenly between the sweep's stop and ``upper``), so that a
    feasibility that is not monotonic in the payload is seen and reported
    (:attr:`SearchResult.monotonic`); they do not change the answer.
    A verdict that is not conclusive (:attr:`Verdict.conclusive`) ends the search with
    status ``OUT_OF_BUDGET`` (or ``NOT_CONVERGED``) and no capacity.

    With a ``guess`` (kg; a map passes its neighbouring cells' answers) the bisection starts
    from the bracket guess ± w, w = max(2 resolution, ``GUESS_WIDTH`` guess), each end moved
    out (the top doubled, the bottom halved) until it brackets: feasible below, infeasible
    above, so the answer does not depend on the guess beyond the resolution wherever
    feasibility is monotonic. m = 0 is then checked last, as the one verification (its
    answer is the same :class:`InfeasibleAtZero`).
    """
    if not callable(oracle):
        raise SearchError(f"oracle must be a function m -> Verdict, got {type(oracle).__name__}")
    upper, resolution, max_upper = _check_settings(upper, resolution, method, max_upper)
    verify = whole("verify", verify, 0, 100, SearchError)
    if method == "bisection":
        total = 2 + math.ceil(math.log2(upper / resolution)) + verify
    else:
        total = math.ceil(upper / resolution) + 1
    log = _Log(
        oracle, method, resolution, upper, tracker(progress, total, f"max payload ({method})")
    )
    if guess is not None:
        guess = number("guess", guess, 0.0, MAX_PAYLOAD, SearchError, "kg")
    try:
        if guess is not None and method == "bisection":
            return _guided(log.judge, log.done, guess, resolution, max_upper, log.bound)
        return _run(log.judge, log.done, method, upper, resolution, max_upper, verify, log.bound)
    except _Undecided as stop:
        verdict = stop.verdict
        status = (
            Status.OUT_OF_BUDGET
            if verdict.simulation.status == RunStatus.OUT_OF_BUDGET
            else Status.NOT_CONVERGED
        )
        seen = [e.payload for e in log.evaluations if e.feasible]
        reason = f"no verdict at {verdict.payload:g} kg: {verdict.reason}"
        return log.done(max(seen) if seen else 0.0, verdict.payload, reason, status=status)
    finally:
        if log.bar is not None:
            log.bar.close()


class _Log:
    """A search's record: every verdict asked of the oracle, the one at the answer, the
    bracket's top, the progress; :meth:`done` makes the result."""

    def __init__(self, oracle: Oracle, method: str, resolution: float, upper: float, bar) -> None:
        self.oracle, self.method, self.resolution, self.bar = oracle, method, resolution, bar
        self.start = time.perf_counter()
        self.evaluations: list[Evaluation] = []
        self.best: Verdict | None = None
        self.bound = [upper]

    def judge(self, m: float, verifying: bool = False) -> Verdict:
        verdict = self.oracle(m)
        self.evaluations.append(
            Evaluation(
                float(m), verdict.feasible, verdict.margin, verdict.torque_ratio, verdict.reason
            )
        )
        if not verdict.conclusive:
            raise _Undecided(verdict)
        # the verdict at the answer (kept for its simulation); verifications never are it
        best = self.best
        if verdict.feasible and not verifying and (best is None or m >= best.payload):
            self.best = verdict
        if self.bar is not None:
            self.bar.update(f"m = {m:.4g} kg {'feasible' if verdict.feasible else 'infeasible'}")
        return verdict

    def done(
        self, lo: float, hi: float, reason: str, at_least: bool = False,
        status: Status = Status.FOUND,
    ) -> SearchResult:  # fmt: skip
        return SearchResult(
            max_payload=lo,
            bracket=(lo, hi),
            evaluations=tuple(self.evaluations),
            method=self.method,
            stop_reason=reason,
            n_simulations=len(self.evaluations),
            wall_time=time.perf_counter() - self.start,
            resolution=self.resolution,
            upper=self.bound[0],
            at_least=at_least,
            capacity_verdict=self.best,
            status=Status.AT_LEAST if at_least else status,
        )


def _run(judge, done, method, upper, resolution, max_upper, verify, bound) -> SearchResult:
    """The search proper; ``judge(m)`` records each verdict, ``done`` builds the result."""
    zero = judge(0.0)
    if not zero.feasible:
        raise InfeasibleAtZero(f"the task is infeasible even without payload: {zero.reason}", zero)
    if method == "sweep":
        return _sweep(judge, done, upper, resolution, verify)
    lo, hi = 0.0, upper
    while judge(hi).feasible:  # grow the bracket: double the upper bound up to max_upper
        if hi >= max_upper:
            return done(hi, hi, f"feasible at the largest upper bound {hi:g} kg (max_upper)", True)
        lo, hi = hi, min(2.0 * hi, max_upper)
        bound[0] = hi
    lo, hi = _bisect(judge, lo, hi, resolution)
    for k in range(1, verify + 1):
        judge(lo * k / (verify + 1), verifying=True)
    return done(lo, hi, f"bracket narrower than the resolution {resolution:g} kg")


GUESS_WIDTH = 0.02
"""The guided bisection's first half-width, as a share of the guess."""


def _guided(judge, done, guess, resolution, max_upper, bound) -> SearchResult:
    """Bisection from a guessed bracket (see :func:`search`)."""
    width = max(2.0 * resolution, GUESS_WIDTH * guess)
    lo, hi = max(0.0, guess - width), min(max_upper, guess + width)
    if hi <= lo:
        hi = min(max_upper, lo + width)
    while judge(hi).feasible:  # the top end moved up until infeasible: by w, then doubling
        if hi >= max_upper:
            return done(hi, hi, f"feasible at the largest upper bound {hi:g} kg (max_upper)", True)
        lo, hi = hi, min(max_upper, max(hi + width, 2.0 * hi))
        bound[0] = hi
    while lo > 0.0 and not judge(lo).feasible:  # the bottom end moved down: halving
        hi, lo = lo, max(0.0, min(lo - width, 0.5 * lo))
        if lo < resolution:
            lo = 0.0
    lo, hi = _bisect(judge, lo, hi, resolution)
    zero = judge(0.0, verifying=lo > 0.0)
    if not zero.feasible:
        raise InfeasibleAtZero(f"the task is infeasible even without payload: {zero.reason}", zero)
    return done(lo, hi, f"bracket narrower than the resolution {resolution:g} kg (from a guess "
                f"of {guess:g} kg)")  # fmt: skip


def _bisect(judge, lo: float, hi: float, resolution: float) -> tuple[float, float]:
    """[lo feasible, hi infeasible] halved until narrower than ``resolution``."""
    for _ in range(MAX_EVALUATIONS):
        if hi - lo <= resolution:
            break
        mid = 0.5 * (lo + hi)
        if judge(mid).feasible:
            lo = mid
        else:
            hi = mid
    return lo, hi


def _sweep(judge, done, upper, resolution, verify) -> SearchResult:
    """Korayem et al.'s sweep: m += resolution from 0 until infeasible, up to ``upper``."""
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
