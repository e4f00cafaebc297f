"""The load diagram: the capacity against the payload's centre-of-gravity offset from the
payload frame, as Universal Robots' payload chart and KUKA's load diagrams draw it.

For each offset d (m) along a direction (``axial``: the payload frame's z, ``radial``: its
x, or a vector), the payload's shape moves by d and its capacity is found:

- ``static``: the worst pose over the arm's joint ranges: the static capacity (the closed
  form of :mod:`payload.methods.static`) at ``samples`` random poses, then a local search
  (Nelder-Mead within the ranges) from the worst few; the pose is reported.
- any registered method on a task (trajectory, path, bisection, ...): that method's capacity
  of the task with the moved payload.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from robot import Arm, MotorLimits, Payload

from ..exceptions import PayloadError

DIRECTIONS = {"axial": (0.0, 0.0, 1.0), "radial": (1.0, 0.0, 0.0)}
SAMPLES = 256
REFINED = 4


@dataclass(frozen=True)
class DiagramPoint:
    """One point: ``offset`` m, the ``method``, its ``capacity`` (kg, None when there is
    none), what binds, and the pose (static: the worst pose found)."""

    offset: float
    method: str
    capacity: float | None
    binding: str
    pose: list[float] | None
    status: str

    def to_dict(self) -> dict:
        return {"offset": self.offset, "method": self.method, "capacity": self.capacity,
                "binding": self.binding, "pose": self.pose, "status": self.status}  # fmt: skip


def direction_of(text: str | Sequence[float]) -> np.ndarray:
    """The unit direction of ``axial``, ``radial`` or ``x,y,z``."""
    if isinstance(text, str):
        if text in DIRECTIONS:
            return np.array(DIRECTIONS[text])
        try:
            values = [float(x) for x in text.split(",")]
        except ValueError:
            values = []
    else:
        values = list(text)
    v = np.asarray(values, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.linalg.norm(v) > 0:
        raise PayloadError(f"direction must be axial, radial or x,y,z (not all 0), not {text!r}")
    return v / np.linalg.norm(v)


def moved(payload: Payload, offset: float, direction: np.ndarray) -> Payload:
    """The payload's shape with its centre of mass moved by ``offset`` m along ``direction``."""
    return Payload(payload.com + offset * direction, payload.gyration, payload.kind, payload.size)


def static_at(arm: Arm, motor: MotorLimits, q: np.ndarray) -> tuple[float, int]:
    """(capacity kg, the binding joint's index) of holding at rest at ``q``: the closed form
    τ = G0 + Φ_g m within the motor's bounds at rest; (0, j) where the arm alone is beyond
    joint j's, (inf, -1) where the payload loads no joint."""
    phi, g0 = arm.gravity_terms(q)
    lo, hi = motor.bounds(np.zeros(arm.nv))
    if np.any(g0 > hi) or np.any(g0 < lo):
        return 0.0, int(np.argmax((g0 > hi) | (g0 < lo)))
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(phi > 0, (hi - g0) / phi, np.where(phi < 0, (lo - g0) / phi, np.inf))
    j = int(np.argmin(room))
    return (float(room[j]), j) if np.isfinite(room[j]) else (math.inf, -1)


def _unheld(arm: Arm, motor: MotorLimits, q: np.ndarray) -> bool:
    """Whether the motors cannot hold the arm alone (no payload) at rest at ``q``."""
    g0 = arm.gravity_terms(q)[1]
    lo, hi = motor.bounds(np.zeros(arm.nv))
    return bool(np.any(g0 > hi) or np.any(g0 < lo))


def worst_pose(
    arm: Arm,
    motor: MotorLimits,
    samples: int = SAMPLES,
    seed: int = 0,
    starts: Sequence[np.ndarray] = (),
) -> tuple[float, np.ndarray, int]:
    """(the smallest static capacity over the joint ranges, its pose, the binding joint):
    ``samples`` random poses and ``starts`` (say, the worst poses of a neighbouring
    offset), then Nelder-Mead from the worst few and from the worst pose of each joint
    that binds somewhere (the worst pose of one joint's motor is often not near another's)."""
    from scipy.optimize import minimize

    from robot.checks import whole

    samples = whole("samples", samples, 1, 1_000_000, PayloadError)
    seed = whole("seed", seed, 0, 2**32 - 1, PayloadError)
    lower, upper = arm.position_limits
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(seed)
    poses = lo + (hi - lo) * rng.random((samples, arm.nv))
    if len(starts):
        poses = np.vstack([poses, np.clip(np.asarray(starts, dtype=float), lo, hi)])
    found = [static_at(arm, motor, q) for q in poses]
    values = np.array([v for v, _ in found])
    joints = np.array([j for _, j in found])
    picks = list(np.argsort(values)[:REFINED])
    for j in set(joints.tolist()) - {-1}:
        mine = np.flatnonzero(joints == j)
        picks.append(int(mine[np.argmin(values[mine])]))
    best_q, best = poses[int(np.argmin(values))], float(values.min())

    def objective(x: np.ndarray) -> float:
        return static_at(arm, motor, np.clip(x, lo, hi))[0]

    for k in dict.fromkeys(int(i) for i in picks):
        if not math.isfinite(values[k]):  # no joint bears the load there (no gravity on it)
            continue
        options = {"maxfev": 400 * arm.nv, "xatol": 1e-6, "fatol": 1e-9}
        result = minimize(objective, poses[k], method="Nelder-Mead", options=options)
        if result.fun < best:
            best, best_q = float(result.fun), np.clip(result.x, lo, hi)
    return best, best_q, static_at(arm, motor, best_q)[1]


def load_diagram(
    arm: Arm,
    motor: MotorLimits,
    offsets: Sequence[float],
    direction: np.ndarray,
    methods: Sequence[str] = ("static",),
    dynamic: Callable[[Arm, str], object] | None = None,
    samples: int = SAMPLES,
    progress: Callable[[str], None] | None = None,
) -> list[DiagramPoint]:
    """The diagram's points, offset by offset. ``dynamic(arm, method)`` gives a task
    method's :class:`~payload.problem.capacity.Capacity` for an arm (the CLI builds it from the
    setup); ``static`` needs none."""
    offsets = [float(d) for d in offsets]
    if not offsets or any(not math.isfinite(d) or abs(d) > 10.0 for d in offsets):
        raise PayloadError(f"offsets must be finite numbers of m within ±10, not {offsets!r}")
    points: list[DiagramPoint] = []
    worst: list[np.ndarray] = []  # every offset's worst pose: starts for the others
    for d in offsets:
        shaped = arm.with_payload(moved(arm.payload, d, direction))
        for method in methods:
            if progress is not None:
                progress(f"offset {1000 * d:g} mm, {method}")
            if method == "static":
                value, pose, j = worst_pose(shaped, motor, samples, starts=worst)
                worst.append(pose)
                finite = math.isfinite(value)
                binding = f"{arm.joint_names[j]} at rest (worst pose)" if j >= 0 else "none"
                status = "found" if finite else "unbounded"
                capacity = value if finite else None
                if _unheld(shaped, motor, pose):  # the arm alone is beyond a motor there
                    status, capacity = "infeasible_at_zero", None
                    binding = (
                        f"{arm.joint_names[j]} cannot hold the arm itself at rest at the worst pose"
                    )
                points.append(DiagramPoint(d, method, capacity, binding, pose.tolist(), status))
                continue
            if dynamic is None:
                raise PayloadError(f"method {method!r} needs a task (q0, qf, duration)")
            answer = dynamic(shaped, method)
            points.append(DiagramPoint(
                d, method, answer.capacity, answer.binding.short(), None, answer.status.value,
            ))  # fmt: skip
    return points


@dataclass(frozen=True)
class PlanePoint:
    """One cell of the plane diagram: the COG at ``lxy`` m along the payload frame's x (its
    radial offset) and ``lz`` m along its z (axial), and that point's answer."""

    lxy: float
    lz: float
    point: DiagramPoint

    def to_dict(self) -> dict:
        return {"lxy": self.lxy, "lz": self.lz, **self.point.to_dict()}


def plane_diagram(
    arm: Arm,
    motor: MotorLimits,
    offsets: Sequence[float],
    methods: Sequence[str] = ("static",),
    dynamic: Callable[[Arm, str], object] | None = None,
    samples: int = SAMPLES,
    progress: Callable[[str], None] | None = None,
) -> list[PlanePoint]:
    """The load diagram as KUKA draws it: the capacity over the plane of the COG's radial
    offset L_xy (the payload frame's x) and axial offset L_z (its z), both over ``offsets``
    (m); each cell is :func:`load_diagram`'s point for the COG at (L_xy, 0, L_z)."""
    offsets = [float(d) for d in offsets]
    cells = []
    for lz in offsets:
        for lxy in offsets:
            vector = np.array([lxy, 0.0, lz])
            norm = float(np.linalg.norm(vector))
            direction = vector / norm if norm > 0 else np.array(DIRECTIONS["axial"])
            if progress is not None:
                progress(f"L_xy {1000 * lxy:g} mm, L_z {1000 * lz:g} mm")
            found = load_diagram(arm, motor, [norm], direction, methods, dynamic, samples)
            cells += [PlanePoint(lxy, lz, p) for p in found]
    return cells


__all__ = [
    "DiagramPoint", "PlanePoint", "direction_of", "load_diagram", "moved", "plane_diagram",
    "static_at", "worst_pose",
]  # fmt: skip
