"""Load data as integrators check it: the static capacity (closed form on one link, Pinocchio
with the load appended on a UR5), multi-body loads (the parallel-axis theorem by hand and by
Pinocchio), the load diagram, --describe, the default task, utilisation and binding."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pinocchio as pin
import pytest
from conftest import one_link_urdf
from hypothesis import given, settings
from hypothesis import strategies as st

from payload.cli import main
from payload.loads.bodies import combine, read_load_file
from payload.methods.registry import capacity
from payload.problem.capacity import Binding
from payload.problem.task import Task
from payload.report.load_diagram import direction_of, load_diagram, static_at, worst_pose
from robot import Arm, Payload

LENGTH, MASS, EFFORT, G = 0.5, 2.0, 30.0, 9.81


@pytest.fixture(scope="module")
def link_urdf(tmp_path_factory):
    return one_link_urdf(tmp_path_factory.mktemp("link"), LENGTH, MASS, 0.05, effort=EFFORT)


def _one_link_static(q: float, cx: float, cz: float) -> float:
    """The one link's static capacity at q with the payload's COM at (cx, 0, cz) from the
    tip (link frame: x along the link): τ = g (M L/2 cos q + m x_w) within ±U, x_w the
    COM's horizontal distance from the joint."""
    g0 = G * MASS * LENGTH / 2 * np.cos(q)
    phi = G * ((LENGTH + cx) * np.cos(q) - cz * np.sin(q))
    return (EFFORT - g0) / phi if phi > 0 else (-EFFORT - g0) / phi


@pytest.mark.parametrize("cx, cz", [(0.0, 0.0), (0.1, 0.0), (0.0, 0.15), (-0.2, 0.05)])
def test_static_capacity_on_one_link_is_the_closed_form(link_urdf, cx, cz):
    for q in (-1.2, -0.3, 0.0, 0.4, 1.1, 2.5):
        arm = Arm.from_urdf(link_urdf, gravity=G, payload=Payload.point([cx, 0.0, cz]))
        got = capacity(arm, Task([q], [q], 1.0), "static")
        assert got.status.value == "found"
        assert got.capacity == pytest.approx(_one_link_static(q, cx, cz), rel=1e-12)
        assert got.binding.joint == "j" and got.binding.kind == "holding at rest"


def test_static_capacity_of_a_ur5_is_pinocchios_with_the_load_appended(rng):
    """An independent computation: the load appended to the flange's joint as a body, RNEA at
    rest, and the largest mass whose torques stay within the limits (bisection)."""
    com, gyration = np.array([0.02, -0.01, 0.08]), np.diag([2e-3, 3e-3, 1e-3])
    arm = Arm.from_example_robot_data("ur5", payload=Payload(com, gyration, "rigid"))
    frame = arm.model.frames[arm.payload_frame_id]
    zero = np.zeros(arm.nv)
    lower, upper = arm.position_limits

    def fits(q, m):
        model = arm.model.copy()
        model.appendBodyToJoint(frame.parentJoint, pin.Inertia(m, com, m * gyration),
                                frame.placement)  # fmt: skip
        tau = pin.rnea(model, model.createData(), q, zero, zero)
        return bool(np.all(np.abs(tau) <= arm.effort_limit))

    for _ in range(4):
        q = rng.uniform(np.maximum(lower, -3), np.minimum(upper, 3))
        got = capacity(arm, Task(q, q, 1.0), "static").capacity
        lo, hi = 0.0, 200.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fits(q, mid) else (lo, mid)
        assert got == pytest.approx(lo, rel=1e-9)


def test_static_takes_the_smaller_of_q0_and_qf():
    arm = Arm.from_example_robot_data("ur5")
    a, b = np.zeros(6), np.array([0.0, -1.57, 0.0, 0.0, 0.0, 0.0])  # stretched, then upright
    both = capacity(arm, Task(a, b, 2.0), "static")
    one = [capacity(arm, Task(q, q, 2.0), "static").capacity for q in (a, b)]
    assert both.capacity == pytest.approx(min(one), rel=1e-12)
    assert both.binding.time == 0.0  # the stretched arm at q0 binds


def test_two_boxes_combine_by_the_parallel_axis_theorem(tmp_path):
    """A box 0.2 x 0.1 x 0.1 of 1 kg at (0, 0, 0.05) and one of 0.5 kg, 0.1 x 0.1 x 0.3,
    turned 90 deg about z, at (0.1, 0, 0.2) (through a frame offset): by hand, and as
    Pinocchio's sum of the two bodies."""
    path = tmp_path / "load.toml"
    path.write_text(
        '[[body]]\nname = "plate"\nmass = 1.0\nshape = "box"\nsize = [0.2, 0.1, 0.1]\n'
        "com = [0, 0, 0.05]\n\n"
        '[[body]]\nname = "post"\nmass = 0.5\nshape = "box"\nsize = [0.1, 0.1, 0.3]\n'
        "com = [0.1, 0, 0.1]\nrpy = [0, 0, 1.5707963267948966]\n"
        "frame = { xyz = [0, 0, 0.1] }\n\n"
        '[[body]]\nname = "part"\nmass = "search"\nshape = "sphere"\nsize = [0.03]\n'
        "com = [0, 0, 0.2]\n"
    )
    load = read_load_file(path)
    box1 = np.diag([0.1**2 + 0.1**2, 0.2**2 + 0.1**2, 0.2**2 + 0.1**2]) / 12.0
    box2 = 0.5 * np.diag([0.1**2 + 0.3**2, 0.1**2 + 0.3**2, 0.1**2 + 0.1**2]) / 12.0
    box2 = box2[[1, 0, 2]][:, [1, 0, 2]]  # turned 90 deg about z: x and y swap
    c1, c2 = np.array([0, 0, 0.05]), np.array([0.1, 0, 0.2])
    com = (1.0 * c1 + 0.5 * c2) / 1.5
    by_hand = np.zeros((3, 3))
    for m, c, inertia in ((1.0, c1, box1), (0.5, c2, box2)):
        d = c - com
        by_hand += inertia + m * (d @ d * np.eye(3) - np.outer(d, d))
    fixed = load.fixed
    assert fixed.mass == pytest.approx(1.5)
    np.testing.assert_allclose(fixed.com, com, atol=1e-15)
    np.testing.assert_allclose(fixed.inertia, by_hand, atol=1e-15)
    total = pin.Inertia(1.0, c1, box1) + pin.Inertia(0.5, c2, box2)
    np.testing.assert_allclose(fixed.inertia, total.inertia, atol=1e-15)
    assert load.searched.com.tolist() == [0, 0, 0.2]
    np.testing.assert_allclose(load.searched.gyration, np.eye(3) * 2 * 0.03**2 / 5)
    assert combine([fixed]).mass == fixed.mass


def test_every_method_takes_a_load_file(tmp_path, capsys):
    """The fixed bodies are part of the arm, the searched one the payload: every method
    runs with the file, the motors' methods carry less than on the bare arm (the gripper
    takes its share), and the load at the capacity is both bodies'. (The closed loop's
    capacity is set by its tracking, not by the motors, and need not fall.)"""
    path = tmp_path / "load.toml"
    path.write_text('[[body]]\nname = "gripper"\nmass = 1.2\ncom = [0, 0, 0.06]\n'
                    "inertia = [2e-3, 2e-3, 1e-3, 0, 0, 0]\n\n"
                    '[[body]]\nname = "part"\nmass = "search"\nshape = "cylinder"\n'
                    "size = [0.03, 0.1]\ncom = [0, 0, 0.15]\n")  # fmt: skip
    args = ["--robot", "ur5", "--json"]
    found = {}
    for method in ("static", "trajectory", "bisection"):
        assert main([*args, "--method", method, "--load", str(path)]) == 0
        data = json.loads(capsys.readouterr().out)
        assert main([*args, "--method", method]) == 0
        bare = json.loads(capsys.readouterr().out)["result"]["capacity"]
        found[method] = data["result"]["capacity"]
        if method != "bisection":
            assert found[method] < bare
        load = data["result"]["load"]
        assert load["mass"] == pytest.approx(found[method] + 1.2)
        assert load["load_data"]["ur"].startswith(f"set_target_payload({load['mass']:.4f}")
    assert found["static"] >= found["trajectory"] >= found["bisection"]


@pytest.mark.parametrize(
    "text, words",
    [
        ('[[body]]\nmass = "search"\nshape = "cube"\nsize = [1]\n', "shape must be one of"),
        ('[[body]]\nname = "a"\nmass = 1\ncolour = "red"\ninertia = [0,0,0,0,0,0]\n',
         "[[body]] 1 (a): unknown key 'colour'"),
        ('[[body]]\nname = "a"\nmass = -1\ninertia = [0,0,0,0,0,0]\n', "mass must be a number"),
        ('[[body]]\nname = "a"\nmass = 1\ninertia = [0,0,0,0,0,0]\n', 'exactly one [[body]]'),
        ('[[body]]\nmass = "search"\nshape = "box"\nsize = [1, 2]\n', "size must be 3 finite"),
        ("[[body]\n", "not TOML"),
    ],
)  # fmt: skip
def test_a_bad_load_file_is_one_line(tmp_path, capsys, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["--robot", "ur5", "--method", "static", "--load", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_static_diagram_falls_with_the_offset(name, rng):
    """The worst-pose static capacity decreases as the COG moves out along the flange's
    axis, and at offset 0 it is no larger than the static capacity at any pose sampled here
    (and is the static method's at its own pose)."""
    arm = Arm.from_example_robot_data(name)
    motor = arm.motor_limits()
    points = load_diagram(arm, motor, [0.0, 0.1, 0.2, 0.3], direction_of("axial"),
                          samples=128)  # fmt: skip
    values = [p.capacity for p in points]
    assert all(b < a for a, b in itertools.pairwise(values)), values
    lower, upper = arm.position_limits
    lo, hi = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    for q in lo + (hi - lo) * rng.random((60, arm.nv)):
        assert values[0] <= static_at(arm, motor, q)[0] + 1e-9
    pose = np.array(points[0].pose)
    at_pose = capacity(arm, Task(pose, pose, 1.0, limits=False), "static").capacity
    assert at_pose == pytest.approx(values[0], rel=1e-9)


def test_one_link_worst_pose_is_the_closed_forms_minimum(link_urdf):
    arm = Arm.from_urdf(link_urdf, gravity=G, payload=Payload.point([0.1, 0.0, 0.05]))
    value, _, _ = worst_pose(arm, arm.motor_limits(), samples=64)
    grid = np.linspace(-10, 10, 200001)
    want = min(_one_link_static(q, 0.1, 0.05) for q in grid)
    assert value == pytest.approx(want, rel=1e-6)


def test_the_diagram_command(tmp_path, capsys):
    args = ["diagram", "--robot", "ur5", "--offsets", "0,0.1", "--samples", "32", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["method"] for p in data["points"]] == ["static", "static"]
    assert set(data["points"][0]) == {"offset", "method", "capacity", "binding", "pose",
                                      "status"}  # fmt: skip
    out = tmp_path / "diagram"
    task = ["--q0=0,-1.57,1.57,0,0,0", "--qf=0.5,-1,1,0,0,0", "--duration", "2"]
    assert main([*args[:-1], *task, "--rated", "5", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "trajectory" in text and (out / "diagram.png").is_file()
    saved = json.loads((out / "diagram.json").read_text())
    assert {p["method"] for p in saved["points"]} == {"static", "trajectory"}
    assert saved["rated"] == 5.0
    assert main(["diagram", "--robot", "ur5", "--direction", "0,0,0"]) == 2
    assert "direction must be" in capsys.readouterr().err
    # a set of tasks: each task method's point is the smallest over them
    pairs = [[[0, -1.57, 1.57, 0, 0, 0], [0.5, -1, 1, 0, 0, 0]],
             [[0, -1.2, 1.2, 0, 0, 0], [0.4, -1.0, 1.4, 0, 0, 0]]]  # fmt: skip
    (tmp_path / "pairs.json").write_text(json.dumps(pairs))
    assert main(["diagram", "--robot", "ur5", "--offsets", "0.1", "--samples", "8", "--json",
                 "--pairs", str(tmp_path / "pairs.json"), "--duration", "2"]) == 0  # fmt: skip
    got = [p for p in json.loads(capsys.readouterr().out)["points"] if p["method"] != "static"]
    arm = Arm.from_example_robot_data("ur5", payload=Payload.point([0, 0, 0.1]))
    each = [capacity(arm, Task(a, b, 2.0), "trajectory").capacity for a, b in pairs]
    assert got[0]["capacity"] == pytest.approx(min(each), rel=1e-12)


def test_describe_says_what_the_arm_is(capsys):
    assert main(["--robot", "panda", "--describe", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [j["name"] for j in data["joints"]] == [f"panda_joint{i}" for i in range(1, 8)]
    first = data["joints"][0]
    assert set(first) >= {"name", "type", "lower", "upper", "velocity", "effort"}
    assert first["effort"] == 87.0 and first["upper"] == pytest.approx(2.8973)
    assert "panda_hand_tcp" in data["payload_frames"] and data["payload_frame"] == "panda_hand_tcp"
    assert set(data["default_task"]) >= {"q0", "qf", "duration"}
    assert data["locked"] == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert 10.0 < data["mass"] < 30.0 and 0.8 < data["reach"] < 1.6
    assert main(["--robot", "ur5", "--describe"]) == 0
    text = capsys.readouterr().out
    assert "shoulder_pan_joint" in text and "default task" in text


def test_the_default_task_is_the_documented_rule(capsys):
    from payload.problem.default_task import goal_from, middle

    assert main(["--robot", "ur5", "--method", "trajectory", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    arm = Arm.from_example_robot_data("ur5")
    q0 = middle(arm)
    np.testing.assert_allclose(data["task"]["q0"], q0)
    np.testing.assert_allclose(data["task"]["qf"], goal_from(arm, q0))
    assert np.count_nonzero(np.array(data["task"]["qf"]) - q0) == 3
    assert data["task"]["duration"] == 3.0 and "default task" in data["task_filled"]
    assert main(["--robot", "ur5", "--method", "trajectory"]) == 0
    assert "default task: from the middle" in capsys.readouterr().out.splitlines()[0]


def test_every_answer_has_its_utilisation_and_binding(capsys):
    assert main(["--robot", "ur5", "--method", "trajectory", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)["result"]
    usage = result["utilisation"]
    assert max(usage.values()) == pytest.approx(1.0, abs=1e-9)
    assert max(usage, key=usage.get) == result["binding"]["joint"]
    assert result["binding"]["kind"] == "motor"
    assert main(["--robot", "ur5", "--method", "trajectory"]) == 0
    assert "shoulder_lift_joint at 0.00 s: motor" in capsys.readouterr().out


def test_the_kind_of_a_broken_limit_is_set_where_it_is_found():
    """What binds is stated by the check that finds it, not read back from its words."""
    from payload.config.setup import from_options
    from payload.problem.capacity import BindingKind
    from payload.problem.limits import first_violation

    arm = from_options(robot="ur5").arm
    t = np.linspace(0.0, 1.0, 11)
    q, v = np.zeros((11, arm.nv)), np.zeros((11, arm.nv))
    v[4, 2] = 2.0 * arm.velocity_limits[2]
    fast = first_violation(arm, t, q, v)
    assert (fast.kind, fast.joint) == (BindingKind.VELOCITY, arm.joint_names[2])
    assert str(fast).startswith(f"joint {arm.joint_names[2]} exceeds its velocity limit")
    q[7, 0] = arm.position_limits[1][0] + 0.1
    v[:] = 0.0
    far = first_violation(arm, t, q, v)
    assert (far.kind, far.joint) == (BindingKind.POSITION, arm.joint_names[0])
    # a binding whose words say "velocity limit" is what it was made as
    assert Binding("j", 1.0, "joint j exceeds its velocity limit").kind == BindingKind.OTHER


def test_the_documented_load_file_runs(capsys):
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "docs" / "gripper_and_part.toml"
    assert main(["--robot", "ur5", "--method", "trajectory", "--load", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["result"]["load"]["mass"] == pytest.approx(data["result"]["capacity"] + 0.9)


def test_the_text_output_prints_the_load_at_the_capacity_as_controllers_take_it():
    """A custom arm's answer is followed by the KUKA and UR lines of the load at the
    capacity (the mass the table shows, the payload's COG and inertia)."""
    import re
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "payload", "--robot", "ur5", "--method",
                          "trajectory", "--payload-shape", "box:0.1x0.2x0.3"],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert out.returncode == 0, out.stderr
    mass = float(re.search(r"trajectory\s+([0-9.]+)", out.stdout).group(1))
    ur = re.search(r"the load at the capacity, UR: +set_target_payload\(([0-9.]+),", out.stdout)
    kuka = re.search(r"the load at the capacity, KUKA: \$LOAD = \{M ([0-9.]+),", out.stdout)
    assert ur and kuka, out.stdout
    assert float(ur.group(1)) == pytest.approx(mass, abs=0.005)
    assert float(kuka.group(1)) == pytest.approx(mass, abs=0.005)


@pytest.mark.slow  # 18 cells, 9 of them a worst-pose search: about 5 s
def test_the_plane_diagram_is_kukas_lz_against_lxy(tmp_path, capsys):
    """diagram --plane: every (L_xy, L_z) of the offsets, each the capacity with the COG at
    (L_xy, 0, L_z) in the payload frame (the trajectory method's against a point payload put
    there directly), a table per method, contours in diagram.png; bad offsets one line."""
    offsets = [0.0, 0.1, 0.2]
    task = ["--q0=0,-1.57,1.57,0,0,0", "--qf=0.5,-1,1,0,0,0", "--duration", "2"]
    args = ["diagram", "--robot", "ur5", "--plane", "--offsets", "0,0.1,0.2", "--samples", "8",
            "--method", "trajectory", *task]  # fmt: skip
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    cells = {(p["lxy"], p["lz"]): p for p in data["points"]}
    assert sorted(cells) == sorted((x, z) for x in offsets for z in offsets)
    for (lxy, lz), p in cells.items():
        arm = Arm.from_example_robot_data("ur5", payload=Payload.point([lxy, 0.0, lz]))
        want = capacity(arm, Task([0, -1.57, 1.57, 0, 0, 0], [0.5, -1, 1, 0, 0, 0], 2.0),
                        "trajectory").capacity  # fmt: skip
        assert p["capacity"] == pytest.approx(want, rel=1e-12), (lxy, lz)
    assert len({round(p["capacity"], 6) for p in cells.values()}) > 3  # it does vary
    out = tmp_path / "plane"
    assert main([*args, "--method", "static", "--rated", "8", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "static: L_z [mm] down, L_xy [mm] across" in text and "trajectory: L_z" in text
    assert (out / "diagram.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads((out / "diagram.json").read_text())
    assert saved["plane"] == {"lxy": offsets, "lz": offsets} and len(saved["points"]) == 18
    for bad, words in (
        (["--offsets", "-0.1,0"], "offsets >= 0 m"),
        (["--offsets", ",".join(["0.01"] * 21)], "more than the 400"),
    ):
        assert main(["diagram", "--robot", "ur5", "--plane", *bad]) == 2
        assert words in capsys.readouterr().err


@given(
    moments=st.lists(st.floats(0.0, 2.0), min_size=2, max_size=2),
    share=st.floats(0.0, 1.0),
    angles=st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3),
    mass=st.floats(0.0, 50.0),
)
@settings(max_examples=100, deadline=None)
def test_a_load_takes_a_bodys_inertia_and_refuses_any_other(moments, share, angles, mass):
    """payload.Load: an inertia about the centre of gravity of principal moments a, b and
    c in [|a - b|, a + b], in any orientation, is a body's and is taken as given; c beyond
    a + b (by 1 % of the largest), or a negative moment, is refused, naming the moments
    (robot.validate.inertia_problem, as a URDF's links are checked)."""
    from payload import Load, PayloadError

    a, b = moments
    r = pin.rpy.rpyToMatrix(*angles)
    c = abs(a - b) + share * (a + b - abs(a - b))
    inertia = r @ np.diag([a, b, c]) @ r.T
    load = Load(mass, [0.0, 0.1, 0.2], inertia)
    np.testing.assert_allclose(load.inertia, inertia, rtol=0, atol=1e-15)
    top = max(a, b, 1e-3)
    for bad in ([a, b, a + b + 0.01 * top], [-0.01 * top, b, c]):
        with pytest.raises(PayloadError) as caught:
            Load(mass, [0.0, 0.1, 0.2], r @ np.diag(bad) @ r.T)
        assert str(caught.value).startswith("load inertia must be a body's: it ")
        assert "principal moments" in str(caught.value) or "eigenvalues" in str(caught.value)
