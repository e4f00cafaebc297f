"""ODE integrators for the closed loop: adaptive Dormand-Prince 5(4) and fixed-step RK4.

Both return the state on a uniform output grid ``t_k = k dt``. Dormand-Prince takes steps of
its own size under error control (the torque clipping makes the right-hand side only
piecewise smooth, and the controller shrinks the step where it kinks) and fills the grid
with its 4th-order dense output. RK4 takes ``substeps`` equal steps per output interval and
serves as the fine reference.

The integrators stop early, with a reason, when ``check`` rejects a state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from robot.checks import number, whole

from .exceptions import SimulationError

Rhs = Callable[[float, np.ndarray], np.ndarray]
Check = Callable[[float, np.ndarray], str | None]
Switch = Callable[[float, np.ndarray], np.ndarray]
OnStop = Callable[[float, np.ndarray], np.ndarray]
"""At a stop (a sampled controller's sample): the state after it (the controller's own state
updated); f may change there (a new torque held), so the integrator starts afresh."""


# Dormand & Prince (1980), the 5th-order solution is propagated (FSAL).
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = [
    np.array([]),
    np.array([1 / 5]),
    np.array([3 / 40, 9 / 40]),
    np.array([44 / 45, -56 / 15, 32 / 9]),
    np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
    np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]),
]
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
# b - b_hat (error estimate), 7 stages with the FSAL stage last
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
# dense output (Shampine 1986): y(t + σh) = y + h K^T P [σ, σ², σ³, σ⁴]
_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)
_POW = np.arange(1.0, 5.0)


class RunStatus(StrEnum):
    """How a simulation ended: it reached its duration, or stopped early and why."""

    COMPLETED = "completed"
    DIVERGED = "diverged"  # the state left the sane bound or stopped being finite
    STEP_UNDERFLOW = "step_underflow"  # the adaptive step became too small
    OUT_OF_BUDGET = "out_of_budget"  # the step budget ran out

    @property
    def conclusive(self) -> bool:
        """True when the run says something about the closed loop (completed or diverged)."""
        return self in (RunStatus.COMPLETED, RunStatus.DIVERGED)


@dataclass(frozen=True, eq=False)
class Integration:
    """What an integrator returns: the state on the output grid and how it went."""

    t: np.ndarray
    x: np.ndarray
    status: RunStatus
    message: str
    nfev: int
    nsteps: int
    nrejected: int


BLOWUP_BOUND = 1e3
"""rad, rad/s: a run whose |q| or |v| exceeds this has diverged."""
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-7
DEFAULT_MAX_STEPS = 200_000
"""Dormand-Prince's step budget per run (accepted, rejected and cut steps)."""
MAX_RK4_STEPS = 2_000_000


class Method(StrEnum):
    """The integrators: adaptive Dormand-Prince 5(4), or RK4 with fixed substeps."""

    DOPRI5 = "dopri5"
    RK4 = "rk4"


@dataclass(frozen=True)
class IntegratorSettings:
    """How a run is integrated: ``method`` (``dopri5`` adaptive, default, or ``rk4`` with
    ``substeps`` steps per output interval), Dormand-Prince's ``rtol`` in (0, 0.1], ``atol``
    in (0, 1], largest step ``max_step`` (s) and step budget ``max_steps``. Checked when made;
    a bad value is a :class:`SimulationError` naming it."""

    method: Method = Method.DOPRI5
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    substeps: int = 1
    max_step: float = 0.02
    max_steps: int = DEFAULT_MAX_STEPS

    def __post_init__(self) -> None:
        try:
            method = Method(self.method)
        except ValueError:
            names = ", ".join(m.value for m in Method)
            raise SimulationError(f"method must be one of {names}, got {self.method!r}") from None
        object.__setattr__(self, "method", method)
        checked = {
            "rtol": number("rtol", self.rtol, 0.0, 0.1, SimulationError, low_open=True),
            "atol": number("atol", self.atol, 0.0, 1.0, SimulationError, low_open=True),
            "max_step": number(
                "max_step", self.max_step, 0.0, math.inf, SimulationError, "s", low_open=True
            ),
            "max_steps": whole(
                "max_steps", self.max_steps, 1, 100 * DEFAULT_MAX_STEPS, SimulationError
            ),
            "substeps": whole("substeps", self.substeps, 1, MAX_RK4_STEPS, SimulationError),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def check_grid(self, duration: float, dt: float) -> None:
        """RK4's whole number of steps within :data:`MAX_RK4_STEPS`."""
        steps = round(duration / dt) * self.substeps
        if self.method == Method.RK4 and steps > MAX_RK4_STEPS:
            raise SimulationError(
                f"rk4 with {self.substeps} substeps per dt would take {steps} steps, "
                f"more than {MAX_RK4_STEPS}"
            )


def blowup_check(n: int, bound: float = BLOWUP_BOUND) -> Check:
    """A ``check`` that stops a run whose state is not finite or whose |q|, |v| (the first
    ``2 n`` entries) exceed ``bound``."""
    n2 = 2 * n
    bound2 = bound * bound
    dot = np.dot

    def check(t: float, x: np.ndarray) -> str | None:
        if dot(x, x) <= bound2:  # all |x_i| <= bound; False for NaN
            return None
        worst = float(np.abs(x).max())
        if worst < np.inf and float(np.abs(x[:n2]).max()) <= bound:
            return None
        if not np.all(np.isfinite(x)):
            return f"state is not finite at t = {t:.4g} s"
        worst = float(np.abs(x[:n2]).max())
        return f"state left the sane bound |q|, |v| <= {bound:g} at t = {t:.4g} s ({worst:.3g})"

    return check


@dataclass(frozen=True, eq=False)
class LoopRun:
    """What an engine returns (:mod:`adaptive.engines`): the state and the torque demand on
    the output grid, and how the run ended."""

    t: np.ndarray
    x: np.ndarray
    demand: np.ndarray
    status: RunStatus
    message: str
    nfev: int
    nsteps: int
    nrejected: int


def _grid(t_end: float, dt: float) -> np.ndarray:
    n = round(t_end / dt)
    return np.arange(n + 1) * dt


@dataclass(frozen=True, eq=False)
class LinearSwitch:
    """A switching function affine in the state, g(x) = d + G x (torque demand vs capacity).

    On a Dormand-Prince step the dense output is a quartic in σ, so each component of g is a
    quartic too and its root is found on the polynomial, without evaluating the law again.
    """

    d: np.ndarray
    G: np.ndarray

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.d + np.dot(self.G, x)


@dataclass(frozen=True)
class Bounds:
    """A component of the state that the law keeps in [lower, upper] by projection (the
    estimate θ̂): its rate jumps to zero where it reaches a bound.

    Dormand-Prince ends a step where x_i reaches a bound (:meth:`rows`, affine in x) and
    then puts x_i on the bound exactly (:meth:`snap`), so that the rate there is the
    projected one and the next steps do not straddle the jump (without this the error
    control shrinks the step across it towards zero). RK4 clips x_i to the bounds after each
    step. One of the bounds may be infinite.
    """

    index: int
    lower: float
    upper: float

    def rows(self, dim: int) -> tuple[np.ndarray, np.ndarray]:
        """(d, G) of g = d + G x: x_i - lower and upper - x_i, the finite ones."""
        d, G = [], []
        for bound, sign in ((self.lower, 1.0), (self.upper, -1.0)):
            if math.isfinite(bound):
                row = np.zeros(dim)
                row[self.index] = sign
                d.append(-sign * bound)
                G.append(row)
        return np.array(d), np.array(G).reshape(len(G), dim)

    def snap(self, x: np.ndarray, rate: np.ndarray) -> bool:
        """Put x_i on a bound that it has crossed, or would reach within ``_AT_START`` s at
        its rate, while it moves towards it (in place); True if x changed."""
        i = self.index
        m, r = float(x[i]), float(rate[i])
        if r <= 0.0 and m != self.lower and (m < self.lower or m - self.lower <= -r * _AT_START):
            x[i] = self.lower
            return True
        if r >= 0.0 and m != self.upper and (m > self.upper or self.upper - m <= r * _AT_START):
            x[i] = self.upper
            return True
        return False

    def clip(self, x: np.ndarray) -> None:
        """x_i into [lower, upper] (in place)."""
        i = self.index
        x[i] = min(max(x[i], self.lower), self.upper)


def _with_bounds(switch: Switch | None, bounds: Bounds | None, dim: int) -> Switch | None:
    """The switching functions with the bounds' rows appended."""
    if bounds is None:
        return switch
    d, G = bounds.rows(dim)
    if switch is None:
        return LinearSwitch(d, G)
    if isinstance(switch, LinearSwitch):
        return LinearSwitch(np.concatenate((switch.d, d)), np.vstack((switch.G, G)))
    concat, dot = np.concatenate, np.dot

    def g(t: float, x: np.ndarray) -> np.ndarray:
        return concat((switch(t, x), d + dot(G, x)))

    return g


def _poly_root(c0: float, c1: float, c2: float, c3: float, c4: float) -> float:
    """Root in [0, 1] of c0 + c1 s + ... + c4 s^4, where the value changes sign on [0, 1].

    Safeguarded Newton with bisection, in Python floats.
    """
    a, b = 0.0, 1.0
    fa = c0
    s = 0.5
    fb = c0 + c1 + c2 + c3 + c4
    if fb != fa:
        s = min(max(fa / (fa - fb), 0.0), 1.0)
    for _ in range(60):
        f = c0 + s * (c1 + s * (c2 + s * (c3 + s * c4)))
        if f == 0.0:
            return s
        if (f > 0.0) == (fa > 0.0):
            a, fa = s, f
        else:
            b = s
        df = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * 4.0 * c4))
        nxt = s - f / df if df != 0.0 else 0.5 * (a + b)
        if not a < nxt < b:
            nxt = 0.5 * (a + b)
        if abs(nxt - s) < 1e-14:
            return nxt  # Newton has converged on the root
        if b - a < 1e-14:
            return b  # the bracket has closed on it
        s = nxt
    return b


def _first_root(
    switch: Switch,
    t: float,
    h: float,
    x: np.ndarray,
    k: np.ndarray,
    g0: np.ndarray,
    g1: np.ndarray,
) -> float:
    """Earliest time in (t, t + h] where a component of g changes sign, on the dense output.

    A component that sits on its kink at t (the step before was cut there, and rounding left
    it a hair short of the other side) crosses at σ ≈ 0: that crossing has happened, and it
    must not mask a later one in the same step (two kinks a few ms apart, one joint entering
    saturation as another leaves it). Such roots, within ``_AT_START`` of t, are passed over.
    """
    crossing = np.flatnonzero((g0 > 0) != (g1 > 0))
    if isinstance(switch, LinearSwitch):
        coef = (switch.G[crossing] @ (h * k.T)) @ _P  # (m, 4): σ .. σ^4
        roots = [
            _poly_root(float(g0[i]), *map(float, row))
            for i, row in zip(crossing, coef, strict=True)
        ]
        return t + _earliest(roots, h) * h
    roots = []
    for i in crossing:
        # regula falsi (Illinois) on the dense output
        a, fa, b, fb = 0.0, float(g0[i]), 1.0, float(g1[i])
        side = 0
        for _ in range(60):
            c = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
            xc = x + h * ((_P @ (c**_POW)) @ k)
            fc = float(switch(t + c * h, xc)[i])
            if (fc > 0) == (fb > 0):
                b, fb = c, fc
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                a, fa = c, fc
                if side == 1:
                    fb *= 0.5
                side = 1
            if b - a < 1e-12 or fc == 0.0:
                break
        roots.append(b)
    return t + _earliest(roots, h) * h


_AT_START = 1e-9
"""s: a root closer than this to a step's start is a crossing already made."""


def _earliest(roots: list[float], h: float) -> float:
    """The earliest root σ (in [0, 1] of a step of h s) that is not at the step's start."""
    later = [r for r in roots if r * h > _AT_START]
    return min(later) if later else min(roots)


def _start(f: Rhs, x0: np.ndarray, t_end: float, dt: float):
    """(the output grid, the output array with the first row, the state, the stages with
    the first)."""
    grid = _grid(t_end, dt)
    x = np.array(x0, dtype=float)
    out = np.empty((grid.shape[0], x.shape[0]))
    out[0] = x
    k = np.empty((7, x.shape[0]))
    k[0] = f(0.0, x)
    return grid, out, x, k


def _budget(max_steps: int, t: float) -> str:
    return f"the step budget ({max_steps} steps) ran out at t = {t:.6g} s"


def _underflow(t: float) -> str:
    return f"step size underflow at t = {t:.6g} s"


def _stages(f: Rhs, t: float, x: np.ndarray, h: float, k: np.ndarray) -> np.ndarray:
    """Stages 2 to 7 of a Dormand-Prince step of h from (t, x) into ``k`` (``k[0]`` is the
    first); the 5th-order solution."""
    dot = np.dot
    k[1] = f(t + 0.2 * h, x + (h * _A[1][0]) * k[0])
    k[2] = f(t + 0.3 * h, x + h * dot(_A[2], k[:2]))
    k[3] = f(t + 0.8 * h, x + h * dot(_A[3], k[:3]))
    k[4] = f(t + (8.0 / 9.0) * h, x + h * dot(_A[4], k[:4]))
    k[5] = f(t + h, x + h * dot(_A[5], k[:5]))
    x_new = x + h * dot(_B, k[:6])
    k[6] = f(t + h, x_new)
    return x_new


def _switching(g, t: float, h: float, x, x_new, k, g_now, mode: bytes):
    """(g at the step's end, its sign pattern, the step to a switching point inside the step
    where one is, else None)."""
    g_new = g(t + h, x_new)
    mode_new = (g_new > 0).tobytes()
    if mode_new != mode:
        t_root = _first_root(g, t, h, x, k, g_now, g_new)
        if _AT_START < t_root - t < h * (1.0 - 1e-6):
            return g_new, mode_new, t_root - t
    return g_new, mode_new, None


def _dense_output(out, grid, k_out: int, t: float, h: float, x, k) -> int:
    """Fill the output grid's points in (t, t + h] from the step's dense output; the next
    point to fill."""
    n_out = grid.shape[0]
    j = k_out
    while j < n_out and grid[j] <= t + h + 1e-12:
        j += 1
    if j > k_out:
        sigma = (grid[k_out:j] - t) / h
        powers = sigma[None, :] ** _POW[:, None]
        out[k_out:j] = x + h * ((_P @ powers).T @ k)
    return j


@dataclass(frozen=True)
class Events:
    """What ends or changes a Dormand-Prince run's steps (:func:`dopri5`): ``check(t, x)``,
    why the state is no longer sane (None when it is: the run stops ``"diverged"``);
    ``switch``: g(t, x) (or a :class:`LinearSwitch`) whose components change sign where f is
    not smooth (the demand crossing the motor capacity): a step across such a point is cut to
    end on it, so that no step straddles a kink; ``stops``: increasing times where f is not
    smooth in t (a sampled reference's samples): a step ends on one instead of straddling it;
    ``bounds``: a component the law projects onto an interval (:class:`Bounds`): a step ends
    where it reaches a bound, and it is put on the bound; ``on_stop``: called where a step
    lands on a stop, x = on_stop(t, x) (a sampled controller's sample: f changes there); the
    next step starts afresh from f(t, x), never reusing the stage of the step before (no
    FSAL across a sample)."""

    check: Check | None = None
    switch: Switch | None = None
    stops: np.ndarray | None = None
    bounds: Bounds | None = None
    on_stop: OnStop | None = None


_NO_EVENTS = Events()


def dopri5(
    f: Rhs,
    x0: np.ndarray,
    t_end: float,
    dt: float,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-9,
    max_step: float = 0.02,
    max_steps: int = 1_000_000,
    events: Events = _NO_EVENTS,
) -> Integration:
    """Integrate x' = f(t, x) from 0 to t_end; the state at t = 0, dt, 2 dt, ...

    Error control on the max norm of ``err / (atol + rtol |x_new|)`` (a state that stays
    constant, such as an inert θ̂, does not change the steps). ``max_steps``: the budget of
    steps (accepted, rejected and cut); a run that exhausts it stops ``"out_of_budget"``.
    ``events``: what ends or changes the steps (:class:`Events`).
    """
    check, bounds, on_stop = events.check, events.bounds, events.on_stop
    grid, out, x, k = _start(f, x0, t_end, dt)
    n_out, dim = out.shape
    t, t_final, k_out = 0.0, float(grid[-1]), 1
    h = min(max_step, dt, t_final)
    nfev, nsteps, nrej, attempts, h_resume = 1, 0, 0, 0, 0.0
    status, message = RunStatus.COMPLETED, ""
    g, E = _with_bounds(events.switch, bounds, dim), _E
    g_now = g(t, x) if g is not None else None
    mode = (g_now > 0).tobytes() if g_now is not None else b""
    stops = _Stops(events.stops, t_final)
    while t < t_final and k_out < n_out:
        if (attempts := attempts + 1) > max_steps:  # accepted, rejected and cut steps
            status, message = RunStatus.OUT_OF_BUDGET, _budget(max_steps, t)
            break
        h = min(h, t_final - t)
        h, h_resume, landing = stops.cut(t, h, h_resume)
        x_new = _stages(f, t, x, h, k)
        nfev += 6
        err = float(np.abs((h * np.dot(E, k)) / (atol + rtol * np.abs(x_new))).max())
        if not err <= 1.0:  # also catches NaN
            nrej += 1
            h *= 0.2 if not math.isfinite(err) else max(0.2, 0.9 * err**-0.2)
            if h < 1e-12 * max(1.0, t):
                status, message = RunStatus.STEP_UNDERFLOW, _underflow(t)
                break
            continue
        if g is not None:
            g_new, mode_new, cut = _switching(g, t, h, x, x_new, k, g_now, mode)
            if cut is not None:  # cut the step at the switching point and take it again
                h_resume, h = max(h_resume, h), cut
                continue
            g_now, mode = g_new, mode_new
        k_out = _dense_output(out, grid, k_out, t, h, x, k)
        t, x = (stops.next if landing and on_stop is not None else t + h), x_new
        k[0] = k[6]
        nsteps += 1
        if landing and on_stop is not None:
            x = on_stop(t, x)
            stops.passed()
            nfev, g_now, mode = _restart(f, g, t, x, k, nfev)
        if bounds is not None and bounds.snap(x, k[0]):
            nfev, g_now, mode = _restart(f, g, t, x, k, nfev)
        reason = check(t, x) if check is not None else None
        if reason:
            status, message = RunStatus.DIVERGED, reason
            break
        factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err**-0.2)
        h, h_resume = min(max_step, max(h * factor, h_resume)), 0.0
    return Integration(grid[:k_out], out[:k_out], status, message, nfev, nsteps, nrej)


def _restart(f: Rhs, g, t: float, x: np.ndarray, k: np.ndarray, nfev: int):
    """f changed at t (a sample, the estimate put on its bound): the next step starts from
    f(t, x) afresh, and the switching functions from there; (nfev, g, its signs)."""
    k[0] = f(t, x)
    if g is None:
        return nfev + 1, None, b""
    g_now = g(t, x)
    return nfev + 1, g_now, (g_now > 0).tobytes()


class _Stops:
    """The times a run's steps must land on (:attr:`Events.stops` within the run)."""

    def __init__(self, stops: np.ndarray | None, t_final: float) -> None:
        self.at = [] if stops is None else [float(s) for s in stops if 0.0 < s < t_final]
        self.k = 0

    @property
    def next(self) -> float:
        return self.at[self.k]

    def cut(self, t: float, h: float, h_resume: float) -> tuple[float, float, bool]:
        """(the step, the step to resume with, whether it lands on the next stop): a step
        that would cross the next stop ends on it."""
        at = self.at
        if not at:
            return h, h_resume, False
        while self.k < len(at) and at[self.k] <= t + _AT_START:
            self.k += 1
        if self.k < len(at) and t + h > at[self.k]:
            return at[self.k] - t, max(h_resume, h), True
        return h, h_resume, self.k < len(at) and t + h == at[self.k]

    def passed(self) -> None:
        self.k += 1


def rk4(
    f: Rhs,
    x0: np.ndarray,
    t_end: float,
    dt: float,
    *,
    substeps: int = 1,
    check: Check | None = None,
    bounds: Bounds | None = None,
    every: int = 0,
    on_stop: OnStop | None = None,
) -> Integration:
    """Classical RK4 with ``substeps`` equal steps per output interval ``dt``.

    Its cost is known in advance (``4 substeps t_end / dt`` evaluations): the caller bounds it.
    ``bounds``: a component the law projects onto an interval, clipped to it after each step.
    ``every``, ``on_stop``: x = on_stop(t, x) before every ``every``-th step (a sampled
    controller's sample, at a whole number of steps; t = 0 is the caller's).
    """
    grid = _grid(t_end, dt)
    x = np.array(x0, dtype=float)
    out = np.empty((grid.shape[0], x.shape[0]))
    out[0] = x
    h = dt / substeps
    status, message = RunStatus.COMPLETED, ""
    k_out = 1
    for k_out in range(1, grid.shape[0]):
        t0 = grid[k_out - 1]
        for s in range(substeps):
            t = t0 + s * h
            if on_stop is not None and every and ((k_out - 1) * substeps + s) % every == 0:
                if (k_out - 1) * substeps + s > 0:
                    x = on_stop(t, x)
            k1 = f(t, x)
            k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
            k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
            k4 = f(t + h, x + h * k3)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if bounds is not None:
                bounds.clip(x)
        out[k_out] = x
        if check is not None:
            reason = check(grid[k_out], x)
            if reason:
                status, message = RunStatus.DIVERGED, reason
                break
    else:
        k_out = grid.shape[0] - 1
    n = k_out + 1
    steps = (n - 1) * substeps
    return Integration(grid[:n], out[:n], status, message, 4 * steps, steps, 0)
