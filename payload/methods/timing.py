"""The timing of a geometric path (toppra): the path through its points, its torque and
velocity constraints, and the time-optimal trajectory for a payload, with the joints'
friction as a known term settled by iteration. The path method
(:mod:`payload.methods.path`) judges a payload by it; the closed loop's path reference
(:mod:`payload.methods.references`) is its timing at zero payload stretched to T.
"""

from __future__ import annotations

import logging

import numpy as np

from adaptive import native
from robot import Arm, MotorLimits

from ..exceptions import TaskError
from ..problem.task import Task

_UNLIMITED_SPEED = 1e6
"""rad/s: the velocity bound toppra is given for a joint without a velocity limit."""
FRICTION_ITERATIONS = 12
"""toppra solves at most, per payload, for the friction along the path to settle."""
FAINT = 1e-4
"""A joint whose torque coefficients along the path (toppra's a, b) are at most this share
of its stall torque, and its static torque at most half of it, hardly loads: its rows may be
left out of a solve toppra's LP fails, the timing then checked against them
(:meth:`PathTiming._solved`)."""
FRICTION_TOLERANCE = 1e-6
"""N m: two solves' frictions at every grid point within this: settled."""
_SHIFTED: dict = {}


def _shifted(constraint):
    """toppra's joint torque constraint with a known torque ``shift`` (N + 1, nv) added at
    each grid point (the joints' friction along the path; None: nothing added), and its
    coefficients ``params`` (a, b, c at the grid, :meth:`PathTiming._coefficients`) given
    instead of toppra's three inverse-dynamics calls per grid point."""
    if "class" not in _SHIFTED:
        from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

        class ShiftedTorque(constraint.JointTorqueConstraint):
            """With a shift, the constraint holds at both ends of every interval (toppra's
            interpolation scheme): the friction changes fastest where the path slows to
            rest, and a bound met at an interval's start alone is exceeded at its end."""

            shift = None
            params = None
            keep = None  # the joints whose bounds are rows (None: every joint)

            def _collocated(self, path, gridpoints):
                if self.params is None or len(gridpoints) != self.params[0].shape[0]:
                    self.set_discretization_type(constraint.DiscretizationType.Collocation)
                    return super().compute_constraint_params(path, gridpoints)
                dof = self.get_dof()
                F = np.concatenate((np.eye(dof), -np.eye(dof)))
                g = np.concatenate((self.tau_lim[:, 1], -self.tau_lim[:, 0]))
                if self.keep is not None:
                    rows = np.concatenate((self.keep, self.keep + dof))
                    F, g = F[rows], g[rows]
                return (*self.params, F, g, None, None)

            def compute_constraint_params(self, path, gridpoints):
                if self.shift is None and self.params is None:
                    return super().compute_constraint_params(path, gridpoints)
                a, b, c, F, g, _, _ = self._collocated(path, gridpoints)
                if self.shift is None:
                    return a, b, c, F, g, None, None
                return canlinear_colloc_to_interpolate(
                    a, b, c + self.shift, F, g, None, None, gridpoints, identical=True
                )

        _SHIFTED["class"] = ShiftedTorque
    return _SHIFTED["class"]


class PathTiming:
    """The geometric path, its toppra constraints, and the minimal time for a payload."""

    def __init__(
        self,
        arm: Arm,
        task: Task,
        waypoints: np.ndarray | None,
        motor: MotorLimits,
        gridpoints: int,
    ) -> None:
        import toppra as ta
        import toppra.algorithm as algorithm
        import toppra.constraint as constraint

        # toppra logs a warning for every payload it cannot time (too heavy to hold): that
        # is the search's business, reported in its result, not the user's screen
        logging.getLogger("toppra").setLevel(logging.ERROR)
        self._ta, self._algorithm, self._constraint = ta, algorithm, constraint
        points = np.stack((task.q0, task.qf)) if waypoints is None else waypoints
        s = np.linspace(0.0, 1.0, points.shape[0])
        self.geometry = ta.SplineInterpolator(s, points, bc_type="natural")
        self.arm, self.motor, self.task = arm, motor, task
        self.grid = np.linspace(0.0, 1.0, gridpoints + 1)
        self.tangent = np.asarray(self.geometry(self.grid, 1), dtype=float)  # p'(s) at the grid
        self._parts = self._coefficients()
        self.velocity = None
        if task.limits:
            vmax = np.where(np.isfinite(arm.velocity_limits), arm.velocity_limits, _UNLIMITED_SPEED)
            self.velocity = constraint.JointVelocityConstraint(np.stack((-vmax, vmax), axis=1))

    def _coefficients(self) -> tuple[np.ndarray, ...]:
        """toppra's torque coefficients at the grid, τ = a s̈ + b ṡ² + c, without payload
        and per kg: (a0, b0, c0, a1, b1, c1), each (N + 1, nv), from the path's p, p', p''
        (:meth:`robot.Arm.torque_parts`: RNEA is linear in the payload's mass, so each
        payload's are a0 + m a1, ... with no dynamics of its own)."""
        p = np.asarray(self.geometry(self.grid), dtype=float)
        ps = self.tangent
        pss = np.asarray(self.geometry(self.grid, 2), dtype=float)
        zero = np.zeros_like(p)
        c0, c1 = native.torque_parts(self.arm, p, zero, zero)
        a0, a1 = native.torque_parts(self.arm, p, zero, ps)
        b0, b1 = native.torque_parts(self.arm, p, ps, pss)
        return a0 - c0, b0 - c0, c0, a1 - c1, b1 - c1, c1

    def timed(self, m: float):
        """toppra's time-optimal trajectory with payload m (kg), or None if none exists.

        With joint friction (:class:`robot.Drives`) the friction at each grid point,
        f(p'(s) ṡ), is added to toppra's torque constraint as a known term from the
        previous solve's path speed ṡ(s) (zero at first), until two solves' frictions agree
        to :data:`FRICTION_TOLERANCE`: the timing then meets the bounds with the friction
        it produces (a fixed point). One that does not settle in
        :data:`FRICTION_ITERATIONS` solves is no timing (None): a conservative verdict.
        """

        def inverse_dynamics(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
            return self.arm.inverse_dynamics(q, v, a, m)

        drives = self.arm.drives
        shift = None
        for _ in range(FRICTION_ITERATIONS if drives.has_friction else 1):
            trajectory, solver = self._solved(inverse_dynamics, shift, m)
            if trajectory is None or not drives.has_friction:
                return trajectory
            speed = np.asarray(solver.problem_data.sd_vec, dtype=float)[:, None]
            friction = drives.friction(self.tangent * speed)
            if shift is not None and np.abs(friction - shift).max() <= FRICTION_TOLERANCE:
                return trajectory
            shift = friction
        return None

    def _solved(self, inverse_dynamics, shift: np.ndarray | None, m: float):
        """(toppra's trajectory or None, its solver). Where toppra's LP fails on the whole
        problem (its seidel solver, on rows of a joint whose torque along the path is a
        millionth of its bound: a light wrist that hardly loads), the problem is solved
        again without the rows of such joints (:meth:`_faint`), and that timing kept only
        if it keeps their bounds at every grid point too: then it is the whole problem's
        time-optimal timing (the optimum of a relaxation that is feasible)."""
        solver = self._solver(inverse_dynamics, shift, m)
        trajectory = solver.compute_trajectory(0.0, 0.0)
        faint = self._faint(m)
        if trajectory is not None or not faint.any():
            return trajectory, solver
        solver = self._solver(inverse_dynamics, shift, m, keep=np.flatnonzero(~faint))
        trajectory = solver.compute_trajectory(0.0, 0.0)
        if trajectory is None or not self._within(solver, shift, m, faint):
            return None, solver
        return trajectory, solver

    def _coefficients_at(self, m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a0, b0, c0, a1, b1, c1 = self._parts
        return a0 + m * a1, b0 + m * b1, c0 + m * c1

    def _faint(self, m: float) -> np.ndarray:
        """The joints whose torque along the path hardly depends on its timing and stays
        far from their bound: |a|, |b| at most :data:`FAINT` of the stall torque, |c| half
        of it, at every grid point."""
        a, b, c = self._coefficients_at(m)
        stall = self.motor.stall
        return ((np.abs(a).max(axis=0) <= FAINT * stall) & (np.abs(b).max(axis=0) <= FAINT * stall)
                & (np.abs(c).max(axis=0) <= 0.5 * stall))  # fmt: skip

    def _within(self, solver, shift: np.ndarray | None, m: float, joints: np.ndarray) -> bool:
        """``joints``' torque a s̈ + b ṡ² + c (+ the shift) within their stall torques at
        every grid point of the solver's timing, with the path acceleration of the interval
        before and after it."""
        a, b, c = self._coefficients_at(m)
        if shift is not None:
            c = c + shift
        x = np.asarray(solver.problem_data.sd_vec, dtype=float) ** 2
        u = np.asarray(solver.problem_data.sdd_vec, dtype=float)
        stall = self.motor.stall[joints] * (1.0 + 1e-9)
        for accel in (np.append(u, u[-1]), np.insert(u, 0, u[0])):
            tau = a[:, joints] * accel[:, None] + b[:, joints] * x[:, None] + c[:, joints]
            if np.any(np.abs(tau) > stall):
                return False
        return True

    def _solver(self, inverse_dynamics, shift: np.ndarray | None, m: float,
                keep: np.ndarray | None = None):  # fmt: skip
        stall = self.motor.stall
        torque = _shifted(self._constraint)(
            inverse_dynamics, np.stack((-stall, stall), axis=1), np.zeros(self.arm.nv)
        )
        torque.shift, torque.keep = shift, keep
        torque.params = self._coefficients_at(m)
        constraints = [torque] if self.velocity is None else [torque, self.velocity]
        return self._algorithm.TOPPRA(
            constraints, self.geometry, gridpoints=self.grid, parametrizer="ParametrizeConstAccel"
        )


GIVEN_PATH_POINTS = 100
"""Points of a given motion's path (:mod:`payload.problem.motion_file`) toppra's spline passes
through, evenly along it."""


def path_points(arm: Arm, task: Task, waypoints: object) -> np.ndarray | None:
    """The path's points: ``waypoints`` checked, else a given motion's path (its samples
    evenly along it, :data:`GIVEN_PATH_POINTS`), else None (the straight line)."""
    if waypoints is None:
        return None if task.motion is None else task.motion.path_points(GIVEN_PATH_POINTS)
    try:
        points = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise TaskError(f"waypoints must be (K, {arm.nv}) joint positions") from None
    if points.ndim != 2 or points.shape[1] != arm.nv or points.shape[0] < 2:
        raise TaskError(f"waypoints must be (K >= 2, {arm.nv}) positions, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise TaskError("waypoints must be finite")
    if not (np.allclose(points[0], task.q0) and np.allclose(points[-1], task.qf)):
        raise TaskError("the waypoints must start at the task's q0 and end at its qf")
    return points
