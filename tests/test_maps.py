"""Maps: cells equal single calls, the store resumes, Dask (embedded and a real scheduler),
monotonicity in T, the motors needed against closed forms."""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from conftest import interruptible

from adaptive import native
from payload import PayloadError, get_scenario
from payload.config.setup import from_options
from payload.maps import (
    MapResult,
    define_duration,
    define_motors,
    define_workspace,
    duration_map,
    local,
    motors_map,
    pairs_map,
    run_map,
    workspace_map,
)
from payload.maps.definition import parse_range, parse_shape
from payload.maps.motor_scale import scaled
from payload.maps.store import MapStore
from payload.methods.registry import run
from payload.methods.verdict import feasibility
from robot import Arm
from robot.ik import inverse_kinematics

FIG5 = get_scenario("fig5")
VALUES = ["status", "capacity", "at_least", "binding_joint", "binding_reason", "scale"]


def same_values(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Two maps' records agree exactly, cell by cell (times and workers aside)."""
    assert list(a["cell"]) == list(b["cell"])
    for column in VALUES:
        x, y = a[column].to_numpy(object), b[column].to_numpy(object)
        for k, (u, v) in enumerate(zip(x, y, strict=True)):
            floats = isinstance(u, float) and isinstance(v, float)
            both_nan = floats and math.isnan(u) and math.isnan(v)
            assert both_nan or u == v, f"cell {k}, {column}: {u!r} != {v!r}"


def same_capacity(single, value: float) -> bool:
    """A single call's capacity (None without one) is a record's (NaN without one)."""
    return (single.capacity is None and math.isnan(value)) or single.capacity == value


# ---------------------------------------------------------------------- cells = single calls
def test_workspace_cells_equal_single_calls():
    """Each cell is exactly the capacity of one max-payload run to that goal (IK by hand),
    a bisection cell's started from the answer of the cell before it in its row (``guess``),
    as the map does."""
    result = workspace_map(("bisection", "trajectory"), grid="5x5", workers=0)
    assert result.complete and result.status == "complete"
    assert len(result.frame) == 50
    grid = result.definition.grid
    assert grid["axes"] == "xz"  # the paper's arm moves in the x-z plane
    arm = Arm.paper()
    answered = result.frame[result.frame["capacity"].notna()]
    assert len(answered) >= 6
    for _, row in answered.iterrows():
        ik = inverse_kinematics(arm, [row["x"], row["y"], row["z"]], FIG5.q0,
                                attempt=native.ik_attempt(arm))  # the map's  # fmt: skip
        assert ik.success
        np.testing.assert_array_equal(ik.q, row["qf"])
        np.testing.assert_allclose(
            arm.payload_position(ik.q), [row["x"], row["y"], row["z"]], atol=1e-9
        )
        point, n = row["cell"] // 2, grid["shape"][-1]
        before = result.frame[(result.frame["cell"] // 2 == point - 1)
                              & (result.frame["method"] == row["method"])]  # fmt: skip
        guess = None
        if row["method"] == "bisection" and point % n and before.iloc[0]["status"] == "found":
            guess = float(before.iloc[0]["capacity"])
        single = run(from_options(FIG5, qf=ik.q.tolist(), guess=guess), row["method"])
        assert single.capacity == row["capacity"]
        assert single.status.value == row["status"]
    unreachable = result.frame[result.frame["status"] == "unreachable"]
    radius = np.hypot(unreachable["x"], unreachable["z"])
    assert ((radius > 0.65 - 1e-9) | (radius < 0.15 + 1e-9)).all()  # outside the annulus
    reached = result.frame[result.frame["status"] != "unreachable"]
    r = np.hypot(reached["x"], reached["z"])
    assert ((r <= 0.65 + 1e-9) & (r >= 0.15 - 1e-9)).all()


@pytest.mark.slow
def test_duration_cells_equal_single_calls_and_run_on_the_embedded_cluster():
    """The default backend (an embedded local cluster of processes) gives the plain loop's
    values exactly, and the cells ran in other processes."""
    definition = define_duration(("bisection", "trajectory"), durations="0.8:2.0:0.4")
    cluster = run_map(definition, workers=2, progress=False)
    plain = run_map(definition, workers=0)
    same_values(cluster.frame, plain.frame)
    pids = {w.rsplit(":", 1)[1] for w in cluster.frame["worker"]}
    assert str(os.getpid()) not in pids
    for _, row in plain.frame.iterrows():
        single = run(from_options(FIG5, duration=row["duration"]), row["method"])
        assert same_capacity(single, row["capacity"]) and single.status.value == row["status"]


def test_pairs_map_cells_equal_single_calls():
    pairs = [(FIG5.q0, FIG5.qf), (FIG5.qf, FIG5.q0), ([0.2, 1.5], [0.9, 1.2])]
    result = pairs_map(pairs, "trajectory", workers=0)
    for (q0, qf), (_, row) in zip(pairs, result.frame.iterrows(), strict=True):
        single = run(from_options(FIG5, q0=list(q0), qf=list(qf)), "trajectory")
        assert same_capacity(single, row["capacity"]) and single.status.value == row["status"]


def test_a_six_joint_arm_keeps_the_start_orientation():
    q0 = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]
    result = workspace_map(
        "trajectory", robot="ur5", q0=q0, qf=q0, duration=3.0, grid="3x3",
        extent=[[0.1, 0.5], [0.1, 0.5]], workers=0,
    )  # fmt: skip
    assert result.definition.grid["orientation"] == "kept"
    arm = Arm.from_example_robot_data("ur5")
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.array(q0))
    start = pin.updateFramePlacement(arm.model, data, arm.payload_frame_id).rotation.copy()
    ok = result.frame[~result.frame["status"].isin(["unreachable", "outside_limits"])]
    assert len(ok) >= 3
    for _, row in ok.iterrows():
        pin.forwardKinematics(arm.model, data, np.asarray(row["qf"]))
        goal = pin.updateFramePlacement(arm.model, data, arm.payload_frame_id)
        np.testing.assert_allclose(goal.rotation, start, atol=1e-9)
        np.testing.assert_allclose(goal.translation, [row["x"], row["y"], row["z"]], atol=1e-9)
        assert row["status"] in ("found", "infeasible_at_zero")


# ---------------------------------------------------------------------- the store
def test_store_resumes_and_refuses_another_map(tmp_path):
    store = tmp_path / "map"
    first = duration_map("trajectory", durations="1:2:0.5", store=store, workers=0, batch=1)
    assert first.complete and first.resumed == 0
    assert len(list(store.glob("part-*.parquet"))) == 3
    again = duration_map("trajectory", durations="1:2:0.5", store=store, workers=0)
    assert again.resumed == 3 and len(list(store.glob("part-*.parquet"))) == 3
    same_values(first.frame, again.frame)
    read = pd.read_parquet(store)  # pandas reads the store directly
    assert sorted(read["cell"]) == [0, 1, 2]
    with pytest.raises(PayloadError, match=r"holds another map \(its grid.durations differ\)"):
        duration_map("trajectory", durations="1:2.5:0.5", store=store, workers=0)
    with pytest.raises(PayloadError, match="methods"):
        duration_map("bisection", durations="1:2:0.5", store=store, workers=0)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(PayloadError, match="not a map store"):
        duration_map("trajectory", store=other, workers=0)


def test_one_store_one_writer(tmp_path):
    definition = define_duration("trajectory", durations="1,2")
    with MapStore(tmp_path / "s", definition):
        with pytest.raises(PayloadError, match="being written by another run"):
            MapStore(tmp_path / "s", definition)


def _cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "payload", "map", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=interruptible, **kwargs,
    )  # fmt: skip


def _wait_for_parts(store: Path, count: int, p: subprocess.Popen, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if len(list(store.glob("part-*.parquet"))) >= count:
            return
        assert p.poll() is None, p.communicate()
        time.sleep(0.05)
    raise AssertionError("no parts written")


@pytest.mark.slow
@pytest.mark.parametrize("how", ["kill", "ctrl-c"])
def test_a_stopped_map_resumes_to_the_uninterrupted_values(tmp_path, how):
    """Killed (SIGKILL) or interrupted (SIGINT to the process group, as a terminal's Ctrl-C)
    half-way on the embedded cluster: the store is valid, the next run computes only the
    rest, and every cell is there once with the values of an uninterrupted run."""
    store = tmp_path / "map"
    args = ["workspace", "--grid", "9x9", "--store", str(store), "--workers", "2", "--batch", "2"]
    p = _cli(*args)
    _wait_for_parts(store, 3, p)
    if how == "kill":
        p.kill()
    else:
        os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    done = len(pd.read_parquet(store))
    assert 0 < done < 81
    if how == "ctrl-c":  # one line: what the store kept, and that the same command resumes
        assert p.returncode == 130, err
        assert err == (
            f"max-payload: interrupted: the store {store} keeps the {done} finished cells of "
            "81; the same command resumes the map\n"
        )
    p = _cli(*args, "--json")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    summary = json.loads(out)
    assert summary["resumed"] == done and summary["recorded"] == 81
    frame = pd.read_parquet(store).sort_values("cell").reset_index(drop=True)
    assert sorted(frame["cell"]) == list(range(81))
    reference = workspace_map(grid="9x9", workers=0).frame
    same_values(frame, reference)


# ---------------------------------------------------------------------- a real scheduler
@pytest.mark.slow
def test_a_map_on_a_dask_scheduler_and_worker_of_their_own(tmp_path):
    """`dask scheduler` and `dask worker` as separate processes on 127.0.0.1; the CLI's
    --scheduler runs the map there, and says a clean goodbye (no CommClosedError traceback
    in the scheduler's log)."""
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    log = (tmp_path / "scheduler.log").open("w")
    scheduler = subprocess.Popen(
        [*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(file)], stdout=subprocess.DEVNULL, stderr=log,
    )  # fmt: skip
    worker = None
    try:
        end = time.monotonic() + 60
        address = ""
        while time.monotonic() < end:  # the scheduler creates its file, then writes it
            try:
                address = json.loads(file.read_text())["address"]
                break
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                time.sleep(0.1)
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
             "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"], **quiet,
        )  # fmt: skip
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
            worker_pids = set(client.run(os.getpid).values())
        p = _cli("duration", "--method", "trajectory", "--durations", "1,1.5,2",
                 "--scheduler", address, "--json")  # fmt: skip
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
        data = json.loads(out)
        assert data["status"] == "complete"
        used = {int(r["worker"].rsplit(":", 1)[1]) for r in data["records"]}
        assert used == worker_pids
        plain = duration_map("trajectory", durations="1,1.5,2", workers=0).frame
        assert [r["capacity"] for r in data["records"]] == list(plain["capacity"])
        time.sleep(1.0)  # the scheduler's log of the goodbye
        said = (tmp_path / "scheduler.log").read_text()
        assert "Remove client" in said and "CommClosedError" not in said, said[-2000:]
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=30)


def test_an_unreachable_scheduler_is_one_line(capsys, monkeypatch):
    from payload.cli import main
    from payload.maps import execute

    monkeypatch.setattr(execute, "CONNECT_TIMEOUT", 1.0)
    code = main(["map", "duration", "--method", "trajectory", "--durations", "1",
                 "--scheduler", "tcp://127.0.0.1:9"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'" in err


# ---------------------------------------------------------------------- physics
@pytest.mark.slow
def test_capacity_never_falls_as_the_motion_slows():
    """Trajectory: a slower quintic lowers every inertial and Coriolis torque (exactly:
    τ = M(q(s)) q'' / T^2 + ... along the same path); optimal: without gravity the arm holds
    any payload at rest, so the faster motion then rest is always possible."""
    durations = "1:2.2:0.3"  # five; the optimal program takes 10-13 s a cell past 2.2 s
    result = duration_map(("trajectory", "optimal"), durations=durations, workers=0, optimal_gap=0)
    for method in ("trajectory", "optimal"):
        rows = result.method(method)
        assert rows["status"].eq("found").all(), rows[["duration", "status"]]
        assert result.decreases(method) == []
        assert np.all(np.diff(rows["capacity"].to_numpy()) > 0)


@pytest.mark.slow
def test_capacity_with_gravity_never_falls_where_the_goal_can_be_held():
    arm_args = {"gravity": 9.81, "effort_limit": [120.0, 40.0]}
    result = duration_map(("trajectory", "optimal"), durations="1:3:0.5", workers=0, **arm_args)
    for method in ("trajectory", "optimal"):
        assert result.method(method)["status"].eq("found").all()
        assert result.decreases(method) == []


def test_motors_needed_along_the_quintic_is_the_closed_form(tmp_path):
    """One link, quintic from 0 to 1 rad in 1 s: τ = (I + m_l lc^2 + m l^2) q̈ + (m_l lc +
    m l) g cos q; the scale needed is max |τ| / U on the 1 ms samples."""
    from conftest import one_link_urdf

    urdf = one_link_urdf(tmp_path, length=0.5, mass=2.0, inertia=0.05, effort=10.0)
    m = 1.5
    result = motors_map(
        "trajectory", urdf=str(urdf), q0=[0.0], qf=[1.0], duration=1.0, payloads=[m],
        workers=0,
    )  # fmt: skip
    row = result.frame.iloc[0]
    t = np.linspace(0, 1, 1001)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    acc = 60 * t - 180 * t**2 + 120 * t**3
    inertia = 0.05 + 2.0 * 0.25**2 + m * 0.5**2
    tau = inertia * acc + (2.0 * 0.25 + m * 0.5) * 9.81 * np.cos(s)
    assert row["status"] == "found"
    assert abs(row["scale"] - np.abs(tau).max() / 10.0) < 1e-12
    assert abs(row["torque"][0] - np.abs(tau).max()) < 1e-11


def test_the_closed_loop_scale_is_a_closed_bracket():
    """Carried with the motors scaled by the answer, not 0.1 % below it."""
    definition = define_motors("bisection", payloads=[5.0])
    row = run_map(definition, workers=0).frame.iloc[0]
    setup = from_options(FIG5)
    s = row["scale"]
    ok = feasibility(setup.arm, setup.controller, setup.task, 5.0, motor=scaled(setup.motor, s))
    below = feasibility(
        setup.arm, setup.controller, setup.task, 5.0, motor=scaled(setup.motor, s * 0.998)
    )
    assert ok.feasible and not below.feasible
    np.testing.assert_allclose(row["torque"], np.abs(ok.simulation.tau).max(axis=0))
    assert np.all(np.asarray(row["torque"]) <= s * setup.motor.stall + 1e-9)


# ---------------------------------------------------------------------- input and output
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: parse_shape("0x3"), "two or three counts from 1 to 1000"),
        (lambda: parse_range("3:1:0.1", "duration", 0, 10, "s"), "stop >= start"),
        (lambda: parse_range("0:200:0.1", "duration", 0.001, 100, "s"), "outside"),
        (lambda: define_workspace(axes="xq"), "distinct letters of x, y, z"),
        (lambda: define_workspace(elbow="sideways"), "'up' or 'down'"),
        (
            lambda: define_workspace(elbow="up", robot="ur5", q0=[0] * 6, qf=[0] * 6, duration=2),
            "2-joint arm",
        ),
        (lambda: define_duration("fastest"), "no capacity method 'fastest'"),
        (lambda: define_motors(payloads=[-1.0]), "masses >= 0"),
        (lambda: run_map(define_duration("trajectory"), workers=-1), "from 0"),
    ],
)
def test_bad_map_input_is_named(call, message):
    with pytest.raises(PayloadError, match=message):
        call()


@pytest.mark.slow
def test_cli_map_json_and_figures(tmp_path):
    from payload.cli import main

    out = tmp_path / "figures"
    p = subprocess.run(
        [sys.executable, "-m", "payload", "map", "workspace", "--grid", "4x4", "--workers", "0",
         "--method", "trajectory", "--json", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)
    assert data["status"] == "complete" and data["cells"] == 16 and len(data["records"]) == 16
    assert sorted(x.name for x in out.iterdir()) == [
        "cells.csv",
        "map.json",
        "map.png",
        "max-payload.set",
    ]
    assert main(["map", "duration", "--axes", "xz"]) == 2
    assert main(["map", "workspace", "--extent", "0,1,2"]) == 2


def test_figures_of_each_kind():
    import matplotlib.pyplot as plt

    from payload.maps import figures

    ws = workspace_map(("trajectory",), grid="6x6", workers=0)
    fig = figures.plot_workspace(ws, contours=(5.0,))
    assert len(fig.axes) == 2  # the panel and its colour bar
    plt.close(fig)
    du = duration_map(("trajectory",), durations="0.6,1,1.5", workers=0)
    fig = figures.plot_duration(du)
    assert fig.axes[0].get_lines()[0].get_xdata().tolist() == [1.0, 1.5]  # answers only
    plt.close(fig)
    mo = motors_map(("trajectory",), payloads=[2.0], workers=0)
    fig = figures.plot_motors(mo)
    heights = [p.get_height() for p in fig.axes[0].patches]
    assert heights[:2] == [25.0, 9.0] and heights[2:] == list(mo.frame.iloc[0]["torque"])
    plt.close(fig)


def test_the_motors_figure_draws_every_payload_and_its_speed_and_power():
    """Three payloads: a column each, with torque, speed and power rows; each panel has one
    bar per joint for the reference and per method, and the speed and power are the
    quintic's own peaks."""
    import matplotlib.pyplot as plt

    from payload.maps import figures

    mo = motors_map(("trajectory", "bisection"), payloads=[2.0, 5.0, 10.0], workers=0)
    fig = figures.plot_motors(mo)
    assert len(fig.axes) == 9
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [f"the motors {m:g} kg needs" for m in (2, 5, 10)]
    for ax in fig.axes[:6]:  # torque and speed: the reference and two methods, 2 joints
        assert len(ax.patches) == 6
    assert all(len(ax.patches) == 4 for ax in fig.axes[6:])  # power: no reference
    plt.close(fig)
    setup = from_options(FIG5)
    q, v, a = setup.task.quintic().sample(np.linspace(0, setup.task.duration, 1201))
    row = mo.frame[(mo.frame["method"] == "trajectory") & (mo.frame["payload"] == 5.0)].iloc[0]
    tau = setup.arm.torques(q, v, a, 5.0)
    np.testing.assert_allclose(row["speed"], np.abs(v).max(axis=0), rtol=1e-6)
    np.testing.assert_allclose(row["power"], np.abs(tau * v).max(axis=0), rtol=1e-3)


def test_the_workspace_figure_has_a_scale_per_method_and_a_legend():
    import matplotlib.pyplot as plt

    from payload.maps import figures

    ws = workspace_map(("trajectory", "bisection"), grid="5x5", workers=0)
    fig = figures.plot_workspace(ws)
    assert len(fig.axes) == 4  # two panels, two colour bars
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["unreachable or outside the limits", "infeasible without payload",
                      "no answer"]  # fmt: skip
    plt.close(fig)
    fig = figures.plot_workspace(ws, shared_scale=True)
    assert len(fig.axes) == 3
    plt.close(fig)


def test_a_failing_cell_is_recorded_and_the_others_are_answers(monkeypatch):
    from payload.maps import cells

    original = cells.run

    def flaky(setup, method):
        if abs(setup.task.duration - 1.5) < 1e-12:
            raise RuntimeError("boom")
        return original(setup, method)

    monkeypatch.setattr(cells, "run", flaky)
    result = duration_map("trajectory", durations="1,1.5,2", workers=0)
    assert list(result.frame["status"]) == ["found", "error", "found"]
    assert result.frame.iloc[1]["error"] == "RuntimeError: boom"
    assert result.status == "complete_with_failures" and result.failed == 1


@pytest.mark.slow
def test_a_batch_that_kills_its_worker_is_lost_and_the_others_are_answers():
    """A real worker process dies (os._exit) running one batch, on each worker that tries
    it: that batch's cells are recorded as lost, the rest are computed."""
    from payload.maps.execute import _on_dask

    definition = define_duration("trajectory", durations="1,1.5,2,2.5")

    def killer(text, cells, urdf_text):
        import os

        from payload.maps.cells import compute_batch

        if cells[0]["cell"] == 1:
            os._exit(1)
        return compute_batch(text, cells, urdf_text)

    records = []
    _on_dask(definition.to_json(), definition.cells(), records.extend, None, 2, 1, None, killer,
             definition)  # fmt: skip
    by_cell = {r["cell"]: r for r in records}
    assert sorted(by_cell) == [0, 1, 2, 3]
    assert by_cell[1]["status"] == "lost" and "worker died" in by_cell[1]["error"]
    assert [by_cell[k]["status"] for k in (0, 2, 3)] == ["found"] * 3


def _killer(text, cells, urdf_text):
    """compute_batch, but the batch of cell 1 kills its worker and that of cell 2 raises."""
    from payload.maps.cells import compute_batch

    if cells[0]["cell"] == 1:
        os._exit(1)
    if cells[0]["cell"] == 2:
        raise RuntimeError("a batch's own fault")
    return compute_batch(text, cells, urdf_text)


@pytest.mark.skipif(not local.available(), reason="the forked pool runs on Linux")
def test_the_local_pool_loses_only_the_batch_that_kills_its_worker():
    """On the forked pool: the batch that kills its worker (os._exit) is lost, even beside
    another batch in flight; one that raises is an error; the rest are the plain loop's
    answers, and no worker is left behind."""
    from payload.maps.execute import _failed

    definition = define_duration("trajectory", durations="1,1.5,2,2.5,3")
    records = []
    pool = local.LocalPool(2, _killer, definition.to_json(), None, records.extend, _failed)
    pool.run([[c] for c in definition.cells()])
    by_cell = {r["cell"]: r for r in records}
    assert sorted(by_cell) == [0, 1, 2, 3, 4]
    assert by_cell[1]["status"] == "lost" and "worker died" in by_cell[1]["error"]
    assert by_cell[2]["status"] == "error" and "a batch's own fault" in by_cell[2]["error"]
    plain = run_map(definition, workers=0).frame.set_index("cell")
    for k in (0, 3, 4):
        assert by_cell[k]["status"] == "found"
        assert by_cell[k]["capacity"] == plain.loc[k, "capacity"]
    assert multiprocessing.active_children() == []


def test_read_a_store(tmp_path):
    duration_map("trajectory", durations="1,2", store=tmp_path / "s", workers=0)
    read = MapResult.read(str(tmp_path / "s"))
    assert read.complete and read.definition.kind == "duration"


def test_the_progress_line_says_done_total_rate_and_time_left():
    import io

    from payload.maps.progress_bar import MapProgress

    stream = io.StringIO()
    bar = MapProgress(100, 20, "workspace", stream=stream)
    time.sleep(0.05)
    bar.update(30)
    line = stream.getvalue().split("\r")[-1]
    assert "50/100 cells" in line and "cells/s" in line and "left" in line
    rate = float(line.split("cells, ")[1].split(" cells/s")[0])
    assert 0 < rate < 30 / 0.05 + 1  # 30 new cells in at least 0.05 s
    bar.close()


def test_a_worker_without_the_urdf_file_builds_the_arm_from_its_text(tmp_path):
    """A remote worker has no copy of the user's URDF: the batch carries its text."""
    from conftest import one_link_urdf

    from payload.maps.cells import compute_batch

    urdf = one_link_urdf(tmp_path)
    definition = define_duration(
        "trajectory", urdf=str(urdf), q0=[0.0], qf=[1.0], duration=1.0, durations="1,2"
    )
    text = urdf.read_bytes()
    here = compute_batch(definition.to_json(), definition.cells(), text)
    urdf.unlink()  # as on a machine that never had it
    from payload.maps import cells

    cells._ARMS.clear()
    there = compute_batch(definition.to_json(), definition.cells(), text)
    assert [r["status"] for r in there] == ["found", "found"]
    assert [r["capacity"] for r in there] == [r["capacity"] for r in here]


def test_a_urdf_edited_after_the_definition_is_refused(tmp_path):
    """The definition holds the URDF's hash: a file changed since is not mapped silently."""
    from conftest import one_link_urdf

    urdf = one_link_urdf(tmp_path)
    definition = define_duration(
        "trajectory", urdf=str(urdf), q0=[0.0], qf=[1.0], duration=1.0, durations="1,2"
    )
    assert run_map(definition, workers=0, progress=False).complete
    urdf.write_text(urdf.read_text().replace("<robot", "<!-- edited -->\n<robot", 1))
    with pytest.raises(PayloadError, match="changed since the map was defined"):
        run_map(definition, workers=0, progress=False)


def test_cli_pairs_from_a_file_and_its_errors(tmp_path, capsys):
    from payload.cli import main

    pairs = tmp_path / "pairs.json"
    pairs.write_text(json.dumps([[list(FIG5.q0), list(FIG5.qf)]]))
    assert main(["map", "pairs", "--pairs", str(pairs), "--method", "trajectory",
                 "--workers", "0", "--json"]) == 0  # fmt: skip
    data = json.loads(capsys.readouterr().out)
    assert data["records"][0]["capacity"] == run(from_options(FIG5), "trajectory").capacity
    assert main(["map", "pairs", "--pairs", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read --pairs" in err
    pairs.write_text("[[1, 2]]")
    assert main(["map", "pairs", "--pairs", str(pairs)]) == 2
    assert "pairs must be" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extent", "named"),
    [
        ([[1.0, 0.0], [0.0, 1.0]], "along x must be (low, high) in m, two finite numbers with "
                                   "low <= high, got [1.0, 0.0]"),
        ([[0.0, 1.0], [0.0, float("nan")]], "along z must be"),
        ([[0.0, 1.0, 2.0], [0.0, 1.0]], "along x must be"),
        ([[0.0, 1.0]], "one (low, high) in m per axis of 'xz', got [[0.0, 1.0]]"),
        ("far", "per axis of 'xz', got 'far'"),
        ([[0.0, "a"], [0.0, 1.0]], "per axis of 'xz'"),
    ],
)  # fmt: skip
def test_a_bad_extent_is_named_with_its_axis(extent, named):
    """A workspace map's extent: one (low, high) per axis of the grid, finite, low <= high;
    otherwise the package's error names the axis and the values (not an unpacking error)."""
    with pytest.raises(PayloadError) as caught:
        define_workspace(grid="3x3", axes="xz", extent=extent)
    assert named in str(caught.value)
    good = define_workspace(grid="3x3", axes="xz", extent=[[0.0, 0.0], [-1, 1]])
    assert good.grid["extent"] == [[0.0, 0.0], [-1.0, 1.0]]
