"""The settings of a capacity computation, as a few frozen specs.

:func:`payload.config.setup.build` takes them: :class:`ArmSpec` (which arm: the paper's, a URDF or
an example-robot-data robot, and how it is loaded), :class:`MotorSpec` (its motors),
:class:`TaskSpec` (the motion and its criterion), :class:`GainSpec` (the controller's gains
and estimate) and :class:`SearchSpec` (the methods' bounds, solver and engine). ``None``
keeps a scenario's value or the default. Every field name is unique across the specs, so a
flat set of keywords (the maps', a notebook's) splits into them by name
(:func:`split_options`), and the CLI fills them from ``cli_options.toml``, whose entries name
their spec and field: adding an option is a field here and an entry there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

from adaptive import EngineChoice
from adaptive.exceptions import GainError
from adaptive.gains import GainRule
from adaptive.laws import Estimate
from adaptive.registry import LAWS, PAPER_LAW, law_kind
from robot.motors import Drive
from robot.payloads import Payload

from ..exceptions import PayloadError
from ..problem.capacity import Solver
from ..problem.task import ReferenceKind


def _enum(spec: object, name: str, kind: type) -> None:
    """Replace the field ``name`` by its member of ``kind``, or raise naming the choices."""
    value = getattr(spec, name)
    try:
        member = kind(value)
    except ValueError:
        choices = ", ".join(c.value for c in kind)
        raise PayloadError(f"{name} must be one of {choices}, got {value!r}") from None
    object.__setattr__(spec, name, member)


@dataclass(frozen=True)
class ArmSpec:
    """Which arm, and how it is loaded: the paper's (with a scenario), a ``urdf`` file (or a
    xacro description, expanded with ``xacro_args``), an ``mjcf`` model or an
    example-robot-data ``robot``; the ``payload_frame`` (default the URDF's last link),
    ``package_dirs`` for its meshes (and a xacro file's packages), joints to ``lock`` (name:
    value) or ``unlock`` (the robot's automatic gripper locks), a ``mount`` (floor, wall,
    ceiling or roll, pitch, yaw), ``strict`` URDF checks, ``repair_inertia``, the payload's
    shape and centre of mass (``payload_shape``, ``payload_com``) or a multi-body
    ``load_file`` (:mod:`payload.loads.bodies`), the ``tip`` frame whose chain moves (a tree
    robot: the other joints locked), and gravity (a magnitude, or a ``gravity_vector``). The drives
    (:mod:`robot.drives`) over the model file's: a ``drives_file``, then
    ``friction_viscous`` (N m s/rad), ``friction_coulomb`` (N m), ``armature`` (kg m²),
    ``continuous_torque`` (N m), one value per joint or one for every joint, and the Coulomb
    friction's ``friction_width`` (rad/s)."""

    urdf: str | Path | None = None
    mjcf: str | Path | None = None
    robot: str | None = None
    payload_frame: str | None = None
    package_dirs: Sequence[str] = ()
    xacro_args: Sequence[str] = ()
    lock: Mapping[str, float] | None = None
    unlock: Sequence[str] = ()
    mount: object = None
    strict: bool = False
    repair_inertia: bool = False
    payload_shape: str | Payload | None = None
    payload_com: Sequence[float] | None = None
    gravity: float | None = None
    gravity_vector: Sequence[float] | None = None
    load_file: str | Path | None = None
    tip: str | None = None
    drives_file: str | Path | None = None
    friction_viscous: Sequence[float] | None = None
    friction_coulomb: Sequence[float] | None = None
    armature: Sequence[float] | None = None
    continuous_torque: Sequence[float] | None = None
    friction_width: Sequence[float] | None = None

    def __post_init__(self) -> None:
        if self.load_file is not None and (self.payload_shape or self.payload_com):
            raise PayloadError(
                "give the payload's shape in the load file or by payload_shape/payload_com "
                "(--payload-shape, --payload-com), not both"
            )
        if sum(x is not None for x in (self.urdf, self.mjcf, self.robot)) > 1:
            raise PayloadError("give one of a URDF, an MJCF model and a robot, not several")
        if self.xacro_args and self.urdf is None and self.mjcf is None:
            raise PayloadError(
                "xacro arguments (--xacro-arg) are for a .xacro description given by --urdf"
            )
        if self.unlock and self.robot is None:
            raise PayloadError(
                "unlock frees the automatic locks of an example-robot-data robot (--robot); "
                "a URDF's joints are locked only by lock"
            )
        if self.gravity_vector is not None and (self.gravity is not None or self.mount is not None):
            raise PayloadError(
                "give a gravity vector, or a gravity magnitude with a mount, not both"
            )

    @property
    def custom(self) -> bool:
        """True for an arm other than the paper's (a URDF or a robot)."""
        return any(x is not None for x in (self.urdf, self.mjcf, self.robot))


@dataclass(frozen=True)
class MotorSpec:
    """The motors: ``effort_limit`` (N m or N, default the URDF's), a speed-torque
    ``motor_slope`` (N m s/rad; 0 is a constant limit) and its ``motor_drive``
    (:class:`~robot.motors.Drive`). Vectors: one value per joint, or one for every joint."""

    effort_limit: Sequence[float] | None = None
    motor_slope: Sequence[float] | None = None
    motor_drive: Drive = Drive.CURRENT_LIMITED

    def __post_init__(self) -> None:
        _enum(self, "motor_drive", Drive)


@dataclass(frozen=True)
class TaskSpec:
    """The motion, rest to rest: ``q0`` to ``qf`` in ``duration`` s; feasible when the payload
    frame stays within ``tolerance`` (m) of the goal over [T, T + ``hold``] and, with
    ``limits``, within the joint limits throughout. ``reference``: the desired motion the
    closed loop follows (:class:`~payload.problem.task.ReferenceKind`; default the law's own: the
    step for the paper's law, the quintic for the tracking laws). ``goal`` (x, y, z, m, world;
    with ``goal_rpy`` its orientation) in place of qf and ``start`` in place of q0: solved by
    the toolkit's IK (:func:`robot.ik.inverse_kinematics`) from q0, and from ``seed`` (default
    the middle of the ranges). ``dwell`` (s): the rest at qf after the move when it is
    repeated, for the motors' RMS torque over the cycle (:mod:`payload.problem.thermal`).
    ``trajectory``: a CSV file of the motion itself (:mod:`payload.problem.motion_file`), in place
    of q0, qf and duration."""

    q0: Sequence[float] | None = None
    qf: Sequence[float] | None = None
    duration: float | None = None
    tolerance: float | None = None
    hold: float | None = None
    limits: bool = True
    reference: ReferenceKind | None = None
    goal: Sequence[float] | None = None
    goal_rpy: Sequence[float] | None = None
    start: Sequence[float] | None = None
    seed: Sequence[float] | None = None
    dwell: float | None = None
    trajectory: str | None = None

    def __post_init__(self) -> None:
        if self.reference is not None:
            _enum(self, "reference", ReferenceKind)
        if self.trajectory is not None:
            given = [k for k in ("q0", "qf", "duration", "goal", "start")
                     if getattr(self, k) is not None]  # fmt: skip
            if given:
                raise PayloadError(f"a trajectory file gives the motion; {given[0]} is for a "
                                   f"move from q0 to qf")  # fmt: skip
        for cartesian, joints, flag in (("goal", "qf", "--goal"), ("start", "q0", "--start")):
            if getattr(self, cartesian) is not None and getattr(self, joints) is not None:
                raise PayloadError(f"give {joints} or {cartesian} ({flag}: a position the IK "
                                   f"solves for), not both")  # fmt: skip
        if self.goal_rpy is not None and self.goal is None:
            raise PayloadError("goal_rpy (--goal-rpy) orients a goal: give goal (--goal) too")
        if self.seed is not None and self.start is None:
            raise PayloadError("seed (--seed) starts the IK of start (--start): give start too")


@dataclass(frozen=True)
class GainSpec:
    """The closed loop's ``law`` (a name of :data:`adaptive.registry.LAWS`, ``slotine_li`` or
    ``slotine-li``; None, the default, follows the arm:
    :data:`DEFAULT_LAW` says which) and its gains: for the paper's law the
    ``gain_rule`` (:class:`~adaptive.gains.GainRule`) for the gains not given, for a tracking
    law :func:`adaptive.bandwidth.tracking_gains` (``kp``, ``kv`` and ``gamma`` override it:
    DCAL's Kp and Kv, Slotine-Li's K as ``kv``); ``kp``, ``kv`` per joint (or one for all),
    ``gamma``, ``eps0`` (the paper's law); the ``estimate`` (:class:`~adaptive.laws.Estimate`:
    ``rigid`` for a tracking law only), projected onto [0, the search's cap] with
    ``projection``. ``control_rate`` (Hz): the law sampled with a zero-order hold
    (:mod:`adaptive.sampling`; None, the default, in continuous time), with a one-sample
    ``control_delay`` and the encoder's ``encoder_counts`` per revolution;
    ``compensate_friction``: the law adds the drives' nominal friction at q̇_d
    (:mod:`adaptive.compensation`)."""

    law: str | None = None
    gain_rule: GainRule = GainRule.VELOCITY_LIMITED
    kp: Sequence[float] | None = None
    kv: Sequence[float] | None = None
    gamma: float | None = None
    eps0: float | None = None
    projection: bool = True
    estimate: Estimate = Estimate.MASS
    control_rate: float | None = None
    control_delay: bool = False
    encoder_counts: int | None = None
    compensate_friction: bool = False

    def __post_init__(self) -> None:
        if self.control_rate is None and (self.control_delay or self.encoder_counts is not None):
            raise PayloadError(
                "a control delay or an encoder resolution is of a sampled controller: give "
                "its rate too (--control-rate HZ)"
            )
        _enum(self, "gain_rule", GainRule)
        _enum(self, "estimate", Estimate)
        if self.law is not None:
            try:
                kind = law_kind(self.law)
            except GainError as exc:
                raise PayloadError(str(exc)) from None
            object.__setattr__(self, "law", kind.name)
            if self.estimate not in kind.estimates:
                takes = [k.flag for k in LAWS.values() if self.estimate in k.estimates]
                raise PayloadError(
                    f"estimate {self.estimate.value!r} is not one of the law {kind.flag}'s "
                    f"({', '.join(kind.estimates)}); the laws that take it: {', '.join(takes)}"
                )


DEFAULT_LAW = {"paper": PAPER_LAW, "other": "slotine_li"}
"""The law when none is given: the paper's own (with its step) on the paper's arm and its
scenarios; Slotine-Li along the quintic on any other arm, the tracking law that carries
most of the trajectory capacity across the six arms of example-robot-data (README)."""


def default_law(paper_arm: bool) -> str:
    """The law a run uses when none is given (:data:`DEFAULT_LAW`)."""
    return DEFAULT_LAW["paper" if paper_arm else "other"]


@dataclass(frozen=True)
class SearchSpec:
    """The methods' settings: the search's first ``upper`` bound, its cap ``max_upper`` and
    ``resolution`` (kg); ``saturate`` the torque (else Korayem's |τ| <= U throughout); the
    optimal program's ``solver`` (:class:`~payload.problem.capacity.Solver`) and ``optimal_gap``;
    the closed loop's ``engine`` (:class:`~adaptive.EngineChoice`); a bisection's ``guess`` (kg,
    which sets its first upper bound: a map's neighbouring answers); the optimal program's
    first mesh of ``knots``. These are the methods' options (:mod:`payload.config.options`),
    field for field (a test holds the two to each other); :func:`~payload.config.setup.build`
    checks them by those classes' rules (written in one place, not here)."""

    upper: float | None = None
    max_upper: float | None = None
    resolution: float | None = None
    saturate: bool = True
    solver: Solver = Solver.IPOPT
    optimal_gap: float | None = None
    engine: EngineChoice = EngineChoice.AUTO
    guess: float | None = None
    knots: int | None = None

    def __post_init__(self) -> None:
        _enum(self, "solver", Solver)
        _enum(self, "engine", EngineChoice)


SPECS: dict[str, type] = {
    "arm": ArmSpec,
    "motor": MotorSpec,
    "task": TaskSpec,
    "gains": GainSpec,
    "search": SearchSpec,
}
"""The specs by the name :func:`payload.config.setup.build` takes them under."""

ARM_FIELDS = tuple(f.name for f in fields(ArmSpec))
"""The fields that make the arm (:func:`payload.config.setup.make_arm`)."""

FIELDS: dict[str, str] = {f.name: group for group, spec in SPECS.items() for f in fields(spec)}
"""Each field's spec (the names are unique across the specs)."""


def split_options(options: Mapping[str, object]) -> dict[str, object]:
    """Flat keywords (``robot="ur5", q0=..., kp=...``) as specs by group; an unknown name is a
    :class:`PayloadError` listing the known ones. ``None`` values are left out."""
    unknown = [k for k in options if k not in FIELDS]
    if unknown:
        raise PayloadError(f"no option {unknown[0]!r}; options: {', '.join(FIELDS)}")
    grouped: dict[str, dict[str, object]] = {group: {} for group in SPECS}
    for key, value in options.items():
        if value is not None:
            grouped[FIELDS[key]][key] = value
    return {group: SPECS[group](**values) for group, values in grouped.items()}


def flat_options(**specs: object) -> dict[str, object]:
    """The fields of the specs given (by group), as flat keywords: the inverse of
    :func:`split_options` (values that are ``None`` left out)."""
    out: dict[str, object] = {}
    for spec in specs.values():
        if spec is None:
            continue
        for f in fields(spec):
            value = getattr(spec, f.name)
            if value is not None:
                out[f.name] = value
    return out
