"""A runnable setup: the arm, the task, the controller and the methods' settings, from a
bundled scenario with fields overridden, or from any URDF arm.

This is where the rules live that turn what a user gives (the specs of :mod:`payload.config.specs`)
into a task to run: a scenario's values unless overridden, a value per joint or one for every
joint, the motor from the effort limits and a speed-torque slope, the gain rule
(:func:`adaptive.default_gains`) for gains not given, the estimate projected onto
[0, max_upper] unless asked otherwise. The CLI (and a notebook) call :func:`build` (or
:func:`from_options` with flat keywords) and run the result with
:func:`payload.methods.registry.run`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from adaptive import ControlLaw, Sampling, SimulationError, default_gains, resolve
from adaptive.bandwidth import tracking_gains
from adaptive.compensation import FrictionCompensated
from adaptive.engines import check_available
from adaptive.registry import PAPER_LAW, law_kind
from robot import Arm, MotorLimits
from robot.checks import keywords
from robot.loaders import loads_another_model
from robot.payloads import Payload, parse_shape

from ..exceptions import PayloadError
from ..loads.rigid import Load
from ..problem import default_task
from ..problem.capacity_problem import CapacityProblem
from ..problem.task import ReferenceKind, Task
from ..progress import ProgressCallback, callback
from .options import ClosedLoopOptions, MethodOptions, OptimalOptions, SearchOptions
from .scenarios import Scenario, get_scenario
from .specs import (
    ArmSpec,
    GainSpec,
    MotorSpec,
    SearchSpec,
    TaskSpec,
    default_law,
    split_options,
)

DEFAULT_GRAVITY = 9.81
"""m/s^2 for arms other than the paper's (whose scenarios say 0, as its simulations)."""


@dataclass(frozen=True, eq=False)
class Setup:
    """Everything one capacity computation needs, and how to describe it: the arm, the task,
    the controller, the motor, the methods' settings (``search``, with the defaults and the
    scenario's values filled in), the scenario it came from and the progress callback."""

    arm: Arm
    task: Task
    controller: ControlLaw
    motor: MotorLimits
    search: SearchSpec
    scenario: Scenario | None = None
    progress: ProgressCallback | None = None
    law: str = PAPER_LAW
    reference: ReferenceKind = ReferenceKind.STEP
    filled: str = ""
    """What of the task the default task's rule filled in (:mod:`payload.problem.default_task`)."""
    sampling: Sampling | None = None
    """A sampled controller (:mod:`adaptive.sampling`); None: continuous time."""
    paper_task: bool = False
    """The task is the scenario's own (q0, qf, T), so that the paper's number is for it;
    False when an option moved it, or without a scenario."""
    law_default: bool = False
    """The law was not given: it is the arm's default (:func:`payload.config.specs.default_law`)."""

    @property
    def problem(self) -> CapacityProblem:
        """What every method solves: the arm, the task, the motor, the controller, the
        reference and the sampling (:class:`~payload.CapacityProblem`)."""
        return CapacityProblem(
            self.arm, self.task, self.motor, self.controller, self.reference, self.sampling
        )

    def options_for(self, kind: type[MethodOptions]) -> MethodOptions:
        """The options of a method whose options class is ``kind`` (the registry's)."""
        values = {f.name: getattr(self.search, f.name) for f in fields(self.search)}
        values["progress"] = self.progress
        return kind.pick(values)

    @property
    def engine(self) -> str:
        """The closed loop's simulator that runs: ``"compiled"`` or ``"python"`` (``auto``
        is the compiled loop where it is built and can build the arm and the law)."""
        return self._engine()[0]

    def _engine(self) -> tuple[str, str]:
        engine, why = resolve(self.arm, self.search.engine, self.controller)
        return engine.name, why

    def load_at(self, mass: float) -> Load:
        """The load the arm carries with ``mass`` kg of its payload: that mass of the
        payload's shape, with the load file's fixed bodies, in the payload frame
        (:class:`~payload.loads.rigid.Load`)."""
        shape = self.arm.payload
        searched = Load(mass, shape.com, mass * shape.gyration)
        tool = self.arm.tool
        if tool is None or tool[1] is None:
            return searched
        from ..loads.bodies import combine

        body = tool[1]
        return combine([Load(body.mass, body.lever, body.inertia), searched])

    @property
    def title(self) -> str:
        if self.scenario is not None and self.paper_task:
            return self.scenario.title
        q0, qf = (",".join(f"{x:g}" for x in q) for q in (self.task.q0, self.task.qf))
        text = f"{self.arm.name}: {q0} to {qf} in {self.task.duration:g} s"
        return text if self.scenario is None else f"{text} ({self.scenario.name}'s arm)"

    def header(self) -> str:
        """The task's line above a table: arm, payload frame, gravity, motors, what is
        locked, and the limits (or that they are ignored)."""
        arm = self.arm
        parts = [f"{arm.name}, payload at {arm.payload_frame}", f"g = {arm.gravity:g} m/s^2"]
        erd = arm.source.endswith(".urdf") and arm.provenance.xacro_args is None
        if erd and loads_another_model(arm.name, arm.source):
            parts.insert(1, f"model {Path(arm.source).name}")
        if arm.provenance.xacro_args is not None:
            parts.insert(1, arm.origin.split(", ", 1)[1])
        if arm.tool is not None:
            parts.append(arm.tool[0])
        elif not (arm.payload.is_point and not np.any(arm.payload.com)):
            parts.append(f"payload {arm.payload.describe()}")
        if arm.mount is not None:
            parts.append(f"mounted {arm.mount}")
        parts.append(self.motor.describe(arm.effort_units))
        if not arm.drives.is_ideal:
            parts.append(drives_summary(arm))
        if self.task.dwell:
            parts.append(f"repeated with a dwell of {self.task.dwell:g} s")
        if arm.provenance.tip:
            parts.append(f"the chain to {arm.provenance.tip} moves ({arm.nv} joints)")
        if arm.locked:
            parts.append("locked " + ", ".join(f"{k} = {v:g}" for k, v in arm.locked.items()))
        parts.append(arm.describe_limits() if self.task.limits else "joint limits ignored")
        if self.filled:
            parts.append(self.filled)
        given = self.task.motion
        if given is not None:
            parts.append(f"the motion from {given.source} ({given.t.size} samples)")
        if given is not None and self.reference != ReferenceKind.PATH:
            chosen = f"law {self.law.replace('_', '-')} along the given trajectory"
            if self.law_default:
                chosen += " (the default for an arm other than the paper's; --law picks another)"
            parts.append(chosen)
        elif self.law != PAPER_LAW or self.reference != ReferenceKind.STEP:
            chosen = f"law {self.law.replace('_', '-')} along the {self.reference}"
            if self.law_default:
                chosen += " (the default for an arm other than the paper's; --law picks another)"
            parts.append(chosen)
        if isinstance(self.controller, FrictionCompensated):
            parts.append("the law compensates the nominal friction at the desired velocity")
        if self.sampling is not None:
            parts.append(self.sampling.describe())
        engine, why = self._engine()
        if engine == "python":  # said only when it is not the compiled loop
            parts.append(f"Python loop ({why})" if why else "Python loop")
        return f"{self.title} ({'; '.join(parts)})"

    def to_dict(self) -> dict:
        arm, law = self.arm, self.controller
        return {
            "scenario": self.scenario.name if self.scenario else None,
            "warnings": list(self.arm.warnings),
            "title": self.title,
            "paper_capacity": self.scenario.paper_capacity if self.paper_task else None,
            "arm": {
                "name": arm.name,
                "source": arm.source,
                "xacro_args": arm.provenance.xacro_args,
                "payload_frame": arm.payload_frame,
                "gravity": arm.gravity,
                "gravity_vector": arm.gravity_vector.tolist(),
                "effort_limit": arm.effort_limit.tolist(),
                "effort_units": arm.effort_units,
                "motor": self.motor.describe(arm.effort_units),
                "payload": arm.payload.describe(),
                "locked": arm.locked,
                "drives": arm.drives.to_dict(arm.joint_names),
                "model_warnings": list(arm.warnings),
                "limits": {
                    "enforced": self.task.limits,
                    "position": [list(b) for b in zip(*arm.position_limits, strict=True)],
                    "velocity": arm.velocity_limits.tolist(),
                    "description": arm.describe_limits(),
                },
            },
            "controller": _describe(law, self.law, self.reference, self.law_default),
            "task": self.task.to_dict(),
            "task_filled": self.filled or None,
            "saturate": self.search.saturate,
            "optimal_solver": self.search.solver,
            "engine": self.engine,
            "engine_option": self.search.engine,
            "sampling": self.sampling.to_dict() if self.sampling is not None else None,
        }


def make_arm(scenario: Scenario | None = None, spec: ArmSpec | None = None) -> Arm:
    """The arm of :func:`build` from its :class:`~payload.config.specs.ArmSpec`: the scenario's
    paper arm, a URDF's or an example-robot-data robot's. The maps call it once per worker and pass
    the arm to :func:`build` for each cell."""
    spec = ArmSpec() if spec is None else spec
    if not isinstance(spec, ArmSpec):
        raise PayloadError(
            f"spec must be a payload.config.specs.ArmSpec, got {type(spec).__name__}"
        )
    options = {"lock": spec.lock, "package_dirs": spec.package_dirs, "mount": spec.mount}
    if spec.xacro_args:
        options["xacro_args"] = list(spec.xacro_args)
    options |= {"strict": spec.strict, "repair_inertia": spec.repair_inertia}
    if spec.tip is not None:
        options["tip"] = spec.tip
    options["payload"] = payload_description(spec.payload_shape, spec.payload_com)
    load = None
    if spec.load_file is not None:
        from ..loads.bodies import read_load_file

        load = read_load_file(spec.load_file)
        options["payload"] = load.searched
    arm = _load_arm(scenario, spec, options)
    if load is not None and load.fixed is not None:
        fixed = load.fixed
        arm = arm.with_tool(fixed.mass, fixed.com, fixed.inertia, label=load.describe())
    elif load is not None:
        arm.tool = (load.describe(), None)
    return with_drives(arm, spec)


def drives_summary(arm: Arm) -> str:
    """The drives in a few words for the header: what is given, and from where."""
    drives, parts = arm.drives, []
    for field, label, unit in (("viscous", "viscous", "N m s/rad"), ("coulomb", "Coulomb", "N m"),
                               ("armature", "armature", "kg m^2"),
                               ("continuous", "continuous", "N m")):  # fmt: skip
        values = getattr(drives, field)
        known = np.isfinite(values) & (values != 0)
        if np.any(known):
            shown = [f"{x:g}" if k else "-" for x, k in zip(values, known, strict=True)]
            where = sorted({drives.source(field, i) for i in np.flatnonzero(known)})
            parts.append(f"{label} [{', '.join(shown)}] {unit} ({'/'.join(where)})")
    return "drives: " + ", ".join(parts)


def with_drives(arm: Arm, spec: ArmSpec) -> Arm:
    """The arm with the drives the spec gives over the model file's (:mod:`robot.drives`):
    a drives file's values first, then the options' (one value per joint, or one for all)."""
    from robot.drives import FIELDS, apply, read_drives_file

    drives = arm.drives
    if spec.drives_file is not None:
        values, width = read_drives_file(spec.drives_file, arm.joint_names)
        drives = apply(drives, values, "file", width)
    options = {}
    for field in FIELDS:
        given = per_joint(f"the {field.replace('_', ' ')}", getattr(spec, DRIVE_OPTIONS[field]),
                          arm.nv)  # fmt: skip
        if given is not None:
            options[field] = dict(enumerate(given))
    width = per_joint("the friction width", spec.friction_width, arm.nv)
    drives = apply(drives, options, "option", width)
    return arm if drives is arm.drives else arm.with_drives(drives)


DRIVE_OPTIONS = {
    "viscous": "friction_viscous",
    "coulomb": "friction_coulomb",
    "armature": "armature",
    "continuous": "continuous_torque",
}
"""Each drive field's option in :class:`~payload.config.specs.ArmSpec`."""


def _load_arm(scenario: Scenario | None, spec: ArmSpec, options: dict) -> Arm:
    g = spec.gravity_vector if spec.gravity_vector is not None else spec.gravity
    if scenario is not None:
        return scenario.arm(
            payload_frame=spec.payload_frame, **options, **({"gravity": g} if g is not None else {})
        )
    if spec.mjcf is not None:
        if spec.xacro_args:
            raise PayloadError("xacro arguments (--xacro-arg) are for a .xacro file, not MJCF")
        return Arm.from_mjcf(spec.mjcf, spec.payload_frame, gravity=_or(g, DEFAULT_GRAVITY),
                             **options)  # fmt: skip
    if spec.urdf is not None:
        g = _or(g, DEFAULT_GRAVITY)
        return Arm.from_urdf(spec.urdf, spec.payload_frame, gravity=g, **options)
    if spec.robot is not None:
        return Arm.from_example_robot_data(
            spec.robot, spec.payload_frame, gravity=_or(g, DEFAULT_GRAVITY), unlock=spec.unlock,
            **options,
        )  # fmt: skip
    raise PayloadError("give a scenario, a URDF or an example-robot-data robot")


def per_joint(name: str, values: Sequence[float] | None, n: int) -> list[float] | None:
    """One value for every joint, or exactly one per joint (``name`` for the message)."""
    if values is None:
        return None
    values = list(values)
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise PayloadError(f"{name} has {len(values)} values, the arm has {n} joints")
    return values


def _spec(value: object, kind: type, name: str) -> object:
    if value is None:
        return kind()
    if not isinstance(value, kind):
        raise PayloadError(f"{name} must be a payload.config.specs.{kind.__name__}, got {value!r}")
    return value


@keywords(PayloadError)
def build(
    scenario: Scenario | str | None = None,
    *,
    arm: ArmSpec | Arm | None = None,
    motor: MotorSpec | None = None,
    task: TaskSpec | None = None,
    gains: GainSpec | None = None,
    search: SearchSpec | None = None,
    progress: ProgressCallback | bool | None = None,
) -> Setup:
    """A :class:`Setup` from a scenario whose fields the specs override, or (with a URDF or a
    robot in ``arm``) from an arm and a task given in full (:mod:`payload.config.specs`). ``None``
    keeps the scenario's value or the default. ``arm`` may be a :class:`robot.Arm` that
    :func:`make_arm` built (the maps build it once per worker). ``progress``: a function of
    each :class:`~payload.progress.Step` of the methods' work (True: a line on stderr).
    A scenario may be given by its name (``"fig5"``)."""
    if isinstance(scenario, str):
        scenario = get_scenario(scenario)
    elif scenario is not None and not isinstance(scenario, Scenario):
        raise PayloadError(
            f"scenario must be a payload.config.scenarios.Scenario or its name, got {scenario!r}"
        )
    motor_spec, task_spec = _spec(motor, MotorSpec, "motor"), _spec(task, TaskSpec, "task")
    gain_spec, search_spec = _spec(gains, GainSpec, "gains"), _spec(search, SearchSpec, "search")
    law_default = gain_spec.law is None
    if isinstance(arm, Arm):
        built = arm
    else:
        arm_spec = _spec(arm, ArmSpec, "arm")
        if arm_spec.custom and scenario is not None:
            raise PayloadError(
                "a scenario is for the paper's arm; give q0, qf and duration instead"
            )
        if scenario is not None and arm_spec.gravity is not None:
            scenario = dataclasses.replace(scenario, gravity=arm_spec.gravity)
        built = make_arm(scenario, arm_spec)
    if law_default:  # the law follows the arm: the paper's own on its arm, a tracking law else
        paper = scenario is not None or _is_paper_arm(built)
        gain_spec = dataclasses.replace(gain_spec, law=default_law(paper))
    original = scenario
    scenario = _override(scenario, task_spec, search_spec, built)
    built, limits = _motor(built, motor_spec)
    the_task, filled = _task(built, scenario, task_spec)
    paper = original is not None and _same_motion(original.task(), the_task)
    check_available(search_spec.engine, PayloadError)
    resolved = _search(scenario, search_spec)
    cap = SearchOptions(upper=resolved.upper, max_upper=resolved.max_upper).search_cap
    sampling = _sampling(gain_spec)
    law = _controller(built, scenario, the_task, gain_spec, (0.0, cap), sampling)
    if gain_spec.compensate_friction:
        if not built.drives.has_friction:
            raise PayloadError(
                "friction compensation needs the drives' friction: the arm has none (give "
                "--friction-viscous / --friction-coulomb, a drives file, or a model with it)"
            )
        law = FrictionCompensated(law)
    try:
        steps = callback(progress)
    except TypeError as exc:
        raise PayloadError(str(exc)) from None
    reference = task_spec.reference
    if reference is None:  # the law's own: the paper's steps, the tracking laws follow a quintic
        tracking = law_kind(gain_spec.law).follows == "quintic"
        reference = ReferenceKind.QUINTIC if tracking else ReferenceKind.STEP
    return Setup(built, the_task, law, limits, resolved, scenario, steps, gain_spec.law, reference,
                 filled, sampling, paper, law_default)  # fmt: skip


@keywords(PayloadError)
def from_options(
    scenario: Scenario | str | None = None,
    *,
    arm: Arm | None = None,
    progress: ProgressCallback | bool | None = None,
    **options: object,
) -> Setup:
    """:func:`build` from flat keywords, the specs' fields by name (``robot="ur5",
    q0=[...], qf=[...], duration=2.0, kp=[...]``; :func:`payload.config.specs.split_options`);
    ``arm``: a :class:`robot.Arm` built already, instead of the arm's keywords."""
    specs = split_options(options)
    if arm is not None:
        if not isinstance(arm, Arm):
            raise PayloadError(f"arm must be a robot.Arm, got {type(arm).__name__}")
        specs["arm"] = arm
    return build(scenario, progress=progress, **specs)


def _is_paper_arm(arm: Arm) -> bool:
    """True for the paper's two-link arm (the bundled URDF)."""
    from robot.loaders import bundled_urdf_path

    try:
        return Path(arm.source).resolve() == bundled_urdf_path().resolve()
    except (OSError, ValueError):
        return False


def _same_motion(a: Task, b: Task) -> bool:
    """The same q0, qf and T (to 1e-12 rad)."""
    return bool(
        a.motion is None
        and b.motion is None
        and np.allclose(a.q0, b.q0, rtol=0, atol=1e-12)
        and np.allclose(a.qf, b.qf, rtol=0, atol=1e-12)
        and a.duration == b.duration
    )


def _override(scenario, task: TaskSpec, search: SearchSpec, arm: Arm) -> Scenario | None:
    """The scenario with the values the specs give (per joint for q0, qf)."""
    if scenario is None:
        return None
    n = arm.nv
    _check_lengths(arm, task)
    given = {"q0": per_joint("q0", task.q0, n), "qf": per_joint("qf", task.qf, n)}
    given |= {"duration": task.duration, "tolerance": task.tolerance, "hold": task.hold}
    given |= {"upper": search.upper, "resolution": search.resolution}
    return dataclasses.replace(scenario, **{k: v for k, v in given.items() if v is not None})


def _check_lengths(arm: Arm, task: TaskSpec) -> None:
    for name, value in (("q0", task.q0), ("qf", task.qf)):
        if value is not None and len(value) not in (1, arm.nv):
            raise PayloadError(
                f"{name} has {len(value)} values, {arm.name} has {arm.nv} joints "
                f"({', '.join(arm.joint_names)}); give one per joint, or one for every joint"
            )


def _motor(arm: Arm, spec: MotorSpec) -> tuple[Arm, MotorLimits]:
    """The arm with the effort limits given, and its motor."""
    n = arm.nv
    effort = per_joint("the effort limit", spec.effort_limit, n)
    if effort is not None:
        arm = arm.with_effort_limit(effort)
    slope = per_joint("the motor slope", spec.motor_slope, n)
    motor = MotorLimits.speed_torque(
        arm.require_effort_limit(), slope or 0.0, drive=spec.motor_drive
    )
    return arm, motor


def _task(arm: Arm, scenario: Scenario | None, spec: TaskSpec) -> tuple[Task, str]:
    """The task, and what of it the IK (``start``, ``goal``) and the default task's rule
    filled in ("" when nothing)."""
    if spec.trajectory is not None:
        from ..problem.motion_file import read_trajectory

        motion = read_trajectory(spec.trajectory, arm)
        own = scenario.task(limits=spec.limits) if scenario is not None else Task(
            motion.q[0], motion.q[-1], motion.duration, limits=spec.limits)  # fmt: skip
        task = Task(
            motion.q[0], motion.q[-1], motion.duration,
            _or(spec.tolerance, own.tolerance), _or(spec.hold, own.hold), spec.limits,
            _or(spec.dwell, 0.0), motion,
        )  # fmt: skip
        filled = ""
    elif scenario is not None:
        own = scenario.task(limits=spec.limits)
        q0, qf, solved = _cartesian(arm, spec, list(own.q0), list(own.qf), list(own.q0))
        task = Task(q0, qf, own.duration, own.tolerance, own.hold, own.limits,
                    _or(spec.dwell, 0.0))  # fmt: skip
        filled = "; ".join(solved)
    else:
        _check_lengths(arm, spec)
        q0, qf = per_joint("q0", spec.q0, arm.nv), per_joint("qf", spec.qf, arm.nv)
        q0, qf, solved = _cartesian(arm, spec, q0, qf, default_task.middle(arm).tolist())
        q0, qf, duration, rule = default_task.fill(arm, q0, qf, spec.duration)
        filled = "; ".join([*solved, rule] if rule else solved)
        task = Task(
            q0, qf, duration, _or(spec.tolerance, Task.tolerance), _or(spec.hold, Task.hold),
            spec.limits, _or(spec.dwell, 0.0),
        )  # fmt: skip
    task.check(arm)
    return task, filled


def _cartesian(arm: Arm, spec: TaskSpec, q0, qf, seed) -> tuple[list | None, list | None, list]:
    """q0 from ``spec.start`` (the IK from ``spec.seed``, else ``seed``) and qf from
    ``spec.goal`` (from q0, else ``seed``) where given, and the IK's notes."""
    solved = []
    if spec.start is not None:
        start_seed = per_joint("seed", spec.seed, arm.nv) or seed
        q0, note = _solve_ik(arm, "start", spec.start, None, start_seed)
        solved.append(note)
    if spec.goal is not None:
        qf, note = _solve_ik(arm, "goal", spec.goal, spec.goal_rpy, q0 if q0 is not None else seed)
        solved.append(note)
    return q0, qf, solved


def _solve_ik(arm: Arm, name: str, position, rpy, seed) -> tuple[list[float], str]:
    """The configuration putting the payload frame at ``position`` (and ``rpy``), and a note
    with the solution and its residual; :class:`PayloadError` where the IK finds none."""
    from adaptive import native
    from robot.ik import inverse_kinematics

    target = np.asarray(position, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise PayloadError(f"{name} must be x,y,z in m, not {position!r}")
    rotation = None
    if rpy is not None:
        angles = np.asarray(rpy, dtype=float)
        if angles.shape != (3,) or not np.all(np.isfinite(angles)):
            raise PayloadError(f"{name}_rpy must be roll,pitch,yaw in rad, not {rpy!r}")
        import pinocchio as pin

        rotation = pin.rpy.rpyToMatrix(*angles)
    found = inverse_kinematics(arm, target, seed, rotation, attempt=native.ik_attempt(arm))
    where = ",".join(f"{x:g}" for x in target)
    if not found.success:
        raise PayloadError(
            f"{name} ({where}) m: the IK found no configuration (residual {found.error:.3g} m"
            f" from seed {','.join(f'{x:.3g}' for x in seed)}); try another "
            + ("--seed" if name == "start" else "start")
        )
    q = ",".join(f"{x:.6g}" for x in found.q)
    return found.q.tolist(), f"{name} ({where}) by IK: {q} (residual {found.error:.1e} m)"


def _search(scenario: Scenario | None, spec: SearchSpec) -> SearchSpec:
    """The methods' settings with the scenario's and the defaults filled in (and checked)."""
    upper = _or(spec.upper, scenario.upper if scenario else SearchOptions.upper)
    resolution = _or(spec.resolution, scenario.resolution if scenario else SearchOptions.resolution)
    gap = _or(spec.optimal_gap, OptimalOptions.optimal_gap)
    knots = _or(spec.knots, OptimalOptions.knots)
    filled = dataclasses.replace(spec, upper=upper, resolution=resolution, optimal_gap=gap,
                                 knots=knots)  # fmt: skip
    values = {f.name: getattr(filled, f.name) for f in fields(filled)}
    for kind in (ClosedLoopOptions, OptimalOptions):  # each value checked by its options class
        kind.pick(values)
    return filled


def _sampling(spec: GainSpec) -> Sampling | None:
    """The sampled controller the spec asks for (a :class:`PayloadError` for a bad value)."""
    if spec.control_rate is None:
        return None
    try:
        return Sampling(spec.control_rate, spec.control_delay, spec.encoder_counts)
    except SimulationError as exc:
        raise PayloadError(str(exc)) from None


def _controller(arm, scenario, task: Task, spec: GainSpec, bounds, sampling=None) -> ControlLaw:
    """The law of ``spec``: for the paper's, the scenario's own with the gains given, or the
    gain rule for what is not given (its bandwidths bounded by the control rate); for a
    tracking law, the bandwidth rule with the gains given."""
    period = sampling.period if sampling is not None else None
    if law_kind(spec.law).rule is not None:
        return _tracking(arm, task, spec, bounds, period)
    n = arm.nv
    given = {"kp": per_joint("kp", spec.kp, n), "kv": per_joint("kv", spec.kv, n)}
    given |= {"gamma": spec.gamma, "eps0": spec.eps0}
    given = {k: v for k, v in given.items() if v is not None}
    bounds = bounds if spec.projection else None
    if scenario is not None:
        return dataclasses.replace(scenario, **given).controller(bounds, estimate=spec.estimate)
    gains = default_gains(arm, task.q0, task.qf, spec.gain_rule, period=period)
    rule = dataclasses.replace(gains, **given)
    return rule.controller(bounds, estimate=spec.estimate)


def _describe(law: ControlLaw, kind: str, reference: ReferenceKind,
              law_default: bool = False) -> dict:  # fmt: skip
    """The controller as ``--json`` states it: the law, its reference and its gains."""
    out: dict = {"law": kind, "reference": reference.value,
                 "friction_compensation": isinstance(law, FrictionCompensated)}  # fmt: skip
    out["law_default"] = law_default
    for name in ("kp", "kv", "k", "lam", "kn", "gamma", "eps0", "update", "bounds", "estimate"):
        if not hasattr(law, name):
            continue
        value = getattr(law, name)
        key = "estimate_bounds" if name == "bounds" else name
        out[key] = value.tolist() if isinstance(value, np.ndarray) else value
    return out


def _tracking(arm: Arm, task: Task, spec: GainSpec, bounds, period=None) -> ControlLaw:
    """A law with a gain rule (:attr:`adaptive.registry.LawKind.rule`: the tracking laws)
    from the bandwidth rule for the quintic of the task, the gains given replacing the
    rule's (those the law takes: its ``gains``)."""
    kind = law_kind(spec.law)
    for name in ("kp", "kv", "gamma", "eps0"):
        if getattr(spec, name) is not None and name not in kind.gains:
            flags = ", ".join(f"--{t}" for t in kind.gains)
            raise PayloadError(
                f"the law {kind.flag} takes no {name} (--{name}); its gains are {flags} "
                "(docs/laws.md)"
            )
    rule = tracking_gains(arm, task.quintic(), task.duration, period=period)
    bounds = bounds if spec.projection else None
    given = {"kp": per_joint("kp", spec.kp, arm.nv), "kv": per_joint("kv", spec.kv, arm.nv)}
    given |= {"gamma": spec.gamma, "eps0": spec.eps0}
    given = {k: v for k, v in given.items() if v is not None}
    return kind.rule(rule, given, bounds, spec.estimate)


def payload_description(shape: str | Payload | None, com: Sequence[float] | None) -> Payload | None:
    """The payload from ``box:AxBxC``-like text (or a :class:`~robot.payloads.Payload`) and
    a centre of mass (m, payload frame) that replaces the shape's own."""
    if shape is None and com is None:
        return None
    described = shape if isinstance(shape, Payload) else parse_shape(shape or "point")
    if com is None:
        return described
    return Payload(np.asarray(com, dtype=float), described.gyration, described.kind, described.size)


def _or(value: object, default: object) -> object:
    return default if value is None else value
