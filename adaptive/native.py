"""The compiled closed loop: the Python side of ``adaptive._native`` (C++, ``cpp/``).

The compiled loop is the same algorithm as the Python one (:mod:`adaptive.integrators`,
:mod:`adaptive.plant`, the laws' torque and update), step for step, with Pinocchio's ABA
called from C++. Its model is built from the :class:`~robot.Arm`'s joints, placements and
inertias (nothing of Pinocchio's Python objects crosses into it), once per arm.

It runs the laws of :mod:`adaptive.laws` (:class:`~adaptive.laws.PDGravity`,
:class:`~adaptive.laws.AdaptivePD`, every option) and the tracking laws of
:mod:`adaptive.tracking` (DCAL and Slotine-Li, every estimate) on set points, quintics,
set-point sequences and sampled trajectories, every motor model. A law of one's own, or a reference
given as Python callables, runs in the Python loop (``engine="auto"`` chooses it; asking
for ``engine="compiled"`` then raises, saying why).
"""

from __future__ import annotations

import importlib.machinery
import weakref
from pathlib import Path

import numpy as np

from robot import Arm, MotorLimits
from robot import ik as _ik
from robot.ik import Attempt, IKResult

from .exceptions import SimulationError
from .integrators import BLOWUP_BOUND, LoopRun, RunStatus
from .laws import LawForm
from .loop import Loop
from .trajectory import Quintic, Reference, SetPoint, SetPoints, Trajectory

INTERFACE = 13
"""The version of the compiled module's interface this file calls (``_native.INTERFACE``): the one
place it is written (CMakeLists.txt reads this line into the compiled module)."""


TERMS_TABLE = True
"""Whether the compiled laws read their terms along a quintic reference (DCAL's inverse
dynamics terms, the paper's laws' gravity terms at q_d) from the series tabulated once per
run (``cpp/terms_table.hpp``: within 1e-13 of each term's scale, to rounding where measured),
rather than a direct pass at each distinct time as the Python loop does. Off, the two loops
compute the same terms to the bit: the tests that hold a chaotic run of the compiled loop to
the Python loop's own spread switch it off (the series' rounding is another perturbation)."""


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
        import pkgutil  # the fallback's only (start-up)
        from importlib.util import module_from_spec, spec_from_file_location

        module = None
        for folder in pkgutil.extend_path([], __package__):
            if Path(folder).resolve() == here:
                continue
            for suffix in importlib.machinery.EXTENSION_SUFFIXES:
                candidate = Path(folder) / f"_native{suffix}"
                if candidate.is_file():
                    spec = spec_from_file_location(f"{__package__}._native", candidate)
                    module = module_from_spec(spec)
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

_arms: weakref.WeakKeyDictionary[Arm, object] = weakref.WeakKeyDictionary()


def available() -> bool:
    """True when the compiled loop was built with the package."""
    return _native is not None


class Unsupported(SimulationError):
    """The compiled loop cannot run this case (the Python loop can)."""


def native_arm(arm: Arm) -> object:
    """The compiled twin of ``arm`` (built once per arm, then cached)."""
    if _native is None:
        raise Unsupported(f"the compiled loop is not built ({BUILD_ERROR})")
    twin = _arms.get(arm)
    if twin is None:
        twin = _build(arm)
        _arms[arm] = twin
    return twin


def limit_kernel() -> object | None:
    """The compiled first-limit-violation kernel, or None where the loop is not built
    (:func:`adaptive.kernels.first_limit_violation` falls back to numpy)."""
    return None if _native is None else _native.first_limit_violation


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
    return twin.frame_positions(qs, *_payload_frame(arm))


def _payload_frame(arm: Arm) -> tuple[int, np.ndarray, np.ndarray]:
    """(its joint, its rotation and translation on that joint): the payload frame as the
    compiled kernels take it."""
    frame = arm.model.frames[arm.payload_frame_id]
    placement = frame.placement
    return int(frame.parentJoint), placement.rotation.copy(), placement.translation.copy()


def torque_parts(arm: Arm, q: np.ndarray, v: np.ndarray, a: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """:meth:`robot.Arm.torque_parts` in compiled code: (τ0, Φ) at N samples, each (N, nv),
    τ0 by RNEA (the rotor inertia included) and Φ the 1 kg payload's share of it (its force
    carried back through the same pass, not the difference of two passes: equal to rounding);
    falls back to the arm's own where the compiled loop cannot build the arm."""
    shaped = [np.asarray(x, dtype=float) for x in (q, v, a)]
    kernel = None if any(
        x.ndim != 2 or x.shape != shaped[0].shape or x.shape[1:] != (arm.nv,)
        or not np.isfinite(x).all() for x in shaped
    ) else torque_parts_kernel(arm)  # fmt: skip
    if kernel is None:
        return arm.torque_parts(q, v, a)  # its error names the shape
    tau0, phi = kernel(*shaped)
    return np.asarray(tau0), np.asarray(phi)


def torque_parts_kernel(arm: Arm):
    """The compiled (τ0, Φ) of :func:`torque_parts` for ``arm`` as a bare call on finite
    (N, nv) arrays (a caller's inner loop, its arguments checked once), or None where the
    compiled loop is not built or cannot build the arm."""
    if not available():
        return None
    try:
        return native_arm(arm).torque_parts
    except Unsupported:
        return None


def ik_attempt(arm: Arm) -> Attempt | None:
    """:mod:`robot.ik`'s iteration from one seed in compiled code (an ``attempt`` for
    :func:`robot.ik.inverse_kinematics`; the same iteration, to rounding), or None where the
    compiled loop is not built or cannot build the arm."""
    if not available():
        return None
    try:
        twin = native_arm(arm)
    except Unsupported:
        return None
    frame = _payload_frame(arm)

    def attempt(seed, target, rotation, tolerance, max_iterations) -> IKResult:
        q, error, iterations = twin.ik_attempt(
            np.asarray(seed, dtype=float), target, rotation, *frame,
            tolerance, max_iterations, _ik.DAMPING, _ik.STALL, _ik.MAX_STEP,
        )  # fmt: skip
        return IKResult(np.asarray(q), error <= tolerance, float(error), int(iterations))

    return attempt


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
        twin = _native.make_arm(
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
    drives = arm.drives
    if drives.has_friction:
        twin.set_friction(
            np.asarray(drives.viscous, dtype=float),
            np.asarray(drives.coulomb, dtype=float),
            np.asarray(drives.width, dtype=float),
        )
    return twin


def _inertia_row(inertia: object) -> np.ndarray:
    return np.concatenate(([inertia.mass], inertia.lever, np.asarray(inertia.inertia).ravel()))


def _reference(ref: Reference) -> object:
    """The reference as the compiled loop's ``Reference`` settings."""
    out = _native.Reference()
    kinds = _native.ReferenceKind
    if isinstance(ref, SetPoint):
        out.kind, out.q0 = kinds.set_point, ref.qd
    elif isinstance(ref, Quintic):
        out.kind, out.q0, out.qf, out.duration = kinds.quintic, ref.q0, ref.qf, ref.duration
    elif isinstance(ref, SetPoints):
        out.kind, out.points, out.dwell, out.move = (
            kinds.set_points,
            ref.points,
            ref.dwell,
            ref.move,
        )
    elif isinstance(ref, Trajectory) and ref.samples is not None:
        out.kind = kinds.samples
        out.ts, out.qs, out.vs, out.accs = ref.samples
    else:
        raise Unsupported(
            f"a {type(ref).__name__} reference given as Python callables runs in the Python loop"
        )
    return out


def _motor(motor: MotorLimits | None) -> object:
    """The motor as the compiled loop's ``Motor`` settings (None: no saturation)."""
    out = _native.Motor()
    kinds = _native.MotorKind
    if motor is None:
        out.kind = kinds.none
        return out
    out.stall, out.slope = motor.stall, motor.slope
    out.kind = kinds.constant if motor.is_constant else getattr(kinds, str(motor.drive))
    return out


def _law(form: LawForm) -> object:
    """The law as the compiled loop's ``Law`` settings (a vector as a column)."""
    out = _native.Law()
    out.kind, out.friction = form.kind, form.friction
    numbers = {name: float(value) for name, value in form.numbers.items()}
    out.numbers = numbers | {"tabulate": 1.0 if TERMS_TABLE else 0.0}  # a copy when read
    out.matrices = {
        name: np.asarray(value, dtype=float).reshape(np.shape(value)[0], -1)
        for name, value in form.matrices.items()
    }
    return out


def _integrator(settings: object) -> object:
    """The integrator's settings as the compiled loop's ``Integrator``."""
    out = _native.Integrator()
    out.method = getattr(_native.Method, str(settings.method))
    out.rtol, out.atol, out.max_step = settings.rtol, settings.atol, settings.max_step
    out.max_steps, out.substeps, out.bound = settings.max_steps, settings.substeps, BLOWUP_BOUND
    return out


def _sampling(loop: Loop) -> object:
    """A sampled controller (:mod:`adaptive.sampling`) as the compiled loop's ``Sampling``."""
    out = _native.Sampling()
    sampling = loop.sampling
    if sampling is None:
        return out
    from .sampling import resolution

    out.on, out.period, out.delay = True, sampling.period, sampling.delay
    if sampling.counts is not None:
        out.resolution = resolution(loop.arm, sampling.counts)
    return out


def compiles(law: object, arm: Arm) -> bool:
    """True when the compiled loop runs ``law`` (bound at rest at the arm's neutral pose): its
    form names a law of the compiled module (``_native.LAWS``)."""
    return _native is not None and _runs(law.bind(arm, SetPoint(np.zeros(arm.nv))).form())


def _runs(form: object) -> bool:
    """A bound law's form that names a law of the compiled module."""
    return isinstance(form, LawForm) and form.kind in _native.LAWS


def demands(arm: Arm, law: object, reference: Reference, ts: np.ndarray,
            xs: np.ndarray) -> tuple[np.ndarray, int]:  # fmt: skip
    """The compiled law's demand at each ``(ts[i], xs[i])`` along ``reference`` (no motor,
    no payload; ``xs`` rows (q, v, estimate)) and the direct passes its tables took, with
    the terms as :data:`TERMS_TABLE` says (tests/test_terms_table.py compares the two)."""
    form = law.bind(arm, reference).form()
    ts, xs = np.asarray(ts, dtype=float), np.asarray(xs, dtype=float)
    out, passes = _native.demands(native_arm(arm), _law(form), _reference(form.reference), ts, xs)
    return np.asarray(out), int(passes)


def run(loop: Loop) -> LoopRun:
    """One closed-loop run in compiled code (a :class:`~adaptive.engines.Loop` as
    ``simulate`` checked it; its ``motor`` None: no saturation). Raises :class:`Unsupported`
    for a case it cannot run."""
    return Plan(loop).run(loop.payload, loop.x0)


class Plan:
    """The compiled loop's settings of a :class:`~adaptive.engines.Loop`, made once for the
    runs that differ from it only in the payload or the start (a search's:
    :class:`adaptive.simulate.Prepared`): :meth:`run` is :func:`run` of such a loop. Raises
    :class:`Unsupported` for a case the compiled loop cannot run."""

    def __init__(self, loop: Loop) -> None:
        law, arm = loop.law, loop.arm
        self.twin = native_arm(arm)
        form = law.form()
        if not _runs(form):
            raise Unsupported(f"the law {type(law).__name__} runs in the Python loop")
        self.settings = (_law(form), _reference(form.reference), _motor(loop.motor),
                         _integrator(loop.integrator), _sampling(loop))  # fmt: skip
        self.loop = loop

    def run(self, payload: float, x0: np.ndarray) -> LoopRun:
        """The run of this plan's loop with ``payload`` (kg) from the state ``x0``."""
        loop = self.loop
        x, demand, status, message, nfev, nsteps, nrej = _native.simulate(
            self.twin,
            _inertia_row(loop.arm.payload_body_inertia(payload)),
            *self.settings,
            x0,
            loop.duration,
            loop.dt,
        )
        t = np.arange(x.shape[0]) * loop.dt
        return LoopRun(t, x, demand, RunStatus(status.name), message, nfev, nsteps, nrej)
