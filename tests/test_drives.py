"""Real drives (robot/drives.py): friction, rotor inertia and the continuous torque, in the
trajectory, path, optimal and closed-loop methods, against closed forms on one link, the
compiled loop against the Python loop, and MuJoCo as an independent simulator."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import one_link_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adaptive import simulate
from adaptive.laws import BoundLaw, ControlLaw
from payload import CapacityProblem
from payload.config.options import TrajectoryOptions
from payload.methods.path import path_capacity
from payload.methods.trajectory import quintic_capacity, trajectory_method
from payload.problem.task import Task
from payload.problem.thermal import rms_torque, thermal_capacity
from robot import Arm, Drives, ModelError
from robot.drives import DEFAULT_WIDTH, read_drives_file

LENGTH, MASS, IZZ, EFFORT = 0.5, 2.0, 0.05, 10.0
J0 = IZZ + MASS * (LENGTH / 2) ** 2  # the link about its joint, kg m²


def _drives(nv, **values):
    d = Drives.zero(nv)
    for field, v in values.items():
        d = d.set(field, dict(enumerate(np.broadcast_to(v, nv).tolist())), "option")
    return d


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    path = one_link_urdf(tmp_path_factory.mktemp("drives"), LENGTH, MASS, IZZ, EFFORT)
    return Arm.from_urdf(path, "payload", gravity=0.0)


def _quintic(delta, T, t):
    s = t / T
    v = delta / T * (30 * s**2 - 60 * s**3 + 30 * s**4)
    a = delta / T**2 * (60 * s - 180 * s**2 + 120 * s**3)
    return v, a


def _closed_form(delta, T, J, b, fc=0.0, width=DEFAULT_WIDTH, samples=200_001):
    """One link without gravity: τ = (J + m ℓ²) q̈ + b q̇ + f_c tanh(q̇ / v_s) <= U, the
    largest m over a dense grid of the quintic written out (no Pinocchio)."""
    t = np.linspace(0.0, T, samples)
    v, a = _quintic(delta, T, t)
    fric = b * v + fc * np.tanh(v / width)
    up = a > 1e-12
    down = a < -1e-12
    m_up = (EFFORT - J * a[up] - fric[up]) / (LENGTH**2 * a[up])
    m_down = (-EFFORT - J * a[down] - fric[down]) / (LENGTH**2 * a[down])
    return float(min(m_up.min(), m_down.min()))


def test_viscous_friction_on_one_link_is_the_closed_form(tmp_path):
    """The issue's case: <dynamics damping="0.8">, no gravity, 1.3 rad in 0.8 s, 10 N m:
    2.71 kg without friction, 2.31 kg with it."""
    path = one_link_urdf(tmp_path, LENGTH, MASS, IZZ, EFFORT)
    damped = tmp_path / "damped.urdf"
    damped.write_text(
        path.read_text().replace('velocity="10"/>', 'velocity="10"/>\n<dynamics damping="0.8"/>')
    )
    task = Task([0.0], [1.3], 0.8)
    plain = quintic_capacity(Arm.from_urdf(path, "payload", gravity=0.0), task).capacity
    arm = Arm.from_urdf(damped, "payload", gravity=0.0)
    assert arm.drives.viscous[0] == 0.8 and arm.drives.source("viscous", 0) == "model"
    with_friction = quintic_capacity(arm, task).capacity
    assert round(plain, 2) == 2.71 and round(with_friction, 2) == 2.31
    assert with_friction == pytest.approx(_closed_form(1.3, 0.8, J0, 0.8), abs=2e-6)
    assert plain == pytest.approx(_closed_form(1.3, 0.8, J0, 0.0), abs=2e-6)


@pytest.mark.parametrize("b, fc, ja", [(0.0, 0.4, 0.0), (0.3, 0.2, 0.0), (0.0, 0.0, 0.07),
                                       (0.5, 0.3, 0.02)])  # fmt: skip
def test_friction_and_armature_on_one_link(link, b, fc, ja):
    task = Task([0.0], [1.3], 0.8)
    arm = link.with_drives(_drives(1, viscous=b, coulomb=fc, armature=ja))
    got = quintic_capacity(arm, task).capacity
    assert got == pytest.approx(_closed_form(1.3, 0.8, J0 + ja, b, fc), abs=2e-6)
    if b == fc == 0.0:  # the rotor inertia alone: m falls by exactly J_a / ℓ²
        plain = quintic_capacity(link, task).capacity
        assert got == pytest.approx(plain - ja / LENGTH**2, abs=1e-9)


def test_ideal_drives_are_todays_numbers_to_the_bit(link):
    task = Task([0.0], [1.3], 0.8)
    a = quintic_capacity(link, task)
    b = quintic_capacity(link.with_drives(Drives.zero(1)), task)
    assert a.capacity == b.capacity and np.array_equal(a.kappa, b.kappa)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    delta=st.floats(0.2, 1.5), T=st.floats(0.8, 2.0), b=st.floats(0.0, 1.0),
    fc=st.floats(0.0, 1.0), ja=st.floats(0.0, 0.2),
)  # fmt: skip
def test_drives_lower_the_capacity_of_one_link_without_gravity(link, delta, T, b, fc, ja):
    """Without gravity the quintic's peak torque is in its accelerating half, where friction
    and rotor inertia both add to it: each lowers the capacity, and both lower it more."""
    task = Task([0.0], [delta], T)
    plain = quintic_capacity(link, task).capacity
    one_each = (_drives(1, viscous=b), _drives(1, coulomb=fc), _drives(1, armature=ja))
    worse = [quintic_capacity(link.with_drives(d), task).capacity for d in one_each]
    both = quintic_capacity(link.with_drives(_drives(1, viscous=b, coulomb=fc, armature=ja)), task)
    assert all(w <= plain + 1e-9 for w in worse)
    assert both.capacity <= min(worse) + 1e-9


def test_rms_of_the_quintic_is_the_closed_form(link):
    """τ = J q̈ on one link without gravity: RMS = J sqrt(∫ q̈² / T); ∫₀¹ (60s - 180s² +
    120s³)² ds = 120/7, so RMS(q̈) = Δ/T² sqrt(120/7); the thermal capacity is the m with
    (J + m ℓ²) RMS(q̈) = continuous."""
    delta, T, cont = 1.3, 0.8, 4.0
    task = Task([0.0], [delta], T)
    result = quintic_capacity(link, task, dt=1e-4)
    rms_a = delta / T**2 * math.sqrt(120.0 / 7.0)
    tau = result.kappa  # without payload
    rms = rms_torque(link, result.t, result.q, tau, 0.0)
    assert rms[0] == pytest.approx(J0 * rms_a, rel=1e-6)
    arm = link.with_drives(_drives(1, continuous=cont))
    th = thermal_capacity(arm, result.t, result.q, result.kappa, result.phi)
    assert th.capacity == pytest.approx((cont / rms_a - J0) / LENGTH**2, rel=1e-6)
    # with a dwell at rest and no gravity the RMS falls by sqrt(T / (T + dwell))
    rms_d = rms_torque(link, result.t, result.q, tau, 0.0, dwell=1.2)
    assert rms_d[0] == pytest.approx(rms[0] * math.sqrt(T / (T + 1.2)), rel=1e-9)


def test_the_thermal_capacity_binds_the_trajectory_method(link):
    task = Task([0.0], [1.3], 0.8, dwell=0.5)
    peak = trajectory_method(CapacityProblem(link, task), TrajectoryOptions())
    hot = link.with_drives(_drives(1, continuous=3.0))
    got = trajectory_method(CapacityProblem(hot, task), TrajectoryOptions())
    assert got.binding.kind == "thermal" and got.capacity < peak.capacity
    # at the answer the RMS over the cycle is the continuous torque
    m = got.motion
    assert rms_torque(hot, m.t, m.q, m.tau, m.payload, 0.5)[0] == pytest.approx(3.0, rel=1e-9)
    # a continuous torque above the peak binds nothing
    cool_arm = link.with_drives(_drives(1, continuous=EFFORT))
    cool = trajectory_method(CapacityProblem(cool_arm, task), TrajectoryOptions())
    assert cool.capacity == peak.capacity


@pytest.mark.parametrize("solver", ["slsqp", "ipopt"])
def test_the_optimal_programs_heat_is_the_closed_form_on_one_link(link, solver):
    """One link without gravity, at most c RMS over the cycle (T and a dwell at rest): the
    least ∫ q̈² from rest to rest over Δ in T is the cubic's, 12 Δ² / T³ (its q̈ linear), so
    the heaviest payload within the heat is (c sqrt((T + dwell) T³ / 12) / Δ - J) / ℓ², the
    motion that cubic (in the program's spline space, its ∫ q̈² exact by its quadrature);
    its peak 6 Δ / T² (J + m ℓ²) is within the motor here, so the heat alone binds. The
    quintic (the trajectory method) carries less: its ∫ q̈² is 120/7 Δ² / T³."""
    from payload.config.options import OptimalOptions
    from payload.methods.optimal import optimal_method

    delta, T, dwell, cont = 1.3, 0.8, 0.5, 3.0
    task = Task([0.0], [delta], T, dwell=dwell)
    hot = link.with_drives(_drives(1, continuous=cont))
    inertia = cont * math.sqrt((T + dwell) * T**3 / 12.0) / delta
    expected = (inertia - J0) / LENGTH**2
    assert inertia * 6.0 * delta / T**2 < EFFORT  # the peak does not bind
    got = optimal_method(CapacityProblem(hot, task), OptimalOptions(solver=solver, optimal_gap=0.0))
    assert got.status == "found", got.binding.reason
    assert got.capacity == pytest.approx(expected, rel=1e-6)
    assert got.binding.kind == "thermal" and got.binding.joint == hot.joint_names[0]
    m = got.motion
    # on the 1 ms output grid by trapezoids, which err by about 2e-6 here
    assert rms_torque(hot, m.t, m.q, m.tau, m.payload, dwell)[0] == pytest.approx(cont, rel=1e-5)
    quintic = trajectory_method(CapacityProblem(hot, task), TrajectoryOptions())
    assert quintic.capacity == pytest.approx(
        (cont * math.sqrt((T + dwell) * T**3 * 7.0 / 120.0) / delta - J0) / LENGTH**2, rel=1e-6
    )
    assert quintic.capacity < got.capacity
    peak = optimal_method(
        CapacityProblem(link, task), OptimalOptions(solver=solver, optimal_gap=0.0)
    )
    assert got.capacity < peak.capacity


def test_the_optimal_program_with_heat_that_fails_answers_at_least_a_motions(link, monkeypatch):
    """A program that does not converge is no answer; the quintic (and the program's last
    motion) is one it admits, so a motion's exact capacity within the peak and the heat is a
    lower bound, said as such; the motion given carries it within both."""
    from payload.config.options import OptimalOptions
    from payload.methods import optimal

    task = Task([0.0], [1.3], 0.8, dwell=0.5)
    hot = link.with_drives(_drives(1, continuous=3.0))
    real = optimal.optimal_capacity
    monkeypatch.setattr(
        optimal, "optimal_capacity", lambda *a, **k: real(*a, **{**k, "max_iterations": 2})
    )
    got = optimal.optimal_method(CapacityProblem(hot, task), OptimalOptions(solver="slsqp"))
    assert got.result.status == "not_converged"
    quintic = trajectory_method(CapacityProblem(hot, task), TrajectoryOptions())
    assert got.status == "at_least" and got.capacity >= quintic.capacity
    assert "did not converge" in got.binding.reason and "at least" in got.binding.reason
    m = got.motion
    assert m.payload == got.capacity and np.abs(m.tau).max() <= EFFORT * (1 + 1e-9)
    assert rms_torque(hot, m.t, m.q, m.tau, m.payload, 0.5)[0] <= 3.0 * (1 + 1e-9)


def test_a_failed_heat_program_is_bracketed_by_motions_and_the_peak_optimum(link, monkeypatch):
    """The heat program stopped early (two iterations), the peak program not: the answer is
    at least the best blend of a program's motion with the quintic, exact along it (a
    rest-to-rest motion within the peak and the heat, carrying at least the quintic's), and
    at most about the optimum within the peak alone, said with its number; the closed-form
    heat optimum (the cubic's) lies between the two."""
    from payload.config.options import OptimalOptions
    from payload.methods import optimal

    delta, T, dwell, cont = 1.3, 0.8, 0.5, 3.0
    task = Task([0.0], [delta], T, dwell=dwell)
    hot = link.with_drives(_drives(1, continuous=cont))
    real = optimal.optimal_capacity

    def early(arm, *args, **kw):  # only the program with the heat's rows stops early
        return real(arm, *args, **({**kw, "max_iterations": 2} if arm.drives.has_thermal else kw))

    monkeypatch.setattr(optimal, "optimal_capacity", early)
    options = OptimalOptions(solver="slsqp", optimal_gap=0.0)
    got = optimal.optimal_method(CapacityProblem(hot, task), options)
    peak = optimal.optimal_method(CapacityProblem(link, task), options)
    quintic = trajectory_method(CapacityProblem(hot, task), TrajectoryOptions())
    exact = (cont * math.sqrt((T + dwell) * T**3 / 12.0) / delta - J0) / LENGTH**2
    assert got.status == "at_least" and quintic.capacity <= got.capacity <= exact * (1 + 1e-6)
    assert f"at most about {peak.capacity:.4g} kg" in got.binding.reason
    assert exact < peak.capacity
    m = got.motion
    assert m.q[0, 0] == pytest.approx(0.0, abs=1e-9) and m.q[-1, 0] == pytest.approx(delta)
    assert abs(m.v[0, 0]) < 1e-9 and abs(m.v[-1, 0]) < 1e-9
    assert np.abs(m.tau).max() <= EFFORT * (1 + 1e-9)
    assert rms_torque(hot, m.t, m.q, m.tau, m.payload, dwell)[0] <= cont * (1 + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_the_closed_loop_and_the_path_bisect_on_the_heat(robot):
    """With half the peak as continuous torque and a 1 s dwell, the closed loop (DCAL) and
    the path method answer below their peak capacity with ``thermal`` binding; at the
    answer the run is within every continuous torque and just above it one is over. The
    closed loop tracks the quintic, so its thermal capacity is the trajectory method's exact
    one to within 1 % (measured 0.4 % on UR5, 0.7 % on Panda)."""
    from payload.config.setup import from_options
    from payload.methods.registry import run
    from payload.methods.verdict import Judge

    arm = Arm.from_example_robot_data(robot)
    base = {"robot": robot, "law": "dcal", "duration": 1.0, "resolution": 0.01}
    hot = {**base, "continuous_torque": list(0.5 * arm.effort_limit), "dwell": 1.0}
    exact = run(from_options(**hot), "trajectory")
    assert exact.binding.kind == "thermal"
    for method in ("bisection", "path"):
        peak, got = run(from_options(**base), method), run(from_options(**hot), method)
        assert got.binding.kind == "thermal", (method, got.binding)
        assert got.capacity < peak.capacity
    setup = from_options(**hot)
    closed = run(setup, "bisection")
    assert closed.capacity == pytest.approx(exact.capacity, rel=0.01)
    judge = Judge(setup.arm, setup.controller, setup.task, reference="quintic")
    assert judge(closed.capacity).feasible
    above = judge(closed.capacity + 0.01)
    assert not above.feasible and "continuous torque" in above.reason


def test_path_with_friction_is_between_trajectory_and_frictionless_path(link):
    task = Task([0.0], [1.3], 0.8)
    arm = link.with_drives(_drives(1, viscous=0.8, coulomb=0.2))
    traj = quintic_capacity(arm, task).capacity
    path = path_capacity(arm, task).capacity
    free = path_capacity(link, task).capacity
    assert traj <= path <= free
    # at the answer, the timing meets the bound with the friction it makes
    pc = path_capacity(arm, task)
    assert np.abs(pc.tau).max() <= EFFORT * (1 + 1e-6)


class _Constant(ControlLaw):
    """A constant torque, open loop."""

    def __init__(self, tau):
        self.tau = np.asarray(tau, dtype=float)

    def bind(self, arm, reference):
        return _BoundConstant(self.tau)


class _BoundConstant(BoundLaw):
    def __init__(self, tau):
        self.tau, self.z0 = tau, np.zeros(0)

    def torque(self, t, q, v, z):
        return self.tau

    def torque_batch(self, t, q, v, z):
        return np.broadcast_to(self.tau, (np.size(t), self.tau.size)).copy()

    def affine(self):
        return self.tau, np.zeros((self.tau.size, 2 * self.tau.size))


UR5_Q0 = np.array([0.0, -1.57, 1.57, 0.0, 0.0, 0.0])


def _tracking_laws(n):
    from adaptive import AdaptivePD, PDGravity
    from adaptive.tracking import DesiredCompensation, SlotineLi

    return {
        "adaptive-pd": AdaptivePD(np.full(n, 400.0), np.full(n, 60.0), 0.5, 1.0),
        "pd": PDGravity(np.full(n, 300.0), np.full(n, 40.0), payload_guess=1.0),
        "dcal": DesiredCompensation(np.full(n, 300.0), np.full(n, 40.0), np.full(n, 5.0), 0.5),
        "slotine-li": SlotineLi(np.full(n, 40.0), np.full(n, 5.0), 0.5),
    }


@pytest.mark.parametrize("law_name", ["adaptive-pd", "pd", "dcal", "slotine-li"])
def test_the_loop_with_drives_agrees_across_engines(law_name):
    """Friction and rotor inertia in both engines' plant, in one place: RK4 to rounding,
    saturated, along a quintic; and the drives change the motion."""
    from adaptive import quintic

    base = Arm.from_example_robot_data("ur5")
    arm = base.with_drives(_drives(6, viscous=0.7, coulomb=1.5, armature=0.3))
    law = _tracking_laws(6)[law_name]
    qf = UR5_Q0 + np.array([0.5, 0.3, -0.3, 0.2, 0.1, 0.4])
    ref = quintic(UR5_Q0, qf, 1.0)
    runs = [simulate(a, law, UR5_Q0, ref, 1.3, payload=1.5, engine=e, method="rk4", dt=1e-3)
            for a, e in ((arm, "python"), (arm, "compiled"), (base, "compiled"))]  # fmt: skip
    assert runs[1].engine == "compiled"
    assert np.abs(runs[0].q - runs[1].q).max() <= 1e-10
    assert np.abs(runs[0].tau - runs[1].tau).max() <= 1e-7
    assert np.abs(runs[1].q - runs[2].q).max() > 1e-4  # the drives are felt


def _mjcf(arm: Arm, drives: Drives, coulomb: bool) -> str:
    """The arm as MJCF (bodies at the joint placements, motor actuators), with the drives'
    armature and damping, and their Coulomb friction as MuJoCo's frictionloss."""
    import pinocchio as pin

    model = arm.model
    axes = {"RX": "1 0 0", "RY": "0 1 0", "RZ": "0 0 1"}

    def f(x):
        return " ".join(f"{v:.17g}" for v in np.ravel(x))

    def body(j, indent):
        pl = model.jointPlacements[j]
        quat = pin.Quaternion(pl.rotation)
        inertia = model.inertias[j]
        full = np.asarray(inertia.inertia)
        moments = [full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2], full[1, 2]]
        kind = model.joints[j].shortname().removeprefix("JointModel")
        axis = axes.get(kind) or f(model.joints[j].extract().axis)
        i = j - 1
        loss = f' frictionloss="{drives.coulomb[i]:.17g}"' if coulomb else ""
        lines = [
            f'{indent}<body name="b{j}" pos="{f(pl.translation)}" quat="{f([quat.w, quat.x, quat.y, quat.z])}">',  # noqa: E501
            f'{indent} <joint name="j{j}" type="hinge" axis="{axis}" '
            f'armature="{drives.armature[i]:.17g}" damping="{drives.viscous[i]:.17g}"{loss}/>',
            f'{indent} <inertial pos="{f(inertia.lever)}" mass="{inertia.mass:.17g}" '
            f'fullinertia="{f(moments)}"/>',
        ]
        lines += [body(c, indent + " ") for c in range(1, model.njoints) if model.parents[c] == j]
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    tree = "\n".join(body(c, "  ") for c in range(1, model.njoints) if model.parents[c] == 0)
    acts = "\n".join(f'  <motor joint="j{j}" gear="1"/>' for j in range(1, model.njoints))
    return f"""<mujoco><compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
<option timestep="1e-4" integrator="RK4" gravity="{f(model.gravity.linear)}">
<flag contact="disable" {"" if coulomb else 'constraint="disable"'}/></option>
<worldbody>
{tree}
</worldbody><actuator>
{acts}
</actuator></mujoco>"""


def _mujoco_run(xml, q0, tau, duration):
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    d.ctrl[:] = tau
    steps = round(duration / m.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return d.qpos.copy()


def test_mujoco_agrees_with_armature_and_damping():
    """The paper's arm under gravity with rotor inertia and viscous friction, the same
    constant torques open loop for 2 s: MuJoCo (RK4, 0.1 ms) and the toolkit to 1e-6 rad."""
    pytest.importorskip("mujoco")
    arm = Arm.paper(gravity=9.81).with_drives(_drives(2, viscous=[2.0, 0.8], armature=[0.4, 0.1]))
    q0 = np.array([0.3, 0.5])
    tau = np.array([20.0, 6.0])
    ours = simulate(arm, _Constant(tau), q0, q0, 2.0, engine="python", rtol=1e-12, atol=1e-12)
    theirs = _mujoco_run(_mjcf(arm, arm.drives, coulomb=False), q0, tau, 2.0)
    assert np.abs(ours.q[-1] - theirs).max() <= 1e-6


def test_mujoco_frictionloss_and_the_smooth_law_agree_in_direction_and_size():
    """MuJoCo's dry friction is a constraint; the toolkit's is f_c tanh(q̇ / v_s). Both slow
    the same motion, by a similar amount (stated: within 10 % of the effect)."""
    pytest.importorskip("mujoco")
    free = Arm.paper(gravity=0.0)
    arm = free.with_drives(_drives(2, coulomb=[2.0, 0.8]))
    q0, tau = np.array([0.3, 0.5]), np.array([8.0, 2.0])
    ours0 = simulate(free, _Constant(tau), q0, q0, 1.0, engine="python").q[-1]
    ours = simulate(arm, _Constant(tau), q0, q0, 1.0, engine="python").q[-1]
    theirs0 = _mujoco_run(_mjcf(free, free.drives, coulomb=True), q0, tau, 1.0)
    theirs = _mujoco_run(_mjcf(free, arm.drives, coulomb=True), q0, tau, 1.0)
    assert np.abs(ours0 - theirs0).max() <= 1e-5  # frictionless: the same motion
    ours_effect, their_effect = ours - ours0, theirs - theirs0
    assert np.all(np.sign(ours_effect) == np.sign(their_effect))
    assert np.abs(ours_effect - their_effect).max() <= 0.1 * np.abs(their_effect).max()


def test_a_drives_file_and_the_options(tmp_path):
    arm = Arm.from_example_robot_data("ur5")
    path = tmp_path / "drives.toml"
    path.write_text(
        "\ufefffriction_width = 0.05\n[shoulder_pan_joint]\nviscous = 0.5\ncoulomb = 1.2\n"
        "width = 0.3\n"
        "[wrist_3_joint]\narmature = 0.2\ncontinuous = 10\n"
    )
    values, width = read_drives_file(path, arm.joint_names)
    assert width == 0.05 and values["viscous"] == {0: 0.5} and values["armature"] == {5: 0.2}
    assert values["width"] == {0: 0.3}
    out = subprocess.run(
        [sys.executable, "-m", "payload", "--robot", "ur5", "--describe", "--json",
         "--drives", str(path), "--friction-viscous", "0.1,0.2,0.3,0.4,0.5,0.6"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    joints = json.loads(out.stdout)["drives"]["joints"]
    pan = joints["shoulder_pan_joint"]
    assert pan["viscous"] == 0.1 and pan["viscous_source"] == "option"  # the option over the file
    assert pan["coulomb"] == 1.2 and pan["coulomb_source"] == "file" and pan["width"] == 0.3
    assert joints["elbow_joint"]["width"] == 0.05
    assert joints["wrist_3_joint"]["continuous"] == 10.0


@pytest.mark.parametrize(
    "text, words",
    [
        ("[elbow]\nviscous = 1\n", "[elbow] is not a joint"),
        ("[elbow_joint]\nviscose = 1\n", "unknown key 'viscose'"),
        ("[elbow_joint]\nviscous = -1\n", "viscous must be in [0"),
        ("[elbow_joint]\ncontinuous = 0\n", "continuous must be in (0"),
        ("[elbow_joint]\narmature = 'a'\n", "armature must be a number"),
        ("[elbow_joint]\nviscous = nan\n", "viscous must be in"),
        ("elbow_joint = 3\n", "must be a table"),
        ("[[[", "not TOML"),
        ("a = " + "[" * 3000 + "]" * 3000, "drives file"),
        ("friction_width = 0\n", "width must be in (0, 10]"),
        ("[elbow_joint]\nwidth = -1\n", "[elbow_joint]: width must be in (0, 10]"),
    ],
)
def test_a_bad_drives_file_is_one_line_naming_the_joint_and_key(tmp_path, text, words):
    path = tmp_path / "d.toml"
    path.write_text(text)
    out = subprocess.run(
        [sys.executable, "-m", "payload", "--robot", "ur5", "--method", "static", "--drives",
         str(path)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out
    assert len(out.stderr.strip().splitlines()) == 1 and words in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


def test_a_fifo_or_device_is_no_drives_file(tmp_path):
    import os

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    arm = Arm.from_example_robot_data("ur5")
    for bad in (fifo, "/dev/zero", tmp_path):
        with pytest.raises(ModelError, match="not a regular file"):
            read_drives_file(bad, arm.joint_names)


@pytest.mark.slow
@settings(max_examples=3, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16))
def test_the_capacities_stay_ordered_with_drives(seed):
    """trajectory <= path <= optimal, path <= holding, with friction and rotor inertia on UR5
    and Panda (random moves of the three proximal joints): each relaxes the one before, the
    drive or not; the static (holding) capacity is the drive's too (friction is zero at
    rest)."""
    from payload.config.setup import from_options
    from payload.methods.holding import holding_capacity
    from payload.methods.registry import run
    from payload.problem.status import Status

    rng = np.random.default_rng(seed)
    for robot in ("ur5", "panda"):
        arm = Arm.from_example_robot_data(robot)
        lower, upper = arm.position_limits
        q0 = (lower + upper) / 2 + rng.uniform(-0.2, 0.2, arm.nv) * (upper - lower) / 2
        qf = q0.copy()
        qf[:3] += rng.choice([-1, 1], 3) * rng.uniform(0.2, 0.6, 3)
        qf = np.clip(qf, lower + 1e-3, upper - 1e-3)
        drive = {"friction_viscous": [float(rng.uniform(0.2, 2.0))],
                 "friction_coulomb": [float(rng.uniform(0.2, 2.0))],
                 "armature": [float(rng.uniform(0.05, 0.5))]}  # fmt: skip
        setup = from_options(robot=robot, q0=q0.tolist(), qf=qf.tolist(),
                             duration=float(rng.uniform(1.0, 2.5)), **drive)  # fmt: skip
        holding = holding_capacity(setup.arm, setup.task, setup.motor).capacity
        trajectory, path, optimal = (run(setup, m) for m in ("trajectory", "path", "optimal"))
        assert path.status == Status.FOUND and trajectory.status == Status.FOUND
        assert path.capacity <= holding + 1e-9
        assert trajectory.capacity <= path.capacity + 0.01, (trajectory, path)
        if optimal.status == Status.FOUND:
            assert path.capacity <= optimal.capacity + 0.01, (path, optimal)
            assert optimal.capacity <= holding


def test_friction_compensation_is_feedforward_at_the_desired_velocity(link):
    """The compensated law's torque is the law's plus b q̇_d + f_c tanh(q̇_d / v_s), in
    both engines alike; along a step (q̇_d = 0) it adds nothing."""
    from adaptive.compensation import FrictionCompensated
    from adaptive.tracking import DesiredCompensation
    from payload.problem.task import Task as _Task

    arm = link.with_drives(_drives(1, viscous=0.8, coulomb=0.3))
    law = DesiredCompensation([40.0], [6.0], [3.0], 0.5, bounds=(0.0, 50.0))
    task = _Task([0.0], [1.0], 1.0)
    ref = task.quintic()
    plain = law.bind(arm, ref)
    comp = FrictionCompensated(law).bind(arm, ref)
    rng = np.random.default_rng(3)
    for t in rng.uniform(0, 1, 5):
        q, v, z = rng.uniform(-1, 1, 1), rng.uniform(-1, 1, 1), np.array([0.7])
        vd = ref.at(t)[1]
        expected = plain.torque(t, q, v, z) + 0.8 * vd + 0.3 * np.tanh(vd / DEFAULT_WIDTH)
        np.testing.assert_allclose(comp.torque(t, q, v, z), expected, rtol=1e-14)
    from adaptive import as_reference

    step = FrictionCompensated(law).bind(arm, as_reference(np.array([1.0]), 1))
    q, v, z = np.array([0.2]), np.array([0.4]), np.array([0.1])
    plain_step = law.bind(arm, as_reference(np.array([1.0]), 1))
    assert np.array_equal(step.torque(0.3, q, v, z), plain_step.torque(0.3, q, v, z))
    runs = [simulate(arm, FrictionCompensated(law), [0.0], ref, 1.3, payload=0.5, engine=e,
                     method="rk4") for e in ("python", "compiled")]  # fmt: skip
    np.testing.assert_allclose(runs[1].q, runs[0].q, rtol=0, atol=1e-10)
    # compensated, the loop follows the quintic closer than without
    bare = simulate(arm, law, [0.0], ref, 1.3, payload=0.5)
    err = [np.abs(r.q[:, 0] - ref.sample(r.t)[0][:, 0]).max() for r in (bare, runs[0])]
    assert err[1] < 0.5 * err[0]


@pytest.mark.slow
def test_friction_compensation_carries_xarm7_at_the_trajectory_capacity():
    """The README's drives table: xarm7's URDF friction on the 1 s default task. In
    continuous time DCAL carries more than the trajectory capacity with that friction,
    compensating it or not (with the arm's own inertia in the gain rule it stalled,
    infeasible at zero); sampled at xArm's 250 Hz, the rate bounding its gains, it cannot do
    the task even empty."""
    from payload.config.options import ClosedLoopOptions
    from payload.config.setup import from_options
    from payload.methods.registry import run
    from payload.methods.verdict import Judge

    def carries(setup, payload: float) -> bool:  # the closed loop's verdict at one payload
        o, p = setup.options_for(ClosedLoopOptions), setup.problem
        judge = Judge(p.arm, p.controller, p.task, o.saturate, motor=p.motor,
                      reference=p.reference, engine=o.engine, sampling=p.sampling)  # fmt: skip
        return judge(payload).feasible

    # each run is stiff (2.5 s: viscous friction of 2-10 N m s/rad on light links), so the
    # capacity's bound is one verdict each, not a bisection (the search assumes the verdict
    # monotone in the payload: the capacity exceeds m exactly when m is carried)
    base = {"robot": "xarm7", "law": "dcal", "duration": 1.0}
    traj = run(from_options(**base), "trajectory")
    assert traj.status == "found" and traj.capacity > 2.5
    assert carries(from_options(**base), 0.95 * traj.capacity)
    assert carries(from_options(**base, compensate_friction=True), 0.95 * traj.capacity)
    sampled = run(from_options(**base, control_rate=250.0), "bisection")
    assert sampled.status == "infeasible_at_zero"
    args = ["--robot", "ur5", "--law", "dcal", "--compensate-friction"]
    out = subprocess.run([sys.executable, "-m", "payload", *args], capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert out.returncode != 0 and "the arm has none" in out.stderr, out.stderr
