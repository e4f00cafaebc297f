"""The meshcat recorder: one self-contained HTML with the animation, no display, no browser;
and a headless-browser check that the arm is drawn where it has moved."""

import base64
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from adaptive import simulate
from payload import get_scenario
from robot import Arm, RobotError
from robot.viewer import ViewerUnavailable, payload_radius, record_html, record_simulation

CHROMIUM = shutil.which("chromium")


@pytest.fixture(scope="module")
def run():
    sc = get_scenario("fig5")
    return simulate(sc.arm(), sc.controller(), sc.q0, sc.qf, 1.5, payload=5.0)


def commands(html):
    """The meshcat commands embedded in a static HTML (base64 msgpack)."""
    import umsgpack

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_record_writes_the_animation(run, tmp_path):
    rec = record_simulation(run, tmp_path / "motion.html", fps=20)
    html = rec.path.read_text()
    assert rec.size == len(html) and html.lstrip().startswith("<!DOCTYPE html>")
    cmds = commands(html)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1
    tracks = {a["path"]: a for a in anim[0]["animations"]}
    # 1.5 s at 20 frames per second: 31 frames, one keyframe each on every moving body
    assert rec.frames == 31
    payload_track = tracks["/meshcat/payload_mass"]["clip"]["tracks"]
    position = next(tr for tr in payload_track if tr["name"] == ".position")
    assert len(position["keys"]) == 31
    np.testing.assert_allclose(position["keys"][-1]["value"], run.payload_position[-1], atol=1e-9)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert "/meshcat/payload_path" in objects and "/meshcat/payload_mass" in objects
    assert any(p.startswith("/meshcat/two_link_payload/") for p in objects)
    # the payload sphere is sized by its mass (steel)
    sphere = next(
        c for c in cmds if c["type"] == "set_object" and c["path"].endswith("payload_mass")
    )
    radius = sphere["object"]["geometries"][0]["radius"]
    assert radius == pytest.approx(payload_radius(5.0)) == pytest.approx(0.0537, abs=1e-3)


def test_no_server_no_port(run, tmp_path, monkeypatch):
    """The recorder starts no process and binds no socket: nothing to leave running."""
    import socket

    def refuse(*args, **kwargs):
        raise AssertionError("the recorder must not start a process or open a port")

    monkeypatch.setattr(subprocess, "Popen", refuse)
    monkeypatch.setattr(socket.socket, "bind", refuse)
    rec = record_html(run.arm, run.t[::100], run.q[::100], tmp_path / "m.html")
    assert rec.size > 100_000  # the viewer script is embedded
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # atomic write


def test_package_paths_stay_in_their_package(tmp_path):
    """package://x/../../etc/passwd is refused; a missing mesh is named before any work."""
    from robot import RobotError
    from robot.viewer import check_recordable, resolve_mesh

    pkg = tmp_path / "pkgs" / "arm_description" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "link.stl").write_text("solid x\nendsolid x\n")
    dirs = [str(tmp_path / "pkgs")]
    assert resolve_mesh("package://arm_description/meshes/link.stl", dirs) == pkg / "link.stl"
    with pytest.raises(RobotError, match="points outside its package directory"):
        resolve_mesh("package://arm_description/../../../../etc/passwd", dirs)
    with pytest.raises(RobotError, match="not found in the package directories"):
        resolve_mesh("package://arm_description/meshes/gone.stl", dirs)
    ur5 = Arm.from_example_robot_data("ur5", "tool0")
    check_recordable(ur5)  # its meshes are found
    broken = Arm.from_urdf(ur5.source, "tool0", package_dirs=[str(tmp_path)])
    with pytest.raises(RobotError, match="package://example-robot-data/robots/ur_description"):
        check_recordable(broken)


def test_other_arm_with_meshes(tmp_path):
    ur5 = Arm.from_example_robot_data("ur5", "tool0")
    q = np.linspace(np.zeros(6), [0.5, -1.0, 1.0, 0, 0.3, 0], 5)
    rec = record_html(ur5, np.linspace(0, 1, 5), q, tmp_path / "ur5.html", payload=2.0)
    objects = [c for c in commands(rec.path.read_text()) if c["type"] == "set_object"]
    assert sum("ur5" in c["path"] for c in objects) >= 6  # a mesh per link


def test_bad_input(run, tmp_path):
    from robot import DimensionError

    with pytest.raises(DimensionError, match="must have shape"):
        record_html(run.arm, run.t, run.q[:10], tmp_path / "x.html")


def test_without_meshcat_names_the_extra(run, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(ViewerUnavailable, match=r"\[view\]"):
        record_html(run.arm, run.t, run.q, tmp_path / "x.html")


def screenshot(html_path, png_path):
    subprocess.run(
        [
            CHROMIUM,
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--virtual-time-budget=3000",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={png_path.parent / 'profile'}",
            "--window-size=640,480",
            f"--screenshot={png_path}",
            html_path.as_uri(),
        ],
        capture_output=True,
        timeout=120,
        check=True,
    )
    import matplotlib.image

    return matplotlib.image.imread(png_path)[..., :3]


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("REQUIRE_BROWSER"),
    reason="Debian's chromium is not installed (.ci/run installs it and sets REQUIRE_BROWSER)",
)
def test_browser_draws_the_arm_where_it_moved(run, tmp_path):
    """Two frames of the motion rendered headless: the arm is drawn, and it has moved."""
    camera = (0.0, -1.5, 0.2)
    images = []
    for k in (0, len(run.t) - 1):
        path = tmp_path / f"frame{k}.html"
        record_html(
            run.arm, run.t[k : k + 1], run.q[k : k + 1], path, payload=run.payload, camera=camera
        )
        images.append(screenshot(path, tmp_path / f"frame{k}.png"))
    for img in images:
        background = np.median(img.reshape(-1, 3), axis=0)
        drawn = np.abs(img - background).max(axis=2) > 0.1
        assert drawn.sum() > 2000, f"only {drawn.sum()} pixels differ from the background"
        # the links are blue (0.15, 0.35, 0.75) in the URDF
        blue = (img[..., 2] > 0.5) & (img[..., 0] < 0.4)
        assert blue.sum() > 500
    moved = np.abs(images[0] - images[1]).max(axis=2) > 0.1
    assert moved.sum() > 1000, "the two frames look the same: the arm did not move"


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("REQUIRE_BROWSER"),
    reason="Debian's chromium is not installed (.ci/run installs it and sets REQUIRE_BROWSER)",
)
def test_a_z1_recording_is_small_and_drawn(tmp_path):
    """Z1's COLLADA meshes (21 MB of text, 244k triangles) were 57 MB of HTML: drawn as one
    binary buffer each, decimated to MAX_FACES, the recording is under 10 MB, and the arm is
    still drawn (its pixels, where the camera looks)."""
    from robot.viewer import MAX_FACES

    arm = Arm.from_example_robot_data("z1")
    t = np.linspace(0.0, 3.0, 91)
    q = np.linspace(np.zeros(arm.nq), [0.5, 1.0, -1.0, 0.3, 0.2, 0.0], 91)
    rec = record_html(arm, t, q, tmp_path / "z1.html", payload=1.0, camera=(0.0, -1.2, 0.3))
    assert rec.size < 10e6, rec.size
    objects = [c for c in commands(rec.path.read_text()) if c["type"] == "set_object"]
    meshes = [c for c in objects if "z1" in c["path"] and "visuals" in c["path"]]
    assert len(meshes) == 9  # a mesh per visual, each once: no collision copies
    img = screenshot(rec.path, tmp_path / "z1.png")
    background = np.median(img.reshape(-1, 3), axis=0)
    drawn = np.abs(img - background).max(axis=2) > 0.1
    assert drawn.sum() > 2000, f"only {drawn.sum()} pixels differ from the background"
    assert MAX_FACES == 20000


def test_decimation_keeps_the_shape_and_the_bound():
    """Vertex clustering: at most the bound, the bounding box within one cell of the
    original's, and a mesh within the bound untouched."""
    from robot.viewer import decimate

    theta, phi = np.meshgrid(np.linspace(0, np.pi, 200), np.linspace(0, 2 * np.pi, 400))
    vertices = np.column_stack([(np.sin(theta) * np.cos(phi)).ravel(),
                                (np.sin(theta) * np.sin(phi)).ravel(),
                                np.cos(theta).ravel()])  # fmt: skip
    index = np.arange(vertices.shape[0]).reshape(theta.shape)
    a, b, c, d = index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]
    faces = np.vstack([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                       np.column_stack([a.ravel(), c.ravel(), d.ravel()])])  # fmt: skip
    v, f = decimate(vertices, faces, 5000)
    assert 1000 < f.shape[0] <= 5000 and f.max() < v.shape[0]
    np.testing.assert_allclose(v.min(axis=0), vertices.min(axis=0), atol=0.1)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=0.05)  # still a sphere
    same_v, same_f = decimate(vertices, faces[:100], 5000)
    assert same_f.shape == (100, 3) and same_v is vertices


# ---------------------------------------------------------------- issue 20: meshes stay home
def _mesh_arm(tmp_path, filename):
    """The one-link arm with a visual mesh ``filename``; a secret beside the URDF's folder."""
    from conftest import one_link_urdf

    folder = tmp_path / "robot"
    folder.mkdir()
    (tmp_path / "secret.stl").write_text("solid secret\nendsolid\n")
    path = one_link_urdf(folder)
    text = path.read_text().replace(
        '<link name="payload"/>',
        f'<link name="payload"><visual><geometry><mesh filename="{filename}"/></geometry>'
        "</visual></link>",
    )
    path.write_text(text)
    return Arm.from_urdf(path, "payload")


@pytest.mark.parametrize(
    "uri, message",
    [
        ("package://../secret.stl", "'..' is not a package name"),
        ("SECRET", "is an absolute path"),
        ("../secret.stl", "leaves the URDF's folder"),
        ("file://../secret.stl", "leaves the URDF's folder"),
    ],
)
def test_meshes_outside_the_package_or_folder_are_refused(tmp_path, uri, message):
    from robot.viewer import check_recordable

    uri = uri.replace("SECRET", str(tmp_path / "secret.stl"))
    arm = _mesh_arm(tmp_path, uri)
    with pytest.raises(RobotError, match=message):
        check_recordable(arm)
    if "package name" not in message:  # the option the README names lets them through
        check_recordable(arm, meshes_anywhere=True)


def test_a_package_directory_linking_out_is_refused(tmp_path):
    from robot.viewer import resolve_mesh

    packages = tmp_path / "packages"
    packages.mkdir()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "m.stl").write_text("solid m\nendsolid\n")
    (packages / "pkg").symlink_to(outside)
    with pytest.raises(RobotError, match="links out of"):
        resolve_mesh("package://pkg/m.stl", [str(packages)])
    assert resolve_mesh("package://pkg/m.stl", [str(packages)], anywhere=True).is_file()


def test_the_cli_refuses_before_computing(tmp_path):
    import subprocess
    import sys

    arm = _mesh_arm(tmp_path, "../secret.stl")
    run = subprocess.run(
        [sys.executable, "-m", "payload", "--urdf", arm.source, "--q0", "0", "--qf", "0.3",
         "--duration", "1", "--method", "trajectory", "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 2 and "leaves the URDF's folder" in run.stderr
    assert "--meshes-anywhere" in run.stderr and not (tmp_path / "out").exists()


_CUBE = "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nv 0 0 0.1\nv 0.1 0 0.1\nv 0.1 0.1 0.1\n" \
    "v 0 0.1 0.1\nf 1 2 3\nf 1 3 4\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n" \
    "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n"  # fmt: skip


def _mjcf_arm(tmp_path, meshdir="assets", extra_joint=False):
    """Two links: a capsule and an OBJ cube (in ``meshdir``), a site at the tip; with
    ``extra_joint`` a third joint (locked by the test)."""
    (tmp_path / "assets").mkdir(exist_ok=True)
    (tmp_path / "assets" / "cube.obj").write_text(_CUBE)
    third = ('<body name="link3" pos="0.3 0 0"><joint name="j3" type="hinge" axis="0 1 0" '
             'range="-1 1"/><inertial pos="0.05 0 0" mass="0.3" diaginertia="0.001 0.002 '
             '0.002"/><geom type="sphere" size="0.04"/></body>') if extra_joint else ""  # fmt: skip
    motor3 = '<motor joint="j3" ctrlrange="-1 1" gear="5"/>' if extra_joint else ""
    (tmp_path / "arm.xml").write_text(f"""<mujoco model="meshy">
  <compiler angle="radian" meshdir="{meshdir}"/>
  <asset><mesh name="cube" file="cube.obj"/></asset>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 1 0" range="-2 2" damping="0.1"/>
      <inertial pos="0.2 0 0" mass="2" diaginertia="0.01 0.05 0.05"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
      <body name="link2" pos="0.4 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-2 2"/>
        <inertial pos="0.15 0 0" mass="1" diaginertia="0.005 0.02 0.02"/>
        <geom type="mesh" mesh="cube"/>
        <site name="tip" pos="0.3 0 0"/>{third}
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="j1" ctrlrange="-1 1" gear="30"/>
    <motor joint="j2" ctrlrange="-1 1" gear="12"/>{motor3}</actuator>
</mujoco>
""")
    return tmp_path / "arm.xml"


@pytest.mark.parametrize("locked", [False, True])
def test_an_mjcf_arm_is_recorded_with_its_geoms(tmp_path, locked):
    """An MJCF model's geoms (a capsule, an OBJ mesh from the compiler's meshdir; with a
    locked third joint, its sphere on the reduced model) drawn as a URDF's visuals are, and
    moving with the joints."""
    path = _mjcf_arm(tmp_path, extra_joint=locked)
    arm = Arm.from_mjcf(path, "tip", lock={"j3": 0.5} if locked else {})
    assert arm.nv == 2
    t = np.linspace(0.0, 1.0, 31)
    q = np.stack([np.linspace(0.0, 1.0, 31), np.linspace(0.0, -0.5, 31)], axis=1)
    rec = record_html(arm, t, q, tmp_path / "mjcf.html", payload=1.0)
    objects = [c for c in commands(rec.path.read_text()) if c["type"] == "set_object"]
    visuals = sorted(c["path"].rsplit("/", 1)[-1] for c in objects if "visuals" in c["path"])
    expected = ["link1Geom_0", "link2Geom_0"] + (["link3Geom_0"] if locked else [])
    assert visuals == expected
    assert rec.frames == 31


def test_an_mjcf_mesh_outside_its_folder_is_refused(tmp_path):
    from robot.viewer import check_recordable

    inner = tmp_path / "model"
    inner.mkdir()
    path = _mjcf_arm(inner, meshdir="../assets_out")
    (tmp_path / "assets_out").mkdir()
    (tmp_path / "assets_out" / "cube.obj").write_text(_CUBE)
    arm = Arm.from_mjcf(path, "tip")
    with pytest.raises(RobotError, match="leaves the URDF's folder"):
        check_recordable(arm)
    check_recordable(arm, meshes_anywhere=True)
