"""Cycles as integrators write them: waypoints, joint and straight-line segments, dwells, and
where the payload is carried (``--cycle FILE.toml``; API: :func:`read_cycle`, :class:`Cycle`).

The file::

    [[waypoint]]
    name = "home"
    q = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]   # rad; or xyz = [...] (m) and rpy = [...] (rad)
    [[segment]]
    from = "home"          # default: the previous segment's end
    to = "above_pick"
    kind = "joint"         # or "linear"
    via = ["mid"]          # optional, a joint segment: waypoints passed without stopping
    duration = 1.2         # s, or "fastest": the shortest carrying --payload M kg
    carry = true           # the payload is held on this segment (default false)
    dwell = 0.3            # s at rest at its end (default 0)

A Cartesian waypoint (``xyz``, with ``rpy`` the payload frame's orientation, else the
orientation the IK reaches) is solved by the toolkit's IK (:func:`robot.ik.inverse_kinematics`)
from the previous waypoint. A ``joint`` segment is the quintic from one waypoint to the next
(today's task); a ``linear`` one keeps the payload frame on the straight line between them,
its orientation by slerp, the path parameter a quintic in time, the joints from the IK at
every sample seeded with the sample before (refused, naming the point, where the IK fails
or the joints jump: the line leaves the workspace or crosses a singularity). A joint
segment with ``via`` passes through those waypoints without stopping: a cubic spline in
joint space through them (knots by chord length, C²) timed by the quintic's s(t), at rest
only at its ends, sampled like a line.

A segment's duration ``"fastest"`` is the shortest that carries the payload of
``--payload M`` (the trajectory method's, exact; empty where the segment does not carry):
``max-payload --cycle F --payload M`` gives the cycle time with those segments at their
shortest and the others at the file's durations (each checked to carry M), ``--fastest``
every segment at its shortest. A cycle with a ``"fastest"`` segment has no capacity of its
own (its duration depends on the payload): the capacity question refuses it.

The capacity of a cycle is the smallest over its carrying segments, the binding segment
named; each segment's capacity is a method's for that segment alone (trajectory exactly,
path with the segment's geometric path and its time-optimal timing, static as holding at its
ends). The closed loop runs the whole cycle in one go, the estimate carried from segment
to segment (``--method bisection``: :mod:`payload.methods.cycle_loop`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from adaptive import native, quintic
from robot import Arm

from ..exceptions import PayloadError
from ..problem.default_task import middle

MAX_FILE_BYTES = 1_000_000
MAX_WAYPOINTS = 1000
MAX_SEGMENTS = 1000
MAX_DURATION = 3600.0
"""s: the longest segment accepted."""
JUMP = 0.2
"""rad: the largest joint step between two samples of a linear segment (a larger one is
the IK switching branches: a singularity, or the line leaving the workspace)."""
SAMPLE = 1e-3
"""s: a linear segment's sampling."""
MAX_CYCLE_TIME = 600.0
"""s: the longest cycle accepted (its segments' durations and dwells; a shift repeats it)."""
MAX_LINE_SAMPLES = 60_000
"""The most samples a cycle's linear and via segments may take together (60 s of them at
:data:`SAMPLE`; a line's IK takes about 0.5 ms a sample on a UR5: half a minute at most)."""
NOMINAL = 1.0
"""s: the duration a ``"fastest"`` linear segment's samples are made over (then scaled)."""
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}\Z")


class CycleError(PayloadError):
    """A cycle file that cannot be used, naming the waypoint, the segment or the key."""


@dataclass(frozen=True, eq=False)
class Segment:
    """One move of the cycle: from waypoint ``start`` to ``end`` in ``duration`` s,
    ``kind`` ``joint`` or ``linear``; ``carry``: the payload is held; ``dwell`` s at rest at
    its end. ``t``, ``q``, ``v``, ``a``: its samples (a linear segment's from the IK)."""

    index: int
    start: str
    end: str
    kind: str
    duration: float
    carry: bool
    dwell: float
    q0: np.ndarray
    qf: np.ndarray
    samples: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, repr=False
    )
    fastest: bool = False
    """The file's duration is ``"fastest"``: ``duration`` is then the nominal one the line's
    samples are made over (:data:`NOMINAL`), scaled in time to the shortest."""
    via: tuple[str, ...] = ()
    """The waypoints a ``via`` segment passes through without stopping, in order."""
    points: tuple[np.ndarray, ...] = field(default=(), repr=False)
    """Their joint positions."""

    @property
    def name(self) -> str:
        what = f"via {', '.join(self.via)}" if self.via else self.kind
        return f"{self.index + 1}: {self.start} -> {self.end} ({what})"


@dataclass(frozen=True, eq=False)
class Cycle:
    """The waypoints (name: q) and the segments, in order; ``source`` the file."""

    waypoints: dict[str, np.ndarray]
    segments: tuple[Segment, ...]
    source: str = ""

    def __repr__(self) -> str:  # its shape, not every waypoint's joints
        period = "fastest" if self.fastest else f"{self.period:g} s"
        return (
            f"Cycle({len(self.waypoints)} waypoints, {len(self.segments)} segments "
            f"({sum(s.carry for s in self.segments)} carrying), period {period}, "
            f"source={self.source!r})"
        )

    @property
    def period(self) -> float:
        """s: one cycle's duration, moves and dwells (NaN while a segment's is
        ``"fastest"``: it depends on the payload)."""
        if self.fastest:
            return math.nan
        return float(sum(s.duration + s.dwell for s in self.segments))

    @property
    def fastest(self) -> tuple[Segment, ...]:
        """The segments whose duration is ``"fastest"``."""
        return tuple(s for s in self.segments if s.fastest)


def _where(i: int, what: str) -> str:
    return f"{what} {i + 1}"


def _vector(value: object, n: int, where: str, key: str, path: str) -> np.ndarray:
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        why = f"cycle {path}: {where}'s {key} must be {n} numbers, got {value!r}"
        raise CycleError(why) from None
    if out.shape != (n,) or not np.all(np.isfinite(out)) or np.any(np.abs(out) > 100.0):
        raise CycleError(
            f"cycle {path}: {where}'s {key} must be {n} finite numbers (|x| <= 100), got {value!r}"
        )
    return out


def _number(value: object, where: str, key: str, path: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and low <= value <= high):  # fmt: skip
        raise CycleError(
            f"cycle {path}: {where}'s {key} must be a number in [{low:g}, {high:g}], got {value!r}"
        )
    return float(value)


def read_cycle(path: str | Path, arm: Arm, collisions: object = True) -> Cycle:
    """The cycle in the TOML file ``path`` for ``arm`` (module), checked (its self-collision
    too: :func:`cycle_from_data`'s ``collisions``); linear segments sampled through the IK."""
    from robot.files import read_toml_bounded

    return cycle_from_data(read_toml_bounded(path, MAX_FILE_BYTES, "cycle", CycleError), arm,
                           str(path), collisions)  # fmt: skip


def cycle_from_text(text: str, arm: Arm, source: str, collisions: object = True) -> Cycle:
    """The cycle of a file's TOML ``text`` (a map sends the text, not the file), checked as
    :func:`read_cycle` checks it; ``source`` names it in the errors."""
    from robot.files import parse_toml

    if len(text.encode()) > MAX_FILE_BYTES:
        raise CycleError(f"cycle {source}: more than the {MAX_FILE_BYTES} bytes accepted")
    return cycle_from_data(parse_toml(text, source, "cycle", CycleError), arm, source,
                           collisions)  # fmt: skip


def cycle_from_data(data: dict, arm: Arm, source: str, collisions: object = True) -> Cycle:
    """The cycle of a parsed cycle file (:func:`read_cycle`), its motion checked for the
    arm's self-collision (``collisions``: True, the arm's check where it has one; an SRDF's
    path, its pairs; False, none: :func:`check_collisions`)."""
    if not isinstance(arm, Arm):
        raise CycleError(f"arm must be a robot.Arm, got {type(arm).__name__}")
    cycle = _parsed(data, arm, source)
    if collisions is not False:
        check_collisions(cycle, arm, None if collisions is True else collisions)
    return cycle


def check_collisions(cycle: Cycle, arm: Arm, srdf: object = None) -> str:
    """Refuse, naming the links and where, a cycle whose motion brings two of the arm's
    checked collision geometries together (:mod:`robot.collision`; joint segments sampled
    along their quintic, linear ones at their IK samples, no checked samples more than
    :data:`robot.collision.STEP` apart); what was checked, in words."""
    from robot.collision import STEP, self_collision, thinned

    check, how = self_collision(arm, srdf)
    if check is None:
        return how
    for seg in cycle.segments:
        if seg.kind == "joint":
            travel = float(np.abs(seg.qf - seg.q0).max())
            # the quintic moves a joint at most 1.875 travel / T: samples half a STEP apart
            t = np.linspace(0.0, seg.duration, max(2, math.ceil(1.875 * travel / (STEP / 2)) + 1))
            q = quintic(seg.q0, seg.qf, seg.duration).sample(t)[0]
        else:
            t, q = seg.samples[0], seg.samples[1]  # type: ignore[index]
        keep = thinned(q)
        contact = check.first(q[keep])
        if contact is not None:
            k = int(keep[contact.index])
            when = "" if seg.fastest else f" at t = {t[k]:.3f} s of it"
            raise CycleError(
                f"cycle {cycle.source}: segment {seg.name} collides with itself{when}: "
                f"{contact.first} touches {contact.second} (q = "
                f"{np.array2string(q[k], precision=3, separator=', ')}); --no-collision-check "
                "skips the check, --collision-pairs FILE.srdf allows pairs"
            )
    return f"checked for self-collision: {how}"


def _parsed(data: dict, arm: Arm, source: str) -> Cycle:
    """The cycle of a parsed cycle file, before the collision check."""
    unknown = set(data) - {"waypoint", "segment"}
    if unknown:
        raise CycleError(f"cycle {source}: unknown table {sorted(unknown)[0]!r} (the tables: "
                         "[[waypoint]], [[segment]])")  # fmt: skip
    waypoints_raw, segments_raw = data.get("waypoint", []), data.get("segment", [])
    if not isinstance(waypoints_raw, list) or not isinstance(segments_raw, list):
        raise CycleError(f"cycle {source}: waypoint and segment are arrays of tables "
                         "([[waypoint]], [[segment]])")  # fmt: skip
    if len(waypoints_raw) > MAX_WAYPOINTS or len(segments_raw) > MAX_SEGMENTS:
        raise CycleError(f"cycle {source}: more than {MAX_WAYPOINTS} waypoints or "
                         f"{MAX_SEGMENTS} segments")  # fmt: skip
    if not waypoints_raw:
        raise CycleError(f"cycle {source}: needs at least one [[waypoint]] and one [[segment]]")
    waypoints = _waypoints(waypoints_raw, arm, source)
    if not segments_raw:
        raise CycleError(f"cycle {source}: needs at least one [[segment]]")
    segments = []
    previous = None
    for i, raw in enumerate(segments_raw):
        where = _where(i, "segment")
        if not isinstance(raw, dict):
            raise CycleError(f"cycle {source}: {where} is not a table")
        extra = set(raw) - {"from", "to", "kind", "duration", "carry", "dwell", "via"}
        if extra:
            raise CycleError(f"cycle {source}: {where} has an unknown key {sorted(extra)[0]!r} "
                             "(keys: from, to, kind, via, duration, carry, dwell)")  # fmt: skip
        start = raw.get("from", previous)
        end = raw.get("to")
        for key, name in (("from", start), ("to", end)):
            if name is None:
                raise CycleError(f"cycle {source}: {where} needs {key!r} (a waypoint's name)")
            if name not in waypoints:
                raise CycleError(f"cycle {source}: {where}'s {key} {name!r} is no waypoint "
                                 f"(waypoints: {', '.join(waypoints)})")  # fmt: skip
        kind = raw.get("kind", "joint")
        if kind not in ("joint", "linear"):
            raise CycleError(f"cycle {source}: {where}'s kind must be 'joint' or 'linear', "
                             f"got {kind!r}")  # fmt: skip
        if "duration" not in raw:
            raise CycleError(f'cycle {source}: {where} needs a duration (s, or "fastest")')
        fastest = raw["duration"] == "fastest"
        if isinstance(raw["duration"], str) and not fastest:
            raise CycleError(f"cycle {source}: {where}'s duration must be a number of s or "
                             f"\"fastest\", got {raw['duration']!r}")  # fmt: skip
        duration = NOMINAL if fastest else _number(raw["duration"], where, "duration", source,
                                                   1e-3, MAX_DURATION)  # fmt: skip
        carry = raw.get("carry", False)
        if not isinstance(carry, bool):
            raise CycleError(f"cycle {source}: {where}'s carry must be true or false, got "
                             f"{carry!r}")  # fmt: skip
        dwell = _number(raw.get("dwell", 0.0), where, "dwell", source, 0.0, MAX_DURATION)
        if start == end:
            raise CycleError(f"cycle {source}: {where} goes from {start!r} to itself (a rest "
                             "is a dwell)")  # fmt: skip
        via = _via_names(raw, waypoints, kind, (start, end), f"cycle {source}: {where}")
        segments.append(Segment(i, start, end, "via" if via else kind, duration, carry, dwell,
                                waypoints[start], waypoints[end], fastest=fastest, via=via,
                                points=tuple(waypoints[w] for w in via)))  # fmt: skip
        previous = end
    if not any(s.carry for s in segments):
        raise CycleError(f"cycle {source}: no segment carries the payload (carry = true)")
    _bounded(segments, source)
    made = {"linear": lambda s: _linear(arm, s, source), "via": _via}
    return Cycle(waypoints, tuple(made[s.kind](s) if s.kind in made else s for s in segments),
                 source)  # fmt: skip


MAX_VIA = 100
"""The most waypoints one segment passes through."""


def _via_names(raw: dict, waypoints: dict, kind: str, ends: tuple[str, str],
               where: str) -> tuple[str, ...]:  # fmt: skip
    """A segment's ``via`` waypoints, checked: names of waypoints, none twice in a row
    with its neighbours (a chord of length zero), on a joint segment only."""
    if "via" not in raw:
        return ()
    names = raw["via"]
    if (
        not isinstance(names, list)
        or not names
        or len(names) > MAX_VIA
        or not all(isinstance(n, str) for n in names)
    ):
        raise CycleError(f"{where}'s via must be a list of 1 to {MAX_VIA} waypoint names, got "
                         f"{str(names)[:80]}")  # fmt: skip
    if kind != "joint":
        raise CycleError(f"{where}: via is for a joint segment (a linear one is a straight "
                         "line between its two waypoints)")  # fmt: skip
    for name in names:
        if name not in waypoints:
            raise CycleError(f"{where}'s via {name!r} is no waypoint (waypoints: "
                             f"{', '.join(waypoints)})")  # fmt: skip
    chain = [ends[0], *names, ends[1]]
    for a, b in itertools.pairwise(chain):
        if np.array_equal(waypoints[a], waypoints[b]):
            raise CycleError(f"{where} goes from {a!r} to {b!r} at the same joints (a via "
                             "point is passed, not stopped at)")  # fmt: skip
    return tuple(names)


def _via(seg: Segment) -> Segment:
    """The joint path through the segment's waypoints without stopping: a cubic spline in
    the path parameter s (knots by the chord lengths in joint space, C²), s(t) the quintic
    from rest to rest, sampled every :data:`SAMPLE`: q = p(s), q̇ = p'(s) ṡ,
    q̈ = p''(s) ṡ² + p'(s) s̈."""
    from scipy.interpolate import CubicSpline

    points = np.array([seg.q0, *seg.points, seg.qf])
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    knots = np.concatenate(([0.0], np.cumsum(chords))) / chords.sum()
    path = CubicSpline(knots, points, bc_type="not-a-knot")
    t = np.linspace(0.0, seg.duration, _line_samples(seg))
    s, sd, sdd = (x[:, 0] for x in quintic([0.0], [1.0], seg.duration).sample(t))
    ps, pss = path(s, 1), path(s, 2)
    q = path(s)
    q[0], q[-1] = seg.q0, seg.qf
    v = ps * sd[:, None]
    a = pss * (sd**2)[:, None] + ps * sdd[:, None]
    return dataclasses.replace(seg, samples=(t, q, v, a))


def _bounded(segments: list[Segment], source: str) -> None:
    """The cycle within :data:`MAX_CYCLE_TIME` and its lines within :data:`MAX_LINE_SAMPLES`,
    checked before any IK."""
    period = sum(s.duration + s.dwell for s in segments)
    if period > MAX_CYCLE_TIME:
        raise CycleError(f"cycle {source}: {period:g} s of segments and dwells, more than the "
                         f"{MAX_CYCLE_TIME:g} s a cycle may last")  # fmt: skip
    samples = sum(_line_samples(s) for s in segments if s.kind in ("linear", "via"))
    if samples > MAX_LINE_SAMPLES:
        raise CycleError(f"cycle {source}: its linear and via segments need {samples} samples "
                         f"(one per {SAMPLE * 1e3:g} ms), more than the {MAX_LINE_SAMPLES} "
                         "accepted (shorter ones, or joint segments)")  # fmt: skip


def _line_samples(seg: Segment) -> int:
    return max(3, round(seg.duration / SAMPLE) + 1)


def _waypoints(raw: list, arm: Arm, source: str) -> dict[str, np.ndarray]:
    from robot.ik import inverse_kinematics

    attempt = native.ik_attempt(arm)
    out: dict[str, np.ndarray] = {}
    seed = None
    lower, upper = arm.position_limits
    for i, w in enumerate(raw):
        where = _where(i, "waypoint")
        if not isinstance(w, dict):
            raise CycleError(f"cycle {source}: {where} is not a table")
        extra = set(w) - {"name", "q", "xyz", "rpy"}
        if extra:
            raise CycleError(f"cycle {source}: {where} has an unknown key {sorted(extra)[0]!r} "
                             "(keys: name, q, xyz, rpy)")  # fmt: skip
        name = w.get("name")
        if not isinstance(name, str) or not _NAME.match(name):
            raise CycleError(f"cycle {source}: {where}'s name must be letters, digits, _ . - "
                             f"(1 to 64), got {name!r}")  # fmt: skip
        if name in out:
            raise CycleError(f"cycle {source}: two waypoints are named {name!r}")
        where = f"waypoint {name!r}"
        if ("q" in w) == ("xyz" in w):
            raise CycleError(f"cycle {source}: {where} needs q (joints) or xyz (m), not both "
                             "or neither")  # fmt: skip
        if "q" in w:
            if "rpy" in w:
                raise CycleError(f"cycle {source}: {where}: rpy goes with xyz, not q")
            q = _vector(w["q"], arm.nv, where, "q", source)
        else:
            xyz = _vector(w["xyz"], 3, where, "xyz", source)
            rotation = None
            if "rpy" in w:
                rotation = pin.rpy.rpyToMatrix(*_vector(w["rpy"], 3, where, "rpy", source))
            start = seed if seed is not None else middle(arm)
            found = inverse_kinematics(arm, xyz, start, rotation, attempt=attempt)
            if not found.success:
                raise CycleError(f"cycle {source}: {where} at {xyz.tolist()} m: the IK finds no "
                                 f"configuration (error {found.error:.3g})")  # fmt: skip
            q = found.q
        bad = np.flatnonzero((q < lower - 1e-9) | (q > upper + 1e-9))
        if bad.size:
            j = int(bad[0])
            raise CycleError(
                f"cycle {source}: {where}: joint {arm.joint_names[j]} at {q[j]:.4g} is "
                f"outside its range [{lower[j]:g}, {upper[j]:g}]"
            )
        out[name] = q
        seed = q
    return out


def retimed(seg: Segment, duration: float) -> Segment:
    """``seg`` in ``duration`` s (no longer ``"fastest"``): a joint segment's quintic over the
    new duration, a linear one's IK samples scaled in time (the same path, exact at its
    samples: t k, q̇ / k, q̈ / k² with k = duration / the segment's)."""
    if seg.kind == "joint":
        return dataclasses.replace(seg, duration=float(duration), fastest=False)
    t, q, v, a = seg.samples  # type: ignore[misc]
    k = float(duration) / seg.duration
    return dataclasses.replace(seg, duration=float(duration), fastest=False,
                               samples=(t * k, q, v / k, a / k**2))  # fmt: skip


def path_share(t: np.ndarray) -> np.ndarray:
    """s(t / T) of a linear segment over its samples ``t`` (0 to T): the quintic's."""
    return quintic([0.0], [1.0], float(t[-1])).sample(t)[0][:, 0]


def _linear(arm: Arm, seg: Segment, source: str) -> Segment:
    """The straight line of the payload frame from the segment's start to its end, the
    orientation by slerp, s(t) a quintic, the joints by IK at every sample."""
    from scipy.interpolate import make_interp_spline

    from robot.ik import inverse_kinematics

    attempt = native.ik_attempt(arm)
    model = arm.model
    data = model.createData()

    def pose(q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[arm.payload_frame_id].copy()

    a, b = pose(seg.q0), pose(seg.qf)
    n = _line_samples(seg)
    t = np.linspace(0.0, seg.duration, n)
    s = path_share(t)
    qs = np.empty((n, arm.nv))
    qs[0] = seg.q0
    turn = pin.log3(a.rotation.T @ b.rotation)
    for k in range(1, n):
        target = a.translation + s[k] * (b.translation - a.translation)
        rotation = a.rotation @ pin.exp3(s[k] * turn)
        found = inverse_kinematics(arm, target, qs[k - 1], rotation, restarts=0, attempt=attempt)
        step = np.abs(found.q - qs[k - 1]).max() if found.success else np.inf
        if not found.success or step > JUMP:
            why = (
                "the IK finds no configuration" if not found.success
                else f"the joints jump by {step:.3g} rad (a singularity or the workspace's edge)"
            )  # fmt: skip
            raise CycleError(
                f"cycle {source}: segment {seg.name}: the line leaves the reachable, "
                f"singularity-free workspace at t = {t[k]:.3f} s, {target.round(4).tolist()} "
                f"m: {why}"
            )
        qs[k] = found.q
    if np.abs(qs[-1] - seg.qf).max() > 1e-6:  # another branch than the end waypoint's
        raise CycleError(f"cycle {source}: segment {seg.name}: the line ends on another IK "
                         f"branch than waypoint {seg.end!r}'s joints")  # fmt: skip
    qs[-1] = seg.qf
    rest = [(1, np.zeros(arm.nv)), (2, np.zeros(arm.nv))]  # at rest at both ends
    spline = make_interp_spline(t, qs, k=5, bc_type=(rest, rest))
    v, acc = spline.derivative(1)(t), spline.derivative(2)(t)
    return Segment(seg.index, seg.start, seg.end, seg.kind, seg.duration, seg.carry, seg.dwell,
                   seg.q0, seg.qf, (t, qs, v, acc), seg.fastest)  # fmt: skip
