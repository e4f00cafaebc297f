"""Closed-loop simulation of an arm under a control law, with torque saturation.

The plant is the arm with the *true* payload (the correction to eq (41) of the paper: only the
controller sees θ̂). The state is (q, q̇, z) with z the controller's state (θ̂ for
:class:`~adaptive.laws.AdaptivePD`). The applied torque is the demand clipped to the motor
capacity ``arm.effort_limit`` when ``saturate``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field, fields

import numpy as np

from robot import Arm, MotorLimits
from robot.checks import known, number, payload_mass

from . import native
from .engines import PYTHON, EngineChoice, finite_rows, resolve
from .exceptions import SimulationError
from .integrators import (
    BLOWUP_BOUND,
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    MAX_RK4_STEPS,
    IntegratorSettings,
    Method,
    RunStatus,
)
from .laws import ControlLaw, Estimating
from .loop import Loop
from .plant import clipper
from .sampling import Sampling
from .sampling import check_grid as check_sampled_grid
from .trajectory import Reference, as_reference

METHODS = tuple(m.value for m in Method)
MAX_SAMPLES = 1_000_000
"""The most output samples (duration / dt + 1) one run may ask for."""
__all__ = [
    "BLOWUP_BOUND", "DEFAULT_ATOL", "DEFAULT_MAX_STEPS", "DEFAULT_RTOL", "MAX_RK4_STEPS",
    "MAX_SAMPLES", "METHODS", "Prepared", "SimulationResult", "prepare", "simulate",
]  # fmt: skip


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
    z: np.ndarray | None = field(default=None, repr=False, compare=False)
    """(N, nz) the law's own state (its estimate's and filters'), as the loop integrates
    it; ``state`` of the last sample starts a run where this one ended
    (:meth:`Prepared.run`)."""

    def __repr__(self) -> str:  # the arrays' sizes, not their numbers (a notebook's cell)
        span = f"{self.t[-1]:g} s" if self.t.size else "no time"
        return (
            f"SimulationResult({self.t.size} samples over {span}, payload={self.payload:g} kg, "
            f"status={getattr(self.status, 'value', self.status)!r}, engine={self.engine!r}, "
            f"nfev={self.nfev})"
        )

    @property
    def state(self) -> np.ndarray:
        """The closed loop's state at the last sample: (q, q̇, the law's state)."""
        z = np.zeros(0) if self.z is None else self.z[-1]
        return np.concatenate((self.q[-1], self.v[-1], z))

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
    engine: str = "auto",
    sampling: Sampling | None = None,
    **integrator: object,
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
        engine: ``"auto"`` (default: the compiled loop, :mod:`adaptive.native`, where it is
            built and can run the case; else the Python loop), ``"compiled"`` (raise if it
            cannot) or ``"python"`` (the reference implementation), :class:`EngineChoice`.
            The two are one algorithm, step for step (RK4 agrees to rounding; Dormand-Prince
            to 1e-10 rad where the run is that well conditioned: docs/compiled-loop.md). The
            result's ``engine`` says which one ran.
        integrator: :class:`~adaptive.integrators.IntegratorSettings`' fields: ``method``
            (``"dopri5"``, adaptive, default, or ``"rk4"`` with ``substeps`` steps per dt),
            ``rtol``, ``atol``, ``max_step`` (s) and ``max_steps`` (the step budget) of
            Dormand-Prince.
        sampling: a sampled controller (:class:`~adaptive.sampling.Sampling`: the control
            rate with a zero-order hold, a one-sample delay, the encoder's resolution); None,
            the default, evaluates the law in continuous time. Both engines run it.

    A state that stops being finite or exceeds :data:`BLOWUP_BOUND` ends the run early; the
    result then has ``status == "diverged"`` and a ``message`` saying why and when. A run
    that exhausts ``max_steps`` ends with ``status == "out_of_budget"``. At most
    :data:`MAX_SAMPLES` output samples are made: a longer ``duration / dt`` is refused.
    """
    start = time.perf_counter()
    how = {"engine": engine, "integrator": integrator, "sampling": sampling}
    loop, choice = _loop(arm, controller, q0, qd, duration, payload, dt, saturate, v0, motor, how)
    return Prepared(loop, choice, saturate, motor_of(loop, arm, saturate, motor)).run(
        loop.payload, start
    )


class Prepared:
    """:func:`simulate`'s arguments checked and the law bound once, for runs that differ
    only in the payload (a capacity search's): ``prepare(...).run(m)`` is
    ``simulate(..., payload=m)``, without checking and binding again."""

    def __init__(self, loop: Loop, choice: EngineChoice, saturate: bool, motor) -> None:
        self.loop, self.choice, self.saturate, self.motor = loop, choice, saturate, motor
        self._engine: tuple[str, native.Plan | None] | None = None

    def run(self, payload: float, start: float | None = None, *,
            state: object = None) -> SimulationResult:  # fmt: skip
        """The run with ``payload`` kg; ``state``: where it starts (q, q̇ and the law's
        state, as :attr:`SimulationResult.state` gives them: a run continuing another, a
        cycle's next segment with its estimate carried over), default the prepared start."""
        start = time.perf_counter() if start is None else start
        loop = self.loop
        if payload != loop.payload:
            loop = dataclasses.replace(loop, payload=payload_mass(payload))
        if state is not None:
            loop = dataclasses.replace(loop, x0=self._state(state))
        name, plan = self._chosen()
        run = PYTHON.run(loop) if plan is None else plan.run(loop.payload, loop.x0)
        return _result(loop, run, name, self.saturate, self.motor, start)

    def _chosen(self) -> tuple[str, native.Plan | None]:
        """(the engine that runs, the compiled loop's plan: None for the Python loop),
        chosen at the first run: the runs differ only in the payload and the start, which
        neither choice depends on."""
        if self._engine is None:
            chosen, _ = resolve(self.loop.arm, self.choice)
            plan = None
            if chosen is not PYTHON:
                try:
                    plan = native.Plan(self.loop)
                except native.Unsupported:
                    if self.choice == EngineChoice.COMPILED:
                        raise
                    chosen = PYTHON
            self._engine = (chosen.name, plan)
        return self._engine

    def _state(self, state: object) -> np.ndarray:
        x0 = self.loop.x0
        x = np.asarray(state, dtype=float)
        if x.shape != x0.shape or not np.all(np.isfinite(x)):
            raise SimulationError(
                f"state must be {x0.size} finite numbers (q, q̇ and the law's state), got "
                f"shape {x.shape}" + ("" if x.shape != x0.shape else " with a non-finite one")
            )
        return x


def prepare(
    arm: Arm,
    controller: ControlLaw,
    q0: object,
    qd: object,
    duration: float,
    dt: float = 1e-3,
    saturate: bool = True,
    v0: object = None,
    *,
    motor: MotorLimits | None = None,
    engine: str = "auto",
    sampling: Sampling | None = None,
    **integrator: object,
) -> Prepared:
    """:func:`simulate` without the payload, checked and bound once: call ``run(m)`` on the
    result for each payload ``m`` (the arguments are :func:`simulate`'s)."""
    how = {"engine": engine, "integrator": integrator, "sampling": sampling}
    loop, choice = _loop(arm, controller, q0, qd, duration, 0.0, dt, saturate, v0, motor, how)
    return Prepared(loop, choice, saturate, motor_of(loop, arm, saturate, motor))


def motor_of(loop: Loop, arm: Arm, saturate: bool, motor: MotorLimits | None) -> MotorLimits | None:
    """The motor a result reports: the loop's, or (unsaturated) the arm's own if it has one."""
    if loop.motor is not None:
        return loop.motor
    return motor if motor is not None else _optional_motor(arm)


def _loop(arm, controller, q0, qd, duration, payload, dt, saturate, v0, motor, how: dict):
    """The checked :class:`Loop` of :func:`simulate`'s arguments (``how``: its ``engine``,
    ``integrator`` keywords and ``sampling``), and the engine asked for."""
    engine, integrator, sampling = how["engine"], how["integrator"], how["sampling"]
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
    choice = EngineChoice.of(engine)
    settings = _settings(integrator)
    settings.check_grid(duration, dt)
    if motor is None:
        motor = arm.motor_limits() if saturate else None
    elif not isinstance(motor, MotorLimits):
        raise SimulationError(f"motor must be a robot.MotorLimits, got {type(motor).__name__}")
    elif motor.nv != arm.nv:
        raise SimulationError(f"motor limits for {motor.nv} joints, the arm has {arm.nv}")
    reference = as_reference(qd, arm.nv)
    bound = controller.bind(arm, reference)
    x0 = np.concatenate((q0a, v0a, bound.z0))
    if sampling is not None and not isinstance(sampling, Sampling):
        raise SimulationError(
            f"sampling must be an adaptive.Sampling (rate, delay, counts), got {sampling!r}"
        )
    if sampling is not None and settings.method == "rk4":
        check_sampled_grid(sampling, settings, dt)
    loop = Loop(arm, bound, reference, m, motor if saturate else None, x0, duration, dt, settings,
                sampling)  # fmt: skip
    return loop, choice


def _settings(integrator: dict) -> IntegratorSettings:
    """The integrator's settings from :func:`simulate`'s keywords; an unknown one is a
    :class:`SimulationError` naming the known."""
    known("simulate()", integrator, [f.name for f in fields(IntegratorSettings)], SimulationError)
    return IntegratorSettings(**integrator)  # type: ignore[arg-type]


def _result(loop: Loop, run, engine: str, saturate: bool, motor, start: float) -> SimulationResult:
    keep = finite_rows(run.x)
    x, t = run.x[:keep], run.t[:keep]
    n = loop.arm.nv
    q, v, z = x[:, :n], x[:, n : 2 * n], x[:, 2 * n :]
    demand = run.demand[:keep]
    tau = clipper(motor)(demand, v) if saturate else demand.copy()
    bound = loop.law
    return SimulationResult(
        t=t,
        q=q,
        v=v,
        tau=tau,
        tau_demand=demand,
        theta_hat=bound.estimate(z) if isinstance(bound, Estimating) else None,
        payload=loop.payload,
        saturate=saturate,
        status=run.status,
        message=run.message,
        nfev=run.nfev,
        nsteps=run.nsteps,
        wall_time=time.perf_counter() - start,
        arm=loop.arm,
        reference=loop.reference,
        motor=motor,
        engine=engine,
        z=z,
    )
