"""Trust III: the inputs added since the last hardening (load files, logs, excite, diagram,
the store's manifest, the drives), each refused in one line with exit 2, none answered
with a wrong number, none running without bound."""

import json
import os
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload.identification.log import LogError, read_log
from payload.loads.bodies import LoadFileError, read_load_file
from robot import Arm
from robot.drives import read_drives_file
from robot.exceptions import ModelError


def _cli(*args, timeout=120):
    out = subprocess.run(
        [sys.executable, "-m", "payload", *args], capture_output=True, text=True,
        timeout=timeout, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    return out


def _one_line(out, code=2):
    assert out.returncode == code, (out.returncode, out.stdout[-500:], out.stderr[-500:])
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


PART = """[[body]]
name = "part"
mass = "search"
shape = "box"
size = [0.1, 0.1, 0.1]
"""


@pytest.mark.parametrize(
    "body, words",
    [
        ('name = "g"\nmass = 1.0\ninertia = [1.2e-3, 1.2e-3, 6e-4, 5, 5, 5]\n',
         "is not positive semi-definite"),
        ('name = "g"\nmass = 1.0\ninertia = [1, 1, 5, 0, 0, 0]\n', "triangle inequality"),
        ('name = "g"\nmass = 1.0\ninertia = [-1, 1, 1, 0, 0, 0]\n', "(g)"),
        ('name = "g"\nmass = 1.0\nshape = ["box"]\nsize = [1, 1, 1]\n', "shape must be one of"),
        ('name = "g"\nmass = 1.0\ninertia = [1e-3, 1e-3, 1e-3, 0, 0, 0]\ncom = [1e300, 0, 0]\n',
         "beyond 100 m"),
    ],
)  # fmt: skip
def test_a_bad_load_body_is_one_line_naming_it(tmp_path, body, words):
    path = tmp_path / "load.toml"
    path.write_text("[[body]]\n" + body + PART)
    with pytest.raises(LoadFileError, match="body") as err:
        read_load_file(path)
    assert words in str(err.value) and "\n" not in str(err.value)
    line = _one_line(_cli("--robot", "ur5", "--method", "static", "--load", str(path)))
    assert words in line


def test_deep_toml_and_fifos_and_devices_are_refused(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(LoadFileError, match=r"nested too deeply|not TOML"):
        read_load_file(deep)
    inline = tmp_path / "inline.toml"
    inline.write_text("a = " + "{b = " * 2000 + "1" + "}" * 2000 + "\n")
    with pytest.raises(LoadFileError, match=r"nested too deeply|not TOML"):
        read_load_file(inline)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    arm = Arm.from_example_robot_data("ur5")
    for bad in (fifo, "/dev/zero", tmp_path):
        with pytest.raises(LoadFileError, match="not a regular file"):
            read_load_file(bad)
        with pytest.raises(LogError, match="not a regular file"):
            read_log(bad, arm)
        with pytest.raises(ModelError, match="not a regular file"):
            read_drives_file(bad, arm.joint_names)


def test_a_bom_is_read_in_toml_and_csv(tmp_path):
    path = tmp_path / "load.toml"
    path.write_text("\ufeff" + PART, encoding="utf-8")
    assert read_load_file(path).searched_name == "part"
    arm = Arm.from_example_robot_data("ur5")
    log = tmp_path / "log.csv"
    names = arm.joint_names
    header = ",".join(["t", *names, *(f"tau_{n}" for n in names)])
    rows = [",".join(str(x) for x in [k * 0.01] + [0.1] * 12) for k in range(30)]
    log.write_text("\ufeff" + header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    assert read_log(log, arm).t.shape == (30,)


@pytest.mark.parametrize(
    "content, words",
    [
        ('"' + "x" * 200_000 + "\n", "not CSV"),
        ("t,a\n" + "1,2\n" * 3, "no column|column"),
    ],
)
def test_a_bad_log_is_one_line(tmp_path, content, words):
    path = tmp_path / "log.csv"
    path.write_text(content)
    line = _one_line(_cli("identify", "--robot", "ur5", "--log", str(path)))
    assert any(w in line for w in words.split("|")), line


def test_huge_positions_in_a_log_are_refused_before_lapack(tmp_path):
    arm = Arm.from_example_robot_data("ur5")
    names = arm.joint_names
    header = ",".join(["t", *names, *(f"tau_{n}" for n in names)])
    rows = [",".join([str(k * 0.01)] + ["1e200"] * 6 + ["1.0"] * 6) for k in range(40)]
    path = tmp_path / "log.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    out = _cli("identify", "--robot", "ur5", "--log", str(path), "--json")
    line = _one_line(out)
    assert "q is 1e+200" in line
    assert json.loads(out.stdout)["status"] == "error"  # stdout stays JSON: no LAPACK line


@pytest.mark.parametrize(
    "args, words",
    [
        (["excite", "--robot", "ur5", "--duration", "1e9", "--out", "x.csv"], "--duration"),
        (["excite", "--robot", "ur5", "--seed", "-1", "--out", "x.csv"], "--seed"),
        (["excite", "--robot", "ur5", "--duration", "3000", "--rate", "9000", "--out", "x.csv"],
         "samples, more than"),
        (["excite", "--robot", "ur5", "--out", "/nonexist/x.csv"], "no folder /nonexist"),
        (["excite", "--robot", "ur5", "--out", "."], "is a folder"),
        (["diagram", "--robot", "ur5", "--samples", "0"], "--samples"),
        (["diagram", "--robot", "ur5", "--samples", "-1"], "--samples"),
        (["diagram", "--robot", "ur5", "--samples", "1000000000"], "--samples"),
        (["diagram", "--robot", "ur5", "--offsets", ",".join(["0.1"] * 5000)], "--offsets"),
        (["--robot", "ur5", "--law", "slotine-li", "--kp", "-5"], "takes no kp"),
        (["--robot", "ur5", "--law", "slotine-li", "--eps0", "-1"], "takes no eps0"),
        (["--robot", "ur5", "--law", "dcal", "--eps0", "1"], "takes no eps0"),
        (["--robot", "ur5", "--payload-com", "1e300,0,0", "--method", "trajectory"],
         "beyond 100 m"),
        (["--robot", "ur5", "--payload-com", "1e6,0,0", "--method", "trajectory"],
         "beyond 100 m"),
    ],
)  # fmt: skip
def test_bad_numbers_are_one_line_before_the_work(tmp_path, args, words):
    out = subprocess.run(
        [sys.executable, "-m", "payload", *args], capture_output=True, text=True, timeout=120,
        cwd=tmp_path, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    line = _one_line(out)
    assert words in line, line
    assert not os.path.exists("/nonexist")


def test_many_pairs_are_refused(tmp_path):
    pairs = tmp_path / "pairs.json"
    pairs.write_text(json.dumps([[[0.0] * 6, [0.1] * 6]] * 100_000))
    line = _one_line(_cli("diagram", "--robot", "ur5", "--pairs", str(pairs), "--duration", "2"))
    assert "more than the 1000 accepted" in line
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    assert "nested too deeply" in _one_line(
        _cli("diagram", "--robot", "ur5", "--pairs", str(deep), "--duration", "2")
    )


def test_a_negative_urdf_friction_is_refused_by_joint(tmp_path):
    from conftest import one_link_urdf

    path = one_link_urdf(tmp_path)
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        path.read_text().replace('velocity="10"/>', 'velocity="10"/>\n<dynamics friction="-0.39"/>')
    )
    with pytest.raises(ModelError, match=r"joint 'j'.*friction=\"-0.39\""):
        Arm.from_urdf(bad, "payload")


def test_repair_inertia_reports_against_the_original(tmp_path):
    from conftest import one_link_urdf

    path = one_link_urdf(tmp_path, inertia=0.05)
    text = path.read_text().replace('ixx="0.001"', 'ixx="0.2"')  # 0.001 + 0.05 < 0.2 > ...
    bad = tmp_path / "tri.urdf"
    bad.write_text(text)
    arm = Arm.from_urdf(bad, "payload", repair_inertia=True)
    note = next(w for w in arm.warnings if "balanced" in w)
    mean = (0.2 + 0.05 + 0.05) / 3
    assert f"0.2 -> {mean:.6g} ({100 * (mean - 0.2) / 0.2:+.3g} %)" in note, note


def _store_with_parts(tmp_path):
    store = tmp_path / "store"
    out = _cli("map", "workspace", "--grid", "4x4", "--workers", "0", "--method", "trajectory",
               "--store", str(store), "--batch", "4", timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return store


def test_the_store_reads_only_its_own_parts_and_checks_their_cells(tmp_path):
    from payload.maps.store import read_table

    store = _store_with_parts(tmp_path)
    manifest = store / "_manifest.json"
    data = json.loads(manifest.read_text())
    names = sorted(data["parts"])
    assert len(names) >= 2
    rows = read_table(store).num_rows
    (tmp_path / "outside.parquet").write_bytes((store / names[0]).read_bytes())
    forged = dict(data["parts"])
    forged["../outside.parquet"] = forged[names[0]]
    forged["/etc/passwd"] = forged[names[0]]
    manifest.write_text(json.dumps({"parts": forged}))
    assert read_table(store).num_rows == rows  # nothing read from outside the store
    # one part kept, its cells forged to cover the whole map, the rest deleted
    keep = names[0]
    entry = data["parts"][keep]
    entry = {"cells": list(range(16)), "sha256": entry["sha256"]}
    for name in names[1:]:
        (store / name).unlink()
    manifest.write_text(json.dumps({"parts": {keep: entry}}))
    out = _cli("map", "workspace", "--grid", "4x4", "--workers", "0", "--method", "trajectory",
               "--store", str(store), "--batch", "4", timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "-" not in out.stdout.split("cells")[1].split("\n")[0], out.stdout
    assert read_table(store).num_rows == 16
    assert sorted(read_table(store).column("cell").to_pylist()) == list(range(16))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.binary(max_size=400))
def test_any_bytes_as_a_drives_or_load_file_give_an_answer_or_one_error(tmp_path, data):
    path = tmp_path / "f.toml"
    path.write_bytes(data)
    arm_names = ["a", "b"]
    try:
        read_drives_file(path, arm_names)
    except ModelError as exc:
        assert "\n" not in str(exc)
    try:
        read_load_file(path)
    except LoadFileError as exc:
        assert "\n" not in str(exc)


@pytest.mark.parametrize("mass", ["1e-320", "1e308", "0"])
def test_an_absurd_fixed_mass_is_named(tmp_path, mass):
    path = tmp_path / "load.toml"
    path.write_text(f'[[body]]\nname = "gripper"\nmass = {mass}\n'
                    "inertia = [1e-3, 1e-3, 1e-3, 0, 0, 0]\n" + PART)  # fmt: skip
    line = _one_line(_cli("--robot", "ur5", "--method", "static", "--load", str(path)))
    assert "(gripper): mass must be a number in [1e-06, 10000] kg" in line, line


def test_a_diagram_whose_arm_cannot_hold_itself_says_so():
    """talos_arm's arm_left_2_joint needs more than its motor without payload: no point of
    the diagram is 0.00 kg 'found'; exit 3, as --method static says."""
    out = _cli("diagram", "--robot", "talos_arm", "--rated", "1", "--samples", "32", "--json")
    assert out.returncode == 3, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] == "infeasible_at_zero"
    assert all(p["status"] == "infeasible_at_zero" and p["capacity"] is None
               for p in data["points"])  # fmt: skip
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_killed_runs_staging_folder_is_swept_by_the_next_whole_write(tmp_path):
    """A killed --out run leaves .NAME.new-* behind (the old set stays whole); the next run
    that writes the set removes those older than an hour, not a younger one (another run's,
    perhaps still writing)."""
    stale = tmp_path / ".out.new-abc123"
    young = tmp_path / ".out.new-def456"
    for folder in (stale, young):
        folder.mkdir()
        (folder / "result.json").write_text("{}")
    old = 1e9
    os.utime(stale, (old, old))
    out = _cli("--method", "trajectory", "--out", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "out" / "result.json").is_file()
    assert not stale.exists() and young.exists()


_UR5 = {}


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.one_of(st.binary(max_size=600), st.text(alphabet='t,0123456789.-e\n"#x ', max_size=600)))
def test_any_bytes_as_a_log_pairs_or_manifest_give_an_answer_or_one_error(tmp_path, data):
    from payload.cli.diagram import _pairs
    from payload.exceptions import PayloadError
    from payload.maps.store import read_table

    raw = data.encode("utf-8") if isinstance(data, str) else data
    arm = _UR5.setdefault("arm", Arm.from_example_robot_data("ur5"))
    path = tmp_path / "f.csv"
    path.write_bytes(raw)
    for read, error in (
        (lambda: read_log(path, arm), LogError),
        (lambda: _pairs(path), PayloadError),
    ):
        try:
            read()
        except error as exc:
            assert "\n" not in str(exc)
    store = tmp_path / "store"
    store.mkdir(exist_ok=True)
    (store / "_manifest.json").write_bytes(raw)
    assert read_table(store).num_rows == 0  # a store with no parts reads none, whatever it says


def test_an_isotropic_inertia_has_kuka_angles_zero():
    import numpy as np

    from payload.loads.rigid import Load, rotation_zyx

    r = rotation_zyx(30.0, -20.0, 45.0)
    load = Load(2.0, np.array([0.0, 0.0, 0.1]), r @ np.diag([0.02, 0.02, 0.02]) @ r.T)
    kuka = load.kuka()
    assert (kuka["A"], kuka["B"], kuka["C"]) == (0.0, 0.0, 0.0)
    assert kuka["JX"] == pytest.approx(0.02, rel=1e-12)


def test_a_searched_body_with_neither_inertia_nor_shape_is_a_point(tmp_path):
    path = tmp_path / "load.toml"
    path.write_text('[[body]]\nname = "part"\nmass = "search"\ncom = [0.0, 0.0, 0.1]\n')
    load = read_load_file(path)
    assert load.searched.is_point and list(load.searched.com) == [0.0, 0.0, 0.1]
    by_file = _cli("--robot", "ur5", "--method", "static", "--load", str(path), "--json")
    by_com = _cli("--robot", "ur5", "--method", "static", "--payload-com", "0,0,0.1", "--json")
    assert by_file.returncode == by_com.returncode == 0, (by_file.stderr, by_com.stderr)
    a, b = (json.loads(o.stdout)["result"]["capacity"] for o in (by_file, by_com))
    assert a == pytest.approx(b, rel=1e-12)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.one_of(st.binary(max_size=400),
                 st.text(alphabet='<>/"= robtlinkdsaecF\x00&;', max_size=400)))  # fmt: skip
def test_any_bytes_as_collision_pairs_give_pairs_or_one_error(tmp_path, data):
    """--collision-pairs FILE.srdf: any bytes read as an SRDF disable pairs or are one
    line naming the file (Pinocchio's parser behind it)."""
    from robot.collision import build

    arm = _UR5.setdefault("arm", Arm.from_example_robot_data("ur5"))
    path = tmp_path / "pairs.srdf"
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    try:
        found = build(arm, path)
    except ModelError as exc:
        assert "\n" not in str(exc) and "pairs.srdf" in str(exc), str(exc)
    else:
        assert 0 < found.pairs <= 21  # UR5: at most every pair of its seven bodies


def test_a_log_of_too_many_rows_is_refused_before_parsing(tmp_path):
    """2e6 rows (more than MAX_LOG_ROWS): refused on the count of its lines, the same
    words as after parsing; a quoted field (which may span lines) leaves it to the parser."""
    from payload.identification.log import MAX_LOG_ROWS

    arm = _UR5.setdefault("arm", Arm.from_example_robot_data("ur5"))
    names = arm.joint_names
    header = ",".join(["t", *names, *(f"tau_{n}" for n in names)])
    path = tmp_path / "big.csv"
    path.write_text(header + "\n" + "0\n" * (MAX_LOG_ROWS + 1) + "# a comment\n\n")
    with pytest.raises(LogError, match=f"{MAX_LOG_ROWS + 1} samples, more than the"):
        read_log(path, arm)
    path.write_text(header + "\n" + "0\n" * MAX_LOG_ROWS + "# a comment\n\n")
    with pytest.raises(LogError, match="row 2 has 1 values"):  # within the count: parsed
        read_log(path, arm)


def test_the_side_by_side_table_runs_when_the_papers_law_cannot_take_the_options():
    """The bare command's paper-law row with options only the chosen law takes: that row
    says it was not run, the others answer (it stopped the whole table)."""
    out = _cli("--robot", "ur5", "--law", "slotine-li", "--estimate", "rigid", "--resolution",
               "0.5", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["results"]
    paper = next(r for r in rows if r["law"] == "adaptive-pd")
    assert paper["binding"]["reason"].startswith("not run: estimate 'rigid' is not one of")
    assert rows[0]["law"] == "slotine-li" and rows[0]["status"] == "found"
