"""A user's own trajectory (payload.problem.motion_file, --trajectory FILE.csv): a task like any
other, exact where a closed form exists, and every bad file one line."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import one_link_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload.config.setup import from_options
from payload.exceptions import PayloadError, TaskError
from payload.methods.registry import run
from payload.problem.motion_file import TrajectoryFileError, read_trajectory, trajectory_from_arrays
from robot import Arm

Q0 = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]
QF = [0.6, -1.0, 1.2, -1.8, -1.57, 0.4]


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5")


def _write(path, arm, t, q, v=None, a=None):
    names = ["t", *arm.joint_names]
    blocks = [np.reshape(t, (-1, 1)), q]
    for prefix, x in (("v_", v), ("a_", a)):
        if x is not None:
            names += [prefix + j for j in arm.joint_names]
            blocks.append(x)
    rows = np.hstack(blocks)
    path.write_text(",".join(names) + "\n" + "\n".join(",".join(repr(float(x)) for x in r)
                                                       for r in rows) + "\n")  # fmt: skip
    return path


def _quintic(t, T, q0, qf):
    x = np.asarray(t) / T
    s = 10 * x**3 - 15 * x**4 + 6 * x**5
    return np.asarray(q0) + np.outer(s, np.subtract(qf, q0))


def test_a_quintic_given_as_ten_samples_a_second_is_the_quintic_task(ur5, tmp_path):
    """The quintic written at 10 Hz: the file's spline (quintic, at rest at both ends) is the
    quintic itself, so the trajectory method gives today's capacity (at the 1 ms samples: at
    or above the continuously refined one, by less than 1e-6), and the closed loop tracking
    it and the path method along its path give today's to their resolutions."""
    T = 2.0
    t = np.linspace(0.0, T, 21)
    path = _write(tmp_path / "quintic.csv", ur5, t, _quintic(t, T, Q0, QF))
    motion = read_trajectory(path, ur5)
    assert motion.t.size == 2001 and motion.duration == T
    assert np.abs(motion.q - _quintic(motion.t, T, Q0, QF)).max() < 1e-12
    given = from_options(robot="ur5", trajectory=str(path))
    today = from_options(robot="ur5", q0=Q0, qf=QF, duration=T)
    assert given.task.motion is not None and np.array_equal(given.task.qf, QF)
    mine, theirs = run(given, "trajectory"), run(today, "trajectory")
    assert theirs.capacity <= mine.capacity <= theirs.capacity * (1 + 1e-6)
    assert "the given trajectory" in mine.binding.reason
    for method, tolerance in (("bisection", 0.02), ("path", 0.01)):
        mine, theirs = run(given, method), run(today, method)
        assert mine.status == theirs.status == "found", (method, mine.binding)
        assert abs(mine.capacity - theirs.capacity) <= tolerance, (method, mine, theirs)


def test_one_link_along_a_cosine_is_the_closed_form(tmp_path):
    """One link without gravity along q = A (1 - cos(π t / T)) / 2 given with its velocities
    and accelerations: τ = (J + m ℓ²) q̈, so the capacity at the samples is
    (U / max |q̈| - J) / ℓ²; the static capacity (no gravity) is unbounded."""
    length, mass, inertia, effort = 0.5, 2.0, 0.05, 10.0
    arm = Arm.from_urdf(one_link_urdf(tmp_path, length, mass, inertia, effort), gravity=0.0)
    A, T = 1.1, 0.9
    t = np.linspace(0.0, T, 901)
    w = np.pi / T
    q = (A / 2 * (1 - np.cos(w * t)))[:, None]
    v = (A / 2 * w * np.sin(w * t))[:, None]
    a = (A / 2 * w**2 * np.cos(w * t))[:, None]
    path = _write(tmp_path / "cosine.csv", arm, t, q, v, a)
    setup = from_options(urdf=str(one_link_urdf(tmp_path, length, mass, inertia, effort)),
                         gravity=0.0, trajectory=str(path))  # fmt: skip
    found = run(setup, "trajectory")
    J = inertia + mass * (length / 2) ** 2
    exact = (effort / np.abs(a).max() - J) / length**2
    assert found.status == "found"
    assert abs(found.capacity - exact) <= 1e-9 * exact


def test_a_given_motion_is_checked_where_it_is_read(ur5, tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    q = _quintic(t, 1.0, Q0, QF)
    cases = {
        "t must increase": (t[::-1], q, None),
        "must start and end at rest": (t, q, np.ones_like(q)),
        "beyond the largest joint value": (t, np.degrees(q), None),
        "lasts 2000 s": (t * 2000, q, None),
        "at least 2": (t[:1], q[:1], None),
    }
    for words, (tt, qq, vv) in cases.items():
        with pytest.raises(TrajectoryFileError, match=words):
            trajectory_from_arrays(ur5, tt, qq, vv)
    bad = tmp_path / "bad.csv"
    for text, words in [
        ("t,elbow\n0,1\n", "column 'elbow' names no moving joint of ur5"),
        ("t," + ",".join(ur5.joint_names[:5]) + "\n0,0,0,0,0,0\n", "no column 'wrist_3_joint'"),
        ("t," + ",".join(ur5.joint_names) + "\n0,0,0,0,0,0,nan\n1,0,0,0,0,0,0\n", "not finite"),
        ("", "empty"),
    ]:
        bad.write_text(text)
        with pytest.raises(TrajectoryFileError, match=words) as err:
            read_trajectory(bad, ur5)
        assert "\n" not in str(err.value)
    with pytest.raises(PayloadError, match="a trajectory file gives the motion; q0"):
        from_options(robot="ur5", q0=Q0, trajectory=str(bad))
    good = _write(tmp_path / "good.csv", ur5, t, q)
    setup = from_options(robot="ur5", trajectory=str(good))
    with pytest.raises(TaskError, match="the optimal method chooses its own motion"):
        run(setup, "optimal")


def test_the_cli_takes_a_trajectory_and_refuses_what_it_fixes(ur5, tmp_path):
    t = np.linspace(0.0, 2.0, 21)
    path = _write(tmp_path / "move.csv", ur5, t, _quintic(t, 2.0, Q0, QF))
    base = [sys.executable, "-m", "payload", "--robot", "ur5", "--trajectory", str(path)]
    r = subprocess.run([*base, "--method", "trajectory", "--json"], capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["task"]["trajectory"] == {"source": f"trajectory {path}", "samples": 2001,
                                          "duration": 2.0}  # fmt: skip
    r = subprocess.run([*base, "--method", "trajectory"], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert f"the motion from trajectory {path} (2001 samples)" in r.stdout
    for extra, words in [
        (["--q0=0,0,0,0,0,0"], "a trajectory file gives the motion; q0"),
        (["--fastest", "--payload", "2"], "a trajectory file fixes its timing"),
        (["--method", "optimal"], "the optimal method chooses its own motion"),
    ]:
        r = subprocess.run([*base, *extra], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and words in r.stderr, (extra, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(data=st.binary(max_size=400))
def test_any_bytes_as_a_trajectory_give_a_motion_or_one_error(ur5, tmp_path, data):
    path = tmp_path / "any.csv"
    header = ("t," + ",".join(ur5.joint_names) + "\n").encode()
    path.write_bytes(header + data if data[:1] != b"!" else data)
    try:
        read_trajectory(path, ur5)
    except TrajectoryFileError as exc:
        assert "\n" not in str(exc)
