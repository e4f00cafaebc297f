"""The ``max-payload`` command: its table, its JSON, its files and its bad-input exits."""

import json
import subprocess
import sys

import numpy as np
import pytest

from payload.cli import main


def run(*args):
    """The CLI as a user runs it: a separate process (python -m payload)."""
    return subprocess.run(
        [sys.executable, "-m", "payload", *args], capture_output=True, text=True, timeout=600
    )


def stderr_on_tty(*args):
    """The CLI with its stderr on a terminal (a pty): (the process, what stderr showed)."""
    import os
    import pty

    master, slave = pty.openpty()
    try:
        p = subprocess.run(
            [sys.executable, "-m", "payload", *args],
            stdout=subprocess.PIPE,
            stderr=slave,
            timeout=600,
            text=True,
        )
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
    return p, b"".join(chunks).decode(errors="replace")


def test_default_is_fig5_with_the_paper_number():
    p = run()
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].startswith("Fig. 5: quadrant I to II in 1.2 s")
    assert lines[1].split() == [
        "scenario",
        "method",
        "capacity",
        "[kg]",
        "paper",
        "[kg]",
        "simulations",
        "time",
        "[s]",
        "binding",
    ]
    row = lines[2].split()
    assert row[0] == "fig5" and row[1] == "bisection"
    capacity, paper = float(row[2]), float(row[3])
    assert paper == 5.5 and 0 < capacity < 60
    assert p.stderr == ""  # no progress bar when stderr is not a terminal


def test_json_keys(capsys):
    assert main(["--json", "--resolution", "0.1"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {
        "scenario",
        "title",
        "paper_capacity",
        "arm",
        "controller",
        "task",
        "result",
        "saturate",
    } <= set(data)
    res = data["result"]
    for key in ("method", "status", "capacity", "at_least", "binding", "evaluations", "wall_time"):
        assert key in res
    search = res["details"]
    for key in (
        "max_payload",
        "bracket",
        "evaluations",
        "stop_reason",
        "n_simulations",
        "monotonic",
    ):
        assert key in search
    assert res["capacity"] == search["max_payload"] and res["status"] == "found"
    assert res["evaluations"] == search["n_simulations"] == len(search["evaluations"])
    assert data["arm"]["effort_limit"] == [25.0, 9.0] and data["arm"]["gravity"] == 0.0


def test_trajectory_method(capsys):
    assert main(["--method", "trajectory", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["result"]["binding"]["joint"] == "joint1"
    assert data["result"]["details"]["binding_joint"] == "joint1"
    assert data["result"]["evaluations"] == 0


@pytest.mark.slow
def test_optimal_method_and_out(tmp_path, capsys):
    assert main(["--method", "optimal", "--json", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    opt = data["result"]["details"]
    assert opt["success"] and opt["max_violation"] <= 1e-6 and opt["residual"] < 0.005
    assert (tmp_path / "capacity.png").stat().st_size > 10_000


def test_sweep_agrees_with_bisection(capsys):
    assert main(["--json", "--resolution", "0.5"]) == 0
    bis = json.loads(capsys.readouterr().out)["result"]["capacity"]
    assert main(["--json", "--resolution", "0.5", "--method", "sweep"]) == 0
    sweep = json.loads(capsys.readouterr().out)["result"]["capacity"]
    assert abs(bis - sweep) <= 0.5


@pytest.mark.slow
def test_all_table():
    """--all: the four scenarios by every method (and the progress on a terminal's stderr)."""
    p, err = stderr_on_tty("--all")
    assert p.returncode == 0, err
    assert "--all [" in err and "fig7: optimal" in err
    rows = {line.split()[0]: line.split() for line in p.stdout.splitlines()[2:-1]}
    assert set(rows) == {"fig4", "fig5", "fig6", "fig7"}
    assert p.stdout.splitlines()[1].split()[:8] == [
        "scenario",
        "closed",
        "loop",
        "trajectory",
        "path",
        "optimal",
        "paper",
        "paper",
    ]
    # Fig. 7: neither the loop, the quintic nor the straight path can, another path can
    assert rows["fig7"][1:4] == ["infeasible", "infeasible", "infeasible"]
    assert float(rows["fig7"][4]) > 0
    assert rows["fig5"][5] == "5.5" and rows["fig6"][5] == "5.0"
    assert rows["fig4"][5:7] == ["5.4", "5.9"]
    assert rows["fig4"][1:5] == rows["fig5"][1:5]  # Fig. 4 is Fig. 5's task, solved once
    closed, quintic, path, optimal = (float(x) for x in rows["fig5"][1:5])
    assert closed <= quintic <= path <= optimal


def test_out_writes_files(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["--out", str(out), "--resolution", "0.5"]) == 0
    data = json.loads((out / "result.json").read_text())
    assert data["scenario"] == "fig5"
    png = (out / "capacity.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left


def test_other_robot(capsys):
    args = [
        "--robot",
        "double_pendulum",
        "--payload-frame",
        "link2",
        "--effort-limit",
        "30,12",
        "--q0",
        "0,0",
        "--qf",
        "0.3,0.2",
        "--duration",
        "1.5",
        "--gravity",
        "0",
        "--resolution",
        "0.5",
        "--json",
    ]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["arm"]["effort_limit"] == [30.0, 12.0]
    assert data["result"]["capacity"] > 0


def test_the_engine_option(capsys, monkeypatch):
    """--engine says which loop runs: the header names the Python loop when it runs (asked
    for, or because the compiled loop is not built), the JSON the loop that ran; both loops
    give the same capacity; compiled where it is not built is one clear error."""
    from adaptive import native
    from payload.exceptions import PayloadError

    answers = {}
    for engine in ("auto", "compiled", "python"):
        assert main(["--json", "--resolution", "0.1", "--engine", engine]) == 0
        data = json.loads(capsys.readouterr().out)
        assert data["engine_option"] == engine
        assert data["engine"] == ("python" if engine == "python" else "compiled")
        answers[engine] = data["result"]["capacity"]
    assert answers["auto"] == answers["compiled"] == answers["python"]
    assert main(["--resolution", "0.1", "--engine", "python"]) == 0
    assert "; Python loop)" in capsys.readouterr().out.splitlines()[0]
    assert main(["--resolution", "0.1"]) == 0
    assert "Python loop" not in capsys.readouterr().out
    # a package built without a compiler
    monkeypatch.setattr(native, "_native", None)
    monkeypatch.setattr(native, "BUILD_ERROR", "no compiled module (test)")
    assert main(["--resolution", "0.1"]) == 0
    assert "Python loop (the compiled loop is not built)" in capsys.readouterr().out
    monkeypatch.undo()
    # an arm the compiled loop cannot build runs in the Python loop, and the header says why

    def refuse(arm):
        raise native.Unsupported("joint type JointModelPlanar (test)")

    monkeypatch.setattr(native, "native_arm", refuse)
    assert main(["--json", "--resolution", "0.1"]) == 0
    assert json.loads(capsys.readouterr().out)["engine"] == "python"
    assert main(["--resolution", "0.1"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "Python loop (the compiled loop cannot build this arm: joint type" in header
    monkeypatch.undo()
    monkeypatch.setattr(native, "_native", None)
    monkeypatch.setattr(native, "BUILD_ERROR", "no compiled module (test)")
    assert main(["--engine", "compiled"]) == 2
    err = capsys.readouterr().err.strip()
    assert "engine 'compiled': no compiled module (test); use 'auto' or 'python'" in err
    assert len(err.splitlines()) == 1
    from payload import setup
    from payload.config.scenarios import get_scenario

    with pytest.raises(PayloadError, match="engine 'compiled'"):
        setup.from_options(get_scenario("fig5"), engine="compiled")


@pytest.mark.parametrize(
    "args, message, code",
    [
        (["--scenario", "fig9"], "no scenario 'fig9'; scenarios: fig4, fig5, fig6, fig7", 2),
        (["--duration", "abc"], "argument --duration: expected a number, got 'abc'", 2),
        (["--q0", "1,x"], "argument --q0: expected comma-separated numbers, got '1,x'", 2),
        (["--q0", "1,2,3"], "q0 has 3 values, two_link_payload has 2 joints (joint1, joint2)", 2),
        (
            ["--urdf", "/nope/arm.urdf", "--q0", "0", "--qf", "1", "--duration", "1"],
            "URDF file not found: /nope/arm.urdf",
            2,
        ),
        (["--payload-frame", "tool9"], "no frame 'tool9' in the model; frames: universe", 2),
        (["--scenario", "fig7"], "infeasible even without payload", 3),
        (["--method", "golden"], "argument --method: invalid choice: 'golden'", 2),
        (["--kp", "-5", "--resolution", "1"], "gain kp must be > 0", 2),
        (["--duration", "-1"], "duration must be in [0.001, 100] s, got -1.0", 2),
    ],
)
def test_bad_input_one_line_no_traceback(args, message, code):
    p = run(*args)
    assert p.returncode == code
    assert message in p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_json_is_strict():
    from payload.cli.result_files import to_json

    text = to_json({"margin": float("inf"), "x": [float("nan"), 1.0]})
    assert json.loads(text) == {"margin": None, "x": [None, 1.0]}


def test_progress_bar_only_on_a_terminal():
    """With stderr on a terminal the search shows its progress there; not with --json."""
    p, err = stderr_on_tty("--resolution", "1")
    assert p.returncode == 0 and "max payload (bisection) [" in err and "feasible" in err
    p, err = stderr_on_tty("--resolution", "1", "--json")
    assert p.returncode == 0 and "max payload (bisection)" not in err
    assert json.loads(p.stdout)["result"]["capacity"] > 0


def test_package_names_are_the_promised_objects():
    """Every name of payload.__all__ is importable and none is a submodule by mistake."""
    import importlib
    import types

    import payload

    for name in payload.__all__:
        obj = getattr(payload, name)
        assert not isinstance(obj, types.ModuleType), name
    importlib.import_module("payload.methods.closed_loop")  # importing a submodule changes nothing
    assert callable(payload.search) and callable(payload.feasibility)
    assert callable(payload.trajectory_capacity)


def test_an_infeasible_answer_writes_its_figure(tmp_path, capsys):
    """No answer, yet --out draws the planned motion with what failed marked."""
    out = tmp_path / "set"
    args = ["--robot", "ur5", "--q0=0,0,0,0,0,0", "--qf=3,0,0,0,0,0", "--duration", "0.5",
            "--method", "trajectory", "--out", str(out)]  # fmt: skip
    assert main(args) == 3
    assert sorted(p.name for p in out.iterdir()) == ["capacity.png", "max-payload.set",
                                                     "result.json"]  # fmt: skip
    assert (out / "capacity.png").stat().st_size > 10_000
    assert json.loads((out / "result.json").read_text())["status"] == "infeasible_at_zero"


def test_a_tree_robot_moves_the_chain_to_its_tip(capsys):
    args = ["--robot", "baxter", "--tip", "right_hand", "--method", "static"]
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["task"]["q0"]) == 7
    locked = data["arm"]["locked"]
    assert "left_s0" in locked and "head_pan" in locked and "right_s0" not in locked
    assert data["arm"]["payload_frame"] == "right_hand_link"
    assert main(args) == 0
    assert "the chain to right_hand moves (7 joints)" in capsys.readouterr().out
    assert main(["--robot", "baxter", "--tip", "nowhere"]) == 2
    assert "tip 'nowhere' is not a frame" in capsys.readouterr().err


def test_cartesian_goals_are_solved_by_ik(capsys):
    from robot import Arm

    arm = Arm.from_example_robot_data("ur5")
    goal, start = [0.4, 0.2, 0.5], [0.3, -0.3, 0.4]
    base = ["--robot", "ur5", "--method", "trajectory", "--json"]
    assert main([*base, "--q0=0,-1.57,1.57,0,0,0", "--goal", "0.4,0.2,0.5"]) == 0
    data = json.loads(capsys.readouterr().out)
    reached = arm.payload_positions(np.array([data["task"]["qf"]]))[0]
    assert np.linalg.norm(reached - goal) <= 1e-6
    assert "goal (0.4,0.2,0.5) by IK" in data["task_filled"] and "residual" in data["task_filled"]
    assert main([*base, "--start", "0.3,-0.3,0.4", "--seed=0,-1.2,1.2,0,0,0",
                 "--goal", "0.4,0.2,0.5", "--goal-rpy", "3.14159,0,0"]) == 0  # fmt: skip
    data = json.loads(capsys.readouterr().out)
    q0, qf = (np.array([data["task"][k]]) for k in ("q0", "qf"))
    assert np.linalg.norm(arm.payload_positions(q0)[0] - start) <= 1e-6
    assert np.linalg.norm(arm.payload_positions(qf)[0] - goal) <= 1e-6
    assert main(["--robot", "ur5", "--qf=0,0,0,0,0,0", "--goal", "0.4,0.2,0.5"]) == 2
    assert "give qf or goal" in capsys.readouterr().err
    assert main(["--robot", "ur5", "--goal", "3,0,0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the IK found no configuration" in err[0]


def test_a_scenario_whose_task_is_moved_has_no_paper_number(capsys):
    """--qf, or --goal by IK, on a scenario: the title says the task, the paper's column is
    empty (the paper's number is for its own task); the untouched scenario keeps both."""
    assert main(["--qf=1,1", "--method", "trajectory"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("two_link_payload: ") and "(fig5's arm)" in lines[0]
    assert lines[2].split()[3] == "-"
    assert main(["--goal", "0.3,0,0.3", "--method", "trajectory", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["paper_capacity"] is None and "goal (0.3,0,0.3) by IK" in data["task_filled"]
    assert main(["--method", "trajectory", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["paper_capacity"] == 5.5


def test_a_tree_robots_default_task_moves_the_chain_to_the_payload_frame(capsys):
    """baxter (two arms and a head): the default task moves the right arm's first three
    joints, where the payload sits, not head_pan and the left arm (model order); a serial
    arm's default task is unchanged (its first three joints)."""
    from payload.problem.default_task import goal_from, middle
    from robot import Arm

    baxter = Arm.from_example_robot_data("baxter")
    start = middle(baxter)
    moved = [baxter.joint_names[i] for i in np.flatnonzero(goal_from(baxter, start) != start)]
    assert baxter.payload_frame.startswith("right_")
    assert moved == ["right_s0", "right_s1", "right_e0"]
    ur5 = Arm.from_example_robot_data("ur5")
    start = middle(ur5)
    assert np.flatnonzero(goal_from(ur5, start) != start).tolist() == [0, 1, 2]


@pytest.mark.slow
def test_every_method_side_by_side(capsys):
    """--method all: one row per method on the same arm and task (the closed loop with the
    arm's default law and with the paper's), each one's share of the trajectory capacity,
    ordered as the methods' freedom orders them."""
    args = ["--robot", "ur5", "--duration", "1", "--method", "all"]
    assert main([*args, "--json"]) == 0
    table = json.loads(capsys.readouterr().out)["results"]
    assert [(r["method"], r["law"]) for r in table] == [
        ("bisection", "slotine-li"), ("bisection", "adaptive-pd"), ("trajectory", None),
        ("path", None), ("static", None), ("optimal", None)]  # fmt: skip
    rows = {r["method"] if r["law"] != "adaptive-pd" else "paper": r for r in table}
    cap = {m: r["capacity"] for m, r in rows.items()}
    assert cap["trajectory"] <= cap["path"] + 1e-9 <= cap["optimal"] + 2e-9
    assert cap["optimal"] <= cap["static"] + 1e-9
    assert cap["paper"] < cap["bisection"]  # the set-point law's step: the number to beat
    assert rows["trajectory"]["share_of_trajectory"] == 1.0
    assert rows["bisection"]["share_of_trajectory"] == pytest.approx(
        cap["bisection"] / cap["trajectory"])  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out[4:8]] == ["trajectory", "path", "static", "optimal"]
    assert out[2].split()[:3] == ["closed", "loop", "slotine-li"] and "100 %" in out[4]
    assert out[3].split()[:3] == ["closed", "loop", "adaptive-pd"]
    assert any(line.startswith("the spread:") for line in out)


def test_the_bare_command_on_a_real_arm_is_the_table_but_the_optimal(capsys):
    """max-payload --robot ur5 (no --method): the table of --method all without the optimal,
    the closed loop's result as --json's ``result`` and its exit code; --method NAME one row."""
    args = ["--robot", "ur5", "--duration", "1"]
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    methods = [(r["method"], r["law"]) for r in data["results"]]
    assert methods == [("bisection", "slotine-li"), ("bisection", "adaptive-pd"),
                       ("trajectory", None), ("path", None), ("static", None)]  # fmt: skip
    assert data["result"]["capacity"] == data["results"][0]["capacity"]
    assert data["result"]["load"]["mass"] == pytest.approx(data["result"]["capacity"])
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "--method all adds the optimal" in out and "the load at the closed loop's" in out
    assert main([*args, "--method", "trajectory", "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert "results" not in one and one["result"]["method"] == "trajectory"
    assert one["result"]["capacity"] == data["results"][2]["capacity"]
