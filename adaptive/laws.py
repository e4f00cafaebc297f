"""Control laws: PD with desired gravity compensation, fixed (eq 29) or adaptive (eqs 34, 40).

A law is bound to an arm and a reference with :meth:`ControlLaw.bind`; the bound law is what
the simulator calls, with everything that depends only on a constant q_d precomputed.
Gains are matrices: a scalar or a vector is the diagonal; each must be symmetric positive
definite (a positive number for Γ and ε0).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from robot import Arm

from .exceptions import GainError
from .registry import PAPER_LAW, LawKind, register
from .trajectory import Reference


class UpdateLaw(StrEnum):
    """The estimate's update: the paper's eq (40) (default) or eq (35)."""

    EQ40 = "eq40"
    EQ35 = "eq35"


class Estimate(StrEnum):
    """What the law estimates: the payload's mass (one parameter along the known shape) or
    its four gravity parameters (m, m c)."""

    MASS = "mass"
    MOMENTS = "moments"
    RIGID = "rigid"  # all ten inertial parameters: the tracking laws' (adaptive/tracking.py)


UPDATE_LAWS = tuple(u.value for u in UpdateLaw)
ESTIMATES = ("mass", "moments")
"""What :class:`AdaptivePD` estimates: the mass of a payload of known shape, or the four
parameters gravity sees of a rigid payload, θ = (m, m c_x, m c_y, m c_z)."""
GAIN_LIMITS = {"kp": 1e6, "kv": 1e5, "gamma": 1e6, "eps0": 1e3, "k": 1e5, "lam": 1e6}
"""The largest gains accepted: Kp N m/rad, Kv N m s/rad, Γ kg²/(N m s), ε0 1/s; the tracking
laws' K N m s/rad (as Kv) and Λ 1/s.

Beyond them the closed loop is so stiff that no explicit integrator finishes in reasonable
time (and no real drive has such gains)."""


def _same_size(kp: np.ndarray, kv: np.ndarray, names: tuple[str, str] = ("kp", "kv")) -> None:
    """kp and kv (the gains called ``names``) for the same number of joints (a scalar serves
    every joint)."""
    if kp.ndim and kv.ndim and kp.shape[0] != kv.shape[0]:
        raise GainError(
            names[1], kv.tolist(),
            f"must be for as many joints as {names[0]} ({kp.shape[0]}), or a scalar",
        )  # fmt: skip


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
    """A control law bound to an arm and a reference: what the plant evaluates.

    A law states only its torque demand (:meth:`torque`), the rate of its state
    (:meth:`rate`, empty for a law without state) and, where it has one, its affine form
    τ = c + K x over the state x = (q, q̇, z) (:meth:`affine`). The plant
    (:mod:`adaptive.plant`) owns the saturation and the forward dynamics, and builds the
    fast closed loop from the affine form. A law that estimates the payload also has
    ``estimate`` (see :class:`Estimating`).
    """

    z0: np.ndarray
    """Initial controller state (the payload estimate θ̂(0) in kg; empty if none)."""

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """τ demanded (N m) at time t (s), position q, velocity v, controller state z."""

    def rate(self, t: float, x: np.ndarray) -> Sequence[float]:
        """ż, the rate of the controller state, at time t (s) and state x = (q, q̇, z)
        (empty for a law without state)."""
        return _EMPTY

    def affine(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(c, K)`` if the demand is affine in the state, τ = c + K x; else None."""
        return None

    def form(self) -> LawForm | None:
        """The law as the compiled loop states it (None: only the Python loop runs it)."""
        return None

    def projection(self) -> tuple[int, float, float] | None:
        """``(j, lower, upper)`` when :meth:`rate` holds z_j in [lower, upper] by projection
        (its rate set to zero at a bound where it points outwards); else None. The
        integrators end their steps where z_j reaches a bound: the rate jumps there."""
        return None

    def torque_batch(
        self, t: np.ndarray, q: np.ndarray, v: np.ndarray, z: np.ndarray
    ) -> np.ndarray:
        """τ demanded (N, nv) at N samples; laws may give a vectorised form of
        :meth:`torque` (a test checks that they agree)."""
        return np.array(
            [self.torque(float(tk), qk, vk, zk) for tk, qk, vk, zk in zip(t, q, v, z, strict=True)]
        ).reshape(q.shape)


class Estimating:
    """A law that estimates the payload: its estimate θ̂ (kg) from its state."""

    def estimate(self, z: np.ndarray) -> np.ndarray:
        """θ̂ (kg) at each sample of the controller state z (N, nz)."""
        return z[:, 0].copy()


_EMPTY = np.zeros(0)


@dataclass(frozen=True, eq=False)
class LawForm:
    """What the compiled closed loop (:mod:`adaptive.native`) needs of a bound law: its
    ``kind`` (the ``name`` of one of ``cpp/laws.hpp``'s laws; ``_native.LAWS`` lists them),
    its reference, and the numbers and matrices that law reads, by name (a vector is given as
    it is; the compiled side takes it as a column). ``friction``: the arm's nominal friction at
    q̇_d added to the torque (:mod:`adaptive.compensation`)."""

    kind: str
    reference: Reference
    numbers: Mapping[str, float] = field(default_factory=dict)
    matrices: Mapping[str, np.ndarray] = field(default_factory=dict)
    friction: bool = False


class ControlLaw(ABC):
    """A control law before it is bound to an arm and a desired motion."""

    @abstractmethod
    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        """Precompute what depends on the arm and on a constant q_d."""


class _Gravity:
    """Φ_g(q_d) and G0(q_d) of the arm, precomputed for a constant reference."""

    def __init__(self, arm: Arm, reference: Reference, moments: bool = False) -> None:
        self.arm = arm
        self.reference = reference
        self.constant = reference.constant
        self.moments = moments  # Φ_g per (m, m c) (nv, 4), else per kg of the shape (nv,)
        if self.constant:
            self.qd = reference.at(0.0)[0]
            self.phig, self.g0 = arm.gravity_terms(self.qd, moments=moments)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, Φ_g(q_d), G0(q_d)) at t."""
        if self.constant:
            return self.qd, np.zeros_like(self.qd), self.phig, self.g0
        qd, vd, _ = self.reference.at(t)
        return (qd, vd, *self.arm.gravity_terms(qd, moments=self.moments))

    def form(self, matrices: dict, numbers: dict) -> LawForm:
        """The compiled loop's ``gravity`` law with these gains and numbers (and the gravity
        terms at a constant reference: ``phi`` (nv, k), ``g0``)."""
        if self.constant:
            matrices = {**matrices, "phi": self.phig.reshape(self.g0.shape[0], -1), "g0": self.g0}
        return LawForm("gravity", self.reference, numbers, matrices)

    def batch(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self.constant:
            n = t.shape[0]
            shape = (n, self.qd.shape[0])
            return (
                np.broadcast_to(self.qd, shape),
                np.zeros(shape),
                np.broadcast_to(self.phig, (n, *self.phig.shape)),
                np.broadcast_to(self.g0, shape),
            )
        qd, vd, _ = self.reference.sample(t)
        terms = [self.arm.gravity_terms(x, moments=self.moments) for x in qd]
        phig = np.array([p for p, _ in terms])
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
        theta0: float | Sequence[float] = 0.0,
        update: str = "eq40",
        bounds: tuple[float, float] | None = None,
        estimate: str = "mass",
    ) -> None:
        self.kp = _gain_matrix("kp", kp)
        self.kv = _gain_matrix("kv", kv)
        _same_size(self.kp, self.kv)
        self.gamma = _positive_scalar("gamma", gamma)
        self.eps0 = _positive_scalar("eps0", eps0)
        if estimate not in ESTIMATES:
            raise GainError("estimate", estimate, f"must be one of {', '.join(ESTIMATES)}")
        self.estimate = estimate
        if estimate == "moments":
            start = np.zeros(4) if np.ndim(theta0) == 0 else np.asarray(theta0, dtype=float)
            if np.ndim(theta0) == 0:
                start[0] = _finite("theta0", theta0)
            if start.shape != (4,) or not np.all(np.isfinite(start)):
                raise GainError("theta0", theta0, "must be (m, m c_x, m c_y, m c_z) in kg, kg m")
            self.theta0 = start
        else:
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
            if not lower <= np.ravel(self.theta0)[0] <= upper:
                raise GainError("theta0", theta0, f"must lie within bounds {(lower, upper)}")
            bounds = (lower, upper)
        self.bounds = bounds

    def __repr__(self) -> str:
        return (
            f"AdaptivePD(kp={self.kp.tolist()}, kv={self.kv.tolist()}, gamma={self.gamma}, "
            f"eps0={self.eps0}, theta0={np.round(self.theta0, 6).tolist()}, "
            f"update={self.update!r}, bounds={self.bounds}, estimate={self.estimate!r})"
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
        self.z0 = _EMPTY
        if self.grav.constant:
            # τ = c + K x with c = Kp q_d + Φ_g θ_guess + G0, K = [-Kp, -Kv], x = (q, q̇)
            self._c = self.kp @ self.grav.qd + self.grav.phig * self.guess + self.grav.g0
            self._K = np.hstack((-self.kp, -self.kv))

    def torque(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.at(t)
        return self.kp @ (qd - q) + self.kv @ (vd - v) + phig * self.guess + g0

    def torque_batch(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.batch(t)
        return (qd - q) @ self.kp.T + (vd - v) @ self.kv.T + phig * self.guess + g0

    def affine(self):  # type: ignore[override]
        return (self._c, self._K) if self.grav.constant else None

    def form(self) -> LawForm:
        return self.grav.form({"kp": self.kp, "kv": self.kv}, {"guess": self.guess})


class _BoundAdaptive(Estimating, BoundLaw):
    """eqs (34) and (40): τ = Kp q̃ + Kv q̃̇ + Φ_g(q_d) θ̂ + G0(q_d). θ̂ is the mass of the
    payload's shape (one parameter; Φ_g (nv,)) or, with ``estimate="moments"``,
    θ = (m, m c_x, m c_y, m c_z) (Φ_g4 (nv, 4)); the projection acts on the mass."""

    def __init__(self, law: AdaptivePD, arm: Arm, reference: Reference) -> None:
        n = arm.nv
        self.kp = _sized("kp", law.kp, n)
        self.kv = _sized("kv", law.kv, n)
        # eq40: + q̃̇ ; eq35 (the paper's printed sign): - q̃̇
        self.sign = 1.0 if law.update == "eq40" else -1.0
        self.lower, self.upper = law.bounds if law.bounds is not None else (-math.inf, math.inf)
        self.moments = law.estimate == "moments"
        self.grav = _Gravity(arm, reference, moments=self.moments)
        self.z0 = np.array(law.theta0, dtype=float).reshape(-1)
        self._ge, self._gs = law.gamma * law.eps0, law.gamma * self.sign
        if self.grav.constant:
            g = self.grav
            # τ = c + K x with K = [-Kp, -Kv, Φ_g] and x = (q, q̇, θ̂)
            self._c = self.kp @ g.qd + g.g0
            self._K = np.hstack((-self.kp, -self.kv, g.phig.reshape(n, -1)))
            self._phig, self._qd = g.phig, g.qd
            self._inert = not np.any(g.phig)
        self.rate = self._make_rate(n)  # type: ignore[method-assign]

    def torque(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.at(t)
        return self.kp @ (qd - q) + self.kv @ (vd - v) + phig.reshape(g0.shape[0], -1) @ z + g0

    def torque_batch(self, t, q, v, z):  # type: ignore[override]
        qd, vd, phig, g0 = self.grav.batch(t)
        gravity = np.einsum("nik,nk->ni", phig.reshape(*g0.shape, -1), z)
        return (qd - q) @ self.kp.T + (vd - v) @ self.kv.T + gravity + g0

    def affine(self):  # type: ignore[override]
        return (self._c, self._K) if self.grav.constant else None

    def form(self) -> LawForm:
        numbers = {"adaptive": 1.0, "gamma_eps0": self._ge, "gamma_sign": self._gs}
        numbers |= {"lower": self.lower, "upper": self.upper, "moments": float(self.moments)}
        return self.grav.form({"kp": self.kp, "kv": self.kv}, numbers)

    def projection(self):  # type: ignore[override]
        if math.isinf(self.lower) and math.isinf(self.upper):
            return None
        return 0, self.lower, self.upper

    def estimate(self, z):  # type: ignore[override]
        """θ̂ at each sample: the mass (N,), or (m, m c) (N, 4)."""
        return z.copy() if self.moments else z[:, 0].copy()

    def _make_rate(self, n: int):
        """θ̂̇ = Γ Φ_g^T [ε0 q̃ / (1 + ‖q̃‖) ± q̃̇] (eq 40), projected onto [lower, upper]:
        the one statement of the update law, as a function of (t, x)."""
        ge, gs, lower, upper = self._ge, self._gs, self.lower, self.upper
        sqrt, dot = math.sqrt, np.dot
        n2 = 2 * n
        at = self.grav.at
        if self.moments:  # θ ∈ R^4: Φ_g4^T [...], the mass projected

            def rate_moments(t: float, x: np.ndarray) -> np.ndarray:
                qd, vd, phig, _ = at(t)
                e = qd - x[:n]
                r = ge * (phig.T @ e) / (1.0 + sqrt(e @ e)) + gs * (phig.T @ (vd - x[n:n2]))
                mass = x[n2]
                if (r[0] > 0.0 and mass >= upper) or (r[0] < 0.0 and mass <= lower):
                    r[0] = 0.0
                return r

            return rate_moments
        if self.grav.constant:
            if self._inert:
                return lambda t, x: _ZERO
            # Φ_g·q̃ = Φ_g·q_d - Φ_g·q and Φ_g·q̃̇ = -Φ_g·q̇, both from one product W x
            W = np.zeros((2, n2 + 1))
            W[0, :n], W[1, n:n2] = -self._phig, -self._phig
            qd, pqd = self._qd, float(self._phig @ self._qd)

            def rate_constant(t: float, x: np.ndarray) -> tuple[float]:
                pq, pv = dot(W, x).tolist()
                e = qd - x[:n]
                r = ge * (pqd + pq) / (1.0 + sqrt(dot(e, e))) + gs * pv
                theta = x[n2]
                if (r > 0.0 and theta >= upper) or (r < 0.0 and theta <= lower):
                    r = 0.0
                return (r,)

            return rate_constant

        def rate_moving(t: float, x: np.ndarray) -> tuple[float]:
            qd, vd, phig, _ = at(t)
            e = qd - x[:n]
            r = ge * float(phig @ e) / (1.0 + sqrt(dot(e, e))) + gs * float(phig @ (vd - x[n:n2]))
            theta = x[n2]
            if (r > 0.0 and theta >= upper) or (r < 0.0 and theta <= lower):
                r = 0.0
            return (r,)

        return rate_moving


_ZERO = np.zeros(1)


register(
    LawKind(
        PAPER_LAW,
        "the paper's PD with adaptive desired gravity compensation, stepping to qf (the "
        "default on the paper's arm)",
        AdaptivePD, follows="step", gains=("kp", "kv", "gamma", "eps0"), estimates=ESTIMATES,
    )
)  # fmt: skip
