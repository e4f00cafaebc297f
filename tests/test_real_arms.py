"""Real arms as users have them: joint limits in every method, continuous and locked joints,
mounting, a default payload frame, the user's name, and gains that work."""

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from adaptive import default_gains
from payload import (
    InfeasibleAtZero,
    Task,
    TaskError,
    feasibility,
    optimal_capacity,
    quintic_capacity,
)
from payload.cli import main
from robot import Arm, Drives, bundled_urdf_path


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5")


def mid_range(arm):
    lower, upper = arm.position_limits
    return np.where(np.isfinite(lower), 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)), 0.0)


# ------------------------------------------------------------------ limits in every method
def test_start_or_goal_outside_the_range_is_refused(ur5):
    with pytest.raises(TaskError, match=r"qf\[2\] = 9 rad is outside the range of joint "):
        quintic_capacity(ur5, Task(np.zeros(6), [0, -1, 9, 0, 0, 0], 3.0))
    talos = Arm.from_example_robot_data("talos_arm")
    with pytest.raises(TaskError, match=r"'arm_left_4_joint', \[-2.35619, 0\] rad"):
        quintic_capacity(talos, Task([0, 0, 0, -1, 0, 0], [0.5, 0.3, 2.5, -1, 0, 0], 3.0))
    # limits=False: the same goal is studied without them
    free = quintic_capacity(ur5, Task(np.zeros(6), [0, -1, 9, 0, 0, 0], 3.0, limits=False))
    assert free.capacity > 0


def test_closed_loop_breaks_a_velocity_limit(ur5):
    """The scenarios' stiff gains on a UR5: a bang-like move beyond 3.15 rad/s."""
    q0 = mid_range(ur5)
    qf = q0 + np.array([1.0, 0, 0, 0, 0, 0])
    gains = default_gains(ur5, q0, qf, rule="stiff")
    law = gains.controller()
    verdict = feasibility(ur5, law, Task(q0, qf, 2.0), 0.0)
    assert not verdict.feasible
    assert (
        "joint shoulder_pan_joint exceeds its velocity limit 3.15 rad/s at t = " in verdict.reason
    )
    run = verdict.simulation
    assert np.abs(run.v[:, 0]).max() > 3.15
    # without the limits the same run is judged on the goal alone
    free = feasibility(ur5, law, Task(q0, qf, 2.0, limits=False), 0.0)
    assert free.feasible


def test_closed_loop_leaves_a_position_range(tmp_path):
    """The paper's arm with joint 2 limited to [1.87, 1.90] rad: its holding joint swings to
    1.863 rad on Fig. 5's move with 5 kg, out of that range."""
    text = bundled_urdf_path().read_text()
    limits = 'lower="-6.283185307179586" upper="6.283185307179586" effort="9"'
    assert limits in text
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace(limits, 'lower="1.87" upper="1.9" effort="9"'))
    arm = Arm.from_urdf(path, "payload", gravity=0.0)
    from payload import get_scenario

    sc = get_scenario("fig5")
    verdict = feasibility(arm, sc.controller(), sc.task(), 5.0)
    assert (
        not verdict.feasible and "joint joint2 leaves its range [1.87, 1.9] rad" in verdict.reason
    )


def test_trajectory_breaks_a_velocity_limit_for_every_payload(ur5):
    """A quintic's peak speed is 1.875 Δq / T: 2 rad in 1 s is 3.75 rad/s > 3.15."""
    q0 = mid_range(ur5)
    qf = q0 + np.array([2.0, 0, 0, 0, 0, 0])
    with pytest.raises(InfeasibleAtZero, match="breaks a joint limit, for every payload: joint "):
        quintic_capacity(ur5, Task(q0, qf, 1.0))
    slow = quintic_capacity(ur5, Task(q0, qf, 1.25))  # 3.0 rad/s: within
    assert slow.capacity > 0


@pytest.mark.slow
def test_optimal_program_obeys_the_velocity_limit(tmp_path):
    """Velocity limits of 1 rad/s on the paper's arm: the optimal motion stays under them
    and carries less than without them (its free optimum reaches 1.34 rad/s)."""
    text = bundled_urdf_path().read_text().replace('velocity="10"', 'velocity="1.0"')
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    arm = Arm.from_urdf(path, "payload", gravity=0.0)
    from payload import get_scenario

    task = get_scenario("fig5").task()  # 0.785 rad in 1.2 s needs about 1 rad/s at least
    free = optimal_capacity(arm, Task(task.q0, task.qf, task.duration, limits=False))
    assert free.status == "found" and np.abs(free.v).max() > 1.3
    # SLSQP solves 20 and 40 knots (refined no further here: its line search fails at 80,
    # after about 100 s): 'at least' the last mesh's answer, saying why. A solve that stops
    # short (its iteration limit: where SLSQP's line search gives up on its own moves with
    # rounding, with the compiled module's build and numpy's BLAS threads) is reported, not
    # an answer. The velocity limit is a linear constraint and holds all the same
    coarse = optimal_capacity(arm, task, solver="slsqp", max_knots=40)
    assert np.abs(coarse.v).max() <= 1.0 + 1e-9
    stopped = re.search(r"refinement stopped at (\d+) knots", coarse.reasons[-1])
    assert coarse.status == "at_least" and stopped and stopped.group(1) in ("20", "40")
    failed = optimal_capacity(arm, task, knots=40, solver="slsqp", max_iterations=5)
    assert failed.status == "not_converged" and failed.capacity is None
    assert "SLSQP did not converge: Iteration limit reached" in failed.reasons[0]
    limited = optimal_capacity(arm, task, knots=30, converge=0)  # IPOPT, one mesh
    assert limited.status == "found" and np.abs(limited.v).max() <= 1.0 + 1e-9
    assert limited.capacity < free.capacity


def test_a_urdf_without_limits_is_unlimited_and_says_so():
    arm = Arm.from_example_robot_data("double_pendulum", effort_limit=[30.0, 12.0])
    lower, upper = arm.position_limits
    assert np.all(np.isinf(lower)) and np.all(np.isinf(upper))
    assert np.all(np.isinf(arm.velocity_limits))
    assert arm.describe_limits() == (
        "joint limits from the URDF (no position limit: joint1, joint2; "
        "no velocity limit: joint1, joint2)"
    )


# ------------------------------------------------------------------ joints refused before
def test_continuous_joints_are_unbounded_angles():
    kinova = Arm.from_example_robot_data("kinova")
    assert kinova.nq == kinova.nv == 6
    assert kinova.unbounded_joints == ["j2s6s200_joint_1", "j2s6s200_joint_4", "j2s6s200_joint_6"]
    q0 = mid_range(kinova)
    qf = q0 + np.array([0.5, 0.3, 0.3, 0, 0, 0])
    capacity = quintic_capacity(kinova, Task(q0, qf, 3.0))
    assert capacity.status == "found" and capacity.capacity > 0
    # a continuous joint takes any angle (within the toolkit's |q| <= 100 rad)
    far = q0 + np.array([10.0, 0, 0, 0, 0, 0])  # peak 1.875 x 10 / 40 = 0.47 rad/s
    assert quintic_capacity(kinova, Task(q0, far, 40.0)).capacity > 0


def _fingers_fixed(arm):
    """The same Panda with its finger joints made fixed in the URDF (no reduced model)."""
    root = ET.fromstring(arm.urdf_xml)
    for joint in root.findall("joint"):
        if "finger" in joint.get("name"):
            joint.set("type", "fixed")
            for tag in ("mimic", "limit", "axis"):
                for el in joint.findall(tag):
                    joint.remove(el)
    return ET.tostring(root, encoding="unicode")


def test_panda_with_locked_fingers_equals_panda_without_them(tmp_path):
    panda = Arm.from_example_robot_data("panda")
    assert panda.nv == 7
    assert panda.locked == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    path = tmp_path / "panda_fixed.urdf"
    path.write_text(_fingers_fixed(panda))
    fixed = Arm.from_urdf(path, panda.payload_frame, lock={})
    assert fixed.nv == 7 and fixed.joint_names == panda.joint_names
    q0 = mid_range(panda)
    qf = q0 + np.array([0.5, 0.3, 0.3, 0, 0, 0, 0])
    task = Task(q0, qf, 3.0)
    a, b = quintic_capacity(panda, task), quintic_capacity(fixed, task)
    assert a.capacity == pytest.approx(b.capacity, rel=1e-9)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v, acc = rng.uniform(-1, 1, (3, 7))
        np.testing.assert_allclose(
            panda.inverse_dynamics(q, v, acc, 2.0), fixed.inverse_dynamics(q, v, acc, 2.0),
            rtol=1e-10, atol=1e-10,
        )  # fmt: skip


# ------------------------------------------------------------------ mounting and gravity
def test_wall_mounted_gravity_equals_a_rotated_base(ur5, tmp_path):
    """The same UR5 hung on a wall two ways: mount='wall' rotates gravity into the base; a
    URDF with a fixed joint rotating the base keeps gravity along -z of its world."""
    root = ET.fromstring(ur5.urdf_xml)
    children = {j.find("child").get("link") for j in root.findall("joint")}
    base = next(
        link.get("name") for link in root.findall("link") if link.get("name") not in children
    )
    wall = ET.SubElement(root, "link", {"name": "wall"})
    root.remove(wall)
    root.insert(0, wall)
    joint = ET.SubElement(root, "joint", {"name": "wall_mount", "type": "fixed"})
    ET.SubElement(joint, "parent", {"link": "wall"})
    ET.SubElement(joint, "child", {"link": base})
    ET.SubElement(joint, "origin", {"xyz": "0 0 0", "rpy": f"0 {np.pi / 2} 0"})
    path = tmp_path / "ur5_wall.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    rotated = Arm.from_urdf(path, "tool0")
    mounted = Arm.from_urdf(ur5.source, "tool0", mount="wall")
    np.testing.assert_allclose(mounted.gravity_vector, [9.81, 0.0, 0.0], atol=1e-12)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(-3, 3, 6)
        np.testing.assert_allclose(
            mounted.gravity_torque(q, 2.0), rotated.gravity_torque(q, 2.0), rtol=1e-10, atol=1e-10
        )
    assert not np.allclose(ur5.gravity_torque(q), mounted.gravity_torque(q))
    vector = Arm.from_urdf(ur5.source, "tool0", gravity=[9.81, 0.0, 0.0])
    np.testing.assert_allclose(vector.gravity_torque(q), mounted.gravity_torque(q), atol=1e-12)


def test_bad_mounts_are_named():
    from robot import ModelError

    with pytest.raises(ModelError, match="mount must be one of floor, wall, ceiling"):
        Arm.paper().from_urdf(bundled_urdf_path(), mount="roof")
    with pytest.raises(ModelError, match="not both"):
        Arm.from_urdf(bundled_urdf_path(), gravity=[0, 0, -9.81], mount="wall")


# ------------------------------------------------------------------ frames, names, units
@pytest.mark.parametrize(
    "name, frame",
    [
        ("ur5", "tool0"),
        ("panda", "panda_hand_tcp"),
        ("xarm7", "link_eef"),
        ("kinova", "j2s6s200_end_effector"),
    ],
)
def test_default_payload_frame_is_the_tip(name, frame):
    assert Arm.from_example_robot_data(name).payload_frame == frame


def test_the_cli_names_the_arm_as_given_and_its_frame(capsys):
    args = ["--robot", "xarm7", "--method", "trajectory", "--duration", "3"]
    args += ["--q0", "0,0,0,1,0,0,0", "--qf", "0.3,0.2,0,1.2,0,0,0"]
    assert main(args) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert header.startswith("xarm7: 0,0,0,1,0,0,0 to 0.3,0.2,0,1.2,0,0,0 in 3 s (xarm7,")
    assert "payload at link_eef" in header and "UF_ROBOT" not in header
    assert main([*args, "--robot", "panda", "--q0", "0,0,0,-1.5,0,1.5,0", "--qf",
                 "0.3,0.2,0,-1.3,0,1.5,0"]) == 0  # fmt: skip
    header = capsys.readouterr().out.splitlines()[0]
    assert "locked panda_finger_joint1 = 0, panda_finger_joint2 = 0" in header


def test_prismatic_joints_are_in_newtons(tmp_path):
    text = bundled_urdf_path().read_text()
    text = text.replace(
        '<joint name="joint2" type="revolute">', '<joint name="joint2" type="prismatic">'
    )
    text = text.replace('upper="6.283185307179586" effort="9"', 'upper="0.3" effort="9"')
    text = text.replace('lower="-6.283185307179586" upper="0.3"', 'lower="-0.3" upper="0.3"')
    path = tmp_path / "rp.urdf"
    path.write_text(text)
    arm = Arm.from_urdf(path, "payload")
    assert arm.joint_units == ["rad", "m"] and arm.effort_units == ["N m", "N"]
    assert arm.motor_limits().describe(arm.effort_units) == "|tau| <= [25 N m, 9 N]"


# ------------------------------------------------------------------ gains that work
def test_friction_stalls_the_paper_law_on_xarm7():
    """With the friction of xarm7's URDF the paper's law (PD with gravity compensation, no
    friction compensation) stops short of the goal: the Coulomb friction holds the joint
    where Kp e < f_c. The toolkit says so, rather than carry the ideal robot's answer."""
    arm = Arm.from_example_robot_data("xarm7")
    assert arm.drives.has_friction and arm.drives.source("viscous", 0) == "model"
    q0 = mid_range(arm)
    qf = q0.copy()
    qf[0] += 1.0
    law = default_gains(arm, q0, qf).controller(bounds=(0.0, 1000.0))
    verdict = feasibility(arm, law, Task(q0, qf, 2.0), 0.0)
    assert not verdict.feasible and "from the goal" in verdict.reason


@pytest.mark.parametrize("name", ["ur5", "ur10", "panda", "xarm7"])
def test_default_gains_move_each_proximal_joint(name):
    """From mid-range, 1 rad on each of the three proximal joints in 2 s, at zero payload,
    with the URDF's velocity limits: feasible with the default rule. Ideal drives: xarm7's
    URDF carries joint friction (viscous 2-10 N m s/rad, Coulomb 1 N m) that the paper's law
    does not compensate (test_friction_stalls_the_paper_law_on_xarm7)."""
    arm = Arm.from_example_robot_data(name)
    arm = arm.with_drives(Drives.zero(arm.nv))
    upper = arm.position_limits[1]
    for j in range(3):
        q0 = mid_range(arm)
        qf = q0.copy()
        qf[j] += 1.0 if q0[j] + 1.0 <= upper[j] else -1.0
        gains = default_gains(arm, q0, qf)
        law = gains.controller(bounds=(0.0, 1000.0))
        verdict = feasibility(arm, law, Task(q0, qf, 2.0), 0.0)
        assert verdict.feasible, (name, j, verdict.reason)


def test_the_scenarios_gains_are_the_stiff_rule():
    """The bundled scenarios' gains are adaptive.default_gains(rule='stiff') at Fig. 5's goal
    (Kp exactly, Kv rounded to a whole number)."""
    from payload import get_scenario

    sc = get_scenario("fig5")
    rule = default_gains(sc.arm(), sc.q0, sc.qf, rule="stiff")
    np.testing.assert_array_equal(sc.kp, rule.kp)
    assert np.abs(sc.kv - rule.kv).max() <= 2.5
    assert (sc.gamma, sc.eps0) == (rule.gamma, rule.eps0)


def test_optimal_program_obeys_a_ur5_velocity_limit():
    """2 rad of the shoulder in 1 s: the quintic needs 3.75 rad/s (limit 3.15), the trajectory
    method says so; the optimal program finds a motion within 3.15 rad/s."""
    ur5 = Arm.from_example_robot_data("ur5")
    q0 = mid_range(ur5) + np.array([-1.0, -0.5, 0.5, 0, 0, 0])
    qf = q0 + np.array([2.0, 0, 0, 0, 0, 0])
    task = Task(q0, qf, 1.0)
    with pytest.raises(InfeasibleAtZero, match=r"exceeds its velocity limit 3\.15 rad/s"):
        quintic_capacity(ur5, task)
    best = optimal_capacity(ur5, task)
    assert best.status == "found"
    assert np.abs(best.v[:, 0]).max() <= 3.15 + 1e-9
    # without the limit SLSQP's optimum goes beyond it (the capacity is the holding bound at
    # the ends: many motions reach it, and IPOPT's happens to stay within 3.15 rad/s)
    free = optimal_capacity(ur5, Task(q0, qf, 1.0, limits=False), solver="slsqp")
    assert np.abs(free.v[:, 0]).max() > 3.15
