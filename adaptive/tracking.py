"""Adaptive laws that track a desired motion q_d(t) and estimate the payload online.

The paper's law (:class:`~adaptive.laws.AdaptivePD`) regulates to a set point with the gravity
compensation G(q_d) + Φ_g(q_d) θ̂. The two laws here carry its idea to a moving q_d(t): the
compensation of the whole desired dynamics, with the payload's part estimated. Both write
the arm's inverse dynamics as linear in the payload's parameters θ,

    M(q) a + C(q, q̇) w + g(q) = κ(q, q̇, w, a) + Φ(q, q̇, w, a) θ,

θ the mass of a payload of known shape (``estimate="mass"``, one parameter), its four
gravity parameters (m, m c) (``"moments"``: its rotational inertia taken as that of a point)
or all ten inertial parameters (``"rigid"``). The estimate's mass is projected
onto ``bounds`` (kg) as in :class:`~adaptive.laws.AdaptivePD`: the projection removes only
the part of the update that points out of a convex set holding the true payload, so the
Lyapunov arguments below keep their sign (Ioannou & Sun, Robust Adaptive Control, 4.4).

Errors are e = q_d - q, ė = q̇_d - q̇ (rad, rad/s); Λ > 0 is a diagonal gain (1/s).

**Slotine-Li** (:class:`SlotineLi`; Slotine & Li 1987, the reference law of adaptive
manipulator control). With q̇_r = q̇_d + Λ e, q̈_r = q̈_d + Λ ė and s = q̇_r - q̇ = ė + Λ e:

    τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + ĝ(q) + K s = κ(q, q̇, q̇_r, q̈_r) + Φ(q, q̇, q̇_r, q̈_r) θ̂ + K s
    θ̂̇ = Γ Φ(q, q̇, q̇_r, q̈_r)ᵀ s

C is the Coriolis matrix of the Christoffel symbols, for which Ṁ - 2C is skew; the
torque is two RNEA passes (:func:`reference_torques`), its Φ two joint torque regressors.
Then M ṡ = -(C + K) s - Φ θ̃ (θ̃ = θ̂ - θ), and V = ½ sᵀ M(q) s + ½ θ̃ᵀ Γ⁻¹ θ̃ has
V̇ = -sᵀ K s ≤ 0 while the torque is not saturated: s → 0, hence e → 0 (a stable filter of
s), and θ̂ → θ when the motion excites Φ persistently.

**DCAL**, the desired compensation adaptation law (:class:`DesiredCompensation`; Sadegh &
Horowitz 1990): the paper's "desired compensation" carried from G(q_f) to the whole desired
dynamics. With r = ė + Λ e,

    τ = κ(q_d, q̇_d, q̈_d) + Φ(q_d, q̇_d, q̈_d) θ̂ + Kp e + Kv r + k_n ‖e‖² r
    θ̂̇ = Γ Φ(q_d, q̇_d, q̈_d)ᵀ r

The regressor is evaluated along the desired motion only (it does not depend on the state).
With V = ½ rᵀ M(q) r + ½ eᵀ Kp e + ½ θ̃ᵀ Γ⁻¹ θ̃, V̇ = -eᵀ Kp Λ e - rᵀ Kv r - k_n ‖e‖² ‖r‖²
+ rᵀ [Y(q, q̇, q̇_r, q̈_r) - Y(q_d, q̇_d, q̈_d)] θ, whose last term is bounded by
(ζ1 ‖e‖ + ζ2 ‖e‖² + ζ3 ‖e‖ ‖r‖) ‖r‖ along a bounded desired motion: V̇ < 0 when λmin(Kv),
λmin(Kp Λ) and k_n dominate the ζ (semi-global; Sadegh & Horowitz, Theorem 1). The gain rule
(:func:`adaptive.gains.tracking_gains`) sets them from the motors.
"""

from __future__ import annotations

import math

import numpy as np

from robot import Arm

from .exceptions import GainError
from .laws import (
    BoundLaw,
    ControlLaw,
    Estimating,
    LawForm,
    _finite,
    _gain_matrix,
    _positive_scalar,
    _same_size,
    _sized,
)
from .registry import LawKind, register
from .trajectory import Reference

_PARAMETERS = {"mass": 1, "moments": 4, "rigid": 10}
KN_LIMIT = 1e8
"""The largest nonlinear damping gain k_n accepted, N m s/rad³."""


class _Tracking(ControlLaw):
    """What the two laws share: gains, Γ, θ̂(0), the estimate and its projection."""

    estimates: tuple[str, ...] = ("mass", "moments", "rigid")

    def __init__(self, gamma: object, theta0: object, bounds: object, estimate: str) -> None:
        if estimate not in self.estimates:
            raise GainError("estimate", estimate, f"must be one of {', '.join(self.estimates)}")
        self.estimate = estimate
        self.gamma = _positive_scalar("gamma", gamma)
        k = _PARAMETERS[estimate]
        start = np.zeros(k)
        if np.ndim(theta0) == 0:
            start[0] = _finite("theta0", theta0)
        else:
            start = np.asarray(theta0, dtype=float).reshape(-1)
            if start.shape != (k,) or not np.all(np.isfinite(start)):
                raise GainError("theta0", theta0, f"must be {k} finite numbers for {estimate!r}")
        self.theta0 = start
        if bounds is not None:
            try:
                lower, upper = (_finite("bounds", b) for b in bounds)  # type: ignore[union-attr]
            except (TypeError, ValueError):
                raise GainError("bounds", bounds, "must be (lower, upper) in kg") from None
            if not lower < upper:
                raise GainError("bounds", bounds, "must have lower < upper")
            if not lower <= start[0] <= upper:
                raise GainError("theta0", theta0, f"must lie within bounds {(lower, upper)}")
            bounds = (lower, upper)
        self.bounds = bounds


class SlotineLi(_Tracking):
    """The Slotine-Li adaptive law (see the module): ``k`` (N m s/rad, the gain on s),
    ``lam`` (Λ, 1/s), ``gamma`` (Γ), θ̂(0) = ``theta0``, the mass projected onto ``bounds``."""

    def __init__(
        self,
        k: object,
        lam: object,
        gamma: object,
        theta0: object = 0.0,
        bounds: tuple[float, float] | None = None,
        estimate: str = "mass",
    ) -> None:
        self.k = _gain_matrix("k", k)
        self.lam = _gain_matrix("lam", lam)
        _same_size(self.k, self.lam, ("k", "lam"))
        super().__init__(gamma, theta0, bounds, estimate)

    def __repr__(self) -> str:
        return (
            f"SlotineLi(k={self.k.tolist()}, lam={self.lam.tolist()}, gamma={self.gamma}, "
            f"bounds={self.bounds}, estimate={self.estimate!r})"
        )

    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        return _BoundSlotineLi(self, arm, reference)


class DesiredCompensation(_Tracking):
    """DCAL (see the module): ``kp`` (N m/rad), ``kv`` (N m s/rad, on r), ``lam`` (Λ, 1/s),
    ``kn`` (k_n ≥ 0, N m s/rad³, the nonlinear damping), ``gamma`` (Γ), θ̂(0) = ``theta0``,
    the mass projected onto ``bounds``."""

    def __init__(
        self,
        kp: object,
        kv: object,
        lam: object,
        gamma: object,
        kn: float = 0.0,
        theta0: object = 0.0,
        bounds: tuple[float, float] | None = None,
        estimate: str = "mass",
    ) -> None:
        self.kp = _gain_matrix("kp", kp)
        self.kv = _gain_matrix("kv", kv)
        self.lam = _gain_matrix("lam", lam)
        _same_size(self.kp, self.kv)
        _same_size(self.kp, self.lam, ("kp", "lam"))
        self.kn = _finite("kn", kn)
        if not 0.0 <= self.kn <= KN_LIMIT:
            raise GainError("kn", kn, f"must be in [0, {KN_LIMIT:g}]")
        super().__init__(gamma, theta0, bounds, estimate)

    def __repr__(self) -> str:
        return (
            f"DesiredCompensation(kp={self.kp.tolist()}, kv={self.kv.tolist()}, "
            f"lam={self.lam.tolist()}, kn={self.kn}, gamma={self.gamma}, bounds={self.bounds}, "
            f"estimate={self.estimate!r})"
        )

    def bind(self, arm: Arm, reference: Reference) -> BoundLaw:
        return _BoundDCAL(self, arm, reference)


class _Regressors:
    """κ and Φ of the arm's inverse dynamics, per the estimate's parameters."""

    def __init__(self, arm: Arm, estimate: str) -> None:
        self.arm = arm
        self.estimate = estimate

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(κ(q, v, a), Φ(q, v, a) as (nv, k)): RNEA's torque without payload, per θ."""
        arm = self.arm
        kappa = arm.nominal_torque(q, v, a)
        if self.estimate == "mass":
            return kappa, arm.payload_regressor(q, v, a).reshape(-1, 1)
        y = arm.payload_parameter_regressor(q, v, a)
        return kappa, (y[:, :4] if self.estimate == "moments" else y)


class _Estimator(Estimating, BoundLaw):
    """The estimate's state, its projection on the mass and the update θ̂̇ = Γ Φᵀ s."""

    def _setup(self, law: _Tracking, arm: Arm, reference: Reference) -> None:
        self.arm, self.reference, self.n = arm, reference, arm.nv
        self.gamma = law.gamma
        self.z0 = law.theta0.copy()
        self.lower, self.upper = law.bounds if law.bounds is not None else (-math.inf, math.inf)
        self.many = law.estimate != "mass"

    def projection(self):  # type: ignore[override]
        if math.isinf(self.lower) and math.isinf(self.upper):
            return None
        return 0, self.lower, self.upper

    def estimate(self, z):  # type: ignore[override]
        return z.copy() if self.many else z[:, 0].copy()

    def _form(self, kind: str, matrices: dict, numbers: dict | None = None) -> LawForm:
        """The compiled loop's law ``kind``: what both laws share, and their own terms."""
        pmap = _parameter_map(self.arm, self.terms.estimate)
        if pmap is not None:
            matrices = {**matrices, "pmap": pmap}
        numbers = {"gamma": self.gamma, "lower": self.lower, "upper": self.upper, **(numbers or {})}
        return LawForm(kind, self.reference, numbers, matrices)

    def _update(self, phi: np.ndarray, s: np.ndarray, mass: float) -> np.ndarray:
        r = self.gamma * (phi.T @ s)
        if (r[0] > 0.0 and mass >= self.upper) or (r[0] < 0.0 and mass <= self.lower):
            r[0] = 0.0
        return r


class _BoundDCAL(_Estimator):
    def __init__(self, law: DesiredCompensation, arm: Arm, reference: Reference) -> None:
        self._setup(law, arm, reference)
        n = arm.nv
        self.kp, self.kv = _sized("kp", law.kp, n), _sized("kv", law.kv, n)
        self.lam = _sized("lam", law.lam, n)
        self.kn = law.kn
        self.terms = _Regressors(arm, law.estimate)
        self._cache_t = math.nan  # the desired motion's regressor, at the last t asked
        self._cache: tuple = ()

    def form(self) -> LawForm:
        matrices = {"kp": self.kp, "kv": self.kv, "lam": self.lam}
        return self._form("dcal", matrices, {"kn": self.kn})

    def desired(self, t: float):
        """(q_d, q̇_d, κ_d, Φ_d) at t: the desired motion and its regressor (cached per t)."""
        if t != self._cache_t:
            qd, vd, ad = self.reference.at(t)
            self._cache = (qd, vd, *self.terms.rnea(qd, vd, ad))
            self._cache_t = t
        return self._cache

    def torque(self, t, q, v, z):  # type: ignore[override]
        qd, vd, kappa, phi = self.desired(t)
        e, de = qd - q, vd - v
        r = de + self.lam @ e
        return kappa + phi @ z + self.kp @ e + self.kv @ r + self.kn * float(e @ e) * r

    def rate(self, t, x):  # type: ignore[override]
        n = self.n
        qd, vd, _, phi = self.desired(t)
        e = qd - x[:n]
        r = vd - x[n : 2 * n] + self.lam @ e
        return self._update(phi, r, x[2 * n])

    def lyapunov(self, t: float, x: np.ndarray, theta: np.ndarray, payload: float) -> float:
        """V = ½ rᵀ M(q) r + ½ eᵀ Kp e + ½ θ̃ᵀ Γ⁻¹ θ̃ (M with the true payload)."""
        n = self.n
        qd, vd, _ = self.reference.at(t)
        q, v = x[:n], x[n : 2 * n]
        e = qd - q
        r = vd - v + self.lam @ e
        err = x[2 * n :] - theta
        mass = self.arm.mass_matrix(q, payload)
        return 0.5 * (r @ mass @ r + e @ self.kp @ e + err @ err / self.gamma)


class _BoundSlotineLi(_Estimator):
    def __init__(self, law: SlotineLi, arm: Arm, reference: Reference) -> None:
        self._setup(law, arm, reference)
        n = arm.nv
        self.k, self.lam = _sized("k", law.k, n), _sized("lam", law.lam, n)
        self.terms = _Regressors(arm, law.estimate)

    def form(self) -> LawForm:
        return self._form("slotine_li", {"kv": self.k, "lam": self.lam})  # K is "kv"

    def _terms(self, t, q, v):
        """(s, κ_r, Φ_r): the sliding variable and the regressor at (q, q̇, q̇_r, q̈_r)."""
        qd, vd, ad = self.reference.at(t)
        e, de = qd - q, vd - v
        vr, ar = vd + self.lam @ e, ad + self.lam @ de
        kappa, phi = reference_torques(self.terms, q, v, vr, ar)
        return de + self.lam @ e, kappa, phi

    def torque(self, t, q, v, z):  # type: ignore[override]
        s, kappa, phi = self._terms(t, q, v)
        return kappa + phi @ z + self.k @ s

    def rate(self, t, x):  # type: ignore[override]
        n = self.n
        s, _, phi = self._terms(t, x[:n], x[n : 2 * n])
        return self._update(phi, s, x[2 * n])

    def lyapunov(self, t: float, x: np.ndarray, theta: np.ndarray, payload: float) -> float:
        """V = ½ sᵀ M(q) s + ½ θ̃ᵀ Γ⁻¹ θ̃ (M with the true payload)."""
        n = self.n
        qd, vd, _ = self.reference.at(t)
        q, v = x[:n], x[n : 2 * n]
        s = vd - v + self.lam @ (qd - q)
        err = x[2 * n :] - theta
        return 0.5 * (s @ self.arm.mass_matrix(q, payload) @ s + err @ err / self.gamma)


_POLAR = 1.0 / (2.0 * math.sqrt(2.0))


def reference_torques(
    terms: _Regressors, q: np.ndarray, v: np.ndarray, vr: np.ndarray, ar: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(κ_r, Φ_r): M(q) q̈_r + C(q, q̇) q̇_r + g(q) without the payload, and per its
    parameters, C by the Christoffel symbols, for which Ṁ - 2C is skew.

    With h(u) = C(q, u) u the velocity terms of RNEA, a quadratic form whose symmetric
    bilinear form is C(q, v) w (the Christoffel symbols are symmetric in their last two
    indices), C(q, v) w = ¼ [h(v + w) - h(v - w)]; so

        M a_r + C(q, v) v_r + g = 2 RNEA(q, u1, a_r) - RNEA(q, u2, a_r),
        u1 = (v + v_r) / (2√2), u2 = (v - v_r) / 2,

    two RNEA passes (and two regressors for Φ) instead of the mass and Coriolis matrices.
    """
    k1, p1 = terms.rnea(q, (v + vr) * _POLAR, ar)
    k2, p2 = terms.rnea(q, (v - vr) * 0.5, ar)
    return 2.0 * k1 - k2, 2.0 * p1 - p2


def _parameter_map(arm: Arm, estimate: str) -> np.ndarray | None:
    """The compiled loop's Φ = Y P (None: the mass, from RNEA and the payload's force)."""
    return None if estimate == "mass" else arm.parameter_map(_PARAMETERS[estimate])


def _slotine_li_rule(bandwidth, given: dict, bounds, estimate: str) -> SlotineLi:
    """Slotine-Li with the bandwidth rule's gains, K (``kv``) and Γ (``gamma``) given."""
    rule = bandwidth.slotine_li(bounds, estimate)
    k = _gain_matrix("kv", given["kv"]) if "kv" in given else rule.k  # K is the CLI's --kv
    return SlotineLi(k, rule.lam, given.get("gamma", rule.gamma),
                     bounds=bounds, estimate=estimate)  # fmt: skip


def _dcal_rule(bandwidth, given: dict, bounds, estimate: str) -> DesiredCompensation:
    """DCAL with the bandwidth rule's gains, Kp, Kv and Γ given."""
    rule = bandwidth.dcal(bounds, estimate)
    return DesiredCompensation(
        given.get("kp", rule.kp), given.get("kv", rule.kv), rule.lam,
        given.get("gamma", rule.gamma), kn=rule.kn, bounds=bounds, estimate=estimate,
    )  # fmt: skip


register(LawKind(
    "dcal", "the desired compensation adaptation law (Sadegh & Horowitz), along a quintic",
    DesiredCompensation, gains=("kp", "kv", "gamma"), rule=_dcal_rule,
))  # fmt: skip
register(LawKind(
    "slotine_li", "Slotine and Li's adaptive law, along a quintic (the default on any other "
    "arm)", SlotineLi, gains=("kv", "gamma"), rule=_slotine_li_rule,
))  # fmt: skip

__all__ = ["DesiredCompensation", "SlotineLi"]
