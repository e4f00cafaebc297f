"""Logs as robots write them: a ROS 2 bag's ``/joint_states``, a UR RTDE recording, or the
toolkit's CSV (:func:`payload.identification.log.read_log`), told apart by what they are.

- **ROS 2 bag** (a folder with ``metadata.yaml``, or a ``.mcap`` / ``.db3`` file), read by
  the ``rosbags`` package (no ROS needed): ``sensor_msgs/msg/JointState`` messages on
  ``topic`` (default ``/joint_states``), each joint of the arm found by name in every message
  used (messages that lack one, such as a gripper's own states, are skipped), ``position``
  and ``effort`` required, ``velocity`` taken where every message has it; the time from the
  messages' header stamps (the bag's receive time where a stamp is zero), from the first.
- **RTDE CSV** (the header has ``actual_q_0``; space- or comma-separated, as UR's
  ``record.py`` writes it): ``timestamp``, ``actual_q_<i>``, ``actual_qd_<i>`` when present,
  and the torque from ``target_moment_<i>`` or, with ``torque_constant`` (N m/A per joint),
  ``actual_current_<i>``; joint i is the arm's i-th.

Every log then goes through the checks a CSV log does (finite, bounded, increasing time).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot import Arm
from robot.files import read_text_bounded

from .log import MAX_LOG_BYTES, MAX_LOG_ROWS, LogError, MotionLog, _check, read_log

BAG_SUFFIXES = (".mcap", ".db3")
DEFAULT_TOPIC = "/joint_states"


def kind_of(path: str | Path) -> str:
    """``"bag"``, ``"rtde"`` or ``"csv"``: what the log at ``path`` is."""
    p = Path(path)
    if p.is_dir() or p.suffix in BAG_SUFFIXES:
        return "bag"
    if p.is_file():
        try:
            with open(p, "rb") as fh:
                head = fh.read(4096).decode("utf-8", errors="replace")
        except OSError:
            return "csv"
        first = head.lstrip("\ufeff").splitlines()[0] if head.strip() else ""
        if "actual_q_0" in first.replace(",", " ").split():
            return "rtde"
    return "csv"


def read_any(path: str | Path, arm: Arm, *, topic: str | None = None,
             torque_constant: object = None) -> MotionLog:  # fmt: skip
    """The log at ``path`` in whichever of the three formats it is (the module)."""
    kind = kind_of(path)
    if topic is not None and kind != "bag":
        raise LogError(f"log {path}: --topic is for a ROS 2 bag; this log is {kind.upper()}")
    if torque_constant is not None and kind != "rtde":
        raise LogError(f"log {path}: --torque-constant is for an RTDE log of currents")
    if kind == "bag":
        return read_bag(path, arm, topic or DEFAULT_TOPIC)
    if kind == "rtde":
        return read_rtde(path, arm, torque_constant)
    return read_log(path, arm)


def read_bag(path: str | Path, arm: Arm, topic: str = DEFAULT_TOPIC) -> MotionLog:
    """A ROS 2 bag's joint states for ``arm`` (the module)."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:  # pragma: no cover - a dependency
        why = "reading a ROS 2 bag needs the rosbags package (pip install rosbags)"
        raise LogError(why) from None
    p = Path(path)
    if not p.exists():
        raise LogError(f"log {path}: not found")
    size = sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) if p.is_dir() else (
        p.stat().st_size)  # fmt: skip
    if size > 4 * MAX_LOG_BYTES:
        raise LogError(f"log {path}: {size} bytes, more than the {4 * MAX_LOG_BYTES} accepted")
    names = arm.joint_names
    stamps, positions, efforts, velocities, topics = [], [], [], [], set()
    try:
        with AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            topics = {c.topic for c in reader.connections}
            chosen = [c for c in reader.connections if c.topic == topic]
            if not chosen:
                raise LogError(
                    f"log {path}: no topic {topic!r} (topics: {', '.join(sorted(topics))}; "
                    "--topic names another)"
                )
            kinds = {c.msgtype for c in chosen}
            if kinds != {"sensor_msgs/msg/JointState"}:
                raise LogError(f"log {path}: {topic} carries {', '.join(sorted(kinds))}, "
                               "not sensor_msgs/msg/JointState")  # fmt: skip
            for connection, when, raw in reader.messages(connections=chosen):
                if len(stamps) >= MAX_LOG_ROWS:
                    raise LogError(f"log {path}: more than {MAX_LOG_ROWS} messages on {topic}")
                msg = reader.deserialize(raw, connection.msgtype)
                index = {n: i for i, n in enumerate(msg.name)}
                if any(n not in index for n in names):
                    continue
                rows = [index[n] for n in names]
                pos, eff = np.asarray(msg.position), np.asarray(msg.effort)
                if pos.size != len(msg.name) or eff.size != len(msg.name):
                    continue
                stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                stamps.append(stamp if stamp > 0 else int(when))  # ns, exact
                positions.append(pos[rows])
                efforts.append(eff[rows])
                vel = np.asarray(msg.velocity)
                velocities.append(vel[rows] if vel.size == len(msg.name) else None)
    except LogError:
        raise
    except Exception as exc:  # rosbags' many errors on a damaged or foreign bag
        raise LogError(f"log {path}: not a readable ROS 2 bag ({type(exc).__name__}: "
                       f"{str(exc).splitlines()[0] if str(exc) else ''})") from None  # fmt: skip
    if not stamps:
        raise LogError(
            f"log {path}: no message on {topic} has position and effort for every joint of "
            f"{arm.name} ({', '.join(names)})"
        )
    t = np.asarray([s - stamps[0] for s in stamps], dtype=float) * 1e-9  # from the first
    v = None if any(x is None for x in velocities) else np.asarray(velocities, dtype=float)
    log = MotionLog(t, np.asarray(positions, dtype=float),
                    np.asarray(efforts, dtype=float), v, None, f"log {path} ({topic})")  # fmt: skip
    _check(log)
    return uniform(log)


JITTER = 0.01
"""A log whose steps vary by more than this share of the median is resampled."""


def uniform(log: MotionLog) -> MotionLog:
    """The log on a uniform grid at its median rate (linear interpolation) where its steps
    jitter (a bag's receive times), so that the fit's filter can run; a gap (a step above
    1.5 times the median) is left for the fit to refuse, naming it."""
    dt = np.diff(log.t)
    median = float(np.median(dt))
    spread = float(np.max(np.abs(dt / median - 1.0)))
    if spread <= JITTER or np.any(dt > 1.5 * median):
        return log
    t = np.arange(0.0, log.t[-1] - log.t[0] + 1e-12, median) + log.t[0]

    def resample(x: np.ndarray | None) -> np.ndarray | None:
        if x is None:
            return None
        return np.column_stack([np.interp(t, log.t, x[:, j]) for j in range(x.shape[1])])

    return MotionLog(t, resample(log.q), resample(log.tau), resample(log.v), None,
                     f"{log.source}, resampled at {1.0 / median:.6g} Hz")  # fmt: skip


def read_rtde(path: str | Path, arm: Arm, torque_constant: object = None) -> MotionLog:
    """A UR RTDE recording for ``arm`` (the module)."""
    text = read_text_bounded(path, MAX_LOG_BYTES, "log", LogError)
    lines = [line for line in text.splitlines() if line.strip()]
    if len(lines) - 1 > MAX_LOG_ROWS:
        raise LogError(f"log {path}: {len(lines) - 1} samples, more than {MAX_LOG_ROWS}")
    delimiter = "," if "," in lines[0] else " "
    try:
        rows = list(csv.reader(io.StringIO("\n".join(lines)), delimiter=delimiter,
                               skipinitialspace=True))  # fmt: skip
    except csv.Error as exc:
        raise LogError(f"log {path}: not an RTDE CSV ({exc})") from None
    header = [h.strip() for h in rows[0]]
    column = {h: k for k, h in enumerate(header)}
    n = arm.nv
    if "timestamp" not in column:
        raise LogError(f"log {path}: an RTDE log needs its timestamp column")
    need = [f"actual_q_{i}" for i in range(n)]
    missing = [c for c in need if c not in column]
    if missing or f"actual_q_{n}" in column:
        count = sum(1 for h in header if h.startswith("actual_q_"))
        raise LogError(
            f"log {path}: {count} actual_q_ columns, {arm.name} has {n} joints "
            f"({', '.join(arm.joint_names)})"
        )
    if torque_constant is not None:
        try:
            gains = np.broadcast_to(np.asarray(torque_constant, dtype=float).reshape(-1), (n,))
        except ValueError:
            raise LogError(f"torque constant: one value per joint ({n}) or one for all, got "
                           f"{torque_constant!r}") from None  # fmt: skip
        if not np.all(np.isfinite(gains)) or np.any(gains <= 0) or np.any(gains > 1e4):
            raise LogError(f"torque constant must be in (0, 10000] N m/A, got {gains.tolist()}")
        torque_columns, scale = [f"actual_current_{i}" for i in range(n)], gains
    else:
        torque_columns, scale = [f"target_moment_{i}" for i in range(n)], np.ones(n)
    absent = [c for c in torque_columns if c not in column]
    if absent:
        hint = "" if torque_constant is not None else (
            " (a log of currents: actual_current_<i> with --torque-constant)")  # fmt: skip
        raise LogError(f"log {path}: no column {absent[0]}{hint}")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise LogError(f"log {path}: row {i + 2} has {len(row)} values, the header "
                           f"{len(header)}")  # fmt: skip
        try:
            data[i] = [float(x) for x in row]
        except ValueError:
            raise LogError(f"log {path}: row {i + 2} holds something not a number") from None
    if not np.all(np.isfinite(data)):
        raise LogError(f"log {path}: a value is not finite")
    if data.shape[0] == 0:
        raise LogError(f"log {path}: an RTDE header and no samples")

    def block(names: list[str]) -> np.ndarray:
        return data[:, [column[c] for c in names]]

    speeds = [f"actual_qd_{i}" for i in range(n)]
    v = block(speeds) if all(c in column for c in speeds) else None
    t = data[:, column["timestamp"]]
    log = MotionLog(t - t[0], block(need), block(torque_columns) * scale, v, None,
                    f"log {path} (RTDE)")  # fmt: skip
    _check(log)
    return uniform(log)


@dataclass(frozen=True)
class LogSummary:
    """What ``--describe-log`` prints: the format, the joints, the rate, the duration and
    the gaps (steps above 1.5 times the median)."""

    kind: str
    joints: tuple[str, ...]
    samples: int
    rate: float
    duration: float
    gaps: int
    largest_gap: float
    velocities: bool

    def lines(self) -> list[str]:
        speeds = "logged" if self.velocities else "estimated from positions"
        out = [f"{self.kind} log: {self.samples} samples of {', '.join(self.joints)}",
               f"rate {self.rate:.6g} Hz (median), duration {self.duration:.6g} s, "
               f"velocities {speeds}"]  # fmt: skip
        if self.gaps:
            out.append(f"{self.gaps} gaps (the largest {self.largest_gap:.4g} s)")
        else:
            out.append("no gaps")
        return out


def summary(path: str | Path, arm: Arm, log: MotionLog) -> LogSummary:
    dt = np.diff(log.t)
    median = float(np.median(dt))
    gaps = dt > 1.5 * median
    kind = kind_of(path)
    return LogSummary(kind.upper() if kind != "bag" else "ROS 2 bag",
                      tuple(arm.joint_names), int(log.t.size), 1.0 / median,
                      float(log.t[-1] - log.t[0]), int(gaps.sum()),
                      float(dt[gaps].max()) if gaps.any() else 0.0, log.v is not None)  # fmt: skip
