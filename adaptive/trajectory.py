"""Desired motions: a constant set point, a quintic rest-to-rest path, or any trajectory.

A :class:`Reference` gives q_d(t), q̇_d(t), q̈_d(t) (rad, rad/s, rad/s^2). The control laws
read it; a constant reference lets them precompute everything that depends on q_d.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robot.checks import number, vector

from .exceptions import SimulationError

_SQRT3 = np.sqrt(3.0)
_NO_KINKS = np.zeros(0)
QUINTIC_PEAK_ACCELERATION = 10.0 / _SQRT3
"""Peak of |s''(τ)| of the quintic s(τ) = 10τ³ - 15τ⁴ + 6τ⁵ on [0, 1]: 10/√3 ≈ 5.7735.

It is reached at τ = (3 ± √3)/6, where s''' = 60 - 360τ + 360τ² vanishes."""


class Reference:
    """A desired motion q_d(t): :class:`SetPoint`, :class:`Quintic` or :class:`Trajectory`."""

    constant: bool = False
    nv: int

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) at time t (s)."""
        raise NotImplementedError

    def kinks(self) -> np.ndarray:
        """Times (s) where q_d or q̇_d is not smooth (the integrator ends its steps there)."""
        return _NO_KINKS

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) at the times ``t`` (N,), each of shape (N, nv)."""
        rows = [self.at(float(tk)) for tk in np.asarray(t, dtype=float)]
        return tuple(np.array([r[i] for r in rows]).reshape(len(rows), self.nv) for i in range(3))  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class SetPoint(Reference):
    """A constant desired position q_d (rad): position control, as in the paper."""

    qd: np.ndarray
    constant = True

    @property
    def nv(self) -> int:  # type: ignore[override]
        return self.qd.shape[0]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = np.zeros_like(self.qd)
        return self.qd, z, z

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = np.asarray(t).shape[0]
        q = np.broadcast_to(self.qd, (n, self.nv)).copy()
        return q, np.zeros_like(q), np.zeros_like(q)


@dataclass(frozen=True, eq=False)
class Quintic(Reference):
    """Rest-to-rest quintic from q0 to qf in ``duration`` s, then at rest at qf.

    q(t) = q0 + (qf - q0) s(t/T), s(τ) = 10τ³ - 15τ⁴ + 6τ⁵: zero velocity and acceleration
    at both ends; peak acceleration 10/√3 · |qf - q0| / T².
    """

    q0: np.ndarray
    qf: np.ndarray
    duration: float

    @property
    def nv(self) -> int:  # type: ignore[override]
        return self.q0.shape[0]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.duration
        tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)[:, None]
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
        d = (self.qf - self.q0)[None, :]
        return self.q0[None, :] + d * s, d * ds, d * dds

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.duration
        tau = min(max(t / T, 0.0), 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
        d = self.qf - self.q0
        return self.q0 + s * d, ds * d, dds * d


def quintic(q0: object, qf: object, duration: float) -> Quintic:
    """A quintic rest-to-rest :class:`Quintic` from ``q0`` to ``qf`` (rad) in ``duration`` s."""
    q0a = vector("q0", q0, int(np.size(q0)))
    qfa = vector("qf", qf, q0a.shape[0])
    T = number("duration", duration, 0.0, math.inf, SimulationError, "s", low_open=True)
    return Quintic(q0a, qfa, T)


@dataclass(frozen=True, eq=False)
class Trajectory(Reference):
    """A desired trajectory from callables of t, or sampled arrays (linear interpolation)."""

    position: Callable[[float], np.ndarray]
    velocity: Callable[[float], np.ndarray]
    acceleration: Callable[[float], np.ndarray]
    size: int
    samples: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    """(t, q, q̇, q̈) when made :meth:`from_arrays` (the compiled loop interpolates them)."""

    @property
    def nv(self) -> int:  # type: ignore[override]
        return self.size

    def kinks(self) -> np.ndarray:
        """The inner sample times of a sampled trajectory (linear between them)."""
        return _NO_KINKS if self.samples is None else self.samples[0][1:-1]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            np.asarray(self.position(t), dtype=float),
            np.asarray(self.velocity(t), dtype=float),
            np.asarray(self.acceleration(t), dtype=float),
        )

    @classmethod
    def from_arrays(
        cls,
        t: np.ndarray,
        q: np.ndarray,
        v: np.ndarray | None = None,
        a: np.ndarray | None = None,
    ) -> Trajectory:
        """From samples ``t`` (N,) and ``q``, ``v``, ``a`` (N, nv); held constant past the ends.

        Missing ``v`` or ``a`` are differentiated numerically (np.gradient).
        """
        t = np.asarray(t, dtype=float)
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[0] != t.shape[0] and q.shape[1] == t.shape[0]:
            q = q.T
        if t.ndim != 1 or q.shape[0] != t.shape[0] or np.any(np.diff(t) <= 0):
            raise SimulationError("trajectory needs increasing times t (N,) and q of shape (N, nv)")
        v = np.gradient(q, t, axis=0) if v is None else np.asarray(v, dtype=float).reshape(q.shape)
        a = np.gradient(v, t, axis=0) if a is None else np.asarray(a, dtype=float).reshape(q.shape)

        def interp(arr: np.ndarray) -> Callable[[float], np.ndarray]:
            return lambda s: np.array([np.interp(s, t, arr[:, i]) for i in range(arr.shape[1])])

        return cls(interp(q), interp(v), interp(a), q.shape[1], (t, q, v, a))


@dataclass(frozen=True, eq=False)
class SetPoints(Reference):
    """A sequence of set points (rad): each held for ``dwell`` s, reached from the one
    before by a quintic rest-to-rest move of ``move`` s (an excitation sequence: a rigid
    payload's centre of mass is seen by gravity only from several orientations)."""

    points: np.ndarray
    dwell: float
    move: float

    @property
    def nv(self) -> int:  # type: ignore[override]
        return self.points.shape[1]

    @property
    def duration(self) -> float:
        """s: the whole sequence, the first point held, then move and hold for each next."""
        return self.dwell + (self.points.shape[0] - 1) * (self.move + self.dwell)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        period = self.move + self.dwell
        k = int(max(0.0, t - self.dwell) // period) if t > self.dwell else -1
        if k < 0 or k >= self.points.shape[0] - 1:
            last = self.points[0] if k < 0 else self.points[-1]
            z = np.zeros_like(last)
            return last, z, z
        local = t - self.dwell - k * period
        return Quintic(self.points[k], self.points[k + 1], self.move).at(local)


def set_points(points: object, dwell: float, move: float) -> SetPoints:
    """A :class:`SetPoints` reference through ``points`` (K, nv) rad."""
    arr = np.atleast_2d(np.asarray(points, dtype=float))
    if arr.ndim != 2 or arr.shape[0] < 1 or not np.all(np.isfinite(arr)):
        raise SimulationError(f"set points must be (K, nv) finite positions, got {arr.shape}")
    d = number("dwell", dwell, 0.0, 1e3, SimulationError, "s", low_open=True)
    m = number("move", move, 0.0, 1e3, SimulationError, "s", low_open=True)
    return SetPoints(arr, d, m)


def as_reference(qd: object, nv: int) -> Reference:
    """Turn what a user passes as ``qd`` into a :class:`Reference` of size ``nv``.

    Accepted: a Reference; an array of nv positions (a set point); a tuple of three callables
    (q_d, q̇_d, q̈_d) of t; a tuple ``(t, q[, v[, a]])`` of arrays.
    """
    if isinstance(qd, Reference):
        ref = qd
    elif isinstance(qd, tuple) and qd and all(callable(f) for f in qd):
        if len(qd) != 3:
            raise SimulationError("a callable reference needs three callables (q_d, v_d, a_d)")
        ref = Trajectory(qd[0], qd[1], qd[2], nv)
    elif isinstance(qd, tuple) and 2 <= len(qd) <= 4 and all(np.ndim(x) >= 1 for x in qd):
        ref = Trajectory.from_arrays(*qd)  # (t, q[, v[, a]]) samples
    else:
        return SetPoint(vector("qd", qd, nv))  # a tuple of numbers is a set point too
    if ref.nv != nv:
        raise SimulationError(f"reference has {ref.nv} joints, the arm has {nv}")
    return ref
