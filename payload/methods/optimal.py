"""The optimal-control capacity: the largest payload a torque history within the motor
capacity moves from rest at q0 to rest at qf in T, computed over spline motions to within an
estimated gap of the optimum over all motions (the bound the paper compares with, Korayem et
al.: 5.9 kg against the adaptive 5.4 kg).

Direct collocation. q(t) is a clamped cubic B-spline on ``knots`` uniform intervals with
its first two and last two control points fixed at q0 and qf: q(0) = q0, q(T) = qf and
q̇(0) = q̇(T) = 0 are built in, and q̈ is piecewise linear and continuous. Each mesh's answer
is a payload the motors do carry; it rises to the optimum as the square of the interval, and
:func:`optimal_capacity` doubles the mesh until the estimated gap is below a tolerance
(:data:`payload.problem.settings.OPTIMAL_GAP`). At collocation points (each interval's two
ends, from inside, and its middle) τ = κ(q, q̇, q̈) + Φ(q, q̇, q̈) m_p must lie within the
motor bounds, and (with the task's ``limits``) q and q̇ within the joint limits; the
motors must also hold the payload at rest at q0 and at qf (the task starts and ends at
rest), which bounds m_p in closed form: a task whose ends cannot be held even without
payload raises :class:`~payload.exceptions.InfeasibleAtZero`. The
nonlinear program max m_p is solved by IPOPT (through CasADi, with the sparse constraint
Jacobian: :mod:`payload.methods.optimal_ipopt`) or by SLSQP, with exact gradients from Pinocchio's
analytical RNEA derivatives.

The answer counts (status ``FOUND``) only when all of these hold: the solver reports convergence,
the torque stays within the bounds on the whole output grid to :data:`VIOLATION_TOL` (and the
motion within the joint limits), and the open-loop simulation of the optimal torques with that
payload, shot interval by interval from the planned states (:func:`check_open_loop`), stays
within the task's tolerance of the planned motion (which ends at the goal). Otherwise the
status is ``NOT_CONVERGED``, the reasons say which failed, and ``capacity`` is None (the
program's last payload stays in ``payload``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import minimize

from adaptive import ControlLaw, Reference, SimulationResult, simulate
from adaptive.laws import BoundLaw
from robot import Arm, MotorLimits
from robot.checks import keywords, known, number, whole

from ..blas import on_one_thread
from ..config.options import OptimalOptions
from ..exceptions import InfeasibleAtZero, SearchError
from ..problem.capacity import SOLVERS, Binding, BindingKind, Capacity, Motion
from ..problem.capacity_problem import CapacityProblem
from ..problem.limits import excess as limit_excess
from ..problem.limits import first_violation
from ..problem.settings import MAX_PAYLOAD, OPTIMAL_GAP, OPTIMAL_UPPER
from ..problem.status import Status
from ..problem.task import Task
from ..progress import ProgressCallback, tracker
from .holding import Holding, holding_capacity
from .optimal_heat import Heat, hottest_at, overheated

DEFAULT_KNOTS = 20
MAX_KNOTS = 400
MAX_GRID = 200_000
"""The most samples of the output grid (duration / dt + 1)."""
_DEGREE = 3
"""The B-spline's degree: piecewise-linear accelerations, so the torque can follow its bound
within an interval (the capacity converges as the square of the interval; degree 2 gave
piecewise-constant ones and a first-order gap: 55.17, 56.12, 56.59 kg on Fig. 5 at 20, 40,
80 knots against the optimum's 57.05)."""
CONVERGE = OPTIMAL_GAP
"""The estimated relative gap to the optimum below which the refinement stops."""
_RICHARDSON = 3.0
"""2^2 - 1: a second-order method's gap after a doubling, in units of the doubling's change."""
REFINE_KNOTS = 320
"""The finest mesh the refinement solves (intervals)."""
HEAT_KNOTS = 80
"""The finest mesh of a program with the motors' heat (its solves cost seconds each)."""
_REFINEMENTS = 4
_REFINEMENTS_HEAT = 10
"""With the heat the torque rides its bound over whole arcs, and each refinement moves them a
little: UR5's 20-knot program met the bounds on the grid after four refinements warm-started,
seven cold (measured)."""
_REFINE_TOL = 1e-7
"""N m: the largest excess of |τ| over the bound on the output grid before refining."""
_HOLDING_TIE = 1e-6
"""Relative: an optimal capacity this close to the holding capacity is bound by holding."""
VIOLATION_TOL = 1e-6
"""N m: the largest excess of |τ| over the motor bound on the output grid of an answer."""


class _Spline:
    """The clamped cubic B-spline basis on [0, T] and the map from free variables to q."""

    def __init__(self, task: Task, knots: int, straight: bool = False) -> None:
        if not (isinstance(knots, int) and knots >= 3):
            raise SearchError(f"knots must be a whole number >= 3, got {knots!r}")
        self.T = task.duration
        self.knots = knots
        inner = np.linspace(0.0, self.T, knots + 1)
        self.breaks = inner  # the intervals' ends
        k = _DEGREE
        self.t_knots = np.concatenate(([0.0] * k, inner, [self.T] * k))
        self.n_basis = knots + k
        self.basis = BSpline(self.t_knots, np.eye(self.n_basis), k, extrapolate=False)
        self.d1 = self.basis.derivative(1)
        self.d2 = self.basis.derivative(2)
        self.q0, self.qf = task.q0, task.qf
        self.nv = task.q0.shape[0]
        self.n_free = self.n_basis - 4  # P0 = P1 = q0, P_{n-2} = P_{n-1} = qf
        # the program's variables y give the free control points as offset + D y: all of
        # them (any path), or one σ_j per control point on the straight line from q0 to qf,
        # P_j = q0 + σ_j (qf - q0) (a B-spline's control points on a line keep it there)
        if straight:
            self.offset = np.tile(self.q0, self.n_free)
            self.D = np.kron(np.eye(self.n_free), (self.qf - self.q0)[:, None])
        else:
            self.offset, self.D = None, None
        self.n_vars = self.n_free if straight else self.n_free * self.nv

    def free_points(self, y: np.ndarray) -> np.ndarray:
        """The free control points (n_free * nv,) from the program's variables y."""
        return y if self.D is None else self.offset + self.D @ y

    def chain(self, jacobian: np.ndarray) -> np.ndarray:
        """A Jacobian over (free control points, m) as one over (y, m)."""
        if self.D is None:
            return jacobian
        return np.concatenate((jacobian[:, :-1] @ self.D, jacobian[:, -1:]), axis=1)

    def matrices(self, t: np.ndarray):
        """Basis values and derivatives at t, each (len(t), n_basis)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.T)
        B = [np.nan_to_num(f(t)) for f in (self.basis, self.d1, self.d2)]
        return B

    def motion(self, P: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ at times t of the spline with control points P."""
        B0, B1, B2 = self.matrices(t)
        return B0 @ P, B1 @ P, B2 @ P

    def control_points(self, free: np.ndarray) -> np.ndarray:
        """(n_basis, nv) control points from the free ones (n_free * nv,)."""
        P = np.empty((self.n_basis, self.nv))
        P[:2] = self.q0
        P[-2:] = self.qf
        P[2:-2] = self.free_points(free).reshape(self.n_free, self.nv)
        return P

    def fit(self, reference: Reference) -> np.ndarray:
        """Free control points that best fit a reference motion (least squares on q)."""
        t = np.linspace(0.0, self.T, 8 * self.knots + 1)
        B0 = self.matrices(t)[0]
        q = reference.sample(t)[0]
        rhs = (
            q
            - B0[:, :2].sum(axis=1, keepdims=True) * self.q0
            - B0[:, -2:].sum(axis=1, keepdims=True) * self.qf
        )
        free, *_ = np.linalg.lstsq(B0[:, 2:-2], rhs, rcond=None)
        if self.D is None:
            return free.reshape(-1)
        y, *_ = np.linalg.lstsq(self.D, free.reshape(-1) - self.offset, rcond=None)
        return y

    def collocation_times(self) -> np.ndarray:
        starts, h = self.breaks[:-1], np.diff(self.breaks)
        eps = 1e-9 * h
        return np.sort(np.concatenate((starts + eps, starts + 0.5 * h, starts + h - eps)))


@dataclass(frozen=True, eq=False)
class OptimalCapacity:
    """The optimal-control capacity (kg) and the motion behind it.

    ``capacity`` is the answer in kg, or None when ``status`` is not an answer (then
    ``reasons`` says what failed); ``payload`` is the program's last payload either way.
    ``message`` is the solver's (IPOPT's return status or SLSQP's message), ``success`` its
    flag; ``knots`` the spline's intervals where it ended (IPOPT doubles them on failure).
    Arrays on a uniform grid: ``t`` (s), ``q`` (rad), ``v`` (rad/s), ``a`` (rad/s²) and the
    torque ``tau`` (N m) at ``payload``. ``max_violation`` is the worst excess of |τ| over the
    bound on that grid (N m, 0 if none); ``check`` is the open-loop simulation of ``tau``
    with that payload and ``residual`` the largest distance (m) of the payload frame from
    its planned position at the end of a knot interval (:func:`check_open_loop`).
    ``holding`` is the holding capacity at q0 and qf (:mod:`payload.methods.holding`) that bounds
    the program's payload.
    """

    capacity: float | None
    status: Status
    payload: float
    message: str
    reasons: tuple[str, ...]
    success: bool
    iterations: int
    max_violation: float
    wall_time: float
    knots: int
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    residual: float | None = None
    check: SimulationResult | None = field(default=None, repr=False)
    holding: Holding | None = field(default=None, repr=False)
    refinement: tuple[tuple[int, float | None], ...] = ()
    last_change: float | None = None

    def __repr__(self) -> str:  # the answer and the solver's word, not the motion's arrays
        return (
            f"OptimalCapacity(capacity={self.capacity!r}, status={self.status.value!r}, "
            f"knots={self.knots}, message={self.message!r}, iterations={self.iterations}, "
            f"max_violation={self.max_violation:.3g}, wall_time={self.wall_time:.3g})"
        )

    @property
    def estimated_gap(self) -> float | None:
        """The relative gap to the optimum, estimated from the last refinement (or None)."""
        return None if self.last_change is None else abs(self.last_change) / _RICHARDSON

    def to_dict(self) -> dict:
        return {
            "capacity": self.capacity,
            "status": self.status.value,
            "payload": self.payload,
            "message": self.message,
            "reasons": list(self.reasons),
            "success": self.success,
            "iterations": self.iterations,
            "max_violation": self.max_violation,
            "wall_time": self.wall_time,
            "knots": self.knots,
            "residual": self.residual,
            "refinement": [list(r) for r in self.refinement],
            "last_change": self.last_change,
            "estimated_gap": self.estimated_gap,
        }


class _Problem:
    """Objective, constraints and their exact Jacobian, sparse (IPOPT) or dense (SLSQP).

    A torque constraint at collocation time k depends on the control points whose basis is
    nonzero at k (degree + 1 of them) and on the payload: the Jacobian's structure
    (:attr:`rows`, :attr:`cols`) is fixed by the mesh, its values (:meth:`jacobian_values`)
    are computed for those entries only."""

    def __init__(self, arm: Arm, spline: _Spline, motor: MotorLimits, times: np.ndarray) -> None:
        self.arm, self.spline, self.motor = arm, spline, motor
        self.tc = times
        self.B0, self.B1, self.B2 = spline.matrices(self.tc)
        self.n = arm.nv
        self.scale = motor.stall  # constraints in units of the stall torque
        self._structure()

    def _structure(self) -> None:
        n, nk, nf = self.n, self.tc.shape[0], self.spline.n_free
        free = np.stack((self.B0, self.B1, self.B2))[:, :, 2 : 2 + nf]  # (3, nk, nf)
        self._k, self._j = np.nonzero(np.any(free != 0, axis=0))  # (sample, free point) pairs
        self._basis = free[:, self._k, self._j]  # (3, P)
        i = np.arange(n)
        row = self._k[:, None] * n + i[None, :]  # (P, n): the torque rows of each pair
        if self.spline.D is None:  # a block per pair: joint i's torque, point j's joint c
            rows = np.broadcast_to(row[:, :, None], (row.shape[0], n, n))
            cols = self._j[:, None, None] * n + i[None, None, :]
            cols = np.broadcast_to(cols, rows.shape)
        else:  # a column per pair: σ_j
            rows, cols = row, np.broadcast_to(self._j[:, None], row.shape)
        payload_rows = np.arange(nk * n)
        n_vars = self.spline.n_vars
        one = np.concatenate((rows.ravel(), payload_rows))
        one_cols = np.concatenate((cols.ravel(), np.full(nk * n, n_vars)))
        self.rows = np.concatenate((one, one + nk * n))  # upper bounds, then lower bounds
        self.cols = np.concatenate((one_cols, one_cols))
        self.shape = (2 * nk * n, n_vars + 1)

    @property
    def keys(self) -> list[tuple]:
        """Each row's (side, joint, time): a warm start's multipliers follow them."""
        return [(side, i, float(t)) for side in ("upper", "lower") for t in self.tc
                for i in range(self.n)]  # fmt: skip

    def unpack(self, x: np.ndarray):
        P = self.spline.control_points(x[:-1])
        return P, x[-1]

    def motion(self, x: np.ndarray):
        P, m = self.unpack(x)
        return self.B0 @ P, self.B1 @ P, self.B2 @ P, m

    def constraints(self, x: np.ndarray) -> np.ndarray:
        q, v, a, m = self.motion(x)
        m = max(m, 0.0)
        tau = self.arm.motor_torques(q, v, a, m)
        lo, hi = self.motor.bounds(v)
        return np.concatenate(((hi - tau) / self.scale, (tau - lo) / self.scale), axis=None)

    def jacobian_values(self, x: np.ndarray) -> np.ndarray:
        """The Jacobian's values at (:attr:`rows`, :attr:`cols`)."""
        q, v, a, m = self.motion(x)
        m = max(m, 0.0)
        n = self.n
        # dτ_k/dP_j = dτ/dq B0[k, j] + dτ/dv B1[k, j] + dτ/da B2[k, j], free j only
        derivatives = np.stack(self.arm.torque_derivatives(q, v, a, m))  # (3, nk, n, n)
        drives = self.arm.drives
        if drives.has_friction:  # the joints' friction: d/dv of b v + f_c tanh(v / v_s)
            idx = np.arange(self.n)
            derivatives[1][:, idx, idx] += drives.friction_slope(v)
        block = np.einsum("spic,sp->pic", derivatives[:, self._k], self._basis)  # (P, n, n)
        # the bounds move with v for speed-torque motors: d(hi)/dx = -K2 dv/dx, and v_i
        # depends on point j's joint i through B1[k, j]
        dlo, dhi = self.motor.bound_slopes(v)
        b1 = self._basis[1][:, None]  # (P, 1)
        scale = self.scale[None, :]
        payload = self.arm.payload_regressors(q, v, a).reshape(-1)  # (nk n,)
        eye = np.eye(n)
        if self.spline.D is None:
            upper = (dhi[self._k][:, :, None] * b1[:, :, None] * eye - block) / scale[:, :, None]
            lower = (block - dlo[self._k][:, :, None] * b1[:, :, None] * eye) / scale[:, :, None]
        else:
            dq = self.spline.qf - self.spline.q0
            upper = (dhi[self._k] * b1 * dq - block @ dq) / scale
            lower = (block @ dq - dlo[self._k] * b1 * dq) / scale
        s = np.tile(self.scale, q.shape[0])
        return np.concatenate((upper.ravel(), -payload / s, lower.ravel(), payload / s))

    def hessian(self, x: np.ndarray, lam: np.ndarray, lift) -> np.ndarray:
        """Σ λ ∇²g over the program's variables, dense (:mod:`payload.methods.optimal_hessian`;
        ``lift`` at :attr:`tc`): the bounds are linear in q̇, so only τ is curved."""
        from .optimal_hessian import point_hessians

        q, v, a, m = self.motion(x)
        upper, lower = lam.reshape(2, q.shape[0], self.n)
        mu = (lower - upper) / self.scale
        return lift.lift(point_hessians(self.arm, q, v, a, max(m, 0.0), mu))

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """The dense Jacobian (for SLSQP)."""
        J = np.zeros(self.shape)
        np.add.at(J, (self.rows, self.cols), self.jacobian_values(x))
        return J


class _Limits:
    """The joint limits at the collocation points: linear in the free control points.

    q(t_k) = B0[k] P and q̇(t_k) = B1[k] P, so lower <= q <= upper and |q̇| <= q̇_max are
    rows of a constant matrix over x (the payload's column is zero). Only finite limits
    give rows.
    """

    def __init__(self, arm: Arm, spline: _Spline, times: np.ndarray) -> None:
        # q and q̇ are piecewise cubic and quadratic: bounded at the knots, the midpoints
        # and the refinement's times (where the motion was seen to exceed a limit); points
        # just inside an interval's ends would repeat the knots' rows and leave SLSQP with a
        # degenerate linearisation.
        knots = spline.breaks
        middles = 0.5 * (knots[:-1] + knots[1:])
        at = np.unique(np.concatenate((knots, middles, times)))
        B0, B1, _ = spline.matrices(at)
        lower, upper = arm.position_limits
        vmax = arm.velocity_limits
        n, nf = arm.nv, spline.n_free
        rows, offsets, keys = [], [], []
        for kind, (B, values, sign) in enumerate((
            (B0, upper, 1.0),
            (B0, lower, -1.0),
            (B1, vmax, 1.0),
            (B1, -vmax, -1.0),
        )):  # fmt: skip
            # the part of q (or q̇) set by the fixed control points q0, q0, ..., qf, qf
            ends = B[:, :2].sum(axis=1)[:, None], B[:, -2:].sum(axis=1)[:, None]
            fixed = ends[0] * spline.q0 + ends[1] * spline.qf
            for i in np.flatnonzero(np.isfinite(values)):
                row = np.zeros((B.shape[0], nf * n + 1))
                row[:, i : nf * n : n] = -sign * B[:, 2 : 2 + nf]
                rows.append(row)
                offsets.append(sign * (values[i] - fixed[:, i]))
                keys.extend(("limit", kind, int(i), float(t)) for t in at)
        # constraint: offset + row @ x >= 0, i.e. sign (limit - q) >= 0; rows that no
        # control point moves (q0 and qf themselves, at rest) are checked up front
        G = np.vstack(rows) if rows else np.zeros((0, nf * n + 1))
        d = np.concatenate(offsets) if offsets else np.zeros(0)
        if spline.D is not None:  # over the program's variables
            d = d + G[:, :-1] @ spline.offset
            G = spline.chain(G)
        moving = np.abs(G).max(axis=1, initial=0.0) > 0
        self.G, self.d = G[moving], d[moving]
        self.keys = [k for k, keep in zip(keys, moving, strict=True) if keep]
        """Each row's (kind, joint, time): a warm start's multipliers follow them."""

    def __bool__(self) -> bool:
        return self.G.shape[0] > 0

    def fun(self, x: np.ndarray) -> np.ndarray:
        return self.d + self.G @ x

    def jac(self, x: np.ndarray) -> np.ndarray:
        return self.G


class _Resampled:
    """A previous solution's motion as a reference to fit (warm start with more knots)."""

    def __init__(self, result: OptimalCapacity) -> None:
        self.result = result

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        r = self.result
        q = np.stack([np.interp(t, r.t, column) for column in r.q.T], axis=-1)
        return q, None, None


class _OpenLoop(ControlLaw):
    """A torque history τ(t) applied open loop (to check an optimal motion by simulation)."""

    def __init__(self, torque: Callable[[np.ndarray], np.ndarray]) -> None:
        self.torque = torque

    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        return _BoundOpenLoop(self.torque)


class _BoundOpenLoop(BoundLaw):
    def __init__(self, torque: Callable[[np.ndarray], np.ndarray]) -> None:
        self._at = torque
        self.z0 = np.zeros(0)

    def torque(self, t, q, v, z):  # type: ignore[override]
        return self._at(np.array([t]))[0]

    def torque_batch(self, t, q, v, z):  # type: ignore[override]
        return self._at(t)


@keywords(SearchError)
@on_one_thread
def optimal_capacity(
    arm: Arm,
    task: Task,
    knots: int = DEFAULT_KNOTS,
    *,
    converge: float = CONVERGE,
    max_knots: int = REFINE_KNOTS,
    **options: object,
) -> OptimalCapacity:
    """Maximise m_p over motions from (q0, 0) to (qf, 0) in T with τ within the bounds,
    refining the mesh until the answer stops changing.

    The program (:func:`solve_mesh`, whose keyword arguments ``options`` are) is solved on
    ``knots`` uniform intervals, then again on twice as many, warm-started from the last
    motion, until the estimated gap to the optimum is below ``converge`` (relative; default
    0.25 %, :data:`payload.problem.settings.OPTIMAL_GAP`) or the next mesh would have more than
    ``max_knots`` intervals. Each mesh's answer
    is a payload the motors do carry (its motion checked open loop); it rises towards the
    continuous optimum as the mesh refines, as the square of the interval (measured: Fig. 5
    56.591, 56.936, 57.024, 57.046 kg at 20, 40, 80, 160 knots; the changes fall by 4 each
    time), so the gap left after a doubling is about a third of its change, the estimate
    used. ``refinement`` lists (knots, capacity) of every mesh, ``last_change`` the last
    relative change and ``estimated_gap`` a third of it. Refinement that stops at
    ``max_knots`` (or whose finer mesh fails) before converging answers ``AT_LEAST`` the last
    capacity, saying so; ``converge=0`` solves one mesh. An answer at the holding capacity
    (:mod:`payload.methods.holding`), which bounds every motion, is the optimum: not refined.
    """
    converge = number("converge", converge, 0.0, 1.0, SearchError)
    max_knots = whole("max_knots", max_knots, 3, MAX_KNOTS, SearchError)
    start = time.perf_counter()
    result = solve_mesh(arm, task, knots, **options)
    mesh = MeshSettings(arm, Task.require(task), **{**options, "more_knots": 0})  # type: ignore[arg-type]
    history = [(result.knots, result.capacity)]
    change, iterations = None, result.iterations
    refinable = (Status.FOUND, Status.UNVERIFIED)
    holding = result.holding.capacity if result.holding is not None else math.inf
    if result.capacity is not None and result.capacity >= holding * (1.0 - _HOLDING_TIE):
        converge = 0.0  # at the holding capacity, the bound of every motion: the optimum
    while converge > 0 and result.status in refinable and 2 * result.knots <= max_knots:
        finer = _solve_mesh(mesh, 2 * result.knots, result)
        iterations += finer.iterations
        if finer.status not in refinable:
            break  # a finer mesh that fails does not undo the coarser answer
        history.append((finer.knots, finer.capacity))
        change = (finer.capacity - result.capacity) / max(result.capacity, 1e-12)
        result = finer
        if abs(change) / _RICHARDSON < converge:
            break
    unsettled = (
        converge > 0
        and result.status == Status.FOUND
        and (change is None or abs(change) / _RICHARDSON >= converge)
    )
    reasons = result.reasons
    status = result.status
    if unsettled:
        last = "no finer mesh solved" if change is None else f"last change {100 * change:.3g} %"
        reasons = (
            *reasons,
            f"the mesh refinement stopped at {result.knots} knots before the capacity settled "
            f"to {100 * converge:g} % ({last}): the optimum is at least this",
        )
        status = Status.AT_LEAST
    capacity = result.capacity
    if capacity is not None and capacity > holding:  # IPOPT's bounds are relaxed by 1e-8:
        capacity = holding  # the holding capacity bounds every rest-to-rest motion
    return replace(
        result,
        capacity=capacity,
        status=status,
        reasons=reasons,
        refinement=tuple(history),
        last_change=change,
        iterations=iterations,
        wall_time=time.perf_counter() - start,
    )


@dataclass(frozen=True, eq=False)
class MeshSettings:
    """The settings of one mesh's solve (:func:`solve_mesh`'s keywords), checked when made."""

    arm: Arm
    task: Task
    motor: MotorLimits | None = None
    upper: float = OPTIMAL_UPPER
    dt: float = 1e-3
    max_iterations: int = 500
    tol: float = 1e-9
    check: bool = True
    straight: bool = False
    solver: str = "ipopt"
    progress: ProgressCallback | bool | None = None
    more_knots: int = 2

    def __post_init__(self) -> None:
        arm, task = self.arm, Task.require(self.task)
        task.check(arm)
        motor = self.motor
        if motor is None:
            motor = arm.motor_limits()
        elif not isinstance(motor, MotorLimits) or motor.nv != arm.nv:
            raise SearchError(
                f"motor must be a robot.MotorLimits for {arm.nv} joints, got {motor!r}"
            )
        if self.solver not in SOLVERS:
            raise SearchError(f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        checked = {
            "motor": motor,
            "more_knots": whole("more_knots", self.more_knots, 0, 8, SearchError),
            "upper": number("upper", self.upper, 0.0, MAX_PAYLOAD, SearchError, "kg",
                            low_open=True),
            "dt": number("dt", self.dt, 0.0, task.duration, SearchError, "s (duration)",
                         low_open=True),
            "max_iterations": whole("max_iterations", self.max_iterations, 1, 100_000,
                                    SearchError),
            "tol": number("tol", self.tol, 0.0, 1.0, SearchError, low_open=True),
            "straight": bool(self.straight),
        }  # fmt: skip
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def grid(self, knots: int) -> np.ndarray:
        """The times of the returned motion and of the violation check."""
        n_grid = max(round(self.task.duration / self.dt), 10 * knots) + 1
        if n_grid > MAX_GRID:
            raise SearchError(f"duration / dt gives {n_grid} samples, more than {MAX_GRID}")
        return np.linspace(0.0, self.task.duration, n_grid)


@on_one_thread
def solve_mesh(
    arm: Arm, task: Task, knots: int = DEFAULT_KNOTS, **settings: object
) -> OptimalCapacity:
    """Maximise m_p over motions from (q0, 0) to (qf, 0) in T with τ within the bounds, on
    one mesh (:func:`optimal_capacity` refines it).

    Args (the keywords are :class:`MeshSettings`' fields):
        knots: uniform intervals of the cubic B-spline (default 20); the capacity
            approaches the continuous optimum from below as they grow.
        motor: the motor capacity (default the arm's constant effort limits), e.g.
            ``MotorLimits.speed_torque(K1, K2)`` for Korayem's motors.
        upper: bound on m_p in the program, kg; an answer at it is ``AT_LEAST``.
        dt: grid of the returned motion and of the violation check, s (at least
            ``10 knots`` samples are taken).
        max_iterations, tol: SLSQP's iteration limit and tolerance.
        check: simulate the optimal torques open loop, interval by interval, and require
            the payload frame within the task's tolerance of the planned motion (which ends
            at the goal); without it an answer is ``UNVERIFIED``.
        straight: restrict the motion to the straight joint-space path from q0 to qf (only
            its timing is free): the optimal program's answer to the path capacity's
            question (:mod:`payload.methods.path`).
        solver: ``"ipopt"`` (the default: IPOPT through CasADi with the sparse constraint
            Jacobian and a limited-memory Hessian, :mod:`payload.methods.optimal_ipopt`) or
            ``"slsqp"`` (scipy's dense SQP: a little faster on easy tasks, but its cost grows
            as the cube of the knots; see the README for the measurements).
        progress: with IPOPT, a function of each iteration's :class:`~payload.progress.Step`
            (True: a line on stderr; default none).
        more_knots: with IPOPT, when the program fails at ``knots`` (found infeasible, or
            not converged) it is solved again with twice the knots, warm-started from the
            last motion, up to this many times (the result's ``knots`` says where it ended).
    """
    names = [f for f in MeshSettings.__dataclass_fields__ if f not in ("arm", "task")]
    known("solve_mesh()", settings, names, SearchError)
    mesh = MeshSettings(arm, Task.require(task), **settings)  # type: ignore[arg-type]
    return _solve_mesh(mesh, whole("knots", knots, 3, MAX_KNOTS, SearchError))


def _solve_mesh(mesh: MeshSettings, knots: int, start: OptimalCapacity | None = None):
    """:func:`solve_mesh` with checked settings, warm-started from ``start``; when it fails
    with IPOPT it is solved again with twice the knots (up to ``mesh.more_knots`` times)."""
    began = time.perf_counter()
    arm, task = mesh.arm, mesh.task
    grid = mesh.grid(knots)
    spline = _Spline(task, knots, straight=mesh.straight)
    first = task.quintic() if start is None else _Resampled(start)
    x = np.concatenate((spline.fit(first), [0.0 if start is None else start.payload]))
    # at rest at q0 before the motion and at qf after it: the motors must hold the payload
    # there (v = a = 0), which bounds m directly (raises InfeasibleAtZero if they cannot)
    holding = holding_capacity(arm, task, mesh.motor)
    bounds = [(None, None)] * (x.shape[0] - 1) + [(0.0, min(mesh.upper, holding.capacity))]
    res, x, motion, iterations, reasons = _refine(mesh, spline, x, bounds, grid)
    result, reasons = _judge(mesh, res, motion, grid, knots, holding, iterations, reasons)
    residual, run = None, None
    if mesh.check and not reasons:
        run, residual = check_open_loop(arm, task, result, mesh.motor, x=x, spline=spline)
        if not run.completed:
            reasons.append(f"the open-loop check did not complete: {run.message}")
        elif not residual <= task.tolerance:
            reasons.append(
                f"the open-loop check strays {residual * 1e3:.3g} mm from the planned motion "
                f"(tolerance {task.tolerance * 1e3:g} mm)"
            )
    if reasons and mesh.solver == "ipopt" and mesh.more_knots > 0 and 2 * knots <= MAX_KNOTS:
        fewer = replace(mesh, more_knots=mesh.more_knots - 1)
        again = _solve_mesh(fewer, 2 * knots, replace(result, reasons=tuple(reasons)))
        return replace(again, wall_time=time.perf_counter() - began,
                       iterations=iterations + again.iterations)  # fmt: skip
    m = result.payload
    if reasons:
        status, capacity = Status.NOT_CONVERGED, None
    elif not mesh.check:
        status, capacity = Status.UNVERIFIED, m
    elif m >= mesh.upper * (1.0 - 1e-9):
        status, capacity = Status.AT_LEAST, m
    else:
        status, capacity = Status.FOUND, m
    return replace(
        result, capacity=capacity, status=status, reasons=tuple(reasons),
        wall_time=time.perf_counter() - began, residual=residual, check=run,
    )  # fmt: skip


def _refine(mesh: MeshSettings, spline: _Spline, x: np.ndarray, bounds: list, grid: np.ndarray):
    """Solve on the collocation times, then again with the worst instants between them added
    as collocation points, until the bounds hold on the whole grid (at most
    :data:`_REFINEMENTS` times, :data:`_REFINEMENTS_HEAT` with the heat, whose quadrature
    doubles its points where the grid's RMS exceeds it, and whose IPOPT solves start from the
    last one's multipliers): (the last solve, x, the motion, iterations, reasons)."""
    arm, task = mesh.arm, mesh.task
    times = base_times = spline.collocation_times()
    iterations = 0
    reasons: list[str] = []
    motion = _evaluate(arm, spline, mesh.motor, x, grid)
    res = None
    heat = Heat(arm, spline, task) if arm.drives.has_thermal else None
    duals = None
    for _ in range((_REFINEMENTS_HEAT if heat else _REFINEMENTS) + 1):
        problem = _Problem(arm, spline, mesh.motor, times)
        limits = _Limits(arm, spline, times[~np.isin(times, base_times)]) if task.limits else None
        if mesh.solver == "slsqp":
            res = _slsqp(problem, limits, x, bounds, mesh.max_iterations, mesh.tol, heat)
        else:
            keys = _row_keys(problem, limits, heat)
            warm = None if duals is None else (duals[0], np.array([duals[1].get(k, 0.0)
                                                                   for k in keys]))  # fmt: skip
            res = _ipopt(problem, limits, x, bounds, mesh.max_iterations, mesh.tol, mesh.progress,
                         heat, warm)  # fmt: skip
            if heat and res.lam_g is not None:  # the next refinement starts from here
                duals = (res.lam_x, dict(zip(keys, res.lam_g, strict=True)))
        iterations += int(res.nit)
        if not np.all(np.isfinite(res.x)):
            reasons.append(f"{mesh.solver.upper()} returned non-finite values ({res.message})")
            break
        x = res.x
        motion = _evaluate(arm, spline, mesh.motor, x, grid)
        if mesh.solver == "ipopt" and not res.success:
            break  # refining a failed solve does not mend it: more knots will be tried
        excess = motion[-1]
        if task.limits:  # a joint limit, in rad or rad/s, refines the same way
            excess = np.maximum(excess, limit_excess(arm, motion[0], motion[1]))
        # between collocation points the bound can be exceeded a little: add the worst
        # instants as collocation points and solve again from here; a heat the grid sees
        # above the program's quadrature: more points in the quadrature
        q, tau, m = motion[0], motion[3], motion[4]
        hot = heat is not None and overheated(arm, grid, q, tau, m, task.dwell) is not None
        finer = heat.finer() if hot else None
        if excess.max() <= _REFINE_TOL and finer is None:
            break
        if excess.max() > _REFINE_TOL:
            times = np.unique(np.concatenate((times, grid[_worst(excess, spline.knots)])))
        if finer is not None:
            heat = finer
    return res, x, motion, iterations, reasons


def _worst(excess: np.ndarray, knots: int) -> np.ndarray:
    """The grid's samples to add as collocation points: each local peak of the excess over
    the bound (the 4 * knots highest) with its two neighbours, where they exceed it.

    One peak per excursion, bracketed: the 4 * knots largest samples instead (before) were
    clusters around the highest peaks, thousands of rows that left the others unrefined
    (Fig. 6's 20-knot mesh then failed, 6.4e-5 N m over after four refinements)."""
    e = excess
    inner = np.flatnonzero((e[1:-1] > 0) & (e[1:-1] >= e[:-2]) & (e[1:-1] >= e[2:])) + 1
    ends = [k for k, n in ((0, 1), (e.size - 1, e.size - 2)) if e.size > 1 and e[k] > max(e[n], 0)]
    peaks = np.concatenate((inner, np.asarray(ends, dtype=int)))
    peaks = peaks[np.argsort(e[peaks])][-4 * knots :]
    near = np.unique(np.clip(np.concatenate((peaks - 1, peaks, peaks + 1)), 0, e.size - 1))
    return near[e[near] > 0]


def _slsqp(problem, limits, x, bounds, max_iterations, tol, heat=None):
    """One solve of the program by scipy's SLSQP (dense)."""
    n_x = x.shape[0]
    constraints = [{"type": "ineq", "fun": problem.constraints, "jac": problem.jacobian}]
    if limits:
        constraints.append({"type": "ineq", "fun": limits.fun, "jac": limits.jac})
    if heat:
        constraints.append({"type": "ineq", "fun": heat.fun, "jac": heat.jac})
    with np.errstate(all="ignore"):
        return minimize(
            lambda x: -x[-1],
            x,
            jac=lambda x: np.concatenate((np.zeros(n_x - 1), [-1.0])),
            method="SLSQP",
            bounds=bounds,
            constraints=constraints,
            options={"maxiter": max_iterations, "ftol": tol},
        )


def _judge(mesh, res, motion, grid, knots, holding, iterations, reasons):
    """The mesh's result before its open-loop check, and what is wrong with it."""
    arm, task = mesh.arm, mesh.task
    q, v, a, tau, m, excess = motion
    violation = float(max(0.0, excess.max())) if np.all(np.isfinite(excess)) else math.inf
    if not res.success and res.message == "Infeasible_Problem_Detected":
        reasons.append(
            f"IPOPT found no motion within the bounds even without payload at {knots} knots "
            "(a local certificate: more knots may find one)"
        )
    elif not res.success:
        reasons.append(f"{mesh.solver.upper()} did not converge: {res.message}")
    if violation > VIOLATION_TOL:
        k = int(np.nanargmax(excess)) if np.isfinite(violation) else 0
        reasons.append(
            f"the torque exceeds the motor bound by {violation:.3g} N m "
            f"(tolerance {VIOLATION_TOL:g}) at t = {grid[k]:.3f} s"
        )
    broken = first_violation(arm, grid, q, v) if task.limits else None
    if broken:
        reasons.append(f"the motion breaks a joint limit: {broken}")
    hot = overheated(arm, grid, q, tau, m, task.dwell)
    if hot:
        reasons.append(hot)
    result = OptimalCapacity(
        capacity=None, status=Status.NOT_CONVERGED, payload=m, message=str(res.message),
        reasons=(), success=bool(res.success), iterations=iterations, max_violation=violation,
        wall_time=0.0, knots=knots, holding=holding, t=grid, q=q, v=v, a=a, tau=tau,
    )  # fmt: skip
    return result, reasons


def _row_keys(problem: _Problem, limits: _Limits | None, heat: Heat | None) -> list[tuple]:
    """Each row's key in :func:`_ipopt`'s order (torque, limits, heat)."""
    keys = problem.keys + (limits.keys if limits else [])
    return keys + ([("heat", int(i)) for i in heat.joints] if heat else [])


def _ipopt(problem, limits, x, bounds, max_iterations, tol, progress, heat=None, warm=None):
    """One solve of the program by IPOPT, with the Jacobian's structural nonzeros: a torque
    row at a collocation time touches the control points whose basis is nonzero there (each
    for all joints, or its σ on a straight path) and the payload."""
    from .optimal_ipopt import solve

    rows, cols = [problem.rows], [problem.cols]
    ng = problem.shape[0]
    funs, jacs = [problem.constraints], [problem.jacobian_values]
    if limits:
        lr, lc = np.nonzero(limits.G)
        fixed = limits.G[lr, lc]
        rows, cols = [*rows, lr + ng], [*cols, lc]
        ng += limits.G.shape[0]
        funs.append(limits.fun)
        jacs.append(lambda x: fixed)
    if heat:  # dense rows: every variable moves the heat's integral
        hr, hc = np.indices((heat.joints.size, problem.shape[1]))
        rows, cols = [*rows, hr.ravel() + ng], [*cols, hc.ravel()]
        ng += heat.joints.size
        funs.append(heat.fun)
        jacs.append(lambda x: heat.jac(x).ravel())
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    hessian = _hessian(problem, heat, ng) if heat else None

    def g(x: np.ndarray) -> np.ndarray:
        return np.concatenate([f(x) for f in funs])

    def jac(x: np.ndarray) -> np.ndarray:
        return np.concatenate([j(x) for j in jacs])

    lower = np.array([-np.inf if lo is None else lo for lo, _ in bounds])
    upper = np.array([np.inf if hi is None else hi for _, hi in bounds])
    bar = tracker(progress, max_iterations, "optimal")
    report = None
    if bar is not None:

        def report(payload: float, violation: float) -> None:
            bar.update(f"payload {payload:.4g} kg, violation {violation:.1e}")

    try:
        return solve(g, jac, (ng, rows, cols), np.clip(x, lower, upper), lower, upper,
                     max_iterations=max_iterations, tol=tol, progress=report,
                     hessian=hessian, multipliers=warm)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()


def _hessian(problem: _Problem, heat: Heat, ng: int):
    """IPOPT's Lagrangian Hessian for a program with the heat's rows (the limited-memory one
    does not converge there on six joints): (values at the band's entries, rows, cols)."""
    from .optimal_hessian import Lift, band

    rows, cols = band(problem.spline)
    torque, heated = Lift(problem.spline, problem.tc), Lift(problem.spline, heat.t)
    n_torque, n_heat = problem.shape[0], heat.joints.size

    def values(x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        H = problem.hessian(x, lam[:n_torque], torque)
        H += heat.hessian(x, lam[ng - n_heat : ng], heated)
        return H[rows, cols]

    return values, rows, cols


def _evaluate(arm: Arm, spline: _Spline, motor: MotorLimits, x: np.ndarray, t: np.ndarray):
    """q, v, a, τ and the excess of τ over the bounds (N m, per sample) of the motion x."""
    P, m = spline.control_points(x[:-1]), float(max(x[-1], 0.0))
    q, v, a = spline.motion(P, t)
    tau = arm.motor_torques(q, v, a, m)
    lo, hi = motor.bounds(v)
    excess = np.maximum(tau - hi, lo - tau).max(axis=1)
    return q, v, a, tau, m, excess


def check_open_loop(
    arm: Arm,
    task: Task,
    result: OptimalCapacity,
    motor: MotorLimits | None = None,
    *,
    x: np.ndarray | None = None,
    spline: _Spline | None = None,
) -> tuple[SimulationResult, float]:
    """Apply the optimal torques open loop with the capacity payload; the residual (m).

    With the spline (``x``, ``spline``) the torque is the exact inverse dynamics of the
    planned motion at every instant, and the check is a multiple shooting: each knot
    interval is simulated from the planned state at its start, and the residual is the
    largest distance of the payload frame from its planned position at an interval's end
    (at T: from the goal). A single simulation over the whole motion is no check for an arm
    whose open loop is unstable (a light wrist against gravity grows a rounding error by
    e^(λ T), λ of tens per second): the shots keep each error local, and within an interval
    q̈ is smooth (τ jumps at the knots). Otherwise the torque is interpolated from
    ``result.tau`` and the residual is the distance from the goal at T of one simulation.
    """
    m = result.payload
    dt = float(result.t[1] - result.t[0])
    if x is None or spline is None:

        def torque(t: np.ndarray) -> np.ndarray:
            return np.stack([np.interp(t, result.t, c) for c in result.tau.T], axis=-1)

        run = _open_loop(arm, torque, task.q0, None, task.duration, dt, m, motor)
    else:
        P = spline.control_points(x[:-1])
        runs: list[SimulationResult] = []
        planned_q, planned_v, _ = spline.motion(P, spline.breaks)
        residual = 0.0
        for k in range(spline.knots):
            start, end = spline.breaks[k], spline.breaks[k + 1]
            h = end - start

            def torque(t: np.ndarray, start: float = start, end: float = end) -> np.ndarray:
                # inside interval k only: its end belongs to the next interval's polynomial
                s = np.minimum(start + np.asarray(t, dtype=float), end - 1e-12 * (end - start))
                return arm.motor_torques(*spline.motion(P, s), m)

            step = h / max(1, round(h / dt))
            piece = _open_loop(arm, torque, planned_q[k], planned_v[k], h, step, m, motor)
            runs.append(piece)
            if not piece.completed:
                residual = math.inf
                break
            target = arm.payload_position(planned_q[k + 1])
            gap = float(np.linalg.norm(arm.payload_position(piece.q[-1]) - target))
            residual = max(residual, gap)
        return _joined(runs, spline.breaks), residual
    goal = arm.payload_position(task.qf)
    residual = float(np.linalg.norm(arm.payload_position(run.q[-1]) - goal))
    return run, residual


def _open_loop(arm, torque, q0, v0, duration, dt, m, motor) -> SimulationResult:
    return simulate(
        arm,
        _OpenLoop(torque),
        q0,
        q0,
        duration,
        payload=m,
        dt=dt,
        v0=v0,
        motor=motor,
        saturate=False,
        rtol=1e-10,
        atol=1e-11,
    )


def _joined(runs: list[SimulationResult], breaks: np.ndarray) -> SimulationResult:
    """One run from consecutive pieces starting at ``breaks`` (each piece's first sample
    dropped but the first's)."""
    first, last = runs[0], runs[-1]
    parts = [(breaks[k] + r.t, r) for k, r in enumerate(runs)]
    keep = [slice(0, None)] + [slice(1, None)] * (len(runs) - 1)

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(r, name)[s] for (_, r), s in zip(parts, keep, strict=True)])

    return replace(
        first,
        t=np.concatenate([t[s] for (t, _), s in zip(parts, keep, strict=True)]),
        q=cat("q"),
        v=cat("v"),
        tau=cat("tau"),
        tau_demand=cat("tau_demand"),
        theta_hat=None,  # an open loop estimates nothing
        status=last.status,
        message=last.message,
        nfev=sum(r.nfev for r in runs),
        nsteps=sum(r.nsteps for r in runs),
        wall_time=sum(r.wall_time for r in runs),
    )


_HEAT_ACTIVE = 1e-5
"""An answer's heat binds when its largest RMS over continuous torque is within this of 1."""


def _at_least_a_motion(problem: CapacityProblem, options: OptimalOptions, oc, start) -> Capacity:
    """The optimal program with the motors' heat did not converge: any rest-to-rest motion
    in T is one it admits, so a motion's exact capacity within the peak and the heat (the
    trajectory method's, at its samples) is a lower bound of the optimum, and the optimum
    within the peak alone (the program without the heat's rows, which converges where this
    one does not) bounds it above, to that program's estimated gap. ``AT_LEAST`` the best
    of the quintic's and two motions' blends with it (:func:`_blended`: the heat program's
    last motion, nearly within both, and the peak program's optimum), saying why and the
    bound above; the program's failure where none carries anything."""
    from ..config.options import TrajectoryOptions
    from .cycle_capacity import peak_only
    from .trajectory import trajectory_method

    failed = "; ".join(oc.reasons) or oc.message
    best = trajectory_method(problem, TrajectoryOptions())
    best = best if best.status == Status.FOUND and best.capacity is not None else None
    label = "the quintic's"
    peak = optimal_capacity(
        peak_only(problem.arm), problem.task, options.knots, converge=options.optimal_gap,
        motor=problem.motor, upper=max(options.search_cap, OPTIMAL_UPPER),
        solver=options.solver,
    )  # fmt: skip
    for motion, what in ((oc, "the heat program's last motion"),
                         (peak, "the peak program's optimum")):  # fmt: skip
        found, share = _blended(problem, motion)
        if found is not None and (best is None or found.capacity > best.capacity):
            best = found
            label = (f"{what}'s" if share == 1.0 else
                     f"{share:.3g} of {what} and {1 - share:.3g} of the quintic's")  # fmt: skip
    wall = time.perf_counter() - start
    if best is None:
        return Capacity("optimal", oc.status, None, Binding(None, None, failed), None, wall, 1, oc)
    b = best.binding
    above = (f"; at most about {peak.capacity:.4g} kg, the program's optimum within the peak "
             f"alone (to its estimated gap {100 * options.optimal_gap:g} %)"
             if peak.status == Status.FOUND and peak.capacity is not None else "")  # fmt: skip
    why = (f"the optimal program with the motors' heat did not converge ({failed}); at least "
           f"{label} capacity within the peak and the heat, exact along it "
           f"({b.reason}){above}")  # fmt: skip
    binding = Binding(b.joint, b.time, why, b.kind)
    return Capacity("optimal", Status.AT_LEAST, best.capacity, binding, best.motion, wall, 1, oc)


BLEND_STEPS = 20
"""The shares of a program's motion tried in its blend with the quintic (:func:`_blended`),
before a golden-section refinement around the best."""


def _blended(problem: CapacityProblem, oc) -> tuple[Capacity | None, float]:
    """The best exact capacity within the peak and the heat along a blend of a program's
    motion with the quintic, (1 - s) quintic + s motion for s in [0, 1] (a rest-to-rest
    motion from q0 to qf in T too: both are, and the blend is linear in q, q̇, q̈): on a grid
    of :data:`BLEND_STEPS`, refined around the best; (that capacity or None, its s)."""
    from scipy.optimize import minimize_scalar

    from adaptive import quintic

    task = problem.task
    if oc.t is None or oc.q is None:
        return None, 0.0
    base = quintic(task.q0, task.qf, task.duration).sample(oc.t)
    own = (oc.q, oc.v, oc.a)

    seen: dict[float, Capacity | None] = {}

    def at(s: float) -> Capacity | None:
        if s not in seen:  # the best share's answer is one already found
            q, v, a = ((1.0 - s) * b + s * o for b, o in zip(base, own, strict=True))
            seen[s] = _within_both(problem, oc.t, q, v, a)
        return seen[s]

    def value(s: float) -> float:
        found = at(s)
        return -found.capacity if found is not None else 0.0

    shares = np.linspace(0.0, 1.0, BLEND_STEPS + 1)
    values = [value(s) for s in shares]
    k = int(np.argmin(values))
    s = float(shares[k])
    if values[k] < 0.0:
        low, high = shares[max(k - 1, 0)], shares[min(k + 1, BLEND_STEPS)]
        near = minimize_scalar(value, bounds=(low, high), method="bounded",
                               options={"xatol": 1e-4})  # fmt: skip
        if near.fun < values[k]:
            s = float(near.x)
    return at(s), s


def _within_both(problem: CapacityProblem, t, q, v, a) -> Capacity | None:
    """The exact capacity along a motion within the peak and the heat (None where it
    carries nothing, or breaks a limit)."""
    from .trajectory import _thermal, trajectory_capacity

    arm, task = problem.arm, problem.task
    try:
        found = trajectory_capacity(arm, t, q, v, a, problem.motor,
                                    limits=task.limits)  # fmt: skip
        found, hot = _thermal(arm, task, found)
    except InfeasibleAtZero:
        return None
    if hot is not None or found.status != Status.FOUND or found.capacity is None:
        return None
    kind = BindingKind.THERMAL if found.binding_time is None else BindingKind.MOTOR
    what = "the heat" if kind == BindingKind.THERMAL else "the motor bound"
    motion = Motion(found.t, found.q, found.v, found.tau, found.capacity)
    return Capacity("optimal", Status.FOUND, found.capacity,
                    Binding(found.binding_joint, found.binding_time, what, kind), motion, 0.0,
                    1, found)  # fmt: skip


def optimal_method(problem: CapacityProblem, options: OptimalOptions) -> Capacity:
    """The registry's optimal method: the largest payload any admissible torque history
    moves from rest to rest in T."""
    arm, task = problem.arm, problem.task
    if task.motion is not None:
        from ..exceptions import TaskError

        raise TaskError(
            "the optimal method chooses its own motion from q0 to qf; a given trajectory fixes "
            "it (without the trajectory file it bounds what any motion carries)"
        )
    start = time.perf_counter()
    try:
        oc = optimal_capacity(
            arm, task, options.knots, converge=options.optimal_gap, motor=problem.motor,
            upper=max(options.search_cap, OPTIMAL_UPPER), solver=options.solver,
            progress=options.progress,
            # with the heat a failed mesh is not solved again finer (its solves take seconds
            # each): the bracket below answers instead; and the mesh is refined to HEAT_KNOTS
            # at most (the drives table's three tasks settled there in 3-6 minutes)
            more_knots=0 if arm.drives.has_thermal else MeshSettings.more_knots,
            max_knots=HEAT_KNOTS if arm.drives.has_thermal else REFINE_KNOTS,
        )  # fmt: skip
    except InfeasibleAtZero as exc:
        return Capacity.infeasible("optimal", exc, time.perf_counter() - start)
    if oc.capacity is None and arm.drives.has_thermal:
        return _at_least_a_motion(problem, options, oc, start)
    motor = problem.motors
    holding = oc.holding
    at_holding = holding is not None and oc.capacity is not None
    heat = (hottest_at(arm, oc.t, oc.q, oc.tau, oc.payload, task.dwell)
            if arm.drives.has_thermal and oc.capacity is not None else (0.0, 0))  # fmt: skip
    if at_holding and oc.capacity >= holding.capacity * (1.0 - _HOLDING_TIE):
        binding = Binding(holding.joint, holding.time, holding.reason, BindingKind.HOLDING)
    elif heat[0] >= 1.0 - _HEAT_ACTIVE:
        joint = arm.joint_names[heat[1]]
        why = (f"the RMS torque of {joint} over the cycle ({task.duration:g} s and a dwell of "
               f"{task.dwell:g} s, repeated) reaches its continuous torque")  # fmt: skip
        binding = Binding(joint, None, "; ".join((why, *oc.reasons)), BindingKind.THERMAL)
    elif oc.capacity is not None:
        usage = motor.usage(oc.tau, oc.v)
        k, i = np.unravel_index(np.argmax(usage), usage.shape)
        why = "; ".join(("the motor bound", *oc.reasons))  # an 'at least' says why
        binding = Binding(arm.joint_names[i], float(oc.t[k]), why, BindingKind.MOTOR)
    else:
        binding = Binding(None, None, "; ".join(oc.reasons))
    motion = Motion(oc.t, oc.q, oc.v, oc.tau, oc.payload)
    return Capacity("optimal", oc.status, oc.capacity, binding, motion, oc.wall_time, 1, oc)
