"""A sampled controller: the law evaluated at a control rate with a zero-order hold.

Real controllers run at 125 Hz-1 kHz (UR 500 Hz, Franka and KUKA FRI 1 kHz). With
:class:`Sampling` the closed loop is, at each sample t_k = k Δt:

1. the encoder reads q_k, rounded to its resolution 2π / ``counts`` rad (revolute joints;
   prismatic joints are read exactly) and, with an encoder, q̇_k as the backward
   difference of two readings (the first sample reads the true velocity); without one,
   q and q̇ exactly;
2. the controller's own state (θ̂) takes its Euler step over the last period, ż_{k-1} Δt
   (a digital adaptation law), projected as the law projects it;
3. the law's torque u_k = τ(t_k, q_k, q̇_k, z_k) is computed; the drive holds it until the
   next sample, or with ``delay`` holds u_{k-1} (one sample of transport delay; u_{-1} =
   u_0, the controller running before the motion starts).

Between samples the arm moves under the held torque, clipped by the motors and less the
joints' friction (:class:`~adaptive.plant.Plant`), integrated from sample to sample and never
across one (a step ends on each sample; the integrator starts afresh there). The torque
reported on the output grid is the one held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robot.checks import number, whole

from .exceptions import SimulationError

MAX_RATE = 1e5
"""Hz: the fastest control rate accepted."""
MAX_COUNTS = 2**40
"""Encoder counts per revolution accepted."""
POLE_DT = 0.5
"""The gain rules keep the loop's fastest pole p at p Δt <= this at a control period Δt:
p = λ_max(M⁻¹ K_v), the damping gains over the arm's inertia, coupled (a mode of nearly
parallel joints has far less inertia than either joint alone: Panda's first and third joints
at q2 = 0, whose default tracking gains put p at 1907 rad/s, 1.9 / Δt at 1 kHz). A PD sampled
with a hold loses stability near p Δt = 2; at 0.5 it keeps its continuous damping within a
few percent."""
ITERATIONS = 30


def bandwidth_cap(arm, q: np.ndarray, period: float, omega: np.ndarray,
                  inertia: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """The bandwidths ``omega`` (rad/s) of a critically damped PD per joint (K_v = 2 D_i ω_i,
    D the gains' ``inertia``, default the mass matrix's diagonal at ``q``) lowered until its
    fastest pole λ_max(M⁻¹ K_v) at ``q`` (M without payload: the fastest) keeps
    :data:`POLE_DT` at a
    period of ``period`` s: each pass lowers the joints of the fastest mode, each by the
    share of that mode it carries (a joint the fast mode does not move keeps its bandwidth;
    one it moves alone may be left nearly without feedback, the feedforward carrying it);
    where the passes do not meet the bound, every ω scaled alike does. Unchanged where the
    pole is within the bound already."""
    mass = arm.mass_matrix(q, 0.0)
    diagonal = np.diag(mass) if inertia is None else np.asarray(inertia, dtype=float)
    omega = np.array(omega, dtype=float)

    def fastest(w: np.ndarray) -> tuple[float, np.ndarray]:
        values, vectors = np.linalg.eig(np.linalg.solve(mass, np.diag(2.0 * diagonal * w)))
        k = int(np.argmax(values.real))
        return float(values.real[k]) * period / POLE_DT, vectors[:, k].real

    excess, vector = fastest(omega)
    if excess <= 1.0:
        return omega
    floor = omega / excess  # the pole is linear in a common scale of the gains
    trial = omega
    for _ in range(ITERATIONS):
        share = np.abs(vector) ** 2
        trial = trial * excess ** -(share / share.max())
        excess, vector = fastest(trial)
        if excess <= 1.0 + 1e-9:
            return trial
    return floor


@dataclass(frozen=True)
class Sampling:
    """``rate`` (Hz), a one-sample torque ``delay``, and the encoder's ``counts`` per
    revolution (None: positions read exactly). Checked when made."""

    rate: float
    delay: bool = False
    counts: int | None = None

    def __post_init__(self) -> None:
        rate = number("control rate", self.rate, 0.0, MAX_RATE, SimulationError, "Hz",
                      low_open=True)  # fmt: skip
        object.__setattr__(self, "rate", rate)
        if not isinstance(self.delay, bool):
            raise SimulationError(f"control delay must be True or False, got {self.delay!r}")
        if self.counts is not None:
            counts = whole("encoder counts", self.counts, 4, MAX_COUNTS, SimulationError)
            object.__setattr__(self, "counts", counts)

    @property
    def period(self) -> float:
        """Δt, s."""
        return 1.0 / self.rate

    def describe(self) -> str:
        parts = [f"control at {self.rate:g} Hz (zero-order hold"]
        if self.delay:
            parts.append(", one-sample delay")
        if self.counts is not None:
            parts.append(f", encoder {self.counts} counts/rev")
        return "".join(parts) + ")"

    def to_dict(self) -> dict:
        return {"rate": self.rate, "delay": self.delay, "counts": self.counts}


def samples(sampling: Sampling, duration: float) -> np.ndarray:
    """The sample times inside (0, duration)."""
    period = sampling.period
    n = math.ceil(duration / period - 1e-9)
    times = np.arange(1, n) * period
    return times[times < duration * (1.0 - 1e-12)]


class Controller:
    """The sampled controller's state between samples: the torque held, the pending update
    of the law's state, the last encoder reading; ``sample(t, x)`` is the integrators'
    ``on_stop`` (and runs once at t = 0 before them)."""

    def __init__(self, loop, bounds) -> None:
        arm, law, sampling = loop.arm, loop.law, loop.sampling
        self.n, self.law, self.sampling, self.bounds = arm.nv, law, sampling, bounds
        self.period = sampling.period
        self.held = np.zeros(self.n)
        self.previous: np.ndarray | None = None
        self.pending: np.ndarray | None = None
        self.last_read: np.ndarray | None = None
        self.times: list[float] = []
        self.torques: list[np.ndarray] = []
        self.resolution = resolution(arm, sampling.counts) if sampling.counts is not None else None

    def read(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the encoders give: q rounded to the resolution, q̇ by backward difference."""
        if self.resolution is None:
            return q, v
        r = self.resolution
        reading = np.where(r > 0, np.round(q / np.where(r > 0, r, 1.0)) * r, q)
        speed = v if self.last_read is None else (reading - self.last_read) / self.period
        speed = np.where(r > 0, speed, v)
        self.last_read = reading
        return reading, speed

    def sample(self, t: float, x: np.ndarray) -> np.ndarray:
        n = self.n
        x = x.copy()
        if self.pending is not None and x.shape[0] > 2 * n:
            x[2 * n :] += self.pending
            if self.bounds is not None:
                self.bounds.clip(x)
        q, v = self.read(x[:n], x[n : 2 * n])
        z = x[2 * n :]
        u = np.asarray(self.law.torque(t, q, v, z), dtype=float)
        if z.shape[0]:
            measured = np.concatenate((q, v, z))
            self.pending = self.period * np.asarray(self.law.rate(t, measured), dtype=float)
        applied = (self.previous if self.previous is not None else u) if self.sampling.delay else u
        self.previous = u
        self.held = np.array(applied, dtype=float)
        self.times.append(t)
        self.torques.append(self.held)
        return x

    def demand(self, t: np.ndarray) -> np.ndarray:
        """The torque held at each output time (the one applied just after a sample)."""
        times = np.asarray(self.times)
        index = np.searchsorted(times, t + 1e-12, side="right") - 1
        return np.asarray(self.torques)[np.clip(index, 0, len(self.torques) - 1)]


def resolution(arm, counts: int) -> np.ndarray:
    """The encoders' resolution per joint: 2π / counts rad (0, read exactly, for a
    prismatic joint)."""
    revolute = np.array([_revolute(arm, i) for i in range(arm.nv)])
    return np.where(revolute, 2.0 * math.pi / counts, 0.0)


def _revolute(arm, i: int) -> bool:
    model = arm.model
    for j in range(1, model.njoints):
        if model.joints[j].idx_v == i:
            return "Prismatic" not in model.joints[j].shortname()
    return True


def sampled_rhs(plant, controller: Controller):
    """x' = f(t, x) between samples: the held torque through the motors and friction."""
    n, n2 = plant.nv, 2 * plant.nv
    model, data, net = plant.model, plant.data, plant.net
    aba, concat = pin.aba, np.concatenate

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[:n], x[n:n2]
        acc = aba(model, data, q, v, net(controller.held, v))
        return concat((v, acc, np.zeros(x.shape[0] - n2)))

    return rhs


def sampled_switch(plant, controller: Controller):
    """The kinks of the clipped held torque between samples (a speed-torque motor's bounds
    move with q̇); None for constant bounds (the clip is then constant between samples)."""
    motor = plant.motor
    if motor is None or motor.is_constant:
        return None
    n, n2 = plant.nv, 2 * plant.nv
    stall, slope = motor.stall, motor.slope
    limited = motor.drive == "current_limited"
    concat = np.concatenate

    def g(t: float, x: np.ndarray) -> np.ndarray:
        v, u = x[n:n2], controller.held
        line = slope * v
        if not limited:
            return concat((stall - line - u, u + stall + line))
        return concat((stall - line - u, u + stall + line, stall - u, u + stall, v))

    return g


def check_grid(sampling: Sampling, settings, dt: float) -> int:
    """RK4's steps per control period (a whole number, else a :class:`SimulationError`)."""
    h = dt / settings.substeps
    ratio = sampling.period / h
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise SimulationError(
            f"with RK4 the control period {sampling.period:g} s must be a whole number of its "
            f"steps (dt / substeps = {h:g} s): choose substeps so that it is, or dopri5"
        )
    return round(ratio)
