"""The compiled closed loop: the Python side of ``adaptive._native`` (C++, ``cpp/``).

The compiled loop is the same algorithm as the Python one (:mod:`adaptive.integrators`,
:mod:`adaptive.plant`, the laws' torque and update), step for step, with Pinocchio's ABA
called from C++. Its model is built from the :class:`~robot.Arm`'s joints, placements and
inertias (nothing of Pinocchio's Python objects crosses into it), once per arm.

It runs the laws of :mod:`adaptive.laws` (:class:`~adaptive.laws.PDGravity`,
:class:`~adaptive.laws.AdaptivePD`, every option) on set points, quintics, set-point
sequences and sampled trajectories, every motor model. A law of one's own, or a reference
given as Python callables, runs in the Python loop (``engine="auto"`` chooses it; asking
for ``engine="compiled"`` then raises, saying why).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import pkgutil
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robot import Arm, MotorLimits

from .exceptions import SimulationError
from .integrators import BLOWUP_BOUND, RunStatus
from .laws import LawForm
from .trajectory import Quintic, Reference, SetPoint, SetPoints, Trajectory

if TYPE_CHECKING:
    from .engines import Loop

INTERFACE = 4
"""The version of the compiled module's interface this file calls (``_native.INTERFACE``)."""


def _load() -> tuple[object | None, str]:
    """The compiled module, or None and why not.

    It sits beside this file when installed. A source checkout ahead of the installed
    package on ``sys.path`` (``python -m pytest`` in the checkout) has no compiled module:
    the installed package's is used then, if its interface is this file's.
    """
    here = Path(__file__).resolve().parent
    try:
        from . import _native as module
    except ImportError as exc:
        suffixes = importlib.machinery.EXTENSION_SUFFIXES
        built = any((here / f"_native{suffix}").is_file() for suffix in suffixes)
        why = (
            f"adaptive._native does not load: {exc}"
            if built
            else "adaptive._native is not installed (the package was built without a C++ "
            "compiler, or with -Ccmake.define.PAYLOAD_NATIVE=OFF)"
        )
        module = None
        for folder in pkgutil.extend_path([], __package__):
            if Path(folder).resolve() == here:
                continue
            for suffix in importlib.machinery.EXTENSION_SUFFIXES:
                candidate = Path(folder) / f"_native{suffix}"
                if candidate.is_file():
                    spec = importlib.util.spec_from_file_location(f"{__package__}._native",
                                                                  candidate)  # fmt: skip
                    module = importlib.util.module_from_spec(spec)
                    spec.loader.exec_module(module)
                    break
            if module is not None:
                break
        if module is None:
            return None, why
    found = getattr(module, "INTERFACE", None)
    if found != INTERFACE:
        return None, f"the compiled module {module.__file__} has interface {found}, not {INTERFACE}"
    return module, ""


_native, BUILD_ERROR = _load()

_STATUS = (
    RunStatus.COMPLETED,
    RunStatus.DIVERGED,
    RunStatus.STEP_UNDERFLOW,
    RunStatus.OUT_OF_BUDGET,
)
_EMPTY_ROWS = np.zeros((0, 0))
_EMPTY = np.zeros(0)
_arms: weakref.WeakKeyDictionary[Arm, object] = weakref.WeakKeyDictionary()


def available() -> bool:
    """True when the compiled loop was built with the package."""
    return _native is not None


class Unsupported(SimulationError):
    """The compiled loop cannot run this case (the Python loop can)."""


@dataclass(frozen=True, eq=False)
class NativeRun:
    """What the compiled loop returns: the state and the demand on the output grid."""

    t: np.ndarray
    x: np.ndarray
    demand: np.ndarray
    status: RunStatus
    message: str
    nfev: int
    nsteps: int
    nrejected: int


def native_arm(arm: Arm) -> object:
    """The compiled twin of ``arm`` (built once per arm, then cached)."""
    if _native is None:
        raise Unsupported(f"the compiled loop is not built ({BUILD_ERROR})")
    twin = _arms.get(arm)
    if twin is None:
        twin = _build(arm)
        _arms[arm] = twin
    return twin


def first_limit_violation(
    q: np.ndarray,
    v: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    vmax: np.ndarray,
    tol: float,
) -> tuple[int, int, bool]:
    """(sample, joint, is_speed) of the first sample (N, n) with a joint out of [lower - tol,
    upper + tol] or with |v| over vmax + tol (the position first), sample -1 if none; in
    compiled code (:func:`payload.limits.first_out` says it in words and in numpy)."""
    if _native is None:
        raise Unsupported(f"the compiled loop is not built ({BUILD_ERROR})")
    return _native.first_limit_violation(q, v, lower, upper, vmax, tol)


def payload_positions(arm: Arm, qs: np.ndarray) -> np.ndarray:
    """:meth:`robot.Arm.payload_positions` in compiled code: the payload frame's positions
    (N, 3) in m at the configurations ``qs`` (N, nq); falls back to the arm's own where the
    compiled loop cannot build the arm."""
    qs = np.asarray(qs, dtype=float)
    if qs.ndim != 2 or qs.shape[1] != arm.nq:
        return arm.payload_positions(qs)  # its error names the shape
    try:
        twin = native_arm(arm)
    except Unsupported:
        return arm.payload_positions(qs)
    frame = arm.model.frames[arm.payload_frame_id]
    placement = frame.placement
    return twin.frame_positions(
        qs, int(frame.parentJoint), placement.rotation, placement.translation
    )


def _build(arm: Arm) -> object:
    model = arm.model
    parents, types, axes, placements, inertias = [], [], [], [], []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        parents.append(int(model.parents[j]))
        types.append(joint.shortname())
        axis = getattr(joint.extract(), "axis", None)  # the unaligned joints'
        axes.append(np.zeros(3) if axis is None else np.asarray(axis, dtype=float).reshape(3))
        placement = model.jointPlacements[j]
        placements.append(np.concatenate((placement.rotation.ravel(), placement.translation)))
        inertias.append(_inertia_row(model.inertias[j]))
    mass_map, moments_map, params = arm.gravity_maps()
    try:
        return _native.make_arm(
            parents,
            types,
            np.array(axes),
            np.array(placements),
            np.array(inertias),
            np.asarray(model.armature, dtype=float),
            np.asarray(model.gravity.linear, dtype=float),
            arm.payload_joint_id,
            _inertia_row(arm.payload_unit_inertia()),
            mass_map,
            moments_map,
            params,
        )
    except ValueError as exc:
        raise Unsupported(f"{arm.name}: {exc}") from None


def _inertia_row(inertia: object) -> np.ndarray:
    return np.concatenate(([inertia.mass], inertia.lever, np.asarray(inertia.inertia).ravel()))


def _reference(ref: Reference) -> tuple:
    """(kind, q0, qf, duration, points, dwell, move, t, q, v) for the compiled loop."""
    if isinstance(ref, SetPoint):
        return 0, ref.qd, _EMPTY, 1.0, _EMPTY_ROWS, 0.0, 1.0, _EMPTY, _EMPTY_ROWS, _EMPTY_ROWS
    if isinstance(ref, Quintic):
        return (
            1,
            ref.q0,
            ref.qf,
            ref.duration,
            _EMPTY_ROWS,
            0.0,
            1.0,
            _EMPTY,
            _EMPTY_ROWS,
            _EMPTY_ROWS,
        )
    if isinstance(ref, SetPoints):
        return (
            2,
            _EMPTY,
            _EMPTY,
            1.0,
            ref.points,
            ref.dwell,
            ref.move,
            _EMPTY,
            _EMPTY_ROWS,
            _EMPTY_ROWS,
        )
    if isinstance(ref, Trajectory) and ref.samples is not None:
        t, q, v = ref.samples
        return 3, _EMPTY, _EMPTY, 1.0, _EMPTY_ROWS, 0.0, 1.0, t, q, v
    raise Unsupported(
        f"a {type(ref).__name__} reference given as Python callables runs in the Python loop"
    )


def _motor(motor: MotorLimits | None) -> tuple[int, np.ndarray, np.ndarray]:
    if motor is None:
        return 0, _EMPTY, _EMPTY
    if motor.is_constant:
        return 1, motor.stall, motor.slope
    return (2 if motor.drive == "line" else 3), motor.stall, motor.slope


def run(loop: Loop) -> NativeRun:
    """One closed-loop run in compiled code (a :class:`~adaptive.engines.Loop` as
    ``simulate`` checked it; its ``motor`` None: no saturation). Raises :class:`Unsupported`
    for a case it cannot run."""
    law, arm, settings = loop.law, loop.arm, loop.integrator
    form = law.form()
    if not isinstance(form, LawForm):
        raise Unsupported(f"the law {type(law).__name__} runs in the Python loop")
    twin = native_arm(arm)
    ref = _reference(form.reference)
    constant = form.phig is not None
    phig = form.phig if constant else _EMPTY_ROWS
    g0 = form.g0 if constant else _EMPTY
    kind, stall, slope = _motor(loop.motor)
    x, demand, status, message, nfev, nsteps, nrej = _native.simulate(
        twin,
        _inertia_row(arm.payload_body_inertia(loop.payload)),
        form.adaptive,
        form.kp,
        form.kv,
        form.guess,
        form.gamma_eps0,
        form.gamma_sign,
        form.lower,
        form.upper,
        form.moments,
        *ref,
        phig,
        g0,
        kind,
        stall,
        slope,
        loop.x0,
        loop.duration,
        loop.dt,
        0 if settings.method == "dopri5" else 1,
        settings.rtol,
        settings.atol,
        settings.max_step,
        settings.max_steps,
        settings.substeps,
        BLOWUP_BOUND,
    )
    t = np.arange(x.shape[0]) * loop.dt
    return NativeRun(t, x, demand, _STATUS[status], message, nfev, nsteps, nrej)
