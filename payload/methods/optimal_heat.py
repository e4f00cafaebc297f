"""The motors' heat in the optimal program: for each joint with a continuous torque c_i, the
RMS of its torque over the repeated cycle (the motion in T, then the task's dwell at rest at
qf holding the payload: :mod:`payload.problem.thermal`) within c_i, as one smooth constraint per
joint over the whole motion,

    g_i(x) = 1 - (∫ τ_i² dt + dwell G_i(qf, m)²) / (c_i² (T + dwell)) >= 0,

the integral by Gauss-Legendre quadrature (:data:`POINTS` per knot interval) of the torque
of the spline's motion, with its exact gradient: d∫τ_i²/dx = 2 ∫ τ_i dτ_i/dx dt. Its row is
dense (every control point moves the integral); the answer is checked after on the output
grid by the trapezoidal RMS that every method reports."""

from __future__ import annotations

import numpy as np

from robot import Arm

from ..problem.task import Task
from ..problem.thermal import THERMAL_TOL

POINTS = 4
"""Gauss-Legendre points per knot interval of the heat's integral, at first."""
MAX_POINTS = 32
"""At most this many: where the grid's RMS exceeds the program's (a torque whose friction
turns sharply where q̇ crosses zero is not a polynomial on its interval: Panda's 40-knot mesh
1.1e-4 over the tolerance with four), the program is solved again with twice the points
(:meth:`Heat.finer`)."""
HEAT_TOL = THERMAL_TOL
"""The RMS over the continuous torque an answer may reach on the output grid: 1 + this
(:data:`payload.problem.thermal.THERMAL_TOL`: the program's quadrature and the grid's trapezoids
differ by about 2e-6 of it)."""


class Heat:
    """The heat constraints of one mesh (the module); ``joints``: the indices of the joints
    with a continuous torque (no rows without)."""

    def __init__(self, arm: Arm, spline, task: Task, points: object = POINTS) -> None:
        self.arm, self.spline, self.task = arm, spline, task
        self.joints = np.flatnonzero(np.isfinite(arm.drives.continuous))
        self.points = np.broadcast_to(np.asarray(points, dtype=int), (spline.knots,)).copy()
        """The Gauss-Legendre points of each knot interval."""
        ts, ws = [], []
        for a, b, k in zip(spline.breaks[:-1], spline.breaks[1:], self.points, strict=True):
            nodes, weights = np.polynomial.legendre.leggauss(int(k))
            ts.append(0.5 * (a + b) + 0.5 * (b - a) * nodes)
            ws.append(0.5 * (b - a) * weights)
        self.t, self.w = np.concatenate(ts), np.concatenate(ws)
        B = spline.matrices(self.t)
        self.B = B
        self.free = np.stack([m[:, 2 : 2 + spline.n_free] for m in B])  # (3, nk, nf)
        self.dwell = task.dwell
        self.period = task.duration + task.dwell
        self.phi_g, self.g0 = arm.gravity_terms(task.qf)
        c = arm.drives.continuous
        self.budget = np.where(np.isfinite(c), c, 1.0) ** 2 * self.period

    def __bool__(self) -> bool:
        return self.joints.size > 0

    def finer(self) -> Heat | None:
        """The quadrature with twice the points in every interval (up to :data:`MAX_POINTS`),
        or None. (Doubling them only where a joint's Coulomb friction turns saved nothing on
        UR5: its optimal motion keeps the wrists' q̇ near zero and turning in most intervals.)"""
        if np.all(self.points >= MAX_POINTS):
            return None
        return Heat(self.arm, self.spline, self.task, np.minimum(2 * self.points, MAX_POINTS))

    def _motion(self, x: np.ndarray):
        P = self.spline.control_points(x[:-1])
        m = max(float(x[-1]), 0.0)
        return self.B[0] @ P, self.B[1] @ P, self.B[2] @ P, m

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Each joint's ∫ τ² dt over the cycle (the dwell's holding included), N² m² s."""
        q, v, a, m = self._motion(x)
        tau = self.arm.motor_torques(q, v, a, m)
        hold = self.g0 + m * self.phi_g
        return self.w @ tau**2 + self.dwell * hold**2

    def fun(self, x: np.ndarray) -> np.ndarray:
        return (1.0 - self.energy(x) / self.budget)[self.joints]

    def jac(self, x: np.ndarray) -> np.ndarray:
        """The rows' gradient over the program's variables, dense (rows, n_vars + 1)."""
        from .optimal_hessian import torque_gradients

        arm, n = self.arm, self.arm.nv
        q, v, a, m = self._motion(x)
        tau, G, _ = torque_gradients(arm, q, v, a, m)
        D = np.stack([G[:, :, k * n : (k + 1) * n] for k in range(3)])  # (3, nk, n, n)
        phi = G[:, :, -1]  # (nk, n)
        W = self.w[:, None] * tau  # (nk, n)
        # pairwise (optimize): 10x faster than einsum's one loop over all five indices
        grad = 2.0 * np.einsum("skj,ki,skic->ijc", self.free, W, D, optimize=True)  # (n, nf, n)
        hold = self.g0 + m * self.phi_g
        dm = 2.0 * (W * phi).sum(axis=0) + 2.0 * self.dwell * hold * self.phi_g
        full = np.concatenate((grad.reshape(arm.nv, -1), dm[:, None]), axis=1)
        full = -full / self.budget[:, None]
        return self.spline.chain(full)[self.joints]

    def hessian(self, x: np.ndarray, lam: np.ndarray, lift) -> np.ndarray:
        """Σ λ_i ∇²g_i over the program's variables, dense (``lift`` at :attr:`t`):
        ∇²∫τ² = 2 Σ w (∇τ ∇τᵀ + τ ∇²τ), and the dwell's 2 dwell φ_g² on m."""
        from .optimal_hessian import point_hessians, torque_gradients

        arm = self.arm
        q, v, a, m = self._motion(x)
        coef = np.zeros(arm.nv)
        coef[self.joints] = -lam / self.budget[self.joints]  # the rows' weight on E_i
        tau, G, here = torque_gradients(arm, q, v, a, m)
        weight = 2.0 * self.w[:, None] * coef  # (N, n)
        H = point_hessians(arm, q, v, a, m, weight * tau, here)
        H += np.einsum("ki,kia,kib->kab", weight, G, G, optimize=True)
        out = lift.lift(H)
        out[-1, -1] += 2.0 * self.dwell * float(coef @ self.phi_g**2)
        return out


def hottest_at(arm: Arm, t: np.ndarray, q: np.ndarray, tau: np.ndarray, payload: float,
               dwell: float) -> tuple[float, int]:  # fmt: skip
    """(the largest RMS over continuous torque of the motion's cycle, its joint's index)."""
    from ..problem.thermal import hottest, rms_torque

    return hottest(arm, rms_torque(arm, t, q, tau, payload, dwell))


def overheated(arm: Arm, t, q, tau, payload: float, dwell: float) -> str | None:
    """Why the motion's cycle is too hot for the motors (beyond :data:`HEAT_TOL`), or None."""
    if not arm.drives.has_thermal:
        return None
    ratio, i = hottest_at(arm, t, q, tau, payload, dwell)
    if ratio <= 1.0 + HEAT_TOL:
        return None
    return (f"the RMS torque of {arm.joint_names[i]} over the cycle is {ratio:.6g} x its "
            f"continuous torque (tolerance {HEAT_TOL:g})")  # fmt: skip


__all__ = ["HEAT_TOL", "MAX_POINTS", "POINTS", "Heat", "hottest_at", "overheated"]
