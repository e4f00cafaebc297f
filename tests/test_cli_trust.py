"""Every number the command prints is an answer or plainly marked; every run is bounded;
interrupts and concurrent runs leave whole output sets; bad input is one line."""

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import interruptible

from payload.cli import main
from payload.cli.output import MARKER, ResultSet
from robot import bundled_urdf_path

TRACE = "Traceback"


def run(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "payload", *args], capture_output=True, text=True, timeout=timeout
    )


def one_line(text):
    return len(text.strip().splitlines()) == 1


# ------------------------------------------------------------------ answers that are not answers
def test_optimal_that_cannot_hold_is_infeasible(capsys):
    """The paper's motors cannot hold the arm against gravity (86 N m needed at the start,
    25 N m available): the optimal program says so before solving."""
    assert main(["--gravity", "9.81", "--method", "optimal"]) == 3
    out, err = capsys.readouterr()
    assert out.splitlines()[2].split()[:3] == ["fig5", "optimal", "infeasible"]
    assert one_line(err) and "cannot hold the arm at rest at q0 (t = 0)" in err
    assert "joint joint1 at t = 0.000 s needs 86.172 N m without payload" in err


@pytest.mark.slow
def test_optimal_that_failed_is_not_converged(capsys, tmp_path):
    """Velocity limits of 1 rad/s on the paper's arm: IPOPT (the default) solves the program
    on 20, 40 and 80 knots, an answer within the bound, checked open loop. (SLSQP's 'at
    least' on the same program, its refinement stopped where its line search gives up, is
    test_real_arms' test_optimal_program_obeys_the_velocity_limit, through the API: its
    80-knot mesh alone took 100-300 s here; the command line's '>=' and exit 0 for an 'at
    least' answer of every method is test_at_the_bound_is_at_least_everywhere.)"""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(bundled_urdf_path().read_text().replace('velocity="10"', 'velocity="1.0"'))
    args = ["--urdf", str(urdf), "--payload-frame", "payload", "--gravity", "0"]
    args += ["--q0", "0.54245,1.88862", "--qf", "1.327848,1.88862", "--duration", "1.2"]
    assert main([*args, "--method", "optimal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    details = data["result"]["details"]
    assert data["status"] == "found" and details["refinement"][0][0] == 20
    assert details["estimated_gap"] < 2.5e-3 and details["knots"] == details["refinement"][-1][0]
    assert details["max_violation"] <= 1e-6 and details["residual"] <= 5e-3
    assert data["result"]["capacity"] < 57.0  # below the capacity without the limits


def test_at_the_bound_is_at_least_everywhere(capsys, tmp_path):
    args = ["--upper", "5", "--max-upper", "5", "--resolution", "1"]
    assert main(args) == 0
    assert capsys.readouterr().out.splitlines()[2].split()[2:4] == [">=", "5.00"]
    assert main([*args, "--json", "--out", str(tmp_path / "o")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "at_least" and data["result"]["at_least"] is True
    assert data["result"]["capacity"] == 5.0
    saved = json.loads((tmp_path / "o" / "result.json").read_text())
    assert saved["status"] == "at_least"


def test_figure_titles_say_at_least():
    from payload.problem.capacity import Binding, Capacity
    from payload.problem.status import Status

    why = Binding(None, None, "")
    c = Capacity("bisection", Status.AT_LEAST, 5.0, why, None, 0.1, 2)
    assert c.title() == "capacity >= 5.00 kg" and c.cell() == ">= 5.00"
    c = Capacity("optimal", Status.NOT_CONVERGED, None, why, None, 0.1, 1)
    assert c.title() == "not converged" and c.cell() == "not converged"


def test_absurd_joint_values_are_refused_without_warnings():
    p = run("--method", "trajectory", "--qf", "1e300,1")
    assert p.returncode == 2 and one_line(p.stderr)
    assert "qf[0] = 1e+300 is beyond the largest joint value accepted" in p.stderr
    assert "Warning" not in p.stderr and p.stdout == ""


def test_json_always_one_object_with_a_status(capsys):
    assert main(["--scenario", "fig7", "--json"]) == 3
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "infeasible_at_zero" and data["result"]["capacity"] is None
    assert "infeasible even without payload" in data["result"]["binding"]["reason"]
    assert main(["--kp", "-5", "--json"]) == 2
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "error" and "gain kp must be > 0" in data["error"]
    p = run("--duration", "abc", "--json")
    assert p.returncode == 2 and json.loads(p.stdout)["status"] == "error"


# ------------------------------------------------------------------ bounded work
@pytest.mark.parametrize(
    "args, message",
    [
        (["--duration", "1e9"], "duration must be in [0.001, 100] s"),
        (["--hold", "1e9"], "hold must be in [0, 100] s"),
        (["--method", "trajectory", "--duration", "1e5"], "duration must be in [0.001, 100] s"),
        (["--kp", "1e12"], "gain kp must be at most 1e+06"),
        (["--kv", "1e9"], "gain kv must be at most 100000"),
        (["--motor-slope", "1e7"], "speed-torque slope K2 must be in [0, 10000] N m s/rad"),
        (["--method", "optimal", "--duration", "1e-6"], "duration must be in [0.001, 100] s"),
        (["--resolution", "1e-300"], "resolution must be in [1e-06, 60] kg"),
        (["--upper", "1e300"], "upper must be in (0, 100000] kg"),
        (["--gravity", "-1"], "gravity must be a magnitude in [0, 1000] m/s^2"),
    ],
)
def test_runaway_inputs_are_refused_up_front(capsys, args, message):
    start = time.perf_counter()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and one_line(err)
    assert time.perf_counter() - start < 5.0


def _toolkit_frame(err: str) -> bool:
    """True when a traceback passes through one of the toolkit's files."""
    return re.search(r'File "[^"]*[/\\](payload|adaptive|robot)[/\\][^"]*\.py"', err) is not None


def test_the_guard_tells_the_interpreters_start_up_from_the_toolkit():
    site = (
        'Traceback (most recent call last):\n  File "<frozen site>", line 626, in main\n'
        "KeyboardInterrupt\n"
    )
    ours = (
        'Traceback (most recent call last):\n  File "/x/payload/cli/entry.py", line 9, in main\n'
        "KeyboardInterrupt\n"
    )
    assert not _toolkit_frame(site) and _toolkit_frame(ours)


SWALLOWER = """
import sys, time
print("ready", flush=True)
try:  # as a C extension's initialisation can: the interrupt cleared, silently
    time.sleep(5)
except BaseException:
    pass
time.sleep(5)
"""
ENTRY = """
import signal, sys
sys.path.insert(0, sys.argv[1])
from payload.cli import entry
signal.signal(signal.SIGINT, entry._interrupt)
try:
    import swallower
    print("not interrupted")
except KeyboardInterrupt:
    print("interrupted")
"""


def test_an_interrupt_an_import_swallows_is_raised_again(tmp_path):
    """The entry point's handler, when an interrupt lands in an import that clears it (the
    one flaky CI failure: exit 0 after a Ctrl-C at 0.4 s, the sweep run to its end): it is
    raised again 0.1 s later and ends the import; without that the import's next 5 s run."""
    (tmp_path / "swallower.py").write_text(SWALLOWER)
    p = subprocess.Popen([sys.executable, "-c", ENTRY, str(tmp_path)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=interruptible)  # fmt: skip
    assert p.stdout.readline().strip() == "ready"
    start = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert out.strip() == "interrupted", err
    assert time.monotonic() - start < 4.0  # not the import's remaining 5 s
    # and a run that ends after its handler ran (the interrupt swallowed anywhere) is
    # answered as an interrupt, not with the run's own exit code
    late = ("from payload.cli import entry\nentry._INTERRUPTS.append(2)\n"
            "raise SystemExit(entry.main(['--version']))")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", late], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130 and r.stderr == "max-payload: interrupted\n"


@pytest.mark.parametrize("interrupted", [True, False])
def test_what_an_interrupt_turns_into_is_the_interrupt(interrupted):
    """An exception that is not a KeyboardInterrupt after the handler ran (importlib's
    KeyError when a Ctrl-C lands in a module lock's acquire, CPython 3.11; seen in a test
    run at 0.05 s) is answered as the interrupt; without an interrupt it is not hidden."""
    code = ("import payload.cli\nfrom payload.cli import entry\n"
            "def broken(argv):\n    raise KeyError(140360216873856)\n"
            "payload.cli.main = broken\n"
            f"{'entry._INTERRUPTS.append(2)' if interrupted else ''}\n"
            "raise SystemExit(entry.main([]))")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    if interrupted:
        assert r.returncode == 130 and r.stderr == "max-payload: interrupted\n"
    else:
        assert r.returncode == 1 and "KeyError: 140360216873856" in r.stderr


@pytest.mark.parametrize("delay", [0.05, 0.2, 0.4, 0.8, 1.5])
def test_ctrl_c_at_any_moment_is_one_line_and_130(delay):
    """SIGINT while the interpreter loads Pinocchio, and during the search. Under load an
    early one can land in Python's own start-up (<frozen site>, its .pth files, runpy, before
    the entry point's handler runs): that is not the toolkit's to catch, so the try is
    repeated with the signal 50 ms later each time, up to eight times, until it lands in the
    toolkit's own code (on a loaded 2-core machine the start-up alone can outlast 0.05 s)."""
    wait = delay
    for _ in range(8):
        p = subprocess.Popen(
            # the sweep in the Python loop: about 10 s, so that every delay lands before it
            # ends (compiled, it ends in about 1.5 s now that the command starts in 0.4 s)
            [sys.executable, "-m", "payload", "--method", "sweep", "--engine", "python"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=interruptible,
        )
        time.sleep(wait)
        p.send_signal(signal.SIGINT)
        _out, err = p.communicate(timeout=60)
        # a traceback with no frame of the toolkit's own files was interrupted in the
        # interpreter's start-up, before the entry point's handler existed; a frame of
        # payload/, adaptive/ or robot/ is the toolkit's own, and fails the test below
        early = ("Traceback" in err or "Fatal Python error" in err) and not _toolkit_frame(err)
        # killed by the signal itself, silent: it came before the interpreter had installed
        # any handler of its own (its start-up), as under load at 0.05 s (CI, stop 46)
        early = early or (p.returncode == -signal.SIGINT and not err)
        if early:
            wait += 0.05
            continue
        break
    assert p.returncode == 130, err
    assert err == "max-payload: interrupted\n"


# ------------------------------------------------------------------ invalid physics, named
def test_invalid_urdf_through_the_cli(tmp_path):
    bad = tmp_path / "arm.urdf"
    bad.write_text(bundled_urdf_path().read_text().replace('iyy="0.416739"', 'iyy="-0.2"', 1))
    p = run("--urdf", str(bad), "--q0", "0,0", "--qf", "1,1", "--duration", "1")
    assert p.returncode == 2 and one_line(p.stderr) and TRACE not in p.stderr
    assert "link 'link1'" in p.stderr and "not positive semi-definite" in p.stderr


def test_hints_use_the_cli_names(capsys):
    base = ["--q0", "0,0", "--qf", "0.3,0.2", "--duration", "1.5", "--gravity", "0"]
    assert main(["--robot", "double_pendulum", "--payload-frame", "link2", *base]) == 2
    err = capsys.readouterr().err
    assert "give --effort-limit" in err and "effort_limit=" not in err
    from robot import Arm

    urdf = Arm.from_example_robot_data("panda").source  # --urdf: no default lock of fingers
    panda = ["--urdf", urdf, "--payload-frame", "panda_hand", "--q0", "0", "--qf", "0"]
    assert main([*panda, "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "--lock panda_finger_joint1=0.0,panda_finger_joint2=0.0" in err and "lock={" not in err


# ------------------------------------------------------------------ output as a whole set
def test_interrupted_set_leaves_the_old_one(tmp_path):
    target = tmp_path / "out"
    with ResultSet(target) as out:
        (out.path / "result.json").write_text("old")
    with pytest.raises(KeyboardInterrupt), ResultSet(target) as out:
        (out.path / "result.json").write_text("new")
        raise KeyboardInterrupt
    assert (target / "result.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no partial set left


def test_a_reader_never_sees_a_mixed_set(tmp_path):
    """Writers replace a two-file set 200 times while a reader opens the folder and reads
    both files through it: the two always come from the same set (a folder opened just
    before its set was replaced may lose its files, never mix them), and the target is
    never missing."""
    target = tmp_path / "out"
    with ResultSet(target) as out:
        for name in ("a", "b"):
            (out.path / name).write_text("0")
    stop = threading.Event()
    mixed = []

    def reader():
        while not stop.is_set():
            try:
                fd = os.open(target, os.O_RDONLY | os.O_DIRECTORY)
            except FileNotFoundError:
                mixed.append("missing")
                continue
            try:
                texts = []
                for name in ("a", "b"):
                    with open(os.open(name, os.O_RDONLY, dir_fd=fd)) as fh:
                        texts.append(fh.read())
                if texts[0] != texts[1]:
                    mixed.append(texts)
            except FileNotFoundError:
                pass  # the folder it opened was an old set, removed since: read again
            finally:
                os.close(fd)

    thread = threading.Thread(target=reader)
    thread.start()
    try:
        for k in range(1, 201):
            with ResultSet(target) as out:
                for name in ("a", "b"):
                    (out.path / name).write_text(str(k))
    finally:
        stop.set()
        thread.join()
    assert mixed == []
    assert (target / "a").read_text() == "200"


@pytest.mark.slow
def test_concurrent_runs_each_leave_a_whole_set(tmp_path):
    target = tmp_path / "same"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "payload",
                "--scenario",
                name,
                "--resolution",
                "1",
                "--out",
                str(target),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name in ("fig5", "fig6")
    ]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    names = sorted(p.name for p in target.iterdir())
    assert names == sorted(["capacity.png", "motion.html", "result.json", MARKER])
    scenario = json.loads((target / "result.json").read_text())["scenario"]
    html = (target / "motion.html").read_text()
    assert scenario in ("fig5", "fig6") and len(html) > 100_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same"]


def test_out_refuses_a_folder_of_other_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "holds files max-payload did not write (notes.txt)" in err
    assert (tmp_path / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("kind", ["symlink", "dot", "mount"])
def test_out_refuses_links_the_current_folder_and_mount_points(tmp_path, capsys, kind, monkeypatch):
    if kind == "symlink":
        real = tmp_path / "real"
        real.mkdir()
        target = tmp_path / "link"
        target.symlink_to(real)
        said = "is a symbolic link"
    elif kind == "dot":
        monkeypatch.chdir(tmp_path)
        target = "."
        said = "names the current folder"
    else:
        target = "/dev/shm" if os.path.ismount("/dev/shm") else "/proc"
        said = "is a mount point"
    assert main(["--out", str(target)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and said in err and len(err.strip().splitlines()) == 1


def test_out_where_no_folder_can_be_made_is_refused_before_computing(tmp_path, capsys, monkeypatch):
    """--out inside a file system that takes no folders though its permissions say it is
    writable (/proc, for root; a read-only mount): one line naming --out and why, exit 2,
    before any computing (the set's scratch folder is tried first), nothing left behind."""
    import tempfile

    from payload.cli import single

    def refused(*args, **kwargs):
        raise OSError(30, "Read-only file system")

    ran = []
    monkeypatch.setattr(single, "run", lambda *a, **k: ran.append(a))
    monkeypatch.setattr(tempfile, "mkdtemp", refused)
    target = tmp_path / "set"
    assert main(["--out", str(target)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1, err
    assert f"cannot write beside --out {target}: Read-only file system in {tmp_path}" in err
    assert ran == [] and list(tmp_path.iterdir()) == []
    monkeypatch.undo()  # the same command computes where folders can be made
    assert main(["--out", str(target)]) == 0 and (target / "result.json").is_file()


def test_out_refuses_a_set_with_a_file_of_the_users(tmp_path, capsys):
    target = tmp_path / "out"
    with ResultSet(target) as out:
        (out.path / "result.json").write_text("{}")
    assert (target / MARKER).read_text().splitlines()[1:] == [MARKER, "result.json"]
    ResultSet(target).check()  # the set alone can be replaced
    (target / "my_notes.txt").write_text("mine")
    assert main(["--out", str(target)]) == 2
    assert "holds files max-payload did not write (my_notes.txt)" in capsys.readouterr().err
    assert (target / "my_notes.txt").read_text() == "mine"


def test_a_full_disk_leaves_no_partial_set(tmp_path, monkeypatch):
    import errno
    from pathlib import Path

    real = Path.write_text

    def full(self, *args, **kwargs):
        if self.name == MARKER:
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError, match="No space"), ResultSet(tmp_path / "out"):
        pass
    assert list(tmp_path.iterdir()) == []  # no .out.new-* folder


def test_missing_mesh_fails_before_computing(tmp_path, capsys):
    import example_robot_data  # noqa: F401 - the UR5's URDF

    from robot import Arm

    ur5 = Arm.from_example_robot_data("ur5", "tool0")
    urdf = tmp_path / "ur5.urdf"
    urdf.write_text(ur5.urdf_xml)
    args = ["--urdf", str(urdf), "--payload-frame", "tool0", "--q0", "0,-1,1,0,0,0"]
    args += ["--qf", "0.5,-1,1,0,0,0", "--duration", "3", "--out", str(tmp_path / "o")]
    start = time.perf_counter()
    assert main(args) == 2
    out, err = capsys.readouterr()
    assert out == "" and "mesh 'package://example-robot-data/robots/ur_description" in err
    assert "--package-dir" in err and time.perf_counter() - start < 10
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ the CLI as people type it
def test_negative_vectors_and_empty_items(capsys):
    assert main(["--q0", "-1.57,0", "--qf", "-1.2,0.3", "--resolution", "1", "--json"]) in (0, 3)
    data = json.loads(capsys.readouterr().out)
    assert data["task"]["q0"] == [-1.57, 0.0] and data["task"]["qf"] == [-1.2, 0.3]
    assert main(["--q0", "0.5,,1.9"]) == 2
    assert "(an empty value)" in capsys.readouterr().err
    assert main(["--payload-frame", ""]) == 2
    assert "expected a name, got an empty string" in capsys.readouterr().err


def test_help_and_version():
    p = run("--help")
    assert p.returncode == 0
    text = " ".join(p.stdout.split())
    assert "comma-separated, or one value for every joint" in text
    for method in ("bisection", "sweep", "trajectory", "optimal"):
        assert f"{method}:" in text
    for code in ("0 an answer", "2 bad input", "3 infeasible", "4 not converged", "130"):
        assert code in text
    assert "(default 0.005)" in text and "(default 1000)" in text
    p = run("--version")
    assert p.returncode == 0 and p.stdout.startswith("max-payload 0.")


def test_a_reader_that_leaves_ends_the_command_quietly():
    """``max-payload --list | head -0``: no "Broken pipe" line, no traceback, exit 141."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "payload", "--list"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # before the command has written anything
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=120) == 141
    assert err == ""


# ---------------------------------------------------------------- issue 20: numbers, --list
@pytest.mark.parametrize("value", ["1_2", "１２", "1.2 .5", "0x10"])
def test_numbers_are_ascii_decimals(value):
    p = run("--duration", value)
    assert p.returncode == 2 and p.stdout == ""
    assert len(p.stderr.strip().splitlines()) == 1 and repr(value) in p.stderr


def test_list_json_is_one_object():
    p = run("--list", "--json")
    assert p.returncode == 0
    data = json.loads(p.stdout)
    assert data["status"] == "found" and "fig5" in [s["name"] for s in data["scenarios"]]


def test_an_empty_payload_shape_is_an_error():
    p = run("--payload-shape", "")
    assert p.returncode == 2 and "empty" in p.stderr and len(p.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_one_value_serves_every_joint_for_q0_and_qf():
    """As the README says of vectors: --q0 0.5 is 0.5 for every joint (issue 25)."""
    one = run("--robot", "ur5", "--q0", "0.3", "--qf", "0.5", "--duration", "3",
              "--method", "trajectory", "--json")  # fmt: skip
    every = run("--robot", "ur5", "--q0", ",".join(["0.3"] * 6), "--qf", ",".join(["0.5"] * 6),
                "--duration", "3", "--method", "trajectory", "--json")  # fmt: skip
    assert one.returncode == every.returncode == 0, one.stderr
    a, b = json.loads(one.stdout), json.loads(every.stdout)
    assert a["task"] == b["task"] and a["result"]["capacity"] == b["result"]["capacity"]
    paper = run("--q0", "0.5", "--method", "trajectory", "--json")
    assert json.loads(paper.stdout)["task"]["q0"] == [0.5, 0.5]


@pytest.mark.slow
def test_a_robot_name_that_loads_another_model_says_so():
    """example-robot-data's ur3 loads ur5_robot.urdf (issue 25): the header names the file,
    one warning line says so; ur5 itself says nothing."""
    args = ["--q0", "0", "--qf", "0.3", "--duration", "3", "--method", "trajectory"]
    ur3 = run("--robot", "ur3", *args)
    assert ur3.returncode == 0
    assert "(ur3, payload at tool0; model ur5_robot.urdf;" in ur3.stdout.splitlines()[0]
    assert ur3.stderr.strip().splitlines() == [
        "max-payload: warning: example-robot-data's 'ur3' loads ur5_robot.urdf, a model named "
        "for another robot (upstream's choice): the numbers are that model's"
    ]
    ur5 = run("--robot", "ur5", *args)
    assert ur5.stderr == "" and "model " not in ur5.stdout.splitlines()[0]


@pytest.mark.slow
def test_lock_adds_to_the_gripper_locks_and_unlock_frees_them():
    """--lock holds more joints besides the automatic gripper locks; --unlock frees those
    (issue 25: on Baxter all four fingers had to be listed by hand)."""
    args = ["--robot", "panda", "--duration", "3", "--json"]
    task = ["--q0", "0,-0.5,0,-2,0,1.6", "--qf", "0.2,-0.3,0,-1.8,0,1.6", "--method", "trajectory"]
    more = run(*args, *task, "--lock", "panda_joint7=0.5")
    assert more.returncode == 0, more.stderr
    locked = json.loads(more.stdout)["arm"]["locked"]
    assert locked == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0, "panda_joint7": 0.5}
    args += ["--q0", "0", "--qf", "0.2"]
    freed = run(*args, "--unlock", "panda_finger_joint1,panda_finger_joint2")
    assert freed.returncode == 2 and "mimics 'panda_finger_joint1'" in freed.stderr
    wrong = run(*args, "--unlock", "panda_joint1")
    assert wrong.returncode == 2
    assert "automatic locks are panda_finger_joint1, panda_finger_joint2" in wrong.stderr
    paper = run("--unlock", "joint1")
    assert paper.returncode == 2 and "only by lock" in paper.stderr
