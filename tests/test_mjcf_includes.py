"""MJCF models split over files (robot.mjcf.read_model): <include> followed as MuJoCo follows
it, the split model the same arm as the whole one, and the includes that cannot be
followed refused in one line naming the include."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_descriptions import mujoco_mass_matrix

from robot import Arm, ModelError
from robot.mjcf import MAX_INCLUDES, description_bytes, flattened_text, read_model

MJCF = Path(__file__).parent / "data" / "mjcf"
SPLIT = MJCF / "split" / "arm.xml"


def _same_arm(a, b, rng):
    assert a.joint_names == b.joint_names and a.payload_frame == b.payload_frame
    np.testing.assert_array_equal(a.effort_limit, b.effort_limit)
    for name in ("viscous", "coulomb", "armature"):
        np.testing.assert_array_equal(getattr(a.drives, name), getattr(b.drives, name))
    np.testing.assert_array_equal(a.position_limits, b.position_limits)
    for _ in range(5):
        q, v = rng.uniform(-1.5, 1.5, a.nv), rng.uniform(-2, 2, a.nv)
        np.testing.assert_allclose(a.mass_matrix(q, 1.3), b.mass_matrix(q, 1.3), rtol=0,
                                   atol=1e-15)  # fmt: skip
        np.testing.assert_allclose(a.torques(q[None], v[None], v[None], 1.3),
                                   b.torques(q[None], v[None], v[None], 1.3), rtol=0,
                                   atol=1e-13)  # fmt: skip


def test_a_split_model_is_the_whole_one():
    """tests/data/mjcf/split is actuated_arm.xml over five files (the defaults, the
    actuators, the bodies in parts/ and the hand nested in them): the same arm, its effort
    limits from the included actuators and its drives from the included defaults."""
    _same_arm(Arm.from_mjcf(SPLIT), Arm.from_mjcf(MJCF / "actuated_arm.xml"),
              np.random.default_rng(3))  # fmt: skip
    _, included = read_model(SPLIT)
    assert included == 4


def test_the_split_model_against_mujoco_itself():
    """MuJoCo compiles the same files (its own include rules) to the same mass matrix."""
    mujoco = pytest.importorskip("mujoco")
    arm = Arm.from_mjcf(SPLIT)
    model = mujoco.MjModel.from_xml_path(str(SPLIT))
    data = mujoco.MjData(model)
    assert [model.joint(i).name for i in range(model.njnt)] == arm.joint_names
    data.qpos[:] = [0.3, -0.7, 1.1]
    full = mujoco_mass_matrix(mujoco, model, data)
    mass = pin.crba(arm.model, arm.model.createData(), np.array([0.3, -0.7, 1.1]))
    np.testing.assert_allclose(mass, full, rtol=0, atol=1e-12)


def test_the_flattened_model_reads_the_same_from_anywhere(tmp_path):
    """What a map hashes and sends its workers: one file, the includes in it, its folders
    absolute; built from another folder it is the same arm, and editing an included file
    changes it (so a map refuses a model changed since it was defined)."""
    flat = description_bytes(SPLIT)
    assert b"<include" not in flat and description_bytes(MJCF / "actuated_arm.xml") == (
        MJCF / "actuated_arm.xml").read_bytes()  # fmt: skip
    elsewhere = tmp_path / "worker" / "arm.xml"
    elsewhere.parent.mkdir()
    elsewhere.write_bytes(flat)
    _same_arm(Arm.from_mjcf(elsewhere), Arm.from_mjcf(SPLIT), np.random.default_rng(5))
    copy = tmp_path / "copy"
    copy.mkdir()
    for path in (MJCF / "split").rglob("*.xml"):
        target = copy / path.relative_to(MJCF / "split")
        target.parent.mkdir(exist_ok=True)
        target.write_text(path.read_text())
    assert description_bytes(copy / "arm.xml") != flat  # its folders are its own
    before = description_bytes(copy / "arm.xml")
    hand = copy / "parts" / "hand.xml"
    hand.write_text(hand.read_text().replace('mass="0.5"', 'mass="0.6"'))
    assert description_bytes(copy / "arm.xml") != before
    assert Arm.from_mjcf(copy / "arm.xml").model.inertias[3].mass == pytest.approx(0.6)


def test_the_compilers_folders_become_absolute(tmp_path):
    (tmp_path / "a.xml").write_text("<mujoco><worldbody/></mujoco>")
    (tmp_path / "m.xml").write_text(
        '<mujoco><compiler assetdir="assets" texturedir="tex"/><include file="a.xml"/></mujoco>'
    )
    root, _ = read_model(tmp_path / "m.xml")
    text = flattened_text(root, tmp_path / "m.xml")
    assert f'meshdir="{tmp_path / "assets"}"' in text and f'texturedir="{tmp_path / "tex"}"' in text
    assert "assetdir" not in text


_BODY = (
    '<mujoco><body name="b{i}" pos="0.1 0 0"><joint name="j{i}" axis="0 1 0"/>'
    '<inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body></mujoco>'
)
_MAIN = ('<mujoco model="m"><worldbody>{body}</worldbody><actuator>'
         '<motor joint="j0" ctrlrange="-1 1" gear="10"/></actuator></mujoco>')  # fmt: skip

REFUSED = {
    "missing": ('<include file="nowhere.xml"/>', {}, "<include file='nowhere.xml'> (in m.xml): "
                "no such file"),
    "no_file": ("<include/>", {}, "an <include> in m.xml has no file"),
    "twice": ('<include file="b.xml"/><include file="b.xml"/>', {"b.xml": _BODY.format(i=0)},
              "b.xml is already included"),
    "itself": ('<include file="m.xml"/>', {}, "m.xml is already included"),
    "a_loop": ('<include file="b.xml"/>', {"b.xml": '<mujoco><include file="c.xml"/></mujoco>',
                                            "c.xml": '<mujoco><include file="b.xml"/></mujoco>'},
               "(in c.xml): b.xml is already included"),
    "outside": ('<include file="../out.xml"/>', {"../out.xml": _BODY.format(i=0)},
                "is outside the model's folder"),
    "not_mjcf": ('<include file="b.xml"/>', {"b.xml": "<robot/>"}, "root element is <robot>"),
    "entities": ('<include file="b.xml"/>', {"b.xml": '<!DOCTYPE x [<!ENTITY a "b">]><mujoco/>'},
                 "DOCTYPE"),
    "broken": ('<include file="b.xml"/>', {"b.xml": "<mujoco><body></mujoco>"},
               "not well-formed XML"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_an_include_that_cannot_be_followed_is_one_line(tmp_path, case):
    body, files, words = REFUSED[case]
    folder = tmp_path / "model"
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    (folder / "m.xml").write_text(_MAIN.format(body=_BODY.format(i=0).replace(
        "<mujoco>", "").replace("</mujoco>", "").replace("</body>", body + "</body>")))  # fmt: skip
    with pytest.raises(ModelError, match=None) as err:
        Arm.from_mjcf(folder / "m.xml")
    assert words in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_too_many_includes_are_refused(tmp_path):
    n = MAX_INCLUDES + 1
    for i in range(n):
        (tmp_path / f"p{i}.xml").write_text("<mujoco/>")
    includes = "".join(f'<include file="p{i}.xml"/>' for i in range(n))
    (tmp_path / "m.xml").write_text(_MAIN.format(body=_BODY.format(i=0)[8:-9] + includes))
    with pytest.raises(ModelError, match=f"more than {MAX_INCLUDES} files"):
        Arm.from_mjcf(tmp_path / "m.xml")


def test_the_cli_reads_a_split_model_and_says_a_bad_include_in_one_line(tmp_path):
    def cli(path):
        return subprocess.run([sys.executable, "-m", "payload", "--urdf", str(path), "--method",
                               "static", "--q0=0.3,-0.5,0", "--qf=0.5,-0.2,0.4"],
                              capture_output=True, text=True, timeout=120)  # fmt: skip

    r = cli(SPLIT)
    whole = cli(MJCF / "actuated_arm.xml")
    assert r.returncode == 0 == whole.returncode, r.stderr
    assert r.stdout.splitlines()[-1] == whole.stdout.splitlines()[-1]
    (tmp_path / "m.xml").write_text(SPLIT.read_text().replace("defaults.xml", "gone.xml"))
    r = cli(tmp_path / "m.xml")
    assert r.returncode != 0 and r.stderr.count("\n") == 1 and "gone.xml" in r.stderr, r.stderr


def test_a_split_models_meshes_are_recorded(tmp_path):
    """The asset and the geom that uses it in included files, the mesh in the main
    compiler's meshdir: the recording draws it; a meshdir that leaves the folder is refused."""
    pytest.importorskip("meshcat")
    from test_viewer import _CUBE, commands

    from robot.viewer import check_recordable, record_html

    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "cube.obj").write_text(_CUBE)
    (tmp_path / "assets.xml").write_text(
        '<mujoco><asset><mesh name="cube" file="cube.obj"/></asset></mujoco>')  # fmt: skip
    link = '<geom type="mesh" mesh="cube"/><site name="tip" pos="0.1 0 0"/></body>'
    (tmp_path / "link.xml").write_text(_BODY.format(i=1).replace("</body>", link))
    main = _MAIN.format(body=_BODY.format(i=0)[8:-16] + '<include file="link.xml"/></body>')
    main = main.replace("<worldbody>", '<compiler meshdir="meshes"/><include file="assets.xml"/>'
                        "<worldbody>").replace("</actuator>", '<motor joint="j1" ctrlrange="-1 1"'
                                               ' gear="5"/></actuator>')  # fmt: skip
    (tmp_path / "m.xml").write_text(main)
    arm = Arm.from_mjcf(tmp_path / "m.xml", "tip")
    t = np.linspace(0.0, 0.5, 6)
    rec = record_html(arm, t, np.zeros((6, 2)) + t[:, None], tmp_path / "m.html", payload=1.0)
    drawn = [c["path"] for c in commands(rec.path.read_text()) if c["type"] == "set_object"]
    assert any("b1Geom_0" in p for p in drawn), drawn
    (tmp_path / "m.xml").write_text(main.replace('meshdir="meshes"', 'meshdir="../x"'))
    with pytest.raises(Exception, match="leaves the URDF's folder"):
        check_recordable(Arm.from_mjcf(tmp_path / "m.xml", "tip"))
