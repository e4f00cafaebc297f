"""Control laws: PD with desired gravity compensation, fixed (eq 29) or adaptive (eqs 34, 40).

A law is bound to an arm and a reference with :meth:`ControlLaw.bind`; the bound law is what
the simulator calls, with everything that depends only on a constant q_d precomputed.
Gains are matrices: a scalar or a vector is the diagonal; each must be symmetric positive
definite (a positive number for Γ and ε0).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from robot import Arm, MotorLimits

from .exceptions import GainError
from .trajectory import Reference

UPDATE_LAWS = ("eq40", "eq35")
GAIN_LIMITS = {"kp": 1e6, "kv": 1e5, "gamma": 1e6, "eps0": 1e3}
"""The largest gains accepted: Kp N m/rad, Kv N m s/rad, Γ kg²/(N m s), ε0 1/s.

Beyond them the closed loop is so stiff that no explicit integrator finishes in reasonable
time (and no real drive has such gains)."""


def _gain_matrix(name: str, value: object) -> np.ndarray:
    """A gain as given (sized when bound), checked for positivity already."""
    if isinstance(value, str | bytes) or value is None:
        raise GainError(name, value, "must be numbers")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GainError(name, value, "must be numbers") from exc
    if not np.all(np.isfinite(arr)):
        raise GainError(name, value, "must be finite")
    if np.abs(arr).max(initial=0.0) > GAIN_LIMITS[name]:
        raise GainError(name, value, f"must be at most {GAIN_LIMITS[name]:g}")
    if arr.ndim == 0:
        if arr <= 0:
            raise GainError(name, value, "must be > 0")
    elif arr.ndim == 1:
        bad = [i for i, x in enumerate(arr) if x <= 0]
        if bad:
            raise GainError(name, value, f"must be > 0 on the diagonal (entry {bad[0]} is not)")
    elif arr.ndim == 2:
        if arr.shape[0] != arr.shape[1] or not np.allclose(arr, arr.T):
            raise GainError(name, value, "must be a symmetric matrix")
        if np.linalg.eigvalsh(arr).min() <= 0:
            raise GainError(name, value, "must be positive definite")
    else:
        raise GainError(name, value, "must be a scalar, a vector (diagonal) or a matrix")
    return arr


def _sized(name: str, gain: np.ndarray, n: int) -> np.ndarray:
    """The (n, n) matrix of a checked gain."""
    if gain.ndim == 0:
        return float(gain) * np.eye(n)
    if gain.ndim == 1:
        if gain.shape[0] != n:
            raise GainError(name, gain.tolist(), f"must have {n} diagonal entries")
        return np.diag(gain)
    if gain.shape != (n, n):
        raise GainError(name, gain.tolist(), f"must be {n} x {n}")
    return gain


def _finite(name: str, value: object) -> float:
    if isinstance(value, str | bytes | bool):
        raise GainError(name, value, "must be a finite number")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise GainError(name, value, "must be a finite number") from exc
    if not math.isfinite(x):
        raise GainError(name, value, "must be a finite number")
    return x


def _positive_scalar(name: str, value: object) -> float:
    x = _finite(name, value)
    if x <= 0:
        raise GainError(name, value, "must be a positive number")
    if x > GAIN_LIMITS[name]:
        raise GainError(name, value, f"must be at most {GAIN_LIMITS[name]:g}")
    return x


class BoundLaw(ABC):
    """A control law bound to an arm and a reference: what the simulator evaluates."""

    z0: np.ndarray
    """Initial controller state (the payload estimate θ̂(0) in kg; empty if none)."""

    @abstractmethod
    def evaluate(
        self, t: float, q: np.ndarray, v: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(τ demanded in N m, ż) at time t (s), position q, velocity v, controller state z."""

    @abstractmethod
    def torque_batch(
        self, t: np.ndarray, q: np.ndarray, v: np.ndarray, z: np.ndarray
    ) -> np.ndarray:
        """τ demanded (N, nv) at N samples (t (N,), q and v (N, nv), z (N, nz))."""

    @abstractmethod
    def estimate(self, z: np.ndarray) -> np.ndarray:
        """The payload estimate θ̂ (kg) at each sample of the controller state z (N, nz)."""

    def demand(self, nv: int) -> Callable[[float, np.ndarray], np.ndarray]:
        """The torque demand τ(t, x) (N m) as a function of the full state x = (q, q̇, z).

        The simulator uses it to find the instants where the demand crosses the motor
        capacity (where the closed loop is not smooth).
        """
        n2 = 2 * nv

        def one(t: float, x: np.ndarray) -> np.ndarray:
            return self.evaluate(t, x[:nv], x[nv:n2], x[n2:])[0]

        return one

    def linear_demand(self, nv: int) -> tuple[np.ndarray, np.ndarray] | None:
        """``(c, K)`` if the demand is affine in the state, τ = c + K x; else None."""
        return None

    def closed_loop(
        self, model: pin.Model, data: pin.Data, motor: MotorLimits | None
    ) -> Callable[[float, np.ndarray], np.ndarray]:
        """The closed-loop right-hand side x' = f(t, x), x = (q, q̇, z), on the plant ``model``.

        ``motor`` clips the demand to the motor capacity, or None for no saturation. Laws
        override this with a faster fused form where they can; this generic form calls
        :meth:`evaluate`.
        """
        n = model.nv
        n2 = 2 * n
        aba, concat, evaluate = pin.aba, np.concatenate, self.evaluate
        clip = _clipper(motor)

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            q = x[:n]
            v = x[n:n2]
            u, zdot = evaluate(t, q, v, x[n2:])
            return concat((v, aba(model, data, q, v, clip(u, v)), zdot))

        return rhs


def _no_clip(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u


def _clipper(motor: MotorLimits | None) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """clip(u, v): the demand u clipped to the motor's bounds at velocity v."""
    if motor is None:
        return _no_clip
    lo_max, hi_min = np.maximum, np.minimum
    stall, slope = motor.stall, motor.slope
    if motor.is_constant:
        lo = -stall

        def clip_constant(u: np.ndarray, v: np.ndarray) -> np.ndarray:
            return hi_min(lo_max(u, lo), stall)

        return clip_constant
    neg = -stall
    if motor.drive == "line":

        def clip_line(u: np.ndarray, v: np.ndarray) -> np.ndarray:
            shift = slope * v
            return hi_min(lo_max(u, neg - shift), stall - shift)

        return clip_line

    def clip_current_limited(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        lo = neg - slope * hi_min(v, 0.0)
        return hi_min(lo_max(u, lo), stall - slope * lo_max(v, 0.0))

    return clip_current_limited


class ControlLaw(ABC):
    """A control law before it is bound to an arm and a desired motion."""

    @abstractmethod
    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        """Precompute what depends on the arm and on a constant q_d."""


class _Gravity:
    """Φ_g(q_d) and G0(q_d) of the arm, precomputed for a constant reference."""

    def __init__(self, arm: Arm, reference: Reference) -> None:
        self.arm = arm
        self.reference = reference
        self.constant = reference.constant
        if self.constant:
            self.qd = reference.at(0.0)[0]
            self.phig, self.g0 = arm.gravity_terms(self.qd)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, Φ_g(q_d), G0(q_d)) at t."""
        if self.constant:
            return self.qd, np.zeros_like(self.qd), self.phig, self.g0
        qd, vd, _ = self.reference.at(t)
        return (qd, vd, *self.arm.gravity_terms(qd))

    def batch(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self.constant:
            n = t.shape[0]
            shape = (n, self.qd.shape[0])
            return (
                np.broadcast_to(self.qd, shape),
                np.zeros(shape),
                np.broadcast_to(self.phig, shape),
                np.broadcast_to(self.g0, shape),
            )
        qd, vd, _ = self.reference.sample(t)
        terms = [self.arm.gravity_terms(x) for x in qd]
        phig = np.array([p for p, _ in terms]).reshape(qd.shape)
        g0 = np.array([g for _, g in terms]).reshape(qd.shape)
        return qd, vd, phig, g0


class PDGravity(ControlLaw):
    """PD control with desired gravity compensation, eq (29) with a fixed payload guess.

    τ = Kp q̃ + Kv q̃̇ + G(q_d, θ_guess) = Kp q̃ + Kv q̃̇ + Φ_g(q_d) θ_guess + G0(q_d),
    q̃ = q_d - q (rad). Kp in N m/rad, Kv in N m s/rad, ``payload_guess`` in kg.
    The non-adaptive baseline: with θ_guess = θ it is the ideal case.
    """

    def __init__(self, kp: object, kv: object, payload_guess: float = 0.0) -> None:
        self.kp = _gain_matrix("kp", kp)
        self.kv = _gain_matrix("kv", kv)
        self.payload_guess = _finite("payload_guess", payload_guess)

    def __repr__(self) -> str:
        return (
            f"PDGravity(kp={self.kp.tolist()}, kv={self.kv.tolist()}, "
            f"payload_guess={self.payload_guess})"
        )

    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        return _BoundPD(self, arm, reference)


class AdaptivePD(ControlLaw):
    """PD control with adaptive desired gravity compensation (eqs 34 and 40 of the paper).

    τ = Kp q̃ + Kv q̃̇ + Φ_g(q_d) θ̂ + G0(q_d)                              (eq 34)
    θ̂̇ = Γ Φ_g(q_d)^T [ε0 q̃ / (1 + ‖q̃‖) + q̃̇]                            (eq 40)

    For a constant q_d, q̃̇ = -q̇ and the update is θ̂̇ = Γ Φ_g^T [ε0 q̃/(1+‖q̃‖) - q̇]: the
    stable sign of eq (40). The paper's eq (35) writes ``- q̃̇``, which for a constant q_d is
    ``+ q̇``; it is kept as ``update="eq35"`` to show that it diverges, never as a default.

    Units: Kp N m/rad, Kv N m s/rad, Γ kg²/(N m s) (θ̂ in kg), ε0 1/s, θ0 kg.
    With g = 0, Φ_g ≡ 0: the update is zero and the law is plain PD (the paper's simulations).

    ``bounds = (lower, upper)`` (kg) adds the standard parameter projection: the update is
    set to zero when θ̂ is at a bound and the update points outwards, so θ̂ stays in
    [lower, upper] (to the integrator's accuracy). The projection only removes the part of
    the update that points out of a convex set holding the true payload, so the Lyapunov
    argument of eq (40) keeps its sign (Ioannou & Sun, Robust Adaptive Control, 4.4).
    ``bounds=None`` (the default) is the paper's unprojected law.
    """

    def __init__(
        self,
        kp: object,
        kv: object,
        gamma: object,
        eps0: float,
        theta0: float = 0.0,
        update: str = "eq40",
        bounds: tuple[float, float] | None = None,
    ) -> None:
        self.kp = _gain_matrix("kp", kp)
        self.kv = _gain_matrix("kv", kv)
        self.gamma = _positive_scalar("gamma", gamma)
        self.eps0 = _positive_scalar("eps0", eps0)
        self.theta0 = _finite("theta0", theta0)
        if update not in UPDATE_LAWS:
            raise GainError("update", update, f"must be one of {', '.join(UPDATE_LAWS)}")
        self.update = update
        if bounds is not None:
            try:
                lower, upper = (_finite("bounds", b) for b in bounds)
            except (TypeError, ValueError):
                raise GainError("bounds", bounds, "must be (lower, upper) in kg") from None
            if not lower < upper:
                raise GainError("bounds", bounds, "must have lower < upper")
            if not lower <= self.theta0 <= upper:
                raise GainError("theta0", theta0, f"must lie within bounds {(lower, upper)}")
            bounds = (lower, upper)
        self.bounds = bounds

    def __repr__(self) -> str:
        return (
            f"AdaptivePD(kp={self.kp.tolist()}, kv={self.kv.tolist()}, gamma={self.gamma}, "
            f"eps0={self.eps0}, theta0={self.theta0}, update={self.update!r}, "
            f"bounds={self.bounds})"
        )

    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        return _BoundAdaptive(self, arm, reference)


class _BoundPD(BoundLaw):
    def __init__(self, law: PDGravity, arm: Arm, reference: Reference) -> None:
        n = arm.nv
        self.kp = _sized("kp", law.kp, n)
        self.kv = _sized("kv", law.kv, n)
        self.guess = law.payload_guess
        self.grav = _Gravity(arm, reference)
        self.z0 = np.zeros(0)
        self._empty = np.zeros(0)
        if self.grav.constant:
            # τ = c + K x with c = Kp q_d + Φ_g θ_guess + G0, K = [-Kp, -Kv], x = (q, q̇)
            self._c = self.kp @ self.grav.qd + self.grav.phig * self.guess + self.grav.g0
            self._K = np.hstack((-self.kp, -self.kv))

    def evaluate(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.at(t)
        return self.kp @ (qd - q) + self.kv @ (vd - v) + phig * self.guess + g0, self._empty

    def torque_batch(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.batch(t)
        return (qd - q) @ self.kp.T + (vd - v) @ self.kv.T + phig * self.guess + g0

    def linear_demand(self, nv):  # type: ignore[override]
        return (self._c, self._K) if self.grav.constant else None

    def closed_loop(self, model, data, motor):  # type: ignore[override]
        if not self.grav.constant:
            return super().closed_loop(model, data, motor)
        n = model.nv
        c, K = self._c, self._K
        aba, concat, dot = pin.aba, np.concatenate, np.dot
        clip = _clipper(motor)

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            q = x[:n]
            v = x[n:]
            return concat((v, aba(model, data, q, v, clip(c + dot(K, x), v))))

        return rhs

    def estimate(self, z):  # type: ignore[override]
        return np.full(z.shape[0], self.guess)


class _BoundAdaptive(BoundLaw):
    def __init__(self, law: AdaptivePD, arm: Arm, reference: Reference) -> None:
        n = arm.nv
        self.kp = _sized("kp", law.kp, n)
        self.kv = _sized("kv", law.kv, n)
        self.gamma = law.gamma
        self.eps0 = law.eps0
        # eq40: + q̃̇ ; eq35 (the paper's printed sign): - q̃̇
        self.sign = 1.0 if law.update == "eq40" else -1.0
        self.lower, self.upper = law.bounds if law.bounds is not None else (-math.inf, math.inf)
        self.grav = _Gravity(arm, reference)
        self.z0 = np.array([law.theta0])
        if self.grav.constant:
            # τ = c + K x with K = [-Kp, -Kv, Φ_g] and x = (q, q̇, θ̂)
            g = self.grav
            self._c = self.kp @ g.qd + g.g0
            self._K = np.hstack((-self.kp, -self.kv, g.phig[:, None]))
            self._phig = g.phig
            self._qd = g.qd
            self._phig_qd = float(g.phig @ g.qd)
            self._inert = not np.any(g.phig)

    def evaluate(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.at(t)
        e = qd - q
        de = vd - v
        tau = self.kp @ e + self.kv @ de + phig * z[0] + g0
        nrm = math.sqrt(e @ e)
        rate = self.gamma * float(phig @ (self.eps0 * e / (1.0 + nrm) + self.sign * de))
        return tau, np.array([self._project(float(z[0]), rate)])

    def _project(self, theta: float, rate: float) -> float:
        """The projection: no update out of [lower, upper] once θ̂ is on a bound."""
        if (rate > 0.0 and theta >= self.upper) or (rate < 0.0 and theta <= self.lower):
            return 0.0
        return rate

    def torque_batch(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.batch(t)
        return (qd - q) @ self.kp.T + (vd - v) @ self.kv.T + phig * z[:, :1] + g0

    def linear_demand(self, nv):  # type: ignore[override]
        return (self._c, self._K) if self.grav.constant else None

    def closed_loop(self, model, data, motor):  # type: ignore[override]
        if not self.grav.constant:
            return super().closed_loop(model, data, motor)
        # rate of θ̂ from W x = (-Φ_g·q, Φ_g·q̇); everything else is precomputed.
        n = model.nv
        n2 = 2 * n
        K = self._K
        W = np.zeros((2, n2 + 1))
        W[0, :n] = -self._phig
        W[1, n:n2] = self._phig
        c, qd, pqd = self._c, self._qd, self._phig_qd
        ge, gs = self.gamma * self.eps0, self.gamma * self.sign
        aba, concat, sqrt, dot = pin.aba, np.concatenate, math.sqrt, np.dot
        zero = np.zeros(1)
        inert = self._inert
        clip = _clipper(motor)
        lower, upper = self.lower, self.upper

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            q = x[:n]
            v = x[n:n2]
            acc = aba(model, data, q, v, clip(c + dot(K, x), v))
            if inert:
                return concat((v, acc, zero))
            e = qd - q
            r0, r1 = dot(W, x).tolist()
            rate = ge * (pqd + r0) / (1.0 + sqrt(dot(e, e))) - gs * r1
            theta = x[n2]
            if (rate > 0.0 and theta >= upper) or (rate < 0.0 and theta <= lower):
                rate = 0.0
            return concat((v, acc, (rate,)))

        return rhs

    def estimate(self, z):  # type: ignore[override]
        return z[:, 0].copy()
