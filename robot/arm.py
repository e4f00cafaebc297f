"""The arm: a Pinocchio model of a URDF manipulator with a point-mass payload at a frame.

The payload is a point mass ``m_p`` (kg) at the origin of the payload frame. It is never baked
into the model: each call takes the payload as an argument, so one :class:`Arm` answers for any
payload. The dynamics are linear in it (eqs 16-18 of the paper),

    tau = kappa(q, v, a) + Phi(q, v, a) * m_p,

where ``kappa`` is RNEA of the arm without payload and ``Phi`` is Pinocchio's joint torque
regressor reduced with the unit point-mass inertia at the payload frame (:mod:`robot.regressor`).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import checks as _checks
from .drives import Drives
from .exceptions import (
    DimensionError,
    FrameNotFound,
    ModelError,
)
from .frames import frame_id, tip_frame
from .loaded import LoadedModel
from .motors import MotorLimits
from .mounting import gravity_in_base
from .payloads import Payload
from .provenance import Provenance
from .regressor import reduce_regressor
from .twin import TwinParameters
from .validate import check_model, inertia_problem

MAX_EFFORT = 1e6
"""N m (N): the largest motor capacity accepted."""


def _effort_limit(model: pin.Model, effort_limit: object, nv: int) -> np.ndarray:
    """The motor capacity per joint: the URDF's, or the one given, checked."""
    if effort_limit is None:
        return np.array(model.effortLimit, dtype=float)
    limit = _checks.broadcast("effort_limit", effort_limit, nv)
    if np.any(limit <= 0.0) or np.any(limit > MAX_EFFORT):
        raise ModelError(f"effort_limit must be in (0, {MAX_EFFORT:g}] N m, got {limit.tolist()}")
    return limit


def _parameter_map(placement: pin.SE3) -> np.ndarray:
    """T (10 x 10): a body's dynamic parameters in the joint's frame from those in the frame
    at ``placement``. The map is linear; it is taken from ten independent bodies
    (:data:`_BODIES`)."""
    bodies = [pin.Inertia(m, np.array(c), np.array(i).reshape(3, 3)) for m, c, i in _BODIES]
    here = np.array([b.toDynamicParameters() for b in bodies]).T
    there = np.array([placement.act(b).toDynamicParameters() for b in bodies]).T
    return there @ np.linalg.inv(here)


# Ten bodies (mass, centre of mass, inertia about it row by row) drawn once from
# numpy.random.default_rng(0) (mass uniform in [0.5, 2], a 3x3 normal matrix A, inertia
# A Aᵀ + I, the centre normal), written out so that start-up need not load numpy.random; the
# map is the one those draws gave, to the bit.
_BODIES = (
    (
        1.9026086356816523,
        (-0.6232744625373522, 0.0413259793472436, -2.3250307746388343),
        (
            1.4434009546022053,
            0.3155273076854768,
            -0.41184977210581836,
            0.3155273076854768,
            1.4286966956565323,
            -0.6249996895839106,
            -0.41184977210581836,
            -0.6249996895839106,
            4.092621750537536,
        ),
    ),
    (
        1.5059366220404455,
        (0.3515100700930197, 0.9034701816518086, 0.09401229776087457),
        (
            3.136379359455793,
            0.2117375519219225,
            -1.0685670819871493,
            0.2117375519219225,
            1.5657033278156813,
            0.03573635923806225,
            -1.0685670819871493,
            0.03573635923806225,
            3.9705777013915537,
        ),
    ),
    (
        0.9653628133384335,
        (-0.6538286094183394, -0.12961363369276946, 0.7839754700613295),
        (
            2.6118817345112486,
            0.8626208538058276,
            -0.47838244877870545,
            0.8626208538058276,
            2.1115691900549587,
            -0.6260095528547903,
            -0.47838244877870545,
            -0.6260095528547903,
            1.363945089131591,
        ),
    ),
    (
        0.6260230153735773,
        (1.31510376473437, 0.357380410658956, -1.2083186322821715),
        (
            7.1075477953681965,
            1.426615687120922,
            0.6631159737432347,
            1.426615687120922,
            3.491764941618531,
            1.2350685301403421,
            0.6631159737432347,
            1.2350685301403421,
            7.066984514319302,
        ),
    ),
    (
        0.797769566763883,
        (1.739367877130134, -0.4959107284421519, 0.3289696294602021),
        (
            3.090854440960225,
            -0.6163198077816632,
            0.133169419875988,
            -0.6163198077816632,
            1.825379712150344,
            -1.0560906212686791,
            0.133169419875988,
            -1.0560906212686791,
            3.0304613779892184,
        ),
    ),
    (
        1.2498437205314705,
        (0.5737427748605178, 1.8220113633283233, -1.3204309700132935),
        (
            5.317599255382473,
            -3.584268706232258,
            0.597103092576106,
            -3.584268706232258,
            6.259298353109152,
            -1.8113738797644032,
            0.597103092576106,
            -1.8113738797644032,
            2.8571747691253013,
        ),
    ),
    (
        1.8980895299200673,
        (0.5811658124128057, 1.294558819441117, -0.7546057912599311),
        (
            2.3143441590563403,
            -1.1794250276091145,
            -0.8331834327385653,
            -1.1794250276091145,
            5.446050300837435,
            -0.1527128172281431,
            -0.8331834327385653,
            -0.1527128172281431,
            3.9656206580568383,
        ),
    ),
    (
        1.2199818857117481,
        (-1.401520214917428, 0.5026828498748657, 0.989713033285805),
        (
            6.414437108994649,
            -0.12638878535421896,
            0.7741014911096585,
            -0.12638878535421896,
            1.7906319946808917,
            -0.7110746856375321,
            0.7741014911096585,
            -0.7110746856375321,
            2.4326635539600625,
        ),
    ),
    (
        0.523987594285358,
        (-0.07570152622082311, 0.20211439504395987, 0.6941719367070082),
        (
            2.943455162016458,
            1.518631868073504,
            -0.5532128583229129,
            1.518631868073504,
            3.533537936268756,
            2.24434995671413,
            -0.5532128583229129,
            2.24434995671413,
            6.550722829518336,
        ),
    ),
    (
        1.8321774809887699,
        (-0.7695146401767057, -1.4227417685154136, 0.25845279091298756),
        (
            4.1215267771599,
            1.587252362690725,
            -1.5686782082984887,
            1.587252362690725,
            3.689088106897008,
            -0.32347725336291855,
            -1.5686782082984887,
            -0.32347725336291855,
            3.7538668348605144,
        ),
    ),
)


def _drives(model: pin.Model, drives: object) -> Drives:
    """The arm's drives: those the model carries (URDF ``<dynamics>``, MJCF) by default."""
    if drives is None:
        return Drives.from_model(model)
    if not isinstance(drives, Drives) or drives.nv != model.nv:
        raise ModelError(f"drives must be a robot.Drives for {model.nv} joints, got {drives!r}")
    return drives


def _unit(joint: pin.JointModel) -> str:
    return "m" if "Prismatic" in joint.shortname() else "rad"


def _limits(model: pin.Model, unbounded: frozenset[str]):
    """Position limits (±inf where none) and velocity limits (inf where none) per joint."""
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    vmax = np.array(model.velocityLimit, dtype=float)
    for j in range(1, model.njoints):
        i = model.joints[j].idx_v
        none = model.names[j] in unbounded or (lower[i] == 0.0 and upper[i] == 0.0)
        if none or not (np.isfinite(lower[i]) and np.isfinite(upper[i])):
            lower[i], upper[i] = -np.inf, np.inf
    vmax[~(vmax > 0) | ~np.isfinite(vmax)] = np.inf
    return lower, upper, vmax


_CHUNK = 4096
"""Samples whose joint torque regressors are gathered at once (about 12 MB on a six-joint
arm) before numpy takes their payload blocks and link shares in one operation each."""


def _tool_body(mass: object, com: object, inertia: object) -> pin.Inertia:
    """:meth:`Arm.with_tool`'s body, checked: a :class:`ModelError` naming what is not a
    body's (a mass < 0, a centre of mass that is not 3 finite numbers, an inertia that is
    not a finite 3x3 tensor with principal moments >= 0 meeting the triangle
    inequality)."""
    m = _checks.number("tool mass", mass, 0.0, 1e6, ModelError, "kg")
    try:
        c, i = np.asarray(com, dtype=float), np.asarray(inertia, dtype=float)
    except (TypeError, ValueError):
        c = i = np.zeros(0)
    if c.shape != (3,) or not np.isfinite(c).all():
        raise ModelError(f"the tool's centre of mass must be 3 finite numbers in m, got {com!r}")
    if i.shape != (3, 3):
        raise ModelError(f"the tool's inertia must be a 3x3 tensor in kg m^2, got {inertia!r}")
    i = 0.5 * (i + i.T)
    problem = inertia_problem(i)
    if problem:
        raise ModelError(f"the tool's inertia (about its centre of mass) {problem}")
    return pin.Inertia(m, c, i)


class Arm(TwinParameters):
    """A fixed-base manipulator with a payload frame, backed by Pinocchio.

    Build one with :meth:`from_urdf`, :meth:`paper` or :meth:`from_example_robot_data`.
    Configurations ``q`` (rad or m), velocities ``v`` (rad/s) and accelerations ``a``
    (rad/s^2) have length :attr:`nv`; torques are in N m; the payload is a mass in kg.
    Gravity is along -z of the world with magnitude :attr:`gravity` (m/s^2), rotated into
    the base frame by its ``mount`` (:attr:`gravity_vector`).

    An arm can be shared by threads: each thread's calls work in its own Pinocchio ``Data``
    and its own model with the payload, so concurrent calls (every capacity method on one
    arm from several threads) give the sequential answers.
    """

    def __init__(
        self,
        model: pin.Model,
        payload_frame: str | None = "payload",
        *,
        gravity: float | Sequence[float] | np.ndarray = 9.81,
        effort_limit: float | Sequence[float] | np.ndarray | None = None,
        mount: object = None,
        payload: Payload | None = None,
        provenance: Provenance | None = None,
        drives: Drives | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise ModelError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if payload_frame is not None and (not isinstance(payload_frame, str) or not payload_frame):
            raise ModelError(
                f"payload_frame must be the name of a frame of the model, got {payload_frame!r}"
            )
        about = provenance if provenance is not None else Provenance()
        source = about.source
        if model.nq != model.nv:
            odd = [
                model.names[j]
                for j in range(1, model.njoints)
                if model.joints[j].nq != model.joints[j].nv
            ]
            raise ModelError(
                f"only joints with nq == nv are supported (revolute, prismatic); "
                f"{', '.join(odd)} of {source or model.name} are not (continuous or free-flyer?)"
            )
        g_base = gravity_in_base(gravity, mount)
        check_model(model, source or model.name)
        self._model = model.copy()
        self._drives = _drives(self._model, drives)
        self._model.armature = self._drives.armature.copy()  # RNEA, ABA and CRBA include it
        self._model.gravity = pin.Motion(np.concatenate((g_base, np.zeros(3))))
        self._gravity_vector = g_base
        self._gravity = float(np.linalg.norm(g_base))
        self._mount = mount
        self._label = about.label or model.name
        self._locked = dict(about.locked)
        self._unbounded = frozenset(about.unbounded)
        self._local = threading.local()  # Pinocchio's Data and the loaded model, per thread
        self._source = source or model.name
        self.urdf_xml = about.urdf_xml
        self.package_dirs = list(about.package_dirs)
        self._warnings = tuple(about.warnings)
        self._tip = about.tip
        self._xacro_args = dict(about.xacro_args) if about.xacro_args is not None else None
        self._actuators = dict(about.actuators) if about.actuators is not None else None
        self._setup_payload(payload_frame, payload)
        self._effort_limit = _effort_limit(self._model, effort_limit, self.nv)
        self._motor: MotorLimits | None = None
        self._lower, self._upper, self._vmax = _limits(self._model, self._unbounded)

    def _setup_payload(self, payload_frame: str | None, payload: Payload | None) -> None:
        """The payload frame, its joint, the payload's shape and the maps of its parameters."""

        frames = [f.name for f in self._model.frames]
        if payload_frame is None:
            payload_frame = tip_frame(self._model)
        if not self._model.existFrame(payload_frame):
            raise FrameNotFound(payload_frame, frames)
        self._frame_id = frame_id(self._model, payload_frame)
        frame = self._model.frames[self._frame_id]
        self._joint_id = int(frame.parentJoint)
        if self._joint_id == 0:
            raise ModelError(
                f"payload frame {payload_frame!r} is fixed to the world; "
                "choose a frame on a moving link"
            )
        self._payload_frame = payload_frame
        # point mass of 1 kg at the frame origin, in the parent joint's frame
        self._payload = payload if payload is not None else Payload.point()
        if not isinstance(self._payload, Payload):
            raise ModelError(f"payload must be a robot.Payload, got {type(payload).__name__}")
        self._placement = frame.placement.copy()
        self._unit_params = np.asarray(self._loaded.unit().toDynamicParameters(), float).copy()
        self._to_joint = _parameter_map(frame.placement)
        # (m, m c) of the payload in its joint's frame from (m, m c) in the payload frame
        self._moments = np.eye(4)
        self._moments[1:, 0] = frame.placement.translation
        self._moments[1:, 1:] = frame.placement.rotation
        self._zero_v = np.zeros(self._model.nv)
        self._params = np.concatenate(
            [self._model.inertias[j].toDynamicParameters() for j in range(1, self._model.njoints)]
        )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        payload_frame: str | None = None,
        gravity: float | Sequence[float] | np.ndarray = 9.81,
        effort_limit: float | Sequence[float] | np.ndarray | None = None,
        **options: object,
    ) -> Arm:
        """Load an arm from a URDF file: :func:`robot.loaders.load_urdf`, whose keyword
        arguments ``options`` are :class:`robot.loaders.URDFOptions`' fields (``attach_to``,
        ``offset``, ``package_dirs``, ``lock``, ``mount``, ``label``, ``payload``, ``strict``,
        ``repair_inertia``)."""
        from .loaders import load_urdf

        return load_urdf(cls, path, payload_frame, gravity, effort_limit, **options)

    @classmethod
    def from_mjcf(
        cls,
        path: str | Path,
        payload_frame: str | None = None,
        gravity: float | Sequence[float] | np.ndarray = 9.81,
        effort_limit: float | Sequence[float] | np.ndarray | None = None,
        **options: object,
    ) -> Arm:
        """Load an arm from an MJCF file (MuJoCo's XML): :func:`robot.loaders.load_mjcf`.
        The effort limits come from the model's actuators, the drives from its joints'
        ``damping``, ``frictionloss`` and ``armature``; the payload frame may be a site or a
        body. :meth:`from_urdf` loads an MJCF file too (told by its ``<mujoco>`` root)."""
        from .loaders import load_mjcf

        return load_mjcf(cls, path, payload_frame, gravity, effort_limit, **options)

    @classmethod
    def paper(cls, gravity: float = 0.0) -> Arm:
        """The paper's 2-link arm (its Table; Lc = L/2), from the bundled URDF.

        The paper's simulations have no gravity, hence the default ``gravity=0``.
        """
        from .loaders import bundled_urdf_path

        return cls.from_urdf(bundled_urdf_path(), "payload", gravity=gravity)

    @classmethod
    def from_example_robot_data(
        cls,
        name: str,
        payload_frame: str | None = None,
        gravity: float | Sequence[float] | np.ndarray = 9.81,
        effort_limit: float | Sequence[float] | np.ndarray | None = None,
        *,
        unlock: Sequence[str] = (),
        **kwargs: object,
    ) -> Arm:
        """An arm of example-robot-data by name (e.g. ``"ur5"``; payload at ``tool0``):
        :func:`robot.loaders.load_example_robot_data`."""
        from .loaders import load_example_robot_data

        return load_example_robot_data(
            cls, name, payload_frame, gravity, effort_limit, unlock=unlock, **kwargs
        )

    # ------------------------------------------------------------------ properties
    @property
    def provenance(self) -> Provenance:
        """Where the arm came from (:class:`robot.provenance.Provenance`)."""
        return Provenance(
            self._source, self.urdf_xml, tuple(self.package_dirs), self._label,
            dict(self._locked), tuple(sorted(self._unbounded)), self._warnings, self._tip,
            self._xacro_args, self._actuators,
        )  # fmt: skip

    @property
    def _data(self) -> pin.Data:
        """This thread's Pinocchio ``Data`` (one per thread: an arm can be shared by threads,
        each call working in its own)."""
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = self._model.createData()
        return data

    @property
    def _loaded(self) -> LoadedModel:
        """This thread's model with a payload (:class:`robot.loaded.LoadedModel`)."""
        loaded = getattr(self._local, "loaded", None)
        if loaded is None:
            loaded = self._local.loaded = LoadedModel(
                self._model, self._data, self._joint_id, self._placement, self._payload
            )
        return loaded

    @property
    def warnings(self) -> tuple[str, ...]:
        """What loading repaired or let through in the URDF, one line each (empty if nothing):
        a massless link's inertia dropped, an inertia tensor balanced or within the slack."""
        return self._warnings

    @property
    def model(self) -> pin.Model:
        """The Pinocchio model without payload (a live object: copy it before changing it)."""
        return self._model

    @property
    def name(self) -> str:
        """The arm's name as the user gave it (``label``), else the URDF's robot name."""
        return self._label

    @property
    def nv(self) -> int:
        """Number of joint velocities (= joints: every joint has one coordinate)."""
        return int(self._model.nv)

    @property
    def source(self) -> str:
        """Where the model came from (the URDF path)."""
        return self._source

    @property
    def origin(self) -> str:
        """The source in words: the file, and a xacro file's arguments as expanded."""
        if self._xacro_args is None:
            return self._source
        args = " ".join(f"{k}:={v}" for k, v in self._xacro_args.items())
        return f"{self._source}, xacro {args or 'without arguments'}"

    @property
    def nq(self) -> int:
        """Number of joint coordinates (= :attr:`nv`)."""
        return int(self._model.nq)

    @property
    def gravity(self) -> float:
        """Magnitude of gravity, m/s^2."""
        return self._gravity

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity in the base frame, m/s^2 (``(0, 0, -g)`` for a floor-mounted arm); a copy."""
        return self._gravity_vector.copy()

    @property
    def mount(self) -> object:
        """The mounting as given (None: floor)."""
        return self._mount

    @property
    def locked(self) -> dict[str, float]:
        """Joints held fixed, with their positions (rad or m)."""
        return dict(self._locked)

    @property
    def unbounded_joints(self) -> list[str]:
        """Joints without position limits (the URDF's continuous joints)."""
        return [n for n in self.joint_names if n in self._unbounded]

    @property
    def joint_names(self) -> list[str]:
        return [self._model.names[j] for j in range(1, self._model.njoints)]

    @property
    def joint_units(self) -> list[str]:
        """The unit of each joint's position: 'rad' (revolute) or 'm' (prismatic)."""
        return [_unit(self._model.joints[j]) for j in range(1, self._model.njoints)]

    @property
    def effort_units(self) -> list[str]:
        """The unit of each joint's effort: 'N m' (revolute) or 'N' (prismatic)."""
        return ["N" if u == "m" else "N m" for u in self.joint_units]

    @property
    def frame_names(self) -> list[str]:
        return [f.name for f in self._model.frames]

    @property
    def effort_limit(self) -> np.ndarray:
        """Motor capacity U_i per joint, N m (N for prismatic joints); a copy."""
        return self._effort_limit.copy()

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint positions, rad or m; ±inf where a joint has none (a continuous
        joint, or a URDF limit of lower = upper = 0, i.e. none given)."""
        return self._lower.copy(), self._upper.copy()

    @property
    def velocity_limits(self) -> np.ndarray:
        """Largest |q̇_i|, rad/s or m/s; inf where the URDF gives none (or 0)."""
        return self._vmax.copy()

    def describe_limits(self) -> str:
        """The joint limits in one line, saying which joints have none."""
        free_q = [n for n, lo in zip(self.joint_names, self._lower, strict=True) if lo == -np.inf]
        free_v = [n for n, v in zip(self.joint_names, self._vmax, strict=True) if v == np.inf]
        parts = []
        if free_q:
            parts.append(f"no position limit: {', '.join(free_q)}")
        if free_v:
            parts.append(f"no velocity limit: {', '.join(free_v)}")
        return "joint limits from the URDF" + (f" ({'; '.join(parts)})" if parts else "")

    @property
    def payload(self) -> Payload:
        """The payload's shape (:class:`robot.payloads.Payload`); masses are of this shape."""
        return self._payload

    @property
    def payload_frame(self) -> str:
        """The frame whose origin carries the payload."""
        return self._payload_frame

    @property
    def payload_frame_id(self) -> int:
        """Index of the payload frame in :attr:`model`'s frames."""
        return int(self._frame_id)

    @property
    def payload_joint_id(self) -> int:
        """Index of the joint that carries the payload frame."""
        return self._joint_id

    def require_effort_limit(self) -> np.ndarray:
        """The motor capacity, or :class:`ModelError` if a joint has none (limit <= 0)."""
        bad = [n for n, u in zip(self.joint_names, self._effort_limit, strict=True) if u <= 0]
        if bad:
            raise ModelError(
                f"no motor capacity for joint(s) {', '.join(bad)} "
                f"(effort limit {self._effort_limit.tolist()} "
                f"{'/'.join(sorted(set(self.effort_units)))} in {self._source}"
                f"{': no actuator drives it' if self._actuators is not None else ''}); "
                "pass effort_limit=... (--effort-limit)"
            )
        return self.effort_limit

    def motor_limits(self) -> MotorLimits:
        """The constant motor capacity |τ_i| <= U_i as :class:`~robot.motors.MotorLimits`
        (made once per arm, its arrays read-only: every simulation asks for it)."""
        if self._motor is None:
            motor = MotorLimits.constant(self.require_effort_limit())
            motor.stall.setflags(write=False)
            motor.slope.setflags(write=False)
            self._motor = motor
        return self._motor

    @property
    def drives(self) -> Drives:
        """The joints' drives (:class:`robot.drives.Drives`): friction, rotor inertia and the
        continuous torque; by default what the model file carries (zero without data)."""
        return self._drives

    def with_joints_held(self, q: object, held: Sequence[bool]) -> Arm:
        """This arm with the joints where ``held`` is true locked at their value in ``q``
        (Pinocchio's ``buildReducedModel``): the others' model, drives and limits as they
        were, the payload frame too where it still moves (else the reduced model's tip, and
        no payload shape); a calibration that moves some joints (:mod:`adaptive.gains`)."""
        config = self.check_q(q, "q")
        mask = np.asarray(held, dtype=bool)
        if mask.shape != (self.nv,):
            raise DimensionError(f"held must be {self.nv} booleans, got shape {mask.shape}")
        if not mask.any():
            return self
        if mask.all():
            raise ModelError("holding every joint leaves no motion")
        ids = [self._model.getJointId(name) for name, h in zip(self.joint_names, mask,
                                                                   strict=True) if h]  # fmt: skip
        reduced = pin.buildReducedModel(self._model, ids, config)
        keep = ~mask
        d = self._drives
        drives = Drives(d.viscous[keep], d.coulomb[keep], d.armature[keep], d.continuous[keep],
                        d.width[keep], None if d.sources is None else
                        {f: tuple(np.asarray(v)[keep]) for f, v in d.sources.items()})  # fmt: skip
        frame = reduced.frames[reduced.getFrameId(self._payload_frame)]
        moves = frame.parentJoint != 0
        copy = Arm(reduced, self._payload_frame if moves else None,
                   gravity=self._gravity_vector, effort_limit=self._effort_limit[keep],
                   payload=self._payload if moves else None, provenance=self.provenance,
                   drives=drives)  # fmt: skip
        copy._mount = self._mount
        return copy

    def with_drives(self, drives: Drives) -> Arm:
        """A copy of this arm with other drives (its rotor inertia set as the model's
        armature, so every dynamics call includes it)."""
        return self._copy(drives=drives)

    def with_effort_limit(self, effort_limit: float | Sequence[float] | np.ndarray) -> Arm:
        """A copy of this arm with another motor capacity (N m)."""
        return self._copy(effort_limit=effort_limit)

    def with_payload(self, payload: Payload) -> Arm:
        """A copy of this arm whose payload has the shape ``payload`` (its fixed tool kept)."""
        return self._copy(payload=payload)

    def with_tool(
        self,
        mass: float,
        com: Sequence[float],
        inertia: np.ndarray,
        payload: Payload | None = None,
        label: str = "tool",
    ) -> Arm:
        """A copy of this arm with a fixed body (a gripper, an adapter: ``mass`` kg, ``com``
        m and ``inertia`` (3, 3) kg m² about it, in the payload frame) added to the payload
        frame's link, so that it is part of the arm's own dynamics; ``payload`` the shape
        whose mass the capacity methods search (default this arm's)."""
        body = _tool_body(mass, com, inertia)
        model = self._model.copy()
        frame = model.frames[self._frame_id]
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(
            body
        )
        copy = self._copy(model=model, payload=self._payload if payload is None else payload)
        copy.tool = (label, body)
        return copy

    def _copy(self, **change: object) -> Arm:
        """This arm rebuilt with ``change`` (model, effort_limit, payload, drives), its
        gravity, provenance, mount and tool kept: the one constructor call of the with_*."""
        kept = {"model": self._model, "effort_limit": self._effort_limit,
                "payload": self._payload, "drives": self._drives}  # fmt: skip
        kept |= change
        copy = Arm(
            kept["model"],  # type: ignore[arg-type]
            self._payload_frame,
            gravity=self._gravity_vector,
            effort_limit=kept["effort_limit"],  # type: ignore[arg-type]
            payload=kept["payload"],  # type: ignore[arg-type]
            provenance=self.provenance,
            drives=kept["drives"],  # type: ignore[arg-type]
        )
        copy._mount = self._mount  # the gravity vector carries it; kept to describe the arm
        copy.tool = self.tool
        return copy

    tool: tuple[str, pin.Inertia] | None = None
    """The fixed body :meth:`with_tool` added (its label and inertia in the payload frame)."""

    def __getstate__(self) -> dict:
        """Pickled without its per-thread Pinocchio data (made again where it is loaded)."""
        state = self.__dict__.copy()
        state.pop("_local", None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    def __repr__(self) -> str:
        return (
            f"Arm({self.name!r}, nv={self.nv}, payload_frame={self._payload_frame!r}, "
            f"gravity={np.round(self._gravity_vector, 6).tolist()}, "
            f"effort_limit={self._effort_limit.tolist()})"
        )

    # ------------------------------------------------------------------ checks
    def check_q(self, q: object, name: str = "q") -> np.ndarray:
        """``q`` as a float array of length nq, else :class:`DimensionError`."""
        return _checks.vector(name, q, self.nq, lambda: f"nq of {self.name}: {self._listed()}")

    def check_v(self, v: object, name: str = "v") -> np.ndarray:
        """``v`` as a float array of length nv, else :class:`DimensionError`."""
        return _checks.vector(name, v, self.nv, lambda: f"nv of {self.name}: {self._listed()}")

    def _listed(self) -> str:
        return ", ".join(self.joint_names)

    def _with_payload(self, payload: object) -> tuple[pin.Model, pin.Data]:
        """(model, data) carrying this call's payload (:class:`robot.loaded.LoadedModel`)."""
        return self._loaded.at(_checks.payload_mass(payload))

    def model_with_payload(self, payload: float) -> pin.Model:
        """A new Pinocchio model with the payload mass (kg) added at the payload frame."""
        return self._loaded.copy_with(_checks.payload_mass(payload))

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: object, payload: float = 0.0) -> np.ndarray:
        """Joint-space inertia matrix M(q) (eq 10), full and symmetric, kg m^2."""
        q = self.check_q(q)
        model, data = self._with_payload(payload)
        upper = pin.crba(model, data, q)
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis(self, q: object, v: object, payload: float = 0.0) -> np.ndarray:
        """Centrifugal and Coriolis torque vector C(q, v) (eq 11), N m."""
        q, v = self.check_q(q), self.check_v(v)
        model, data = self._with_payload(payload)
        nle = pin.nonLinearEffects(model, data, q, v).copy()
        return nle - pin.computeGeneralizedGravity(model, data, q)

    def gravity_torque(self, q: object, payload: float = 0.0) -> np.ndarray:
        """Gravity torque G(q) (eq 12), N m."""
        q = self.check_q(q)
        model, data = self._with_payload(payload)
        return pin.computeGeneralizedGravity(model, data, q).copy()

    def inverse_dynamics(self, q: object, v: object, a: object, payload: float = 0.0) -> np.ndarray:
        """tau = M(q) a + C(q, v) + G(q) with the payload (eq 1), N m (RNEA)."""
        q, v, a = self.check_q(q), self.check_v(v), self.check_v(a, "a")
        model, data = self._with_payload(payload)
        return pin.rnea(model, data, q, v, a).copy()

    def forward_dynamics(
        self, q: object, v: object, tau: object, payload: float = 0.0
    ) -> np.ndarray:
        """Joint accelerations a = M^-1 (tau - C - G) with the payload, rad/s^2 (ABA)."""
        q, v, tau = self.check_q(q), self.check_v(v), self.check_v(tau, "tau")
        model, data = self._with_payload(payload)
        return pin.aba(model, data, q, v, tau).copy()

    def inverse_dynamics_derivatives(
        self, q: object, v: object, a: object, payload: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(∂τ/∂q, ∂τ/∂v, ∂τ/∂a = M) of RNEA with the payload, Pinocchio's analytical
        derivatives (``computeRNEADerivatives``); each (nv, nv)."""
        q, v, a = self.check_q(q), self.check_v(v), self.check_v(a, "a")
        model, data = self._with_payload(payload)
        dq, dv, M = pin.computeRNEADerivatives(model, data, q, v, a)
        M = np.triu(M) + np.triu(M, 1).T
        return dq.copy(), dv.copy(), M

    # ------------------------------------------------------------------ payload parametrisation
    def payload_regressor(self, q: object, v: object, a: object) -> np.ndarray:
        """Phi(q, v, a), shape (nv,): the torque per kg of payload (eqs 16-17), N m/kg.

        Pinocchio's joint torque regressor reduced with the unit point mass at the payload
        frame.
        """
        q, v, a = self.check_q(q), self.check_v(v), self.check_v(a, "a")
        full = pin.computeJointTorqueRegressor(self._model, self._data, q, v, a)
        return reduce_regressor(full, self.nv, self._joint_id, self._unit_params)

    def payload_parameter_regressor(self, q: object, v: object, a: object) -> np.ndarray:
        """Y_P(q, v, a), shape (nv, 10): the torque per inertial parameter of the payload,
        π = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) in the payload frame
        (about its origin), so τ = κ + Y_P π for any rigid payload. Pinocchio's joint torque
        regressor for the payload's joint, moved from the joint's frame to the payload's."""
        q, v, a = self.check_q(q), self.check_v(v), self.check_v(a, "a")
        full = pin.computeJointTorqueRegressor(self._model, self._data, q, v, a)
        y = np.asarray(full).reshape(self.nv, -1)
        start = 10 * (self._joint_id - 1)
        return y[:, start : start + 10] @ self._to_joint

    def _samples(self, q: object, v: object, a: object) -> tuple[np.ndarray, ...]:
        """(N, nv) arrays of positions, velocities and accelerations, checked once."""
        arrays = []
        for name, x in (("q", q), ("v", v), ("a", a)):
            arr = np.asarray(x, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != self.nv or not np.all(np.isfinite(arr)):
                raise DimensionError(f"{name} must be finite samples of shape (N, {self.nv})")
            arrays.append(arr)
        if not arrays[0].shape == arrays[1].shape == arrays[2].shape:
            raise DimensionError("q, v and a must have the same number of samples")
        return tuple(arrays)

    def torques(self, q: object, v: object, a: object, payload: float = 0.0) -> np.ndarray:
        """RNEA at N samples (q, v, a of shape (N, nv)) with the payload: (N, nv) N m. The
        samples are checked once, not at every one (the form for long trajectories)."""
        qs, vs, accs = self._samples(q, v, a)
        model, data = self._with_payload(payload)
        rnea = pin.rnea
        return np.array([rnea(model, data, *x) for x in zip(qs, vs, accs, strict=True)]).reshape(
            qs.shape
        )

    def motor_torques(self, q: object, v: object, a: object, payload: float = 0.0) -> np.ndarray:
        """The motors' torque at N samples, (N, nv) N m: RNEA with the payload (the rotor
        inertia included) plus the joints' friction b q̇ + f_c tanh(q̇ / v_s)
        (:attr:`drives`). Equal to :meth:`torques` for frictionless drives."""
        tau = self.torques(q, v, a, payload)
        return self.plus_friction(tau, np.asarray(v, dtype=float).reshape(tau.shape))

    def plus_friction(self, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``tau`` (the rigid-body torque, (..., nv) N m) plus the joints' friction at the
        velocities ``v`` of the same shape (:attr:`drives`): the motors' torque; ``tau``
        itself for frictionless drives."""
        if np.shape(tau) != np.shape(v) or np.shape(tau)[-1:] != (self.nv,):
            raise DimensionError(
                f"tau and v must have the same shape (..., {self.nv}), got {np.shape(tau)} and "
                f"{np.shape(v)}"
            )
        return tau + self._drives.friction(v) if self._drives.has_friction else tau

    def motor_torque(self, q: object, v: object, a: object, payload: float = 0.0) -> np.ndarray:
        """:meth:`motor_torques` at one state (q, v, a of length nv), N m."""
        tau = self.inverse_dynamics(q, v, a, payload)
        return self.plus_friction(tau, self.check_v(v)) if self._drives.has_friction else tau

    def torque_derivatives(
        self, q: object, v: object, a: object, payload: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(∂τ/∂q, ∂τ/∂v, M) at N samples, each (N, nv, nv) (see
        :meth:`inverse_dynamics_derivatives`), the samples checked once."""
        qs, vs, accs = self._samples(q, v, a)
        model, data = self._with_payload(payload)
        n = self.nv
        out = np.empty((3, qs.shape[0], n, n))
        for k, x in enumerate(zip(qs, vs, accs, strict=True)):
            out[0, k], out[1, k], out[2, k] = pin.computeRNEADerivatives(model, data, *x)
        upper = np.triu(out[2])  # Pinocchio fills M's upper triangle: mirror it, all at once
        out[2] = upper + np.swapaxes(np.triu(out[2], 1), 1, 2)
        return out[0], out[1], out[2]

    def payload_regressors(self, q: object, v: object, a: object) -> np.ndarray:
        """Φ at N samples, (N, nv) N m/kg (see :meth:`payload_regressor`), checked once."""
        qs, vs, accs = self._samples(q, v, a)
        model, data, nv, joint, unit = (
            self._model, self._data, self.nv, self._joint_id, self._unit_params
        )  # fmt: skip
        regressor = pin.computeJointTorqueRegressor
        return np.array(
            [
                reduce_regressor(regressor(model, data, *x), nv, joint, unit)
                for x in zip(qs, vs, accs, strict=True)
            ]
        ).reshape(qs.shape)

    def torque_parts(self, q: object, v: object, a: object) -> tuple[np.ndarray, np.ndarray]:
        """(τ0, Φ) at N samples, each (N, nv): the rigid-body torque without payload (the
        rotor inertia included, no friction) and the payload's per kg, so that τ(m) = τ0 + Φ m
        (RNEA is linear in the payload's mass). Two RNEA passes, without and with 1 kg: about
        half the time of :meth:`torques` and :meth:`payload_regressors` (the joint torque
        regressor per sample), equal to it to rounding (1e-14 N m on a UR5)."""
        qs, vs, accs = self._samples(q, v, a)
        rnea = pin.rnea
        (m0, d0), (m1, d1) = self._with_payload(0.0), self._with_payload(1.0)
        tau0 = np.empty(qs.shape)
        tau1 = np.empty(qs.shape)
        for k, x in enumerate(zip(qs, vs, accs, strict=True)):
            tau0[k] = rnea(m0, d0, *x)
            tau1[k] = rnea(m1, d1, *x)
        return tau0, tau1 - tau0

    def payload_parameter_regressors(self, q: object, v: object, a: object) -> np.ndarray:
        """Y_P at N samples, (N, nv, 10) (see :meth:`payload_parameter_regressor`), checked
        once: the payload's identification from a log (:mod:`payload.identify`)."""
        return self.regressor_parts(q, v, a, links=False)[0]

    def regressor_parts(self, q: object, v: object, a: object,
                        links: bool = True) -> tuple[np.ndarray, np.ndarray | None]:  # fmt: skip
        """From one joint torque regressor per sample, (Y_P (N, nv, 10), each link's share
        of the torque (N, nv, nb), or None without ``links``): Y's block of link k times its
        ten parameters, so that their sum over k is the rigid-body torque (without the
        drives), and a link's mass and inertia off by a share ε add ε times its column
        (:mod:`payload.identification.fit`'s model error)."""
        qs, vs, accs = self._samples(q, v, a)
        model, data, nv = self._model, self._data, self.nv
        regressor = pin.computeJointTorqueRegressor
        n = qs.shape[0]
        payload = np.empty((n, nv, 10))
        pis = np.stack([np.asarray(model.inertias[j].toDynamicParameters(), dtype=float)
                        for j in range(1, model.njoints)])  # fmt: skip
        shares = np.empty((n, nv, pis.shape[0])) if links else None
        full = np.empty((min(n, _CHUNK), nv, 10 * pis.shape[0]))
        for first in range(0, n, _CHUNK):  # Pinocchio per sample, numpy per chunk
            last = min(n, first + _CHUNK)
            for k in range(first, last):
                full[k - first] = np.asarray(regressor(model, data, qs[k], vs[k], accs[k])
                                             ).reshape(nv, -1)  # fmt: skip
            block = full[: last - first]
            payload[first:last] = self.payload_block(block)
            if shares is not None:
                shares[first:last] = np.einsum(
                    "snbp,bp->snb", block.reshape(last - first, nv, -1, 10), pis
                )
        return payload, shares

    def payload_block(self, full: np.ndarray) -> np.ndarray:
        """Y_P from the arm's own joint torque regressor (:meth:`parameter_regressors`'
        rows, (..., 10 nb)): the payload joint's block in the payload frame's ten
        parameters, (..., 10)."""
        full = np.asarray(full, dtype=float)
        width = 10 * (self._model.njoints - 1)
        if full.ndim < 1 or full.shape[-1] != width:
            raise DimensionError(
                f"the regressor's rows must have {width} columns (parameter_regressors' rows: "
                f"ten per body), got shape {full.shape}"
            )
        start = 10 * (self._joint_id - 1)
        return full[..., start : start + 10] @ self._to_joint

    def parameter_regressors(self, q: object, v: object, a: object) -> np.ndarray:
        """Y at N samples, (N, nv, 10 nb): Pinocchio's joint torque regressor of the arm's
        own links (nb bodies, ten parameters each, Pinocchio's order), τ = Y π without the
        drives' friction and rotor inertia; the arm's base parameters' identification
        (:mod:`payload.identification.two_motions`)."""
        qs, vs, accs = self._samples(q, v, a)
        model, data, nv = self._model, self._data, self.nv
        width = 10 * (model.njoints - 1)
        out = np.empty((qs.shape[0], nv, width))
        for k, x in enumerate(zip(qs, vs, accs, strict=True)):
            out[k] = np.asarray(pin.computeJointTorqueRegressor(model, data, *x)).reshape(nv, -1)
        return out

    def nominal_torque(self, q: object, v: object, a: object) -> np.ndarray:
        """kappa(q, v, a) = M0 a + C0 + G0 (eq 18): the torque without payload, N m."""
        return self.inverse_dynamics(q, v, a, 0.0)

    def gravity_regressor(self, q: object) -> np.ndarray:
        """Phi_g(q) = Phi(q, 0, 0) (eq 32): gravity torque per kg of payload, N m/kg."""
        z = np.zeros(self.nv)
        return self.payload_regressor(q, z, z)

    def nominal_gravity(self, q: object) -> np.ndarray:
        """G0(q): the gravity torque without payload (eq 18), N m."""
        return self.gravity_torque(q, 0.0)

    def gravity_moment_regressor(self, q: object) -> np.ndarray:
        """Φ_g4(q), shape (nv, 4): the gravity torque per (m, m c_x, m c_y, m c_z) of the
        payload (kg, kg m; c its centre of mass in the payload frame), N m per unit. Gravity
        sees only these four of a rigid payload's ten parameters."""
        return self.gravity_terms(self.check_q(q), moments=True)[0]

    def gravity_terms(self, q: object, moments: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(Φ_g(q), G0(q)) from one regressor evaluation: G(q, m_p) = G0 + Φ_g m_p (eq 32).

        The regressor Y(q, 0, 0) gives both: Φ_g from the payload's unit parameters, G0 from
        the arm's own parameters (RNEA is Y π). Used where q_d moves with time. With
        ``moments``, Φ_g is Φ_g4 (nv, 4), per (m, m c) of the payload in its frame.
        """
        q = self.check_q(q)
        z = self._zero_v
        y = np.asarray(pin.computeJointTorqueRegressor(self._model, self._data, q, z, z)).reshape(
            self.nv, -1
        )
        if moments:
            start = 10 * (self._joint_id - 1)
            return y[:, start : start + 4] @ self._moments, y @ self._params
        return reduce_regressor(y, self.nv, self._joint_id, self._unit_params), y @ self._params

    # ------------------------------------------------------------------ kinematics
    def payload_position(self, q: object) -> np.ndarray:
        """Position of the payload frame's origin in the world frame, m."""
        q = self.check_q(q)
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, self._frame_id).translation.copy()

    def payload_positions(self, qs: np.ndarray) -> np.ndarray:
        """Payload frame positions (N, 3) in m for configurations ``qs`` of shape (N, nq)."""
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != self.nq:
            raise DimensionError(f"qs must have shape (N, {self.nq}), got {qs.shape}")
        if not np.isfinite(qs).all():
            raise DimensionError("qs must be finite")
        out = np.empty((qs.shape[0], 3))
        model, data, fid = self._model, self._data, self._frame_id
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            out[k] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def payload_jacobian(self, q: object) -> np.ndarray:
        """Jacobian (3, nv) of the payload position in the world frame, m/rad."""
        q = self.check_q(q)
        jac = pin.computeFrameJacobian(
            self._model, self._data, q, self._frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return jac[:3].copy()
