"""Closed-loop simulation of an arm under a control law, with torque saturation.

The plant is the arm with the *true* payload (the correction to eq (41) of the paper: only the
controller sees θ̂). The state is (q, q̇, z) with z the controller's state (θ̂ for
:class:`~adaptive.laws.AdaptivePD`). The applied torque is the demand clipped to the motor
capacity ``arm.effort_limit`` when ``saturate``.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from robot import Arm, MotorLimits
from robot.checks import number, payload_mass, whole

from . import native
from .exceptions import SimulationError
from .integrators import Bounds, Integration, RunStatus, dopri5, rk4
from .laws import ControlLaw, Estimating
from .plant import Plant, clipper
from .trajectory import Reference, as_reference

METHODS = ("dopri5", "rk4")
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-7
BLOWUP_BOUND = 1e3
"""|q| (rad) or |q̇| (rad/s) beyond which a run is stopped as diverged."""
MAX_SAMPLES = 1_000_000
"""The most output samples (duration / dt + 1) one run may ask for."""
DEFAULT_MAX_STEPS = 200_000
"""Default step budget of ``"dopri5"``: a run that needs more stops as ``"out_of_budget"``."""
MAX_RK4_STEPS = 2_000_000
"""The most RK4 steps (duration / dt x substeps) one run may ask for."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A closed-loop run sampled every ``dt`` s.

    Arrays: ``t`` (N,) s; ``q`` (N, nv) rad; ``v`` (N, nv) rad/s; ``tau`` (N, nv) the applied
    (saturated) torque, N m; ``tau_demand`` (N, nv) the controller's torque before clipping;
    ``theta_hat`` (N,) the controller's payload estimate, kg (None for a law that does not
    estimate the payload).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_demand: np.ndarray
    theta_hat: np.ndarray | None
    payload: float
    saturate: bool
    status: RunStatus
    message: str
    nfev: int
    nsteps: int
    wall_time: float
    arm: Arm = field(repr=False, compare=False)
    reference: Reference = field(repr=False, compare=False)
    motor: MotorLimits | None = field(default=None, repr=False, compare=False)
    engine: str = "python"
    """Which loop ran: ``"compiled"`` or ``"python"``."""

    @property
    def completed(self) -> bool:
        """True when the run reached its duration (not stopped for divergence)."""
        return self.status == RunStatus.COMPLETED

    @property
    def saturated(self) -> bool:
        """True if the demand exceeded the motor capacity at some sample."""
        return self.saturation_time is not None

    @functools.cached_property
    def saturation_mask(self) -> np.ndarray:
        """(N, nv) booleans: where τ_demand is outside the motor capacity."""
        if self.motor is None:
            return np.zeros_like(self.tau_demand, dtype=bool)
        return self.motor.usage(self.tau_demand, self.v) > 1.0

    @property
    def torque_usage(self) -> np.ndarray:
        """(N, nv) applied torque over the capacity at that speed: <= 1 within the bounds."""
        if self.motor is None:
            raise SimulationError("no motor capacity known for this run")
        return self.motor.usage(self.tau, self.v)

    @property
    def saturation_time(self) -> float | None:
        """First sample time (s) at which a torque saturated, or None."""
        rows = np.flatnonzero(self.saturation_mask.any(axis=1))
        return float(self.t[rows[0]]) if rows.size else None

    @property
    def saturated_joints(self) -> list[str]:
        names = self.arm.joint_names
        return [names[i] for i in np.flatnonzero(self.saturation_mask.any(axis=0))]

    @functools.cached_property
    def payload_position(self) -> np.ndarray:
        """(N, 3) payload frame position in the world, m."""
        return self.arm.payload_positions(self.q)

    @property
    def position_error(self) -> np.ndarray:
        """(N,) joint-space error ‖q_d(t) - q(t)‖, rad."""
        qd = self.reference.sample(self.t)[0]
        return np.linalg.norm(qd - self.q, axis=1)


def _optional_motor(arm: Arm) -> MotorLimits | None:
    """The arm's motor capacity if it has one (to report usage of an unsaturated run)."""
    limit = arm.effort_limit
    return MotorLimits.constant(limit) if np.all(limit > 0) else None


def _make_check(n: int, bound: float):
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


def simulate(
    arm: Arm,
    controller: ControlLaw,
    q0: object,
    qd: object,
    duration: float,
    payload: float = 0.0,
    dt: float = 1e-3,
    saturate: bool = True,
    v0: object = None,
    *,
    motor: MotorLimits | None = None,
    method: str = "dopri5",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    substeps: int = 1,
    max_step: float = 0.02,
    max_steps: int = DEFAULT_MAX_STEPS,
    engine: str = "auto",
) -> SimulationResult:
    """Simulate the closed loop from rest (or ``v0``) at ``q0`` for ``duration`` s.

    Args:
        arm: the plant and the model the controller uses.
        controller: a :class:`~adaptive.laws.ControlLaw` (e.g. AdaptivePD, PDGravity).
        q0: initial position, rad.
        qd: desired motion: a constant position (rad), a :class:`~adaptive.trajectory.Reference`
            (e.g. :func:`~adaptive.trajectory.quintic`), three callables (q_d, q̇_d, q̈_d)
            of t, or a tuple of arrays ``(t, q[, v[, a]])``.
        duration: simulated time, s.
        payload: the true payload mass, kg (the plant's; the controller does not see it).
        dt: output sampling period, s.
        saturate: clip the torque to the motor capacity.
        v0: initial velocity, rad/s (default zero).
        motor: the motor capacity (:class:`~robot.motors.MotorLimits`, e.g. Korayem's
            speed-torque line); default the constant ``arm.effort_limit``.
        method: ``"dopri5"`` (adaptive, default) or ``"rk4"`` (``substeps`` steps per dt).
        rtol, atol: tolerances of ``"dopri5"``, in (0, 0.1] and (0, 1].
        substeps: RK4 steps per output interval (``"rk4"``).
        max_step: largest step of ``"dopri5"``, s.
        max_steps: step budget of ``"dopri5"`` (accepted, rejected and cut steps).
        engine: ``"auto"`` (default: the compiled loop, :mod:`adaptive.native`, where it is
            built and can run the case; else the Python loop), ``"compiled"`` (raise if it
            cannot) or ``"python"`` (the reference implementation). The two are one
            algorithm, step for step (RK4 agrees to rounding; Dormand-Prince to 1e-10 rad
            where the run is that well conditioned: README, "The compiled closed loop").
            The result's ``engine`` says which one ran.

    A state that stops being finite or exceeds :data:`BLOWUP_BOUND` ends the run early; the
    result then has ``status == "diverged"`` and a ``message`` saying why and when. A run
    that exhausts ``max_steps`` ends with ``status == "out_of_budget"``. At most
    :data:`MAX_SAMPLES` output samples are made: a longer ``duration / dt`` is refused.
    """
    start = time.perf_counter()
    if not isinstance(arm, Arm):
        raise SimulationError(f"arm must be a robot.Arm, got {type(arm).__name__}")
    if not isinstance(controller, ControlLaw):
        raise SimulationError(f"controller must be a ControlLaw, got {type(controller).__name__}")
    q0a = arm.check_q(q0, "q0")
    v0a = np.zeros(arm.nv) if v0 is None else arm.check_v(v0, "v0")
    m = payload_mass(payload)
    duration = number("duration", duration, 0.0, math.inf, SimulationError, "s", low_open=True)
    dt = number("dt", dt, 0.0, duration, SimulationError, "s (duration)", low_open=True)
    if duration / dt > MAX_SAMPLES:
        raise SimulationError(
            f"duration / dt = {duration / dt:.3g} samples exceeds the limit of {MAX_SAMPLES}; "
            "use a larger dt or a shorter duration"
        )
    if engine not in native.ENGINES:
        raise SimulationError(f"engine must be one of {', '.join(native.ENGINES)}, got {engine!r}")
    if method not in METHODS:
        raise SimulationError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    rtol = number("rtol", rtol, 0.0, 0.1, SimulationError, low_open=True)
    atol = number("atol", atol, 0.0, 1.0, SimulationError, low_open=True)
    max_step = number("max_step", max_step, 0.0, math.inf, SimulationError, "s", low_open=True)
    max_steps = whole("max_steps", max_steps, 1, 100 * DEFAULT_MAX_STEPS, SimulationError)
    substeps = whole("substeps", substeps, 1, MAX_RK4_STEPS, SimulationError)
    if method == "rk4" and round(duration / dt) * substeps > MAX_RK4_STEPS:
        raise SimulationError(
            f"rk4 with {substeps} substeps per dt would take "
            f"{round(duration / dt) * substeps} steps, more than {MAX_RK4_STEPS}"
        )
    if motor is None:
        motor = arm.motor_limits() if saturate else _optional_motor(arm)
    elif not isinstance(motor, MotorLimits):
        raise SimulationError(f"motor must be a robot.MotorLimits, got {type(motor).__name__}")
    elif motor.nv != arm.nv:
        raise SimulationError(f"motor limits for {motor.nv} joints, the arm has {arm.nv}")
    reference = as_reference(qd, arm.nv)
    bound = controller.bind(arm, reference)
    x0 = np.concatenate((q0a, v0a, bound.z0))
    run = None
    if engine != "python":
        try:
            run = native.run(
                arm,
                bound,
                m,
                motor if saturate else None,
                x0,
                duration,
                dt,
                method=method,
                rtol=rtol,
                atol=atol,
                max_step=max_step,
                max_steps=max_steps,
                substeps=substeps,
                bound=BLOWUP_BOUND,
            )
        except native.Unsupported:
            if engine == "compiled":
                raise
    if run is None:
        plant = Plant(arm, m, motor if saturate else None)
        run = _python_loop(
            plant, bound, reference, x0, duration, dt, method, saturate,
            rtol=rtol, atol=atol, max_step=max_step, max_steps=max_steps, substeps=substeps,
        )  # fmt: skip
    x = run.x
    finite = np.all(np.isfinite(x), axis=1)
    keep = int(np.argmin(finite)) if not finite.all() else x.shape[0]
    x, t = x[:keep], run.t[:keep]
    n = arm.nv
    q, v, z = x[:, :n], x[:, n : 2 * n], x[:, 2 * n :]
    demand = run.demand[:keep] if isinstance(run, native.NativeRun) else plant.demand(bound, t, x)
    tau = clipper(motor)(demand, v) if saturate else demand.copy()
    return SimulationResult(
        t=t,
        q=q,
        v=v,
        tau=tau,
        tau_demand=demand,
        theta_hat=bound.estimate(z) if isinstance(bound, Estimating) else None,
        payload=m,
        saturate=saturate,
        status=run.status,
        message=run.message,
        nfev=run.nfev,
        nsteps=run.nsteps,
        wall_time=time.perf_counter() - start,
        arm=arm,
        reference=reference,
        motor=motor,
        engine="compiled" if isinstance(run, native.NativeRun) else "python",
    )


def _python_loop(
    plant: Plant,
    bound: object,
    reference: Reference,
    x0: np.ndarray,
    duration: float,
    dt: float,
    method: str,
    saturate: bool,
    **options: float,
) -> Integration:
    """The reference implementation: the closed loop integrated in Python."""
    rhs = plant.closed_loop(bound)  # type: ignore[arg-type]
    check = _make_check(plant.nv, BLOWUP_BOUND)
    projection = bound.projection()  # type: ignore[attr-defined]
    bounds = None if projection is None else Bounds(2 * plant.nv + projection[0], *projection[1:])
    if method == "dopri5":
        return dopri5(
            rhs,
            x0,
            duration,
            dt,
            rtol=options["rtol"],
            atol=options["atol"],
            max_step=options["max_step"],
            check=check,
            switch=plant.switch(bound) if saturate else None,  # type: ignore[arg-type]
            max_steps=int(options["max_steps"]),
            stops=reference.kinks(),
            bounds=bounds,
        )
    return rk4(rhs, x0, duration, dt, substeps=int(options["substeps"]), check=check, bounds=bounds)
