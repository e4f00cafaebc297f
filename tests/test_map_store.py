"""A map's store trusts only what it wrote whole (issue 20): duplicated, truncated, empty,
garbage parts and parts with a column missing are set aside with one line each and their
cells computed again; a URDF is carried as its bytes, copied only into a private folder."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import warnings

import pandas as pd
import pytest

from payload.exceptions import PayloadError, StoreWarning
from payload.maps import define_duration, duration_map, run_map
from payload.maps.store import MANIFEST, MapStore

DURATIONS = "1:2.5:0.5"  # four cells


def _fresh(tmp_path):
    store = tmp_path / "map"
    first = duration_map("trajectory", durations=DURATIONS, store=store, workers=0, batch=1)
    assert first.complete and len(list(store.glob("part-*.parquet"))) == 4
    return store, first


def _resume(store):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", StoreWarning)
        again = duration_map("trajectory", durations=DURATIONS, store=store, workers=0)
    return again, [str(w.message) for w in caught if w.category is StoreWarning]


def _values(result):
    return result.frame.sort_values("cell")[["cell", "capacity"]].reset_index(drop=True)


def test_a_duplicated_part_is_read_once(tmp_path):
    store, first = _fresh(tmp_path)
    part = sorted(store.glob("part-*.parquet"))[0]
    shutil.copy(part, store / part.name.replace("part-", "part-9"))
    again, said = _resume(store)
    assert again.resumed == 4 and len(again.frame) == 4
    assert len(said) == 1 and "repeats cells already stored" in said[0]
    pd.testing.assert_frame_equal(_values(again), _values(first))
    assert len(pd.read_parquet(store)) == 4  # pandas too: the copy was set aside


@pytest.mark.parametrize(
    "damage",
    ["truncated", "empty", "garbage", "column missing", "bytes changed"],
)
def test_a_damaged_part_is_computed_again(tmp_path, damage):
    import pyarrow.parquet as pq

    store, first = _fresh(tmp_path)
    part = sorted(store.glob("part-*.parquet"))[1]
    data = part.read_bytes()
    if damage == "truncated":
        part.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        part.write_bytes(b"")
    elif damage == "garbage":
        part.write_bytes(os.urandom(len(data)))
    elif damage == "column missing":
        pq.write_table(pq.read_table(part).drop_columns(["capacity"]), part)
    else:  # a part whose bytes differ from the manifest's checksum, even if it still reads
        table = pq.read_table(part)
        pq.write_table(table, part, compression="gzip")
    again, said = _resume(store)
    assert len(said) == 1 and part.name in said[0] and "computed again" in said[0]
    assert again.resumed == 3 and again.complete
    pd.testing.assert_frame_equal(_values(again), _values(first))
    assert (store / f".damaged-{part.name}").exists()
    manifest = json.loads((store / MANIFEST).read_text())
    assert sorted(c for e in manifest["parts"].values() for c in e["cells"]) == [0, 1, 2, 3]


def test_a_part_not_in_the_manifest_is_taken_in_when_whole(tmp_path):
    """Killed between the part's rename and the manifest's: the part is whole, and kept."""
    store, _ = _fresh(tmp_path)
    manifest = json.loads((store / MANIFEST).read_text())
    name = sorted(manifest["parts"])[-1]
    del manifest["parts"][name]
    (store / MANIFEST).write_text(json.dumps(manifest))
    again, said = _resume(store)
    assert said == [] and again.resumed == 4


def test_a_folder_that_is_not_a_store_is_refused_in_one_line(tmp_path):
    definition = define_duration("trajectory", durations=DURATIONS)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "_definition.json").write_bytes(b"\xff\xfe not json")
    with pytest.raises(PayloadError, match="is not a map definition") as info:
        MapStore(bad, definition)
    assert "\n" not in str(info.value)


@pytest.mark.slow
def test_cli_says_what_was_set_aside(tmp_path):
    store = tmp_path / "map"
    args = [
        sys.executable,
        "-m",
        "payload",
        "map",
        "duration",
        "--method",
        "trajectory",
        "--durations",
        DURATIONS,
        "--store",
        str(store),
        "--workers",
        "0",
        "--batch",
        "1",
    ]

    def run():
        return subprocess.run(args, capture_output=True, text=True, timeout=300)

    assert run().returncode == 0
    sorted(store.glob("part-*.parquet"))[0].write_bytes(b"garbage")
    again = run()
    assert again.returncode == 0, again.stderr
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("max-payload map: warning: part ")


@pytest.mark.parametrize("variant", ["crlf", "latin-1"])
def test_a_urdf_whose_text_differs_from_its_bytes_maps(tmp_path, variant):
    from conftest import one_link_urdf

    urdf = one_link_urdf(tmp_path)
    text = urdf.read_text()
    if variant == "crlf":
        urdf.write_bytes(text.replace("\n", "\r\n").encode())
    else:
        urdf.write_bytes(text.replace("<robot", "<!-- caf\xe9 -->\n<robot", 1).encode("latin-1"))
    definition = define_duration(
        "trajectory", urdf=str(urdf), q0=[0.0], qf=[1.0], duration=1.0, durations="1,2"
    )
    result = run_map(definition, workers=0, progress=False)
    assert result.complete and list(result.frame["status"]) == ["found", "found"]


def test_a_worker_copies_the_urdf_into_a_private_folder(tmp_path):
    from conftest import one_link_urdf

    from payload.maps import cells

    urdf = one_link_urdf(tmp_path)
    data = urdf.read_bytes()
    definition = define_duration(
        "trajectory", urdf=str(urdf), q0=[0.0], qf=[1.0], duration=1.0, durations="1,2"
    )
    urdf.unlink()
    cells._ARMS.clear()
    arm = cells.arm_for(definition, data)
    folder = os.path.dirname(arm.source)
    assert folder != os.path.dirname(str(urdf)) and os.path.basename(folder).startswith(
        "payload-map-"
    )
    assert (os.stat(folder).st_mode & 0o777) == 0o700
    assert not os.path.islink(arm.source) and open(arm.source, "rb").read() == data
    assert cells.arm_for(definition, data) is arm  # built once per process and thread


@pytest.mark.slow
def test_an_mjcf_map_sends_its_model_and_refuses_a_changed_one(tmp_path):
    """An MJCF arm's map hashes the model's bytes and sends them as a URDF's: a worker
    without the file builds the arm from them (the same capacities as with the file), and a
    model changed since the definition is refused by name."""
    from pathlib import Path

    from payload.maps import cells

    model = tmp_path / "arm.xml"
    shutil.copy(Path(__file__).parent / "data" / "mjcf" / "actuated_arm.xml", model)
    nv = cells.make_arm(None, cells.ArmSpec(mjcf=str(model))).nv
    task = {"q0": [0.0] * nv, "qf": [0.5] * nv, "duration": 1.0, "durations": "1,2"}
    definition = define_duration("trajectory", mjcf=str(model), **task)
    assert definition.source_sha256 == hashlib.sha256(model.read_bytes()).hexdigest()
    here = run_map(definition, workers=0, progress=False)
    data = model.read_bytes()
    moved = tmp_path / "elsewhere.xml"
    model.rename(moved)
    cells._ARMS.clear()
    arm = cells.arm_for(definition, data)
    assert os.path.basename(os.path.dirname(arm.source)).startswith("payload-map-")
    away = [cells.compute_cell(definition, cell, arm) for cell in definition.cells()]
    assert [r["capacity"] for r in away] == list(here.frame["capacity"])
    moved.rename(model)
    model.write_bytes(data.replace(b"<mujoco", b"<!-- edited -->\n<mujoco", 1))
    with pytest.raises(PayloadError, match=r"the MJCF .* changed since the map was defined"):
        run_map(definition, workers=0, progress=False)


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        parent = todo.pop()
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    ppid = int(stat.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            if ppid == parent:
                out.append(int(entry))
                todo.append(int(entry))
    return out


@pytest.mark.slow
def test_killing_workers_repeatedly_keeps_every_cell(tmp_path):
    """kill -9 of the embedded pool's worker processes (forked: the map's own command
    line), five times: the map ends with every cell recorded (an answer, or 'lost' with
    exit 4), no traceback, no resource tracker's complaint."""
    import time

    store = tmp_path / "map"
    args = [sys.executable, "-m", "payload", "map", "workspace", "--grid", "21x21",
            "--store", str(store), "--workers", "2", "--batch", "2"]  # fmt: skip
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while not list(store.glob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.1)
    killed = 0
    with open(f"/proc/{p.pid}/cmdline", "rb") as cmdline:
        own = cmdline.read()
    for _ in range(5):
        for pid in _descendants(p.pid):
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
                    if cmdline.read() != own:  # a forked worker has its parent's
                        continue
                os.kill(pid, 9)
                killed += 1
            except OSError:
                pass
        time.sleep(0.5)
    _, err = p.communicate(timeout=300)
    assert killed > 0
    assert p.returncode in (0, 4), err
    assert "Traceback" not in err and "resource_tracker" not in err, err
    frame = pd.read_parquet(store)
    assert sorted(frame["cell"]) == list(range(441))
    lost = frame[frame["status"] == "lost"]
    assert (p.returncode == 4) == (len(lost) > 0)


def test_a_store_that_cannot_be_made_is_one_line(tmp_path, capsys, monkeypatch):
    """A store where no folder can be made (a read-only file system; /proc for root): the
    package's error naming the store and why, one line and exit 2 from the CLI."""
    from pathlib import Path

    from payload import PayloadError
    from payload.cli import main
    from payload.maps import define_workspace
    from payload.maps.store import MapStore

    def refused(self, *args, **kwargs):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(Path, "mkdir", refused)
    target = tmp_path / "store"
    with pytest.raises(PayloadError, match=r"^cannot make the map's store .*store: Read-only"):
        MapStore(target, define_workspace(grid="3x3"))
    code = main(["map", "workspace", "--grid", "3x3", "--workers", "0", "--store", str(target)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cannot make the map's store" in err[0], err
