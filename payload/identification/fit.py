"""The payload's inertial parameters from a log: τ - κ(q, q̇, q̈) = Y_P(q, q̇, q̈) π.

Y_P is the toolkit's own regressor (:meth:`robot.Arm.payload_parameter_regressors`, the ten
columns of Pinocchio's joint torque regressor for the payload's joint, moved to the payload
frame), κ the arm's torque without payload. The fit:

1. ordinary least squares, whose residual per joint gives each joint's noise σ_j;
2. weighted least squares (rows by 1/σ_j), on the columns scaled to unit norm, by SVD: the
   condition number is that of the scaled, weighted regressor; a direction whose singular
   value is below ``NULL_TOLERANCE`` of the largest is not excited by the motion, and every
   parameter with a share of it is reported as not identifiable (and not given);
3. where every parameter is identified, the nearest physically consistent set in the fit's
   own metric (min ‖W (A π - b)‖ over π with a positive semi-definite pseudo-inertia, in
   log-Cholesky coordinates, :mod:`.consistent`), when the least-squares one is not;
4. standard deviations from the residual, the covariance inflated by the residual's
   integrated autocorrelation time (the filter makes neighbouring samples' noise alike),
   and carried to the centre of mass and the inertia about it to first order.

With ``friction``, a viscous and a Coulomb coefficient and a rotor inertia (the q̈ column,
beyond the model's armature) per joint are fitted alongside
(τ_f = f_v q̇ + f_c sign(q̇) + J_a q̈).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robot import Arm

from ..blas import one_thread
from ..loads.rigid import Load, inertia_vector
from . import consistent
from .log import LogError, MotionLog, Prepared, prepare
from .misfit import noise_floor

NULL_TOLERANCE = 1e-6
"""A scaled singular value below this share of the largest is a direction not excited."""
POOR_CONDITION = 1e3
"""A condition number above this is reported as a poorly exciting log."""
PARAMETERS = ("mass", "m*cx", "m*cy", "m*cz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
MODEL_ERROR = 0.02
"""The share by which each link's mass and inertia (its ten parameters together) may be off
its URDF's, one σ, that widens a fit made against the model (``mode`` ``"model"``):
:func:`identify`'s ``model_error``."""
WEAK = 0.3
"""A quantity whose σ exceeds this share of its scale is reported as poorly identified."""
"""π in Pinocchio's order (the inertia about the payload frame's origin)."""


@dataclass(frozen=True, eq=False)
class Identification:
    """What a log gives of the payload (see the module).

    ``mass`` kg, ``com`` (3,) m and ``inertia`` [ixx, iyy, izz, ixy, ixz, iyz] kg m² about the
    centre of mass, in the payload frame; each None where the log does not identify it, and
    ``std`` the same with their standard deviations. ``not_identifiable`` names the
    parameters of π the motion does not excite."""

    mass: float | None
    com: np.ndarray | None
    inertia: np.ndarray | None
    std: dict
    residual_rms: dict[str, float]
    condition: float
    not_identifiable: tuple[str, ...]
    projected: bool
    """The least-squares parameters were not a real body's: these are the nearest that are."""
    samples: int
    cutoff: float | None
    parameters: np.ndarray
    """π (10,) as fitted (NaN where not identified)."""
    friction: dict[str, tuple[float, float]] | None = None
    """Per joint (viscous N m s/rad, Coulomb N m), with ``friction=True``."""
    notes: tuple[str, ...] = field(default=())
    armature: dict[str, float | None] | None = None
    """Per joint, kg m²: the rotor inertia beyond the model's (the fit's q̈ column), with
    ``friction=True``; None for a joint whose motion does not excite it apart."""
    mode: str = "model"
    """``"model"``: the torque less the arm's model; ``"tare"``: less a tare log's of the
    same excitation; ``"two_motions"``: a tare log of another motion, the arm's base
    parameters fitted from both logs with the payload (:mod:`.two_motions`)."""
    mismatch: tuple[str, ...] = ()
    """What the log shows the model cannot explain (:mod:`.misfit`): the numbers are not an
    answer."""
    limits: tuple[str, ...] = ()
    """What leaves the fit unbounded (too few samples)."""
    weak: tuple[str, ...] = ()
    """Quantities the motion identifies poorly: their σ above :data:`WEAK` of their scale
    (the mass's, the COG's with a 1 cm floor, the largest principal inertia's)."""
    condition_unscaled: float = math.nan
    """The condition number of the weighted regressor's own columns (not scaled to unit
    norm): how far apart the parameters' units and excitation are; :attr:`condition` is
    the scaled one's, which judges the motion."""
    model_share: tuple[float, float] | None = None
    """(the share σ counts, the share the residual shows): each link's mass and inertia off
    by the first, one σ, the larger of ``model_error`` and the second (the residual's
    excess over the noise floor); None where σ counts the noise alone (a tare log, or
    ``model_error=0``)."""

    def __repr__(self) -> str:  # the answer and its quality, not the fit's arrays
        com = None if self.com is None else [float(f"{x:.6g}") for x in self.com]
        return (
            f"Identification(status={self.status!r}, mass={self.mass!r}, com={com}, "
            f"mode={self.mode!r}, samples={self.samples}, condition={self.condition:.4g}"
            + (f", not_identifiable={list(self.not_identifiable)}" if self.not_identifiable else "")
            + (f", mismatch={list(self.mismatch)}" if self.mismatch else "")
            + ")"
        )

    @property
    def identified(self) -> bool:
        """Every parameter identified, by a log the model explains."""
        return not (self.not_identifiable or self.mismatch or self.limits)

    @property
    def status(self) -> str:
        """``identified``, ``model_mismatch`` (the log contradicts the model: no answer) or
        ``partial`` (some parameters not identified, or too few samples to bound them)."""
        if self.mismatch:
            return "model_mismatch"
        return "identified" if self.identified else "partial"

    def load(self) -> Load | None:
        """The identified load (None unless every parameter is identified)."""
        if not self.identified:
            return None
        return Load(self.mass, self.com, self.inertia)

    def to_dict(self) -> dict:
        def listed(x):
            return None if x is None else np.asarray(x, dtype=float).tolist()

        out = {
            "status": self.status,
            "mass": self.mass,
            "com": listed(self.com),
            "inertia": listed(self.inertia),
            "std": {
                k: (listed(v) if v is not None and np.ndim(v) else v) for k, v in self.std.items()
            },
            "residual_rms": self.residual_rms,
            "condition": self.condition,
            "not_identifiable": list(self.not_identifiable),
            "projected": self.projected,
            "samples": self.samples,
            "cutoff": self.cutoff,
            "friction": None
            if self.friction is None
            else {
                k: {"viscous": v[0], "coulomb": v[1], "armature": (self.armature or {}).get(k)}
                for k, v in self.friction.items()
            },
            "notes": list(self.notes),
            "mode": self.mode,
            "mismatch": list(self.mismatch),
            "limits": list(self.limits),
            "weak": list(self.weak),
            "condition_unscaled": self.condition_unscaled,
            "model_share": None
            if self.model_share is None
            else {"counted": self.model_share[0], "seen": self.model_share[1]},
        }
        load = self.load()
        if load is not None:
            out["load_data"] = load.to_dict()["load_data"]
        return out


def identify(
    arm: Arm,
    log: MotionLog,
    *,
    friction: bool = False,
    cutoff: float | None = None,
    tare: MotionLog | None = None,
    model_error: float = MODEL_ERROR,
) -> Identification:
    """The payload of ``arm`` (at its payload frame) from ``log`` (see the module); numpy's
    BLAS on one thread meanwhile (:func:`payload.blas.one_thread`).

    ``tare``: the same excitation logged without the load (:mod:`.tare`): the payload is
    fitted to the difference of the torques at matched samples, where the arm's model error
    and its friction cancel (``mode`` ``"tare"``; without, ``"model"``: the torque less the
    model's); a tare of another motion is fitted with the loaded log, the arm's own base
    parameters corrected by both (``"two_motions"``, :mod:`.two_motions`).

    ``model_error``: against the model alone, the σ also counts the arm's own error, each
    link's ten parameters off by this share (one σ, independently per link): the payload's
    parameters absorb most of it, unseen in the residual (links 2 % off: the mass 1.6 % off,
    80 σ of the noise's), so its image through the fit is added to the covariance (0: the
    noise's alone; a tare log cancels the error instead). Where the residual's excess over
    the noise floor shows a larger share (the part of the error the fit cannot absorb), σ
    counts that one (``model_share``)."""
    from robot.checks import number

    model_error = number("model_error", model_error, 0.0, 1.0, LogError)
    _check_logs(arm, log, tare)
    with one_thread():
        return _identify(arm, log, friction, cutoff, tare, model_error)


def _check_logs(arm: object, log: object, tare: object) -> None:
    """A :class:`LogError` unless ``arm`` is an Arm and ``log`` (and ``tare`` where given) a
    :class:`MotionLog` of its joints."""
    if not isinstance(arm, Arm):
        raise LogError(f"arm must be a robot.Arm, got {type(arm).__name__}")
    for name, value in (("log", log), ("tare", tare)):
        if value is None and name == "tare":
            continue
        if not isinstance(value, MotionLog):
            raise LogError(
                f"{name} must be a MotionLog (payload.read_log, or "
                f"payload.identification.log_from_arrays), got {type(value).__name__}"
            )
        joints = value.q.shape[1] if value.q.ndim == 2 else None
        if joints != arm.nv:
            where = "" if value.source == "log" else f" ({value.source})"
            raise LogError(
                f"the {name}{where} has {joints} joints; {arm.name} has {arm.nv} "
                f"({', '.join(arm.joint_names)})"
            )


def _fit_system(arm: Arm, log: MotionLog, friction: bool, cutoff: float | None,
                tare: MotionLog | None, links: bool = False):  # fmt: skip
    """(the log prepared, A, b, the mode, a note, each link's share of the torque or None):
    without a tare the torque less the model's (``model``; with ``links``, the links'
    shares from the same regressor evaluations, for the model's error); with a tare of the
    same excitation the loaded less the empty log's at matched samples (``tare``,
    :mod:`.tare`); with a tare of another motion both logs stacked, the arm's base
    parameters fitted with the payload (``two_motions``, :mod:`.two_motions`)."""
    prepared = prepare(log, cutoff)
    if tare is None:
        y, shares = arm.regressor_parts(prepared.q, prepared.v, prepared.a)
        # the links' shares sum to RNEA's torque less the rotors' (one pass for both)
        rigid = shares.sum(axis=2) + arm.model.armature[None, :] * prepared.a
        system = _system(arm, prepared, friction, False, y, rigid)
        return prepared, *system, "model", None, shares if links else None
    from .tare import OtherMotion, match

    empty = prepare(tare, cutoff)
    try:
        matched = match(prepared, empty, log.source)
    except OtherMotion:
        from .two_motions import two_motion_system

        matrix, b, base = two_motion_system(arm, prepared, empty, friction)
        note = (f"the tare log follows another motion: the arm's {base} base parameters are "
                "fitted from both logs with the payload (mode two_motions)")  # fmt: skip
        return prepared, matrix, b, "two_motions", note, None
    keep = np.all(np.isfinite(matched.tau), axis=1)
    tared = Prepared(prepared.t[keep], prepared.q[keep], prepared.v[keep], prepared.a[keep],
                     prepared.tau[keep] - matched.tau[keep], prepared.cutoff,
                     prepared.dropped)  # fmt: skip
    return tared, *_system(arm, tared, friction, True), "tare", None, None


def _system(arm: Arm, prepared: Prepared, friction: bool, tared: bool,
            y: np.ndarray | None = None, rigid: np.ndarray | None = None):  # fmt: skip
    """The least-squares system A x = b over every sample and joint: the payload's ten
    parameters (and, with ``friction``, each joint's viscous, Coulomb and rotor-inertia
    terms); b the torque less the arm's own model (``tared``: the loaded less the empty
    log's, the payload's alone). ``y``: the payload's regressor at the samples, if made;
    ``rigid``: the arm's RNEA torque at them (rotor inertia included), without a tare."""
    from .two_motions import friction_columns

    q, v, a, tau = prepared.q, prepared.v, prepared.a, prepared.tau
    n, samples = arm.nv, q.shape[0]
    if y is None:
        y = arm.payload_parameter_regressors(q, v, a)  # (N, n, 10)
    if tared:
        b = tau.reshape(-1)  # loaded less empty: the payload's alone
    else:  # less the motors' torque: RNEA's and the friction (the arm's own drives)
        b = (tau - arm.plus_friction(rigid, v)).reshape(-1)  # type: ignore[arg-type]
    blocks = [y.reshape(samples * n, 10)]
    if friction:  # the rotor inertia's J_a q̈ beyond the model's with them
        blocks.append(friction_columns(v, a))
    return np.hstack(blocks), b


def _model_covariance(links: np.ndarray, weights, scaled, vt, s, scale, eps):
    """The covariance of the fit's parameters from the arm's own error (each link's ten
    parameters off by ``eps``, one σ, independently): the fit's image of each link's torque
    share (``links``, :meth:`robot.Arm.regressor_parts`'), x_k = V S⁻² Vᵀ Aᵀ (ε τ_k) on the
    excited directions (the fit's own solve)."""
    e = links.reshape(-1, links.shape[2]) * (eps * weights[:, None])
    images = (vt.T @ ((vt @ (scaled.T @ e)) / (s**2)[:, None])) / scale[:, None]
    return images @ images.T


def _with_model(links, fitted, residual, cov, prior: float, floor):
    """σ with the model's own error (:func:`_model_covariance`), at the larger of the
    ``prior`` share and the one the residual shows above the noise ``floor``
    (:func:`.misfit.noise_floor`'s; :func:`_seen_share`): (the covariance, the note, (that
    share, the seen one))."""
    weights, scaled, vt, s, scale = fitted
    seen = _seen_share(links, weights, scaled, vt, s, residual, *floor)
    share = max(prior, seen)
    model = _model_covariance(links, weights, scaled, vt, s, scale, share)
    total, said = _widened(cov, model, share, prior, seen)
    return total, said, (share, seen)


def _seen_share(links: np.ndarray, weights, scaled, vt, s, residual, floor,
                independent: float) -> float:  # fmt: skip
    """The share by which the links are off that the residual shows: the part of each
    link's torque share outside the fit's columns, ‖(I - P) W τ_k‖², is what a share ε of
    error leaves in the residual (ε² Σ_k of it, the links independent); the residual's
    energy above the noise floor's (:func:`.misfit.noise_floor`, weighted as the fit), less
    one standard deviation of that difference's own estimate (the residual's and the floor's
    variances on ``independent`` samples each, over the joints), is that, so
    ε = √(excess / Σ_k ‖(I - P) W τ_k‖²) (0 where the residual is at the floor). One, not
    two: the share widens σ, so erring high is the safe side."""
    samples, n = residual.shape
    e = links.reshape(-1, links.shape[2]) * weights[:, None]
    inside = (vt @ (scaled.T @ e)) / s[:, None]  # P's image, in the fit's orthonormal basis
    outside = float(np.sum(e**2) - np.sum(inside**2))
    w = weights.reshape(samples, n)[0]
    expected = samples * float(np.sum((floor * w) ** 2))
    spread = math.sqrt(4.0 / independent / n)
    excess = float(np.sum(residual**2)) - expected * (1.0 + spread)
    if outside <= 0.0 or excess <= 0.0:
        return 0.0
    return math.sqrt(excess / outside)


def _widened(cov: np.ndarray, model: np.ndarray, share: float, prior: float,
             seen: float) -> tuple[np.ndarray, str]:  # fmt: skip
    """The noise's covariance plus the model error's (``share``: the larger of the
    ``prior`` and the ``seen`` share), and the note that says so."""
    noise = math.sqrt(max(float(cov[0, 0]), 0.0))
    total = cov + model
    why = (f"the residual's excess over the noise floor shows {100 * seen:.2g} %, more than "
           f"the {100 * prior:g} % of --model-error" if seen > prior else
           f"--model-error, a stated prior: the residual's excess over the noise floor shows "
           f"{100 * seen:.2g} %, and the log cannot see the error the fit absorbs")  # fmt: skip
    return total, (
        f"σ counts the arm's own error, each link's mass and inertia {100 * share:.2g} % off "
        f"(one σ; {why}): the mass's {noise:.2g} kg from the noise, "
        f"{math.sqrt(max(float(total[0, 0]), 0.0)):.2g} kg with the model's; a tare log "
        "(--tare) cancels that error"
    )


def _diagnosis(arm, log, prepared, rms, mass, com, parameters: int, mode: str,
               friction: bool, floor=None):  # fmt: skip
    """:func:`.misfit.diagnose` for the fit's mode (a two-motion fit without friction names
    the friction as the likely cause); ``floor``: the noise floor, where the fit measured it
    already."""
    from .misfit import diagnose

    remedy = None
    if mode == "two_motions" and not friction:
        remedy = ("the arm's links are fitted from the two logs, but not friction, which does "
                  "not cancel across motions: fit it (--friction), or log the same excitation "
                  "empty and loaded")  # fmt: skip
    return diagnose(arm, log, prepared, rms, mass, com, parameters, mode == "tare", remedy,
                    floor)  # fmt: skip


def _identify(
    arm: Arm, log: MotionLog, friction: bool, cutoff: float | None, tare: MotionLog | None,
    model_error: float = 0.0,
) -> Identification:  # fmt: skip
    widen = tare is None and model_error > 0
    prepared, matrix, b, mode, note, links = _fit_system(arm, log, friction, cutoff, tare, widen)
    n, p = arm.nv, matrix.shape[1]
    samples = b.size // n  # both logs' in the two-motion fit
    # 1. the noise per joint from an ordinary fit
    # (on the p x p normal form: the noise needs no more accuracy, and the 60000-row
    # least squares was a sixth of the fit's time)
    normal = matrix.T @ matrix
    first = np.linalg.lstsq(normal, matrix.T @ b, rcond=None)[0]
    sigma = np.sqrt(np.mean((matrix @ first - b).reshape(samples, n) ** 2, axis=0))
    sigma = np.maximum(sigma, max(float(sigma.max()), 1e-300) * 1e-3)
    weights = np.tile(1.0 / sigma, samples)
    aw, bw = matrix * weights[:, None], b * weights
    # 2. scaled SVD: conditioning, what is excited, the fit
    scale = np.linalg.norm(aw, axis=0)
    scale[scale == 0.0] = 1.0
    # the SVD of the scaled matrix from its R factor: [A | b] = Q [[R, Qᵀb], [0, ρ]], so A's
    # singular values and right vectors are R's, and the fit needs only Qᵀb (the augmented
    # column): a 60000 x p SVD's work for a QR's, the same numbers to rounding
    augmented = np.linalg.qr(np.column_stack((aw / scale, bw)), mode="r")
    ur, s, vt = np.linalg.svd(augmented[:p, :p])
    qtb = augmented[:p, p]
    excited = s > NULL_TOLERANCE * s[0]
    condition = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    own = np.linalg.svd(augmented[:p, :p] * scale[None, :], compute_uv=False)
    condition_unscaled = float(own[0] / own[-1]) if own[-1] > 0 else math.inf
    null = vt[~excited]
    blind = np.linalg.norm(null, axis=0) > 0.1 if null.size else np.zeros(p, dtype=bool)
    x = (vt[excited].T @ ((ur[:, excited].T @ qtb) / s[excited])) / scale
    notes = [] if note is None else [note]
    if condition > POOR_CONDITION:
        notes.append(f"the log excites the payload poorly (condition number {condition:.3g})")
    # 4. the covariance of x, inflated by the residual's correlation
    residual = (aw @ x - bw).reshape(samples, n)
    dof = max(samples * n - int(excited.sum()), 1)
    inflation = _correlation_time(residual)
    variance = float(np.sum(residual**2)) / dof * inflation
    vs = vt[excited] / s[excited][:, None]
    cov = variance * (vs.T @ vs) / np.outer(scale, scale)
    shares = floor = None
    if links is not None:  # the noise floor measured once, for σ and the misfit test
        floor = noise_floor(log, prepared)
        fitted = (weights, aw / scale, vt[excited], s[excited], scale)
        cov, said, shares = _with_model(links, fitted, residual, cov, model_error, floor)
        notes.append(said)
    # 3. the nearest real body, where all ten are identified
    projected = False
    pi = x[:10].copy()
    if not blind[:10].any() and not consistent.is_consistent(pi):
        x = _nearest_consistent(aw, bw, x)
        pi, projected = x[:10].copy(), True
        notes.append("the least-squares parameters are not a real body's: the nearest that "
                     "is (in the fit's metric) is given")  # fmt: skip
    pi[blind[:10]] = np.nan
    rms = np.sqrt(np.mean((matrix @ x - b).reshape(samples, n) ** 2, axis=0))
    mass, com, inertia, std = _derived(pi, cov[:10, :10], blind[:10])
    names = tuple(PARAMETERS[i] for i in np.flatnonzero(blind[:10]))
    frictions = armature = None
    if friction:
        frictions = {j: (float(x[10 + 3 * k]), float(x[11 + 3 * k]))
                     for k, j in enumerate(arm.joint_names)}  # fmt: skip
        armature = {j: None if blind[12 + 3 * k] else float(x[12 + 3 * k])
                    for k, j in enumerate(arm.joint_names)}  # fmt: skip
    mismatch, limits = _diagnosis(arm, log, prepared, rms, mass, com, p, mode, friction, floor)
    weak = _weak(mass, com, inertia, std)
    if weak:
        notes.append("the motion identifies these poorly (σ above "
                     f"{100 * WEAK:.0f} % of their scale): {', '.join(weak)}; a longer or "
                     "richer excitation sharpens them (max-payload excite)")  # fmt: skip
    return Identification(
        mass, com, inertia, std, dict(zip(arm.joint_names, rms.tolist(), strict=True)),
        condition, names, projected, samples, prepared.cutoff, pi, frictions, tuple(notes),
        armature, mode, tuple(mismatch), tuple(limits),
        tuple(weak), condition_unscaled, shares,
    )  # fmt: skip


def _weak(mass, com, inertia, std) -> list[str]:
    """The quantities whose σ exceeds :data:`WEAK` of their scale (see the field)."""
    out = []
    if mass is not None and std["mass"] is not None and std["mass"] > WEAK * abs(mass):
        out.append(f"mass ({mass:.4g} ± {std['mass']:.2g} kg)")
    if com is not None and std["com"] is not None:
        scale = max(float(np.linalg.norm(com)), 0.01)
        for axis, c, s in zip("xyz", com, std["com"], strict=True):
            if s > WEAK * scale:
                out.append(f"com {axis} ({1e3 * c:.3g} ± {1e3 * s:.2g} mm)")
    if inertia is not None and std["inertia"] is not None:
        scale = max(float(np.max(np.abs(inertia[:3]))), 1e-12)
        for name, value, s in zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), inertia,
                                  std["inertia"], strict=True):  # fmt: skip
            if s > WEAK * scale:
                out.append(f"{name} ({value:.3g} ± {s:.2g} kg m^2)")
    return out


def _correlation_time(residual: np.ndarray) -> float:
    """1 + 2 Σ ρ_k, the integrated autocorrelation time of the residual (the worst joint),
    summed while ρ_k stays above 0.05: how many samples count as one independent one."""
    worst = 1.0
    n = residual.shape[0]
    lags = min(n // 4, 5000)
    centred = residual - residual.mean(axis=0)
    size = 1 << int(np.ceil(np.log2(2 * n)))  # the autocorrelations at once, by FFT
    spectrum = np.fft.rfft(centred, size, axis=0)
    acf = np.fft.irfft(spectrum * np.conj(spectrum), size, axis=0)[:lags]
    for j in range(residual.shape[1]):
        power = float(centred[:, j] @ centred[:, j])
        if power == 0.0:
            continue
        rho = acf[1:, j] / power
        low = np.flatnonzero(rho < 0.05)
        end = int(low[0]) if low.size else rho.size
        worst = max(worst, 1.0 + 2.0 * float(rho[:end].sum()))
    return worst


def _nearest_consistent(aw: np.ndarray, bw: np.ndarray, x: np.ndarray) -> np.ndarray:
    """min ‖aw x' - bw‖ over x' whose first ten are a real body's (log-Cholesky on those,
    the rest, friction, free): on the fit's normal form R x = Qᵀ b."""
    from scipy.optimize import least_squares

    r, qtb = _reduced(aw, bw)
    rest = x[10:]

    def residual(z: np.ndarray) -> np.ndarray:
        return r @ np.concatenate((consistent.from_theta(z[:10]), z[10:])) - qtb

    start = np.concatenate((consistent.to_theta(x[:10]), rest))
    # the diagonal's logarithms bounded (a body of at most e^16 kg, e^-40 m), so that a
    # search from a far-off fit cannot overflow
    lower, upper = np.full(start.shape, -np.inf), np.full(start.shape, np.inf)
    lower[list(consistent.DIAGONAL)], upper[list(consistent.DIAGONAL)] = -40.0, 8.0
    start = np.clip(start, lower + 1e-9, upper - 1e-9)
    found = least_squares(residual, start, bounds=(lower, upper), method="trf", xtol=1e-15,
                          ftol=1e-15, gtol=1e-15, max_nfev=2000)  # fmt: skip
    return np.concatenate((consistent.from_theta(found.x[:10]), found.x[10:]))


def _reduced(aw: np.ndarray, bw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q, r = np.linalg.qr(aw)
    return r, q.T @ bw


def _derived(pi: np.ndarray, cov: np.ndarray, blind: np.ndarray):
    """(mass, com, inertia about the com [ixx, iyy, izz, ixy, ixz, iyz], std) from π and its
    covariance, each None where a parameter it needs is not identified."""

    def com_of(p):
        return p[1:4] / p[0]

    def inertia_of(p):
        c = com_of(p)
        origin = consistent.pseudo_inertia(p)
        sigma = origin[:3, :3] - p[0] * np.outer(c, c)  # second moments about the com
        return np.array(inertia_vector(np.trace(sigma) * np.eye(3) - sigma))

    def spread(fn, p):  # first-order std of fn(π)
        jac = np.empty((np.size(fn(p)), 10))
        for i in range(10):
            h = 1e-7 * max(1.0, abs(p[i]))
            d = np.zeros(10)
            d[i] = h
            jac[:, i] = (np.atleast_1d(fn(p + d)) - np.atleast_1d(fn(p - d))) / (2 * h)
        return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", jac, cov, jac), 0.0))

    std: dict = {"mass": None, "com": None, "inertia": None}
    mass = com = inertia = None
    if not blind[0]:
        mass = float(pi[0])
        std["mass"] = float(math.sqrt(max(cov[0, 0], 0.0)))
    if not blind[:4].any() and pi[0] != 0.0:
        com = com_of(pi)
        std["com"] = spread(com_of, pi)
    if not blind.any() and pi[0] != 0.0:
        inertia = inertia_of(pi)
        std["inertia"] = spread(inertia_of, pi)
    return mass, com, inertia, std


__all__ = ["Identification", "identify"]
