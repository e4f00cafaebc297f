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

from ..exceptions import InfeasibleAtZero, SearchError
from ..problem.capacity import BindingKind
from ..problem.settings import MAX_PAYLOAD, MAX_UPPER, MIN_RESOLUTION, RESOLUTION, UPPER
from ..problem.status import Status
from ..progress import ProgressCallback, tracker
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
    kind: BindingKind = BindingKind.OTHER
    """What the reason is (the verdict's :attr:`~payload.methods.verdict.Verdict.kind`)."""
    joint: str | None = None

    def to_dict(self) -> dict:
        return {**asdict(self), "kind": self.kind.value}


@dataclass(frozen=True)
class SearchResult:
    """The maximum payload of a task, kg, and how it was found.

    ``bracket = (lo, hi)``: lo feasible (the reported capacity), hi infeasible (or ``upper``
    when even that was feasible, ``at_least`` then True). ``status`` says what the number
    is (:class:`~payload.problem.status.Status`): ``FOUND``; ``AT_LEAST`` (feasible at the last
    upper bound); ``OUT_OF_BUDGET`` or ``NOT_CONVERGED`` when a simulation could not decide, and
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

    def __repr__(self) -> str:  # the answer and its bracket, not every evaluation
        return (
            f"SearchResult(max_payload={self.max_payload!r}, bracket={self.bracket!r}, "
            f"status={self.status.value!r}, method={self.method!r}, "
            f"n_simulations={self.n_simulations}, stop_reason={self.stop_reason!r})"
        )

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
    ``max_upper=upper`` for a fixed bracket), then narrows [feasible, infeasible] until it is
    at most ``resolution`` wide. Its steps are Brent's: they go where the verdicts'
    :attr:`~Verdict.excess` interpolates to zero, and halve the bracket when that does not
    shrink it fast enough (:func:`_narrow`), so on a smooth excess (the closed loop's) a
    capacity takes about half the halvings' simulations; the answer is the same to the
    resolution, because the bracket's ends are always a feasible and an infeasible verdict.
    Verdicts without an excess are halved, step for step the plain bisection.
    ``"sweep"`` is Korayem et al.'s algorithm: m += resolution from 0 until infeasible, up
    to ``upper``.
    Then ``verify`` more payloads are tried on the side the method did not explore (evenly
    below the bisection's answer; evenly between the sweep's stop and ``upper``), so that a
    feasibility that is not monotonic in the payload is seen and reported
    (:attr:`SearchResult.monotonic`); they do not change the answer.
    A verdict that is not conclusive (:attr:`Verdict.conclusive`) ends the search with
    status ``OUT_OF_BUDGET`` (or ``NOT_CONVERGED``) and no capacity.

    With a ``guess`` (kg; a map passes its neighbouring cells' answers) the bisection's first
    upper bound is ``GUESS_ABOVE`` guess + 2 resolution (doubled while feasible, as above),
    and there is no verification (a map records no monotonicity): the answer does not depend
    on the guess beyond the resolution wherever feasibility is monotonic.
    """
    if not callable(oracle):
        raise SearchError(f"oracle must be a function m -> Verdict, got {type(oracle).__name__}")
    upper, resolution, max_upper = _check_settings(upper, resolution, method, max_upper)
    verify = whole("verify", verify, 0, 100, SearchError)
    if guess is not None:
        guess = number("guess", guess, 0.0, MAX_PAYLOAD, SearchError, "kg")
        if method == "bisection":
            upper = min(max_upper, max(resolution, GUESS_ABOVE * guess + 2.0 * resolution))
            verify = 0
    if method == "bisection":
        total = 2 + math.ceil(math.log2(upper / resolution)) + verify
    else:
        total = math.ceil(upper / resolution) + 1
    log = _Log(
        oracle, method, resolution, upper, tracker(progress, total, f"max payload ({method})")
    )
    try:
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
        if not isinstance(verdict, Verdict):
            raise SearchError(
                f"the oracle must return a payload.Verdict (payload.feasibility's), got "
                f"{type(verdict).__name__} at {m:g} kg"
            )
        v = verdict
        self.evaluations.append(Evaluation(
            float(m), v.feasible, v.margin, v.torque_ratio, v.reason, v.kind, v.joint
        ))  # fmt: skip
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
    low, high = zero, judge(upper)
    while high.feasible:  # grow the bracket: double the upper bound up to max_upper
        if high.payload >= max_upper:
            top = high.payload
            return done(top, top, f"feasible at the largest upper bound {top:g} kg (max_upper)",
                        True)  # fmt: skip
        low, high = high, judge(min(2.0 * high.payload, max_upper))
        bound[0] = high.payload
    lo, hi = _narrow(judge, low, high, resolution)
    for k in range(1, verify + 1):
        judge(lo * k / (verify + 1), verifying=True)
    return done(lo, hi, f"bracket narrower than the resolution {resolution:g} kg")


GUESS_ABOVE = 1.3
"""With a guess, the bisection's first upper bound is ``GUESS_ABOVE`` guess + 2 resolution:
on the paper's 16x16 workspace map a cell's capacity is at most 1.3 times the one of the
cell before it in its row in 26 of the 43 steps between two answers (the neighbours differ
by 0.4-2.5 times), and a bound below the answer only costs its doubling (1.1-1.5 measured
as well as 1.3, within 2 % in total simulations)."""


def _narrow(judge, low: Verdict, high: Verdict, resolution: float) -> tuple[float, float]:
    """The bracket [low feasible, high infeasible] narrowed until it is at most
    ``resolution`` wide: Brent's method (Brent 1973, ch. 4; the steps of scipy's
    ``brentq``) on the verdicts' :attr:`~Verdict.excess`, whose steps interpolate where the
    excess says the turning is (inverse quadratic, or secant), and halve the bracket when
    interpolation does not shrink it fast enough. Whatever the steps, the bracket's ends
    are always a feasible and an infeasible verdict, so the answer is a bisection's to the
    resolution; a verdict without an excess (±1) leaves only the halving."""
    delta = 0.5 * resolution  # the smallest step, and half the final bracket
    grid = resolution / 64.0
    x_pre, f_pre = low.payload, _signed(low)
    x_cur, f_cur = high.payload, _signed(high)
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(MAX_EVALUATIONS):
        if (f_pre < 0.0) != (f_cur < 0.0):  # the ends across the turning: cur and blk
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):  # cur the end nearer the turning by its excess
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        s_bis = 0.5 * (x_blk - x_cur)
        if abs(s_bis) <= delta:
            break
        s_bis_taken = True
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            s_try = _interpolated(x_pre, f_pre, x_cur, f_cur, x_blk, f_blk)
            if s_try is not None and 2.0 * abs(s_try) < min(abs(s_pre), 3.0 * abs(s_bis) - delta):
                s_pre, s_cur, s_bis_taken = s_cur, s_try, False
        if s_bis_taken:
            s_pre = s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else math.copysign(delta, s_bis)
        # on a grid of resolution / 64 (the steps are at least resolution / 2 from either
        # end, so this keeps them inside): an answer does not carry the excess's rounding,
        # in which the compiled and the Python loops differ (1e-10, not to the bit)
        x_cur = round(x_cur / grid) * grid
        s_cur = x_cur - x_pre
        f_cur = _signed(judge(x_cur))
    else:  # Brent's steps take at most about (log2(width / resolution))^2 < 10,000
        raise SearchError(f"the bracket did not narrow in {MAX_EVALUATIONS} simulations")
    ends = sorted(((x_cur, f_cur), (x_blk, f_blk)), key=lambda end: end[1])
    return ends[0][0], ends[1][0]


def _interpolated(x_pre, f_pre, x_cur, f_cur, x_blk, f_blk) -> float | None:
    """Brent's step from cur to where the excess interpolates to zero: the secant through
    pre and cur when pre is the far end, else inverse quadratic through all three; None
    when the points are degenerate (equal excesses)."""
    try:
        if x_pre == x_blk:
            return -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
        d_pre = (f_pre - f_cur) / (x_pre - x_cur)
        d_blk = (f_blk - f_cur) / (x_blk - x_cur)
        return -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
    except ZeroDivisionError:
        return None


def _signed(verdict: Verdict) -> float:
    """The verdict's excess with the sign of its feasibility (negative feasible, positive
    infeasible; ±1 without an excess), which is what the bracket's ends are told apart by."""
    e = verdict.excess
    if e is None or not math.isfinite(e):
        return -1.0 if verdict.feasible else 1.0
    return min(e, -_TINY) if verdict.feasible else max(e, _TINY)


_TINY = 5e-324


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
