"""A runnable setup: the arm, the task, the controller and the methods' options, from a
bundled scenario with fields overridden, or from any URDF arm.

This is where the rules live that turn what a user gives into a task to run: a scenario's
values unless overridden, a value per joint or one for every joint, the motor from the
effort limits and a speed-torque slope, the gain rule (:func:`adaptive.default_gains`) for
gains not given, the estimate projected onto [0, max_upper] unless asked otherwise. The CLI
(and a notebook) call :func:`build` and run the result with :func:`payload.methods.registry.run`.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adaptive import ENGINES, AdaptivePD, default_gains, native
from robot import Arm, MotorLimits
from robot.arm import loads_another_model
from robot.checks import keywords
from robot.payloads import Payload, parse_shape

from .capacity import SOLVERS, Options
from .exceptions import PayloadError
from .scenarios import Scenario
from .task import Task

DEFAULT_GRAVITY = 9.81
"""m/s^2 for arms other than the paper's (whose scenarios say 0, as its simulations)."""


@dataclass(frozen=True, eq=False)
class Setup:
    """Everything one capacity computation needs, and how to describe it."""

    arm: Arm
    task: Task
    controller: AdaptivePD
    options: Options
    scenario: Scenario | None = None

    @property
    def motor(self) -> MotorLimits:
        assert self.options.motor is not None
        return self.options.motor

    @property
    def engine(self) -> str:
        """The closed loop's simulator that runs: ``"compiled"`` or ``"python"`` (``auto``
        is the compiled loop where it is built and can build the arm)."""
        return native.resolve(self.arm, self.options.engine)[0]

    @property
    def title(self) -> str:
        if self.scenario is not None:
            return self.scenario.title
        q0, qf = (",".join(f"{x:g}" for x in q) for q in (self.task.q0, self.task.qf))
        return f"{self.arm.name}: {q0} to {qf} in {self.task.duration:g} s"

    def header(self) -> str:
        """The task's line above a table: arm, payload frame, gravity, motors, what is
        locked, and the limits (or that they are ignored)."""
        arm = self.arm
        parts = [f"{arm.name}, payload at {arm.payload_frame}", f"g = {arm.gravity:g} m/s^2"]
        if arm.source and loads_another_model(arm.name, arm.source):
            parts.insert(1, f"model {Path(arm.source).name}")
        if not (arm.payload.is_point and not np.any(arm.payload.com)):
            parts.append(f"payload {arm.payload.describe()}")
        if arm.mount is not None:
            parts.append(f"mounted {arm.mount}")
        parts.append(self.motor.describe(arm.effort_units))
        if arm.locked:
            parts.append("locked " + ", ".join(f"{k} = {v:g}" for k, v in arm.locked.items()))
        parts.append(arm.describe_limits() if self.task.limits else "joint limits ignored")
        engine, why = native.resolve(arm, self.options.engine)
        if engine == "python":  # said only when it is not the compiled loop
            parts.append(f"Python loop ({why})" if why else "Python loop")
        return f"{self.title} ({'; '.join(parts)})"

    def to_dict(self) -> dict:
        arm, law = self.arm, self.controller
        return {
            "scenario": self.scenario.name if self.scenario else None,
            "warnings": list(self.arm.warnings),
            "title": self.title,
            "paper_capacity": self.scenario.paper_capacity if self.scenario else None,
            "arm": {
                "name": arm.name,
                "source": arm.source,
                "payload_frame": arm.payload_frame,
                "gravity": arm.gravity,
                "gravity_vector": arm.gravity_vector.tolist(),
                "effort_limit": arm.effort_limit.tolist(),
                "effort_units": arm.effort_units,
                "motor": self.motor.describe(arm.effort_units),
                "payload": arm.payload.describe(),
                "locked": arm.locked,
                "model_warnings": list(arm.warnings),
                "limits": {
                    "enforced": self.task.limits,
                    "position": [list(b) for b in zip(*arm.position_limits, strict=True)],
                    "velocity": arm.velocity_limits.tolist(),
                    "description": arm.describe_limits(),
                },
            },
            "controller": {
                "kp": law.kp.tolist(),  # as given: a scalar, the diagonal or the matrix
                "kv": law.kv.tolist(),
                "gamma": law.gamma,
                "eps0": law.eps0,
                "update": law.update,
                "estimate_bounds": law.bounds,
            },
            "task": self.task.to_dict(),
            "saturate": self.options.saturate,
            "optimal_solver": self.options.solver,
            "engine": self.engine,
            "engine_option": self.options.engine,
        }


@keywords(PayloadError)
def make_arm(
    scenario: Scenario | None = None,
    *,
    urdf: str | Path | None = None,
    robot: str | None = None,
    payload_frame: str | None = None,
    package_dirs: Sequence[str] = (),
    lock: Mapping[str, float] | None = None,
    unlock: Sequence[str] = (),
    mount: object = None,
    strict: bool = False,
    repair_inertia: bool = False,
    payload_shape: str | Payload | None = None,
    payload_com: Sequence[float] | None = None,
    gravity: float | None = None,
    gravity_vector: Sequence[float] | None = None,
) -> Arm:
    """The arm of :func:`build` from its arm arguments (the same names and meanings): the
    scenario's paper arm, a URDF's or an example-robot-data robot's. The maps call it once
    per worker and pass the arm to :func:`build` for each cell."""
    if unlock and robot is None:
        raise PayloadError(
            "unlock frees the automatic locks of an example-robot-data robot (--robot); "
            "a URDF's joints are locked only by lock"
        )
    options = {"lock": lock, "package_dirs": package_dirs, "mount": mount}
    options |= {"strict": strict, "repair_inertia": repair_inertia}
    options["payload"] = payload_description(payload_shape, payload_com)
    g = gravity_vector if gravity_vector is not None else gravity
    if scenario is not None:
        return scenario.arm(
            payload_frame=payload_frame, **options, **({"gravity": g} if g is not None else {})
        )
    if urdf is not None:
        return Arm.from_urdf(urdf, payload_frame, gravity=_or(g, DEFAULT_GRAVITY), **options)
    if robot is not None:
        return Arm.from_example_robot_data(
            robot, payload_frame, gravity=_or(g, DEFAULT_GRAVITY), unlock=unlock, **options
        )
    raise PayloadError("give a scenario, a URDF or an example-robot-data robot")


ARM_ARGUMENTS = tuple(inspect.signature(make_arm).parameters)[1:]
"""The arguments of :func:`build` that make the arm (:func:`make_arm`'s, the scenario aside)."""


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


@keywords(PayloadError)
def build(
    scenario: Scenario | None = None,
    *,
    urdf: str | Path | None = None,
    robot: str | None = None,
    payload_frame: str | None = None,
    package_dirs: Sequence[str] = (),
    lock: Mapping[str, float] | None = None,
    unlock: Sequence[str] = (),
    mount: object = None,
    strict: bool = False,
    repair_inertia: bool = False,
    payload_shape: str | Payload | None = None,
    payload_com: Sequence[float] | None = None,
    estimate: str = "mass",
    gravity: float | None = None,
    gravity_vector: Sequence[float] | None = None,
    effort_limit: Sequence[float] | None = None,
    motor_slope: Sequence[float] | None = None,
    motor_drive: str = "current_limited",
    q0: Sequence[float] | None = None,
    qf: Sequence[float] | None = None,
    duration: float | None = None,
    tolerance: float | None = None,
    hold: float | None = None,
    limits: bool = True,
    gains: str = "velocity_limited",
    kp: Sequence[float] | None = None,
    kv: Sequence[float] | None = None,
    gamma: float | None = None,
    eps0: float | None = None,
    projection: bool = True,
    upper: float | None = None,
    max_upper: float | None = None,
    resolution: float | None = None,
    saturate: bool = True,
    progress: bool = False,
    solver: str = "ipopt",
    optimal_gap: float | None = None,
    engine: str = "auto",
    arm: Arm | None = None,
) -> Setup:
    """A :class:`Setup` from a scenario whose fields the arguments override, or (with
    ``urdf`` or ``robot``) from an arm and a task given in full. Vectors take one value per
    joint or one for every joint; ``None`` keeps the scenario's value or the default.

    ``arm``: the arm :func:`make_arm` built from the same arm arguments (the maps build it
    once per worker); by default it is built here."""
    custom = urdf is not None or robot is not None
    if custom and scenario is not None:
        raise PayloadError("a scenario is for the paper's arm; give q0, qf and duration instead")
    if gravity_vector is not None and (gravity is not None or mount is not None):
        raise PayloadError("give a gravity vector, or a gravity magnitude with a mount, not both")
    if scenario is not None:
        given = {"q0": q0, "qf": qf, "duration": duration, "gravity": gravity}
        given |= {"tolerance": tolerance, "hold": hold, "upper": upper, "resolution": resolution}
        scenario = dataclasses.replace(
            scenario, **{k: v for k, v in given.items() if v is not None}
        )
    if arm is None:
        arm = make_arm(
            scenario,
            urdf=urdf,
            robot=robot,
            payload_frame=payload_frame,
            package_dirs=package_dirs,
            lock=lock,
            unlock=unlock,
            mount=mount,
            strict=strict,
            repair_inertia=repair_inertia,
            payload_shape=payload_shape,
            payload_com=payload_com,
            gravity=gravity,
            gravity_vector=gravity_vector,
        )
    elif not isinstance(arm, Arm):
        raise PayloadError(f"arm must be a robot.Arm, got {type(arm).__name__}")
    n = arm.nv
    for name, value in (("q0", q0), ("qf", qf)):
        if value is not None and len(value) not in (1, n):
            raise PayloadError(
                f"{name} has {len(value)} values, {arm.name} has {n} joints "
                f"({', '.join(arm.joint_names)}); give one per joint, or one for every joint"
            )
    q0, qf = per_joint("q0", q0, n), per_joint("qf", qf, n)  # one value serves every joint
    if scenario is not None:
        given = {"q0": q0, "qf": qf}
        scenario = dataclasses.replace(scenario, **{k: v for k, v in given.items() if v})
    effort = per_joint("the effort limit", effort_limit, n)
    if effort is not None:
        arm = arm.with_effort_limit(effort)
    slope = per_joint("the motor slope", motor_slope, n)
    motor = MotorLimits.speed_torque(arm.require_effort_limit(), slope or 0.0, drive=motor_drive)
    if scenario is not None:
        task = scenario.task(limits=limits)
    else:
        if q0 is None or qf is None or duration is None:
            raise PayloadError(
                "give the task: q0, qf and duration (--q0, --qf, --duration) are needed for "
                "an arm other than the paper's scenarios"
            )
        task = Task(q0, qf, duration, _or(tolerance, Task.tolerance), _or(hold, Task.hold), limits)
    task.check(arm)
    if solver not in SOLVERS:
        raise PayloadError(f"solver must be {' or '.join(SOLVERS)}, got {solver!r}")
    if engine not in ENGINES:
        raise PayloadError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "compiled" and not native.available():
        raise PayloadError(
            f"engine 'compiled': {native.BUILD_ERROR}; use 'auto' or 'python' (the Python loop)"
        )
    search = Options(
        motor=motor,
        upper=_or(upper, scenario.upper if scenario else Options.upper),
        max_upper=max_upper,
        resolution=_or(resolution, scenario.resolution if scenario else Options.resolution),
        saturate=saturate,
        progress=progress,
        solver=solver,
        optimal_gap=_or(optimal_gap, Options.optimal_gap),
        engine=engine,
    )
    gains_given = {"kp": per_joint("kp", kp, n), "kv": per_joint("kv", kv, n)}
    gains_given |= {"gamma": gamma, "eps0": eps0}
    gains_given = {k: v for k, v in gains_given.items() if v is not None}
    bounds = (0.0, search.search_cap) if projection else None
    if scenario is not None:  # the scenario's own law, with the gains given
        scenario = dataclasses.replace(scenario, **gains_given)
        law = scenario.controller(bounds, estimate=estimate)
    else:  # the gain rule for what is not given
        rule = dataclasses.replace(default_gains(arm, task.q0, task.qf, gains), **gains_given)
        law = rule.controller(bounds, estimate=estimate)
    return Setup(arm, task, law, dataclasses.replace(search, controller=law), scenario)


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
