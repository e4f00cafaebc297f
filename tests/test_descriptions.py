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

from payload import trajectory_capacity
from robot import Arm, ModelError, URDFParseError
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
