"""A log of a motion: joint positions and torques against time, read from CSV and checked,
and the velocities and accelerations it lacks estimated (a zero-phase low-pass filter, then
the derivatives of a quintic spline through the filtered positions).

The CSV has a header: ``t`` (s), one column per moving joint named as the joint (rad or m),
``tau_<joint>`` (N m or N); optional ``v_<joint>`` and ``a_<joint>``. Every joint of the arm
needs its position and torque column; a column that names no moving joint is refused.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot import Arm
from robot.files import read_text_bounded, write_text_atomic

from ..exceptions import PayloadError

MIN_SAMPLES = 20
"""The fewest samples a log may have (after its filtered ends are set aside)."""
DEFAULT_CUTOFF = 10.0
"""Hz: the filter's default cut-off (at most a tenth of the sampling rate)."""
FILTER_ORDER = 4


class LogError(PayloadError, ValueError):
    """A log that cannot be used: a missing or unknown column, a bad number, time that does
    not increase, too few samples."""


@dataclass(frozen=True, eq=False)
class MotionLog:
    """Samples of a motion: ``t`` (N,) s; ``q``, ``tau`` (N, nv) in the arm's joint order;
    ``v``, ``a`` (N, nv) where the log gives them (else None)."""

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    v: np.ndarray | None = None
    a: np.ndarray | None = None
    source: str = "log"

    def __repr__(self) -> str:  # its size and what it holds, not its samples
        span = f"{self.t[-1] - self.t[0]:g} s" if self.t.size else "no time"
        given = "".join(f", {name}" for name in ("v", "a") if getattr(self, name) is not None)
        return (
            f"MotionLog({self.t.size} samples of {self.q.shape[1]} joints over {span}: t, "
            f"q, tau{given}; source={self.source!r})"
        )

    @property
    def rate(self) -> float:
        """Hz: the median sampling rate."""
        return 1.0 / float(np.median(np.diff(self.t)))


def log_from_arrays(
    arm: Arm,
    t: object,
    q: object,
    tau: object,
    v: object = None,
    a: object = None,
    source: str = "log",
) -> MotionLog:
    """A :class:`MotionLog` from arrays (``q``, ``tau``, ``v``, ``a`` of shape (N, nv) in the
    arm's joint order), checked as a file is."""
    t = np.asarray(t, dtype=float).reshape(-1)
    arrays = {}
    for name, x in (("q", q), ("tau", tau), ("v", v), ("a", a)):
        if x is None:
            arrays[name] = None
            continue
        arr = np.asarray(x, dtype=float)
        if arr.ndim != 2 or arr.shape != (t.shape[0], arm.nv):
            raise LogError(
                f"{source}: {name} must have shape ({t.shape[0]}, {arm.nv}) (samples, joints "
                f"{', '.join(arm.joint_names)}), not {arr.shape}"
            )
        arrays[name] = arr
    log = MotionLog(t, arrays["q"], arrays["tau"], arrays["v"], arrays["a"], source)
    _check(log)
    return log


def _check(log: MotionLog) -> None:
    where = log.source
    if log.t.shape[0] < MIN_SAMPLES:
        raise LogError(
            f"{where}: {log.t.shape[0]} sample(s); identification needs at least {MIN_SAMPLES}"
        )
    for name in ("t", "q", "tau", "v", "a"):
        x = getattr(log, name)
        if x is not None and not np.all(np.isfinite(x)):
            row = int(np.argwhere(~np.isfinite(x.reshape(x.shape[0], -1)))[0][0])
            raise LogError(f"{where}: {name} is not a finite number at sample {row + 1}")
    for name, top, unit in (("q", MAX_POSITION, "rad (m)"), ("tau", MAX_TORQUE, "N m (N)"),
                            ("t", MAX_TIME, "s")):  # fmt: skip
        x = getattr(log, name)
        if x is not None and np.abs(x).max() > top:
            row = int(np.argwhere(np.abs(x.reshape(x.shape[0], -1)) > top)[0][0])
            raise LogError(
                f"{where}: {name} is {np.abs(x).max():.3g} at sample {row + 1}, beyond the "
                f"{top:g} {unit} accepted (units?)"
            )
    dt = np.diff(log.t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise LogError(
            f"{where}: t must increase; sample {k + 2} has t = {log.t[k + 1]:g} s after "
            f"{log.t[k]:g} s"
        )


MAX_POSITION = 100.0
"""rad (m): the largest |q| a log may hold (as a task's; degrees would exceed it soon)."""
MAX_TORQUE = 1e6
"""N m (N): the largest |tau| a log may hold (the motors' own bound)."""
MAX_TIME = 1e6
"""s: the largest |t| a log may hold."""
MAX_LOG_BYTES = 200_000_000
"""The largest log file read, bytes."""
MAX_LOG_ROWS = 1_000_000
"""The most samples a log may have (a 500 Hz log of 33 minutes)."""


def read_log(path: str | Path, arm: Arm) -> MotionLog:
    """The log at ``path`` (CSV, see the module) for ``arm``; :class:`LogError` names the
    row, the column or the joint that is wrong."""
    t, blocks = read_joint_csv(path, arm, "log", ("", "tau_"), ("v_", "a_"), LogError)
    log = MotionLog(t, blocks[""], blocks["tau_"], blocks["v_"], blocks["a_"], f"log {path}")
    _check(log)
    return log


def read_joint_csv(
    path: str | Path,
    arm: Arm,
    what: str,
    required: tuple[str, ...],
    optional: tuple[str, ...],
    error: type[PayloadError],
) -> tuple[np.ndarray, dict[str, np.ndarray | None]]:
    """A CSV of ``t`` and per-joint columns ``<prefix><joint>`` (``required`` prefixes for
    every moving joint, ``optional`` ones for all or none), bounded in size (
    :data:`MAX_LOG_BYTES`, :data:`MAX_LOG_ROWS`): t (N,) and each prefix's (N, nv) block in
    the arm's joint order (None for an optional one absent). ``error`` names the row, the
    column or the joint that is wrong (``what`` says whose file it is)."""
    path = Path(path)
    text = read_text_bounded(path, MAX_LOG_BYTES, what, error)
    if '"' not in text:  # no quoted field spans lines: a line is a row, counted before parsing
        lines = sum(1 for line in text.splitlines() if line.strip()
                    and not line.lstrip().startswith("#"))  # fmt: skip
        if lines - 1 > MAX_LOG_ROWS:
            raise error(f"{what} {path}: {lines - 1} samples, more than the {MAX_LOG_ROWS} "
                        f"accepted (resample the {what})")  # fmt: skip
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise error(f"{what} {path}: not CSV ({exc})") from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if len(rows) - 1 > MAX_LOG_ROWS:
        raise error(
            f"{what} {path}: {len(rows) - 1} samples, more than the {MAX_LOG_ROWS} accepted "
            f"(resample the {what})"
        )
    names = ", ".join(["t", *(f"{p}<joint>" for p in required)])
    if not rows:
        raise error(f"{what} {path}: empty (a header {names}... is needed)")
    header = [h.strip() for h in rows[0]]
    columns = _columns(header, arm, f"{what} {path}", required, optional, error)
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise error(
                f"{what} {path}: row {i + 2} has {len(row)} values, the header {len(header)}"
            )
        for j, text in enumerate(row):
            try:
                data[i, j] = float(text)
            except ValueError:
                raise error(
                    f"{what} {path}: row {i + 2}, column {header[j]!r}: {text!r} is not a number"
                ) from None
            if not math.isfinite(data[i, j]):
                raise error(
                    f"{what} {path}: row {i + 2}, column {header[j]!r}: {text!r} is not finite"
                )

    def block(prefix: str) -> np.ndarray | None:
        index = [columns.get(prefix + j) for j in arm.joint_names]
        if all(k is None for k in index):
            return None
        missing = [j for j, k in zip(arm.joint_names, index, strict=True) if k is None]
        if missing:
            raise error(f"{what} {path}: no column {prefix}{missing[0]} (the others have one)")
        return data[:, index]

    return data[:, columns["t"]], {p: block(p) for p in (*required, *optional)}


def _columns(header: list[str], arm: Arm, where: str, required: tuple[str, ...],
             optional: tuple[str, ...], error: type[PayloadError]) -> dict[str, int]:  # fmt: skip
    """Column index by name; every joint's required columns present, no unknown name."""
    joints = arm.joint_names
    known = {"t"} | {f"{p}{j}" for p in (*required, *optional) for j in joints}
    columns: dict[str, int] = {}
    for k, h in enumerate(header):
        if h in columns:
            raise error(f"{where}: column {h!r} appears twice")
        if h not in known:
            kinds = ", ".join(["t", *(f"{p}<joint>" for p in required),
                               *(f"optional {p}<joint>" for p in optional)])  # fmt: skip
            raise error(
                f"{where}: column {h!r} names no moving joint of {arm.name} (columns: {kinds}; "
                f"joints: {', '.join(joints)})"
            )
        columns[h] = k
    for need in ["t", *(f"{p}{j}" for p in required for j in joints)]:
        if need not in columns:
            raise error(f"{where}: no column {need!r} (joints: {', '.join(joints)})")
    return columns


def write_log(
    path: str | Path,
    arm: Arm,
    t: np.ndarray,
    q: np.ndarray,
    tau: np.ndarray | None = None,
    v: np.ndarray | None = None,
    a: np.ndarray | None = None,
) -> Path:
    """Write a log (or, without ``tau``, a motion to run) as CSV with the columns of the
    module, whole or not at all (:func:`robot.files.write_text_atomic`)."""
    path = Path(path)
    names = ["t", *arm.joint_names]
    blocks = [np.asarray(t, dtype=float).reshape(-1, 1), np.asarray(q, dtype=float)]
    for prefix, x in (("tau_", tau), ("v_", v), ("a_", a)):
        if x is not None:
            names += [prefix + j for j in arm.joint_names]
            blocks.append(np.asarray(x, dtype=float))
    table = np.hstack(blocks)
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(names)
    writer.writerows([[repr(float(x)) for x in row] for row in table])
    try:
        return write_text_atomic(path, text.getvalue())
    except OSError as exc:
        raise LogError(f"{path}: cannot be written ({exc})") from None


@dataclass(frozen=True, eq=False)
class Prepared:
    """A log ready for the fit: q, q̇, q̈, τ (N, nv) on the kept samples, and how."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    cutoff: float | None
    """Hz: the filter's cut-off (None: the log gave q̇ and q̈, nothing was filtered)."""
    dropped: int
    """Samples set aside at each end (the filter's start and end transients)."""


def prepare(log: MotionLog, cutoff: float | None = None) -> Prepared:
    """q̇ and q̈ where the log lacks them: the positions (or the velocities, where given) and
    the torques through a zero-phase Butterworth low-pass (order 4, forwards and backwards)
    at ``cutoff`` Hz (default ``min(DEFAULT_CUTOFF, rate / 10)``), then differentiated as a
    quintic spline; 2 rate / cutoff samples at each end set aside."""
    if log.v is not None and log.a is not None:
        if cutoff is not None:
            raise LogError(f"{log.source}: gives v and a; a filter cut-off has nothing to filter")
        return Prepared(log.t, log.q, log.v, log.a, log.tau, None, 0)
    from scipy.interpolate import make_interp_spline
    from scipy.signal import butter, sosfiltfilt

    dt = np.diff(log.t)
    rate = 1.0 / float(np.median(dt))
    if np.max(np.abs(dt * rate - 1.0)) > 0.01:
        raise LogError(
            f"{log.source}: the samples are not evenly spaced (steps from {dt.min():g} to "
            f"{dt.max():g} s); the filter needs a constant rate, or give v_ and a_ columns"
        )
    if cutoff is None:
        cutoff = min(DEFAULT_CUTOFF, rate / 10.0)
    cutoff = float(cutoff)
    if not 0.0 < cutoff < rate / 2.0:
        raise LogError(
            f"cutoff {cutoff:g} Hz: must be > 0 and below half the sampling rate "
            f"({rate / 2.0:g} Hz)"
        )
    sos = butter(FILTER_ORDER, cutoff, fs=rate, output="sos")
    drop = math.ceil(2.0 * rate / cutoff)
    if log.t.shape[0] - 2 * drop < MIN_SAMPLES:
        raise LogError(
            f"{log.source}: {log.t.shape[0]} samples leave fewer than {MIN_SAMPLES} once the "
            f"filter's ends ({drop} samples each, at {cutoff:g} Hz) are set aside"
        )
    tau = sosfiltfilt(sos, log.tau, axis=0)
    if log.v is not None:  # velocities given: filter them, differentiate once
        v = sosfiltfilt(sos, log.v, axis=0)
        a = make_interp_spline(log.t, v, k=5, axis=0).derivative(1)(log.t)
        q = log.q
    else:
        q = sosfiltfilt(sos, log.q, axis=0)
        spline = make_interp_spline(log.t, q, k=5, axis=0)
        v, a = spline.derivative(1)(log.t), spline.derivative(2)(log.t)
    keep = slice(drop, log.t.shape[0] - drop)
    return Prepared(log.t[keep], q[keep], v[keep], a[keep], tau[keep], cutoff, drop)


__all__ = ["LogError", "MotionLog", "Prepared", "log_from_arrays", "prepare", "read_log",
           "write_log"]  # fmt: skip
