"""Every bad input to the public API raises the package's own exception (a RobotError),
with the bad value in its message: never a TypeError, a numpy error or a Boost error."""

from pathlib import Path

import numpy as np
import pytest

from adaptive import AdaptivePD, PDGravity, default_gains, quintic, simulate
from payload import (
    Load,
    Task,
    feasibility,
    get_scenario,
    identify,
    load_scenarios,
    max_payload,
    optimal_capacity,
    quintic_capacity,
    search,
    trajectory_capacity,
)
from payload.config.setup import build, from_options
from payload.config.specs import ArmSpec, SearchSpec
from payload.cycles.cycle import read_cycle
from payload.identification import excitation
from payload.maps import define_workspace, run_map
from payload.methods.registry import capacity
from payload.report.load_diagram import worst_pose
from payload.report.time_plots import plot_motion
from robot import (
    Arm,
    Drives,
    MotorLimits,
    Payload,
    RobotError,
    bundled_urdf_path,
    record_html,
)

ARM = Arm.paper()
EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"
LAW = PDGravity([500.0, 180.0], [100.0, 23.0])
TASK = get_scenario("fig5").task()
Q = [0.3, 0.7]

CASES = {
    "mass_matrix(None)": lambda: ARM.mass_matrix(None),
    "mass_matrix('ab')": lambda: ARM.mass_matrix("ab"),
    "inverse_dynamics payload '3'": lambda: ARM.inverse_dynamics(Q, Q, Q, payload="3"),
    "inverse_dynamics payload -1": lambda: ARM.inverse_dynamics(Q, Q, Q, payload=-1.0),
    "with_effort_limit('x')": lambda: ARM.with_effort_limit("x"),
    "with_effort_limit 3 values": lambda: ARM.with_effort_limit([1, 2, 3]),
    "from_urdf(P, 3)": lambda: Arm.from_urdf(bundled_urdf_path(), 3),
    "from_urdf(None)": lambda: Arm.from_urdf(None),
    "from_urdf gravity 'x'": lambda: Arm.from_urdf(bundled_urdf_path(), gravity="x"),
    "Arm(None)": lambda: Arm(None),
    "robot None": lambda: Arm.from_example_robot_data(None, "tool0"),
    "MotorLimits.constant('25')": lambda: MotorLimits.constant("25"),
    "MotorLimits slope wrong length": lambda: MotorLimits.speed_torque([25, 9], [1, 2, 3]),
    "AdaptivePD kp None": lambda: AdaptivePD(None, 1.0, 1.0, 1.0),
    "PDGravity kv 'a'": lambda: PDGravity(1.0, "a"),
    "simulate q0 None": lambda: simulate(ARM, LAW, None, Q, 1.0),
    "simulate rk4 substeps 0": lambda: simulate(ARM, LAW, Q, Q, 1.0, method="rk4", substeps=0),
    "simulate max_step 0": lambda: simulate(ARM, LAW, Q, Q, 1.0, max_step=0),
    "simulate wrong motor": lambda: simulate(ARM, LAW, Q, Q, 1.0, motor=MotorLimits.constant(5.0)),
    "quintic duration 'x'": lambda: quintic(Q, Q, "x"),
    "Task(None, ...)": lambda: Task(None, Q, 1.0),
    "Task duration None": lambda: Task(Q, Q, None),
    "Task tolerance 0": lambda: Task(Q, Q, 1.0, tolerance=0.0),
    "max_payload(task=None)": lambda: max_payload(ARM, LAW, None),
    "max_payload(controller='pd')": lambda: max_payload(ARM, "pd", TASK),
    "max_payload wrong motor": lambda: max_payload(ARM, LAW, TASK, motor=MotorLimits.constant(5.0)),
    "max_payload upper 'x'": lambda: max_payload(ARM, LAW, TASK, upper="x"),
    "max_payload verify -1": lambda: max_payload(ARM, LAW, TASK, verify=-1),
    "feasibility(task=None)": lambda: feasibility(ARM, LAW, None, 1.0),
    "feasibility payload NaN": lambda: feasibility(ARM, LAW, TASK, float("nan")),
    "feasibility payload 'x'": lambda: feasibility(ARM, LAW, TASK, "x"),
    "trajectory_capacity time backwards": lambda: trajectory_capacity(
        ARM, [0, 1, 0.5], np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))
    ),
    "identify(None)": lambda: identify(ARM, None),
    "Load inertia not a body's": lambda: Load(1.0, [0, 0, 0], [0.1, 0.1, 0.3, 0, 0, 0]),
    "define_workspace extent low > high": lambda: define_workspace(extent=[[1, 0], [0, 1]]),
    "run_map of a string": lambda: run_map("fig5"),
    "run_map only a cell beyond the map": lambda: run_map(
        define_workspace(grid="3x3"), only={9}, workers=0
    ),
    "excitation seed -1": lambda: excitation(ARM, 5.0, seed=-1),
    "excitation over a day": lambda: excitation(ARM, 86400.0),
    "excitation candidates 'a'": lambda: excitation(ARM, 5.0, candidates="a"),
    "read_cycle without an arm": lambda: read_cycle(EXAMPLES / "pick_place.toml", None),
    "worst_pose samples -1": lambda: worst_pose(ARM, ARM.motor_limits(), samples=-1),
    "record_html time backwards": lambda: record_html(
        ARM, [1.0, 0.0], np.zeros((2, 2)), "/nonexistent/never.html"
    ),
    "record_html payload -1": lambda: record_html(
        ARM, [0.0, 1.0], np.zeros((2, 2)), "/nonexistent/never.html", payload=-1.0
    ),
    "plot_motion v of other samples": lambda: plot_motion(
        [0.0, 1.0], np.zeros((2, 2)), np.zeros((3, 2)), np.zeros((2, 2)), ["joint1", "joint2"]
    ),
    "Drives viscous NaN": lambda: Drives([np.nan, 0.0], [0, 0], [0, 0], [np.inf] * 2, [0.01] * 2),
    "Drives of two lengths": lambda: Drives([0.0], [0, 0], [0, 0], [np.inf] * 2, [0.01] * 2),
    "Drives.friction of 3 velocities": lambda: ARM.drives.friction(np.zeros(3)),
    "MotorLimits.usage shapes differ": lambda: ARM.motor_limits().usage(
        np.zeros((3, 2)), np.zeros((2, 2))
    ),
    "MotorLimits.bounds of 5 velocities": lambda: ARM.motor_limits().bounds(np.zeros(5)),
    "MotorLimits.clip of 3 joints": lambda: ARM.motor_limits().clip(np.zeros(3), np.zeros(3)),
    "default_gains period -1": lambda: default_gains(ARM, Q, Q, period=-1.0),
    "load_scenarios of a missing file": lambda: load_scenarios("/nonexistent/scenarios.toml"),
    "load_scenarios of a folder": lambda: load_scenarios(EXAMPLES),
    "load_scenarios of a file without scenarios": lambda: load_scenarios(
        EXAMPLES / "pick_place.toml"
    ),
    "Payload.inertia of -1 kg": lambda: ARM.payload.inertia(-1.0),
    "parameter_map k 11": lambda: ARM.parameter_map(11),
    "parameter_map k 'a'": lambda: ARM.parameter_map("a"),
    "payload_block of a vector": lambda: ARM.payload_block(np.zeros(3)),
    "payload_positions NaN": lambda: ARM.payload_positions(np.full((3, 2), np.nan)),
    "plus_friction shapes differ": lambda: ARM.plus_friction(np.zeros((3, 2)), np.zeros((2, 2))),
    "with_tool mass -1": lambda: ARM.with_tool(-1.0, [0, 0, 0], np.eye(3) * 1e-3),
    "with_tool inertia not a body's": lambda: ARM.with_tool(1.0, [0, 0, 0], -np.eye(3)),
    "with_tool com 'abc'": lambda: ARM.with_tool(1.0, ["a", "b", "c"], np.eye(3) * 1e-3),
    "with_tool inertia of 6": lambda: ARM.with_tool(1.0, [0, 0, 0], np.ones(6)),
    "search(oracle=None)": lambda: search(None),
    "search of an oracle that answers None": lambda: search(lambda m: None),
    "search of an oracle that answers a bool": lambda: search(lambda m: m < 3.0),
    "from_options duration 'fast'": lambda: from_options(robot="ur5", duration="fast"),
    "quintic_capacity(arm, None)": lambda: quintic_capacity(ARM, None),
    "quintic_capacity dt 0": lambda: quintic_capacity(ARM, TASK, dt=0),
    "quintic_capacity wrong motor": lambda: quintic_capacity(ARM, TASK, motor="25"),
    "trajectory_capacity shapes": lambda: trajectory_capacity(ARM, [0, 1], [1], [1], [1]),
    "trajectory_capacity nan": lambda: trajectory_capacity(
        ARM, [0, 1], np.full((2, 2), np.nan), np.zeros((2, 2)), np.zeros((2, 2))
    ),
    "optimal_capacity(dt=0)": lambda: optimal_capacity(ARM, TASK, dt=0),
    "optimal_capacity knots 2": lambda: optimal_capacity(ARM, TASK, knots=2),
    "optimal_capacity task None": lambda: optimal_capacity(ARM, None),
    "optimal_capacity upper -1": lambda: optimal_capacity(ARM, TASK, upper=-1),
    "AdaptivePD kp, kv lengths": lambda: AdaptivePD([1.0, 2.0], [1.0, 2.0, 3.0], 1.0, 1.0),
    "capacity upper 'x'": lambda: capacity(ARM, TASK, "bisection", upper="x"),
    "capacity unknown option": lambda: capacity(ARM, TASK, "bisection", uper=3.0),
    "capacity knots 1.5": lambda: capacity(ARM, TASK, "optimal", knots=1.5),
    "optimal_capacity unknown option": lambda: optimal_capacity(ARM, TASK, knot=20),
    "optimal_capacity converge 2": lambda: optimal_capacity(ARM, TASK, converge=2.0),
    "build unknown keyword": lambda: build(get_scenario("fig5"), bogus=1),
    "build upper 'x'": lambda: build(get_scenario("fig5"), search=SearchSpec(upper="x")),
    "build a dict for a spec": lambda: build(get_scenario("fig5"), search={"upper": 3.0}),
    "from_options unknown keyword": lambda: from_options(get_scenario("fig5"), bogus=1),
    "from_options upper 'x'": lambda: from_options(get_scenario("fig5"), upper="x"),
    "ArmSpec urdf and robot": lambda: ArmSpec(urdf="a.urdf", robot="ur5"),
    "SearchSpec engine": lambda: SearchSpec(engine="gpu"),
    "Payload.from_urdf_link missing file": lambda: Payload.from_urdf_link("/nonexistent.urdf", "a"),
    "Payload.from_urdf_link bad XML": lambda: Payload.from_urdf_link(__file__, "a"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_raises_the_packages_error(name):
    with pytest.raises(RobotError) as info:
        CASES[name]()
    assert str(info.value) and "\n" not in str(info.value)
