"""Arms as their makers publish them: xacro descriptions (UR's ``ur_description``, expanded
without ROS) and MJCF models (Pinocchio's parser, the actuators' effort limits)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload import trajectory_capacity
from robot import Arm, ModelError, RobotError, URDFParseError
from robot.xacro_files import expand_xacro

DATA = Path(__file__).parent / "data"
UR = DATA / "ur_description"
UR_XACRO = UR / "urdf" / "ur.urdf.xacro"

# Static capacity at full stretch (q = 0), the issue's figures (independently computed from
# the expanded URDFs): the shoulder's torque against the arm's own weight and the payload's.
UR_STATIC = {"ur3e": 7.98, "ur5e": 11.26, "ur10e": 17.97, "ur16e": 29.48, "ur20": 27.59,
             "ur30": 46.91}  # fmt: skip


def _cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "payload", *args], capture_output=True,
                          text=True, timeout=timeout)  # fmt: skip


@pytest.mark.parametrize("ur_type", sorted(UR_STATIC))
def test_ur_description_static_capacity_at_full_stretch(ur_type):
    """Each e-series arm and the UR20/UR30 from the one xacro file, as the CLI runs it."""
    arm = Arm.from_urdf(UR_XACRO, xacro_args=[f"ur_type:={ur_type}"])
    assert arm.nv == 6
    rest = np.zeros((2, 6))
    capacity = trajectory_capacity(arm, [0.0, 1.0], rest, rest, rest).capacity
    assert capacity == pytest.approx(UR_STATIC[ur_type], abs=0.005)


def test_the_issues_command_prints_the_ur5e_capacity():
    r = _cli("--urdf", str(UR_XACRO), "--xacro-arg", "ur_type:=ur5e", "--method", "static",
             "--q0=0,0,0,0,0,0")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert re.search(r"static\s+11\.26\s", r.stdout), r.stdout
    assert "xacro name:=ur ur_type:=ur5e" in r.stdout  # the header says how it was expanded


@pytest.mark.parametrize("ur_type", ["ur3", "ur5", "ur10", "ur3e", "ur5e", "ur10e", "ur16e",
                                     "ur20", "ur30"])  # fmt: skip
def test_expansion_is_xacros_own_command_line(ur_type, tmp_path):
    """The in-process expansion against the ``xacro`` command on the same files, with the
    ``$(find ur_description)`` a ROS-less user replaces by hand: the same URDF text (the
    banner comment, which names the file, aside) and the same model to 1e-15."""
    xacro = shutil.which("xacro") or str(Path(sys.executable).parent / "xacro")
    copy = tmp_path / "ur_description"
    shutil.copytree(UR, copy)
    for f in (copy / "urdf").rglob("*.xacro"):
        f.write_text(f.read_text().replace("$(find ur_description)", str(copy)))
    r = subprocess.run([xacro, str(copy / "urdf" / "ur.urdf.xacro"), f"ur_type:={ur_type}",
                        "name:=ur"], capture_output=True, text=True, timeout=60)  # fmt: skip
    assert r.returncode == 0, r.stderr
    ours = expand_xacro(UR_XACRO, [f"ur_type:={ur_type}"])
    assert ours.args == {"name": "ur", "ur_type": ur_type}
    assert ours.packages == {"ur_description": str(UR.resolve())}

    def body(text):
        text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
        return text.replace(str(copy), "PKG").replace(str(UR.resolve()), "PKG")

    assert body(ours.text) == body(r.stdout)
    a = pin.buildModelFromXML(ours.text)
    b = pin.buildModelFromXML(r.stdout)
    q = pin.integrate(a, pin.neutral(a), np.linspace(-1, 1, a.nv))
    da, db = a.createData(), b.createData()
    np.testing.assert_allclose(pin.crba(a, da, q), pin.crba(b, db, q), rtol=0, atol=1e-15)
    ga, gb = pin.computeGeneralizedGravity(a, da, q), pin.computeGeneralizedGravity(b, db, q)
    np.testing.assert_allclose(ga, gb, rtol=0, atol=1e-15)


def test_package_dir_names_a_package_and_find_fails_in_one_line(tmp_path):
    """A copy of the description outside its package (no package.xml above it) needs
    ``--package-dir ur_description=PATH``; without it the error names the package."""
    copy = tmp_path / "elsewhere"
    shutil.copytree(UR / "urdf", copy / "urdf")
    r = _cli("--urdf", str(copy / "urdf" / "ur.urdf.xacro"), "--xacro-arg", "ur_type:=ur3e",
             "--method", "static")  # fmt: skip
    assert r.returncode != 0
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert "package 'ur_description' not found" in r.stderr
    assert "--package-dir ur_description=PATH" in r.stderr
    r = _cli("--urdf", str(copy / "urdf" / "ur.urdf.xacro"), "--xacro-arg", "ur_type:=ur3e",
             "--package-dir", f"ur_description={UR}", "--method", "static",
             "--q0=0,0,0,0,0,0")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert re.search(r"static\s+7\.98\s", r.stdout), r.stdout
    # a folder holding packages (ROS's layout) works too
    r = _cli("--urdf", str(copy / "urdf" / "ur.urdf.xacro"), "--xacro-arg", "ur_type:=ur3e",
             "--package-dir", str(DATA), "--method", "static", "--q0=0,0,0,0,0,0")  # fmt: skip
    assert r.returncode == 0, r.stderr


def test_yaml_degrees_and_radians_tags(tmp_path):
    """The unit tags of xacro's YAML (``!degrees``, ``!radians``) as ROS users write them."""
    (tmp_path / "limits.yaml").write_text("lower: !degrees -90\nupper: !radians 1.25\n")
    (tmp_path / "arm.urdf.xacro").write_text("""<?xml version="1.0"?>
<robot xmlns:xacro="http://wiki.ros.org/xacro" name="one">
  <xacro:property name="lim" value="${xacro.load_yaml('limits.yaml')}"/>
  <xacro:arg name="mass" default="2.0"/>
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 -1 0"/>
    <limit lower="${lim['lower']}" upper="${lim['upper']}" effort="10" velocity="2"/></joint>
  <link name="l"><inertial><origin xyz="0.25 0 0"/><mass value="$(arg mass)"/>
    <inertia ixx="0.01" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
""")
    arm = Arm.from_urdf(tmp_path / "arm.urdf.xacro", xacro_args={"mass": "3.5"})
    lower, upper = arm.position_limits
    assert lower[0] == pytest.approx(-np.pi / 2, abs=1e-12)
    assert upper[0] == pytest.approx(1.25, abs=1e-12)
    assert arm.model.inertias[1].mass == 3.5
    assert arm.provenance.xacro_args == {"mass": "3.5"}


def test_a_process_that_maps_much_still_expands(tmp_path):
    """The child's memory bound is on what it adds: a process already mapping more than
    the bound (here 3 GB reserved, untouched; a Jupyter kernel, a test worker) expands as
    any other (the bound on the total failed its first allocation: "more than 2 GB")."""
    import mmap

    from robot.xacro_files import MAX_MEMORY

    (tmp_path / "a.urdf.xacro").write_text("""<?xml version="1.0"?>
<robot xmlns:xacro="http://wiki.ros.org/xacro" name="one">
  <xacro:property name="m" value="2.0"/>
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 -1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <link name="l"><inertial><origin xyz="0.25 0 0"/><mass value="${m}"/>
    <inertia ixx="0.01" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
""")
    reserved = mmap.mmap(-1, MAX_MEMORY + 1024**3)
    try:
        arm = Arm.from_urdf(tmp_path / "a.urdf.xacro")
    finally:
        reserved.close()
    assert arm.nv == 1


@pytest.mark.parametrize(
    "body, why",
    [
        ('<xacro:macro name="m"><xacro:m/></xacro:macro><xacro:m/>', "recurse without end"),
        ('<xacro:include filename="$(find nowhere)/x.xacro"/>', "package 'nowhere' not found"),
        ('<link name="${undefined_thing}"/>', "undefined_thing"),
        ('<xacro:include filename="/etc/passwd"/>', "xacro:"),
        ("<link name='a'>", "xacro:"),  # not well-formed
    ],
)
def test_a_failed_expansion_is_one_line(tmp_path, body, why):
    f = tmp_path / "bad.urdf.xacro"
    f.write_text(f'<robot xmlns:xacro="http://wiki.ros.org/xacro" name="r">{body}</robot>')
    with pytest.raises(URDFParseError, match=re.escape(why)) as caught:
        Arm.from_urdf(f)
    assert "\n" not in str(caught.value)
    r = _cli("--urdf", str(f), "--method", "static")
    assert r.returncode != 0 and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_expansion_is_bounded_in_time_and_size(tmp_path):
    """A description whose arithmetic never ends, or whose macros write millions of links,
    is refused within its bound, like any other input."""
    slow = tmp_path / "slow.xacro"
    slow.write_text('<robot xmlns:xacro="http://wiki.ros.org/xacro" name="r">'
                    '<xacro:property name="x" value="${10**10**9}"/>'
                    '<a v="${x}"/></robot>')  # fmt: skip
    with pytest.raises(URDFParseError, match="took more than 1 s"):
        expand_xacro(slow, timeout=1)
    big = tmp_path / "big.xacro"
    big.write_text("""<robot xmlns:xacro="http://wiki.ros.org/xacro" name="r">
<xacro:property name="pad" value="${'x' * 4000000}"/>
<xacro:macro name="d" params="n"><xacro:if value="${n > 0}"><xacro:d n="${n - 1}"/>
<xacro:d n="${n - 1}"/></xacro:if><xacro:unless value="${n > 0}"><a v="${pad}"/>
</xacro:unless></xacro:macro><xacro:d n="4"/></robot>""")
    with pytest.raises(URDFParseError, match="more than 33554432 bytes"):
        expand_xacro(big, timeout=60)


def test_xacro_arguments_are_checked():
    with pytest.raises(ModelError, match="not NAME:=VALUE"):
        Arm.from_urdf(UR_XACRO, xacro_args=["ur_type=ur5e"])
    with pytest.raises(ModelError, match=r"for a \.xacro file"):
        Arm.from_urdf(DATA.parent.parent / "urdf" / "two_link_payload.urdf",
                              xacro_args=["a:=1"])  # fmt: skip
    r = _cli("--robot", "ur5", "--xacro-arg", "ur_type:=ur5e", "--method", "static")
    assert r.returncode != 0 and "for a .xacro description" in r.stderr, r.stderr


# ------------------------------------------------------------------------------- MJCF
MJCF = DATA / "mjcf"


def _twin_texts(seed: int) -> tuple[str, str]:
    """One random serial arm written twice, as URDF and as MJCF: bodies rotated and offset,
    joints about random axes, inertias off their bodies' origins, motors, damping and
    Coulomb friction, a tool frame (a link; a site)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 5))
    urdf = ['<?xml version="1.0"?>', '<robot name="twin">', '<link name="base"/>']
    mjcf = ['<mujoco model="twin">', '<compiler angle="radian"/>', "<worldbody>"]
    acts, parent, closing = [], "base", []

    def num(v):
        return " ".join(f"{x:.17g}" for x in v)

    for i in range(n):
        rotation = pin.rpy.rpyToMatrix(*rng.uniform(-1, 1, 3))
        xyz = rng.uniform(-0.3, 0.3, 3) + np.array([0.0, 0.0, 0.2 if i == 0 else 0.0])
        axis = np.eye(3)[rng.integers(3)] * rng.choice([-1, 1])
        com = rng.uniform(-0.1, 0.1, 3)
        moments = rng.uniform(0.02, 0.04, 3)  # each at most the sum of the others
        mass, effort = rng.uniform(0.5, 3.0), rng.uniform(30, 90)
        lower, upper = -rng.uniform(2, 3), rng.uniform(2, 3)
        damping, friction = rng.uniform(0, 0.5), rng.uniform(0, 0.3)
        rpy = pin.rpy.matrixToRpy(rotation)
        quat = pin.Quaternion(rotation).coeffs()  # x, y, z, w

        urdf += [
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i}"/><origin xyz="{num(xyz)}" rpy="{num(rpy)}"/>'
            f'<axis xyz="{num(axis)}"/><limit lower="{lower:.17g}" upper="{upper:.17g}" '
            f'effort="{effort:.17g}" velocity="0"/>'
            f'<dynamics damping="{damping:.17g}" friction="{friction:.17g}"/></joint>',
            f'<link name="l{i}"><inertial><origin xyz="{num(com)}"/><mass value="{mass:.17g}"/>'
            f'<inertia ixx="{moments[0]:.17g}" iyy="{moments[1]:.17g}" izz="{moments[2]:.17g}"'
            ' ixy="0" ixz="0" iyz="0"/></inertial></link>',
        ]
        mjcf += [
            f'<body name="l{i}" pos="{num(xyz)}" quat="{num([quat[3], *quat[:3]])}">',
            f'<joint name="j{i}" type="hinge" axis="{num(axis)}" range="{lower:.17g} '
            f'{upper:.17g}" damping="{damping:.17g}" frictionloss="{friction:.17g}"/>',
            f'<inertial pos="{num(com)}" mass="{mass:.17g}" diaginertia="{num(moments)}"/>',
        ]
        closing.append("</body>")
        acts.append(f'<motor joint="j{i}" gear="{effort / 2:.17g}" ctrlrange="-2 2"/>')
        parent = f"l{i}"
    tool = rng.uniform(-0.1, 0.1, 3) + np.array([0.15, 0.0, 0.0])
    urdf += [
        f'<joint name="tool_joint" type="fixed"><parent link="{parent}"/><child link="tool"/>'
        f'<origin xyz="{" ".join(f"{x:.17g}" for x in tool)}"/></joint>',
        '<link name="tool"/>', "</robot>",
    ]  # fmt: skip
    mjcf += [f'<site name="tool" pos="{" ".join(f"{x:.17g}" for x in tool)}"/>', *closing,
             "</worldbody>", "<actuator>", *acts, "</actuator>", "</mujoco>"]  # fmt: skip
    return "\n".join(urdf), "\n".join(mjcf)


def _twins(tmp_path, seed):
    urdf_text, mjcf_text = _twin_texts(seed)
    (tmp_path / "twin.urdf").write_text(urdf_text)
    (tmp_path / "twin.xml").write_text(mjcf_text)
    a = Arm.from_urdf(tmp_path / "twin.urdf", "tool")
    b = Arm.from_mjcf(tmp_path / "twin.xml", "tool")
    return a, b


@pytest.mark.parametrize("seed", range(6))
def test_mjcf_and_urdf_twins_have_the_same_dynamics(tmp_path, seed):
    """M, C and G of the two files of one arm agree to 1e-12 at random states; the
    effort limits (gear x ctrlrange against the URDF's effort), the ranges and the drives
    are the same numbers; so is the payload's regressor at the tool frame."""
    a, b = _twins(tmp_path, seed)
    assert a.nv == b.nv
    np.testing.assert_allclose(b.effort_limit, a.effort_limit, rtol=1e-15)
    for k in range(2):
        np.testing.assert_allclose(b.position_limits[k], a.position_limits[k], rtol=1e-15)
    np.testing.assert_allclose(b.drives.viscous, a.drives.viscous, rtol=1e-15)
    np.testing.assert_allclose(b.drives.coulomb, a.drives.coulomb, rtol=1e-15)
    rng = np.random.default_rng(100 + seed)
    ma, mb = a.model, b.model
    da, db = ma.createData(), mb.createData()
    for _ in range(5):
        q, v, acc = (rng.uniform(-1.5, 1.5, a.nv) for _ in range(3))
        pairs = [
            (pin.crba(mb, db, q), pin.crba(ma, da, q)),
            (pin.computeCoriolisMatrix(mb, db, q, v), pin.computeCoriolisMatrix(ma, da, q, v)),
            (pin.computeGeneralizedGravity(mb, db, q), pin.computeGeneralizedGravity(ma, da, q)),
        ]
        pairs += [(b.inverse_dynamics(q, v, acc, m), a.inverse_dynamics(q, v, acc, m))
                  for m in (0.0, 1.7)]  # fmt: skip
        for mine, theirs in pairs:
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 3])
def test_mjcf_and_urdf_twins_have_the_same_capacities(tmp_path, seed):
    """Every method gives the twins the same capacity, drives (friction) included: the
    closed forms to 1e-9, the optimal program to its gap, the search to its resolution."""
    from payload.config.setup import from_options
    from payload.methods.registry import run

    a, b = _twins(tmp_path, seed)
    common = {"payload_frame": "tool", "resolution": 0.01}
    for method, tolerance in (("static", 1e-9), ("trajectory", 1e-9), ("path", 1e-6),
                              ("optimal", 1e-5), ("bisection", 0.01)):  # fmt: skip
        one = run(from_options(urdf=tmp_path / "twin.urdf", **common), method)
        two = run(from_options(mjcf=tmp_path / "twin.xml", **common), method)
        assert one.status == two.status, (method, one, two)
        assert one.capacity is not None and one.capacity > 0.05, (method, one)
        assert two.capacity == pytest.approx(one.capacity, abs=tolerance), method
    assert a.drives.has_friction and b.drives.has_friction


def test_mjcf_effort_limits_from_the_actuators_and_drives_from_the_classes():
    """actuated_arm.xml by hand: a motor's gear 100 x ctrlrange 0.6 = 60 N m; a general
    actuator's gain 40 x ctrlrange 1 clipped by its forcerange 30; a position actuator's
    forcerange [-6, 8] gives 6 both ways. The default class and the wrist's childclass give
    the damping, frictionloss and armature; the payload frame is the site named tcp."""
    arm = Arm.from_mjcf(MJCF / "actuated_arm.xml")
    assert arm.joint_names == ["shoulder", "elbow", "wrist"]
    np.testing.assert_array_equal(arm.effort_limit, [60.0, 30.0, 6.0])
    np.testing.assert_array_equal(arm.drives.viscous, [0.3, 0.3, 0.05])
    np.testing.assert_array_equal(arm.drives.coulomb, [0.0, 0.0, 0.2])
    np.testing.assert_array_equal(arm.drives.armature, [0.02, 0.02, 0.01])
    np.testing.assert_array_equal(arm.model.armature, [0.02, 0.02, 0.01])
    assert arm.payload_frame == "tcp"
    np.testing.assert_array_equal(arm.position_limits[1], [2.0, 2.5, 3.0])
    # --urdf tells an MJCF file by its root; --describe shows where each number came from
    r = _cli("--urdf", str(MJCF / "actuated_arm.xml"), "--describe")
    assert r.returncode == 0, r.stderr
    assert "shoulder: motor 'm_shoulder': gear 100 x ctrlrange [-0.6, 0.6]" in r.stdout
    assert "wrist: position 'p_wrist', forcerange [-6, 8]" in r.stdout
    assert re.search(r"wrist: v_s 0.05 rad/s, viscous 0.05 .*coulomb 0.2 N m \(model\), "
                     r"armature 0.01 kg m\^2 \(model\)", r.stdout), r.stdout  # fmt: skip


def mujoco_mass_matrix(mujoco, model, data) -> np.ndarray:
    """MuJoCo's own dense mass matrix at ``data``'s state (forward dynamics run first)."""
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):  # MuJoCo 3: the sparse matrix given; 4: the data
        mujoco.mj_fullM(model, full, data.qM)
    else:
        mujoco.mj_fullM(model, data, full)
    return full


def test_mjcf_against_mujoco_itself():
    """MuJoCo's own mass matrix (armature on its diagonal) and bias forces against the
    arm's, on the test arm: the same numbers to 1e-12."""
    mujoco = pytest.importorskip("mujoco")
    arm = Arm.from_mjcf(MJCF / "actuated_arm.xml", gravity=9.81)
    model = mujoco.MjModel.from_xml_path(str(MJCF / "actuated_arm.xml"))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2, 2, 3)
        data.qpos[:], data.qvel[:] = q, v
        full = mujoco_mass_matrix(mujoco, model, data)
        pdata = arm.model.createData()
        np.testing.assert_allclose(pin.crba(arm.model, pdata, q), full, rtol=0, atol=1e-12)
        bias = pin.rnea(arm.model, pdata, q, v, np.zeros(3))
        np.testing.assert_allclose(bias, data.qfrc_bias, rtol=0, atol=1e-12)


REFUSED = {
    "tendon": (None, "tendon 'coupling' couples joints"),
    "equality": ('<equality><joint joint1="j1" joint2="j2"/></equality>',
                 "equality constraint <joint>"),
    "free": ('<body name="floating" pos="1 0 0"><freejoint/><inertial pos="0 0 0" mass="1" '
             'diaginertia="0.01 0.01 0.01"/></body>', "body 'floating' has a free joint"),
    "ball": ('<body name="ball" pos="1 0 0"><joint name="bj" type="ball"/><inertial pos="0 0 0" '
             'mass="1" diaginertia="0.01 0.01 0.01"/></body>', "joint 'bj' of body 'ball' is a "
             "ball joint"),
    "two_joints": ('<body name="two" pos="1 0 0"><joint name="a1" axis="1 0 0"/><joint '
                   'name="a2" axis="0 1 0"/><inertial pos="0 0 0" mass="1" diaginertia="0.01 '
                   '0.01 0.01"/></body>', "body 'two' has 2 joints ('a1', 'a2')"),
    "site_actuator": ('<site name="s" pos="0 0 0"/>', "actuator 's_act' drives a site ('s')"),
    "position_without_forcerange": ('<position name="pj" joint="j2" kp="10"/>',
                                    "actuator 'pj' on joint 'j2' has no force bound"),
    "one_way": ('<motor name="up" joint="j2" ctrlrange="0 1"/>', "pushes one way only"),
    "include": ('<include file="other.xml"/>', "no such file"),
    "entity": (None, "DOCTYPE"),
    "inertia": (None, "which no rigid body has"),
}  # fmt: skip


def _refused_file(tmp_path, kind):
    two = """<mujoco model="r"><worldbody>
<body name="a"><joint name="j1" axis="0 1 0"/><inertial pos="0.2 0 0" mass="1"
 diaginertia="INERTIA"/>
<body name="b" pos="0.4 0 0"><joint name="j2" axis="0 1 0"/><inertial pos="0.2 0 0" mass="1"
 diaginertia="0.01 0.01 0.01"/>BODY</body></body></worldbody>TOP
<actuator><motor joint="j1" ctrlrange="-5 5"/>ACT</actuator></mujoco>"""
    body = top = act = ""
    inertia = "0.01 0.01 0.01"
    extra = REFUSED[kind][0]
    if kind == "tendon":
        return MJCF / "tendon_arm.xml"
    if kind in ("equality", "include"):
        top = extra
    elif kind in ("free", "ball", "two_joints"):
        body = extra
    elif kind == "site_actuator":
        body, act = extra, '<motor name="s_act" site="s" ctrlrange="-1 1"/>'
    elif kind in ("position_without_forcerange", "one_way"):
        act = extra
    elif kind == "inertia":
        inertia = "0.01 0.01 0.05"
    text = two.replace("BODY", body).replace("TOP", top).replace("INERTIA", inertia)
    both = '<motor joint="j2" ctrlrange="-1 1"/>'
    text = text.replace("ACT", act if kind != "equality" else both)
    if "ACT" in two and kind not in ("position_without_forcerange", "one_way", "site_actuator",
                                     "equality"):  # fmt: skip
        text = text.replace("</actuator>", '<motor joint="j2" ctrlrange="-5 5"/></actuator>', 1)
    if kind == "entity":
        text = '<!DOCTYPE mujoco [<!ENTITY x "y">]>' + text
    path = tmp_path / f"{kind}.xml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", sorted(REFUSED))
def test_what_mjcf_has_and_the_toolkit_does_not_model_is_refused_by_name(tmp_path, kind):
    path = _refused_file(tmp_path, kind)
    with pytest.raises(ModelError, match=re.escape(REFUSED[kind][1])) as caught:
        Arm.from_mjcf(path)
    assert "\n" not in str(caught.value)


def test_mjcf_cli_errors_are_one_line(tmp_path):
    """Each refusal through the CLI: one line, no traceback, non-zero; a joint no actuator
    drives needs --effort-limit (or a lock); --mjcf of a URDF is refused."""
    for kind in ("tendon", "ball", "position_without_forcerange"):
        r = _cli("--mjcf", str(_refused_file(tmp_path, kind)), "--method", "static")
        assert r.returncode != 0 and r.stderr.count("\n") == 1, r.stderr
        assert "Traceback" not in r.stderr and REFUSED[kind][1] in r.stderr, r.stderr
    text = (MJCF / "actuated_arm.xml").read_text()
    bare = tmp_path / "bare.xml"
    bare.write_text(text.replace('<motor name="m_shoulder" joint="shoulder" gear="100" '
                                 'ctrlrange="-0.6 0.6"/>', ""))  # fmt: skip
    r = _cli("--mjcf", str(bare), "--method", "static")
    assert r.returncode != 0 and "no motor capacity for joint(s) shoulder" in r.stderr, r.stderr
    assert "no actuator drives it" in r.stderr
    r = _cli("--mjcf", str(bare), "--method", "static", "--effort-limit", "60,30,6")
    assert r.returncode == 0, r.stderr
    r = _cli("--mjcf", str(bare), "--method", "static", "--lock", "shoulder=0.1")
    assert r.returncode == 0, r.stderr
    r = _cli("--mjcf", str(DATA.parent.parent / "urdf" / "two_link_payload.urdf"))
    assert r.returncode != 0 and "expected <mujoco>" in r.stderr, r.stderr


def _robosuite_arms() -> list[Path]:
    import importlib.util

    spec = importlib.util.find_spec("robosuite")
    if spec is None or not spec.submodule_search_locations:
        return []
    root = Path(next(iter(spec.submodule_search_locations))) / "models" / "assets" / "robots"
    names = ("panda", "iiwa", "jaco", "kinova3", "sawyer", "ur5e", "xarm7")
    return [root / n / "robot.xml" for n in names if (root / n / "robot.xml").is_file()]


@pytest.mark.skipif(not _robosuite_arms(), reason="robosuite is not installed (157 MB)")
@pytest.mark.parametrize("path", _robosuite_arms(), ids=lambda p: p.parent.name)
def test_robosuite_arms_load_with_their_actuators(path):
    """robosuite's MJCF arms, when the package is installed: every joint driven, the
    trajectory capacity of the default task positive and bounded by the holding capacity."""
    from payload.config.setup import from_options
    from payload.methods.registry import run

    arm = Arm.from_mjcf(path)
    assert np.all(np.isfinite(arm.effort_limit)) and np.all(arm.effort_limit > 0)
    static = run(from_options(mjcf=path), "static")
    trajectory = run(from_options(mjcf=path), "trajectory")
    assert 0 < trajectory.capacity <= static.capacity + 1e-9


# ------------------------------------------------------------ hostile inputs (Trust III)
_TOKENS = st.sampled_from(["nan", "inf", "-inf", "1e400", "-1", "0", "", "1 2", "x", "1e-320",
                           "0 0", "-5 -1", "1e308 1e308", "3", "true", "false", "auto", "ball",
                           "free", "  ", "1,2", "0x10"])  # fmt: skip


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.lists(st.tuples(st.integers(0, 10_000), _TOKENS), min_size=1, max_size=4))
def test_any_attribute_values_in_an_mjcf_model_give_an_arm_or_one_error(tmp_path, edits):
    """The test arm with attribute values replaced by hostile ones (NaN, 1e400, empty,
    words, the wrong count): an arm whose numbers are finite, or one RobotError line."""
    text = (MJCF / "actuated_arm.xml").read_text()
    values = list(re.finditer(r'="([^"]*)"', text))
    for where, token in edits:
        m = values[where % len(values)]
        text = text[: m.start(1)] + token + text[m.end(1) :]
        values = list(re.finditer(r'="([^"]*)"', text))
    path = tmp_path / "hostile.xml"
    path.write_text(text)
    try:
        arm = Arm.from_mjcf(path)
    except RobotError as exc:
        assert "\n" not in str(exc)
        return
    assert np.all(np.isfinite(arm.effort_limit)) and np.all(arm.effort_limit >= 0)
    for field in ("viscous", "coulomb", "armature"):
        assert np.all(np.isfinite(getattr(arm.drives, field)))


_XACRO_ALPHABET = '<>/="$(){} xacro:robotargmacronameinclude'


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.one_of(st.binary(max_size=300), st.text(alphabet=_XACRO_ALPHABET, max_size=300)))
def test_any_bytes_as_a_xacro_file_give_an_arm_or_one_error(tmp_path, data):
    raw = data.encode("utf-8") if isinstance(data, str) else data
    path = tmp_path / "f.urdf.xacro"
    path.write_bytes(raw)
    try:
        Arm.from_urdf(path)
    except RobotError as exc:
        assert "\n" not in str(exc)
