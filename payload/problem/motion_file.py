"""A user's own trajectory as the task's motion (``--trajectory FILE.csv``; API:
``from_options(trajectory=...)``, :func:`read_trajectory`, :func:`trajectory_from_arrays`).

The CSV has a header: ``t`` (s), one column per moving joint named as the joint (rad or m),
optional ``v_<joint>`` (rad/s) and ``a_<joint>`` (rad/s²), as identify's logs have (without
torques); rows starting with ``#`` are comments. The motion is rest to rest: from q(t0) to
q(t_end), t shifted to start at 0, its duration t_end - t0.

Without velocities the positions are interpolated by a quintic spline held at rest at both
ends (q̇ = q̈ = 0 there), sampled every :data:`DT` s where the file is coarser: the motion is
that spline, its velocities and accelerations its derivatives (exactly, not differenced).
With velocities (and without accelerations, the velocities' quintic spline differentiated)
the samples are taken as given, and both ends must be at rest within :data:`REST`.

Every method sees it: the trajectory method exactly at its samples, the closed loop tracking
it (the reference is the file's motion), the path method along its path with its own timing
replaced by the time-optimal one, static holding at its ends. The optimal method chooses its
own motion and refuses a given one.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from robot import Arm

from ..exceptions import TaskError
from .task import MAX_JOINT_VALUE, GivenMotion

DT = 1e-3
"""s: the sampling of the spline where the file is coarser."""
REST = 1e-3
"""rad/s (m/s): the largest speed at the first and last samples of a file with velocities."""
MIN_SAMPLES = 2
MAX_DURATION = 100.0
"""s: the longest trajectory accepted (a task's longest duration)."""


class TrajectoryFileError(TaskError, ValueError):
    """A trajectory that cannot be a task's motion: a bad column or number, time that does
    not increase, ends not at rest, too long."""


def read_trajectory(path: str | Path, arm: Arm) -> GivenMotion:
    """The trajectory at ``path`` (CSV, see the module) for ``arm``; one-line
    :class:`TrajectoryFileError` naming the row, column or joint that is wrong."""
    from ..identification.log import read_joint_csv

    t, blocks = read_joint_csv(path, arm, "trajectory", ("",), ("v_", "a_"),
                               TrajectoryFileError)  # fmt: skip
    return trajectory_from_arrays(arm, t, blocks[""], blocks["v_"], blocks["a_"],
                                  source=f"trajectory {path}")  # fmt: skip


def trajectory_from_arrays(arm: Arm, t: object, q: object, v: object = None, a: object = None,
                           source: str = "trajectory") -> GivenMotion:  # fmt: skip
    """A :class:`GivenMotion` from arrays (``q``, ``v``, ``a`` (N, nv) in the arm's joint
    order), checked and completed as a file is (see the module)."""
    from scipy.interpolate import make_interp_spline

    t = _array(t, source, "t", (-1,))
    n = t.shape[0]
    q = _array(q, source, "q", (n, arm.nv))
    v = None if v is None else _array(v, source, "v", (n, arm.nv))
    a = None if a is None else _array(a, source, "a", (n, arm.nv))
    if v is None and a is not None:
        raise TrajectoryFileError(f"{source}: accelerations need velocities (v_<joint>) too")
    if n < MIN_SAMPLES:
        raise TrajectoryFileError(f"{source}: {n} sample(s); a motion needs at least 2")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise TrajectoryFileError(
            f"{source}: t must increase; sample {k + 2} has t = {t[k + 1]:g} s after {t[k]:g} s"
        )
    t = t - t[0]
    if not t[-1] <= MAX_DURATION:
        raise TrajectoryFileError(
            f"{source}: lasts {t[-1]:g} s, more than the {MAX_DURATION:g} s a task may (units?)"
        )
    big = np.abs(q) > MAX_JOINT_VALUE
    if big.any():
        k, j = np.argwhere(big)[0]
        raise TrajectoryFileError(
            f"{source}: {arm.joint_names[j]} is {q[k, j]:g} at sample {k + 1}, beyond the "
            f"largest joint value accepted, |q| <= {MAX_JOINT_VALUE:g} rad (or m): units?"
        )
    if v is None:  # a spline at rest at both ends: quintic (q̇ = q̈ = 0), cubic (q̇ = 0)
        rest = np.zeros(arm.nv)
        k, ends = (5, [(1, rest), (2, rest)]) if n >= 6 else (3, [(1, rest)])
        spline = make_interp_spline(t, q, k=k, axis=0, bc_type=(ends, ends))
        if float(np.max(np.diff(t))) > DT:
            t = np.linspace(0.0, t[-1], math.ceil(t[-1] / DT) + 1)
        ends_q = q[[0, -1]]
        q, v, a = spline(t), spline.derivative(1)(t), spline.derivative(2)(t)
        q[[0, -1]] = ends_q  # the file's own ends, not the spline's rounding of them
    else:
        for end, i in (("first", 0), ("last", n - 1)):
            j = int(np.argmax(np.abs(v[i])))
            if abs(v[i, j]) > REST:
                raise TrajectoryFileError(
                    f"{source}: the motion must start and end at rest; {arm.joint_names[j]} "
                    f"moves at {v[i, j]:g} rad/s at the {end} sample (at most {REST:g})"
                )
        if a is None:
            k = 5 if n >= 6 else (3 if n >= 4 else 1)
            a = make_interp_spline(t, v, k=k, axis=0).derivative(1)(t)
    return GivenMotion(t, q, v, a, source)


def _array(x: object, source: str, name: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
        arr = arr.reshape(shape)
    except (TypeError, ValueError):
        raise TrajectoryFileError(
            f"{source}: {name} must be numbers of shape {shape}, got {np.shape(x)}"
        ) from None
    if not np.all(np.isfinite(arr)):
        raise TrajectoryFileError(f"{source}: {name} is not finite everywhere")
    return arr
