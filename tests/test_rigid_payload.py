"""Rigid payloads: the dynamics against Pinocchio with the body in the URDF, the point mass to
the bit, a single-link closed form, and the four-parameter estimate."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from conftest import one_link_urdf

from adaptive import QUINTIC_PEAK_ACCELERATION, AdaptivePD, set_points, simulate
from payload import Task, quintic_capacity
from payload.cli import main
from robot import Arm, bundled_urdf_path
from robot.exceptions import InvalidShape
from robot.payloads import Payload
from robot.regressor import point_mass_parameters, reduce_regressor

SHAPES = {
    "point": Payload.point(),
    "offset point": Payload.point((0.05, -0.02, 0.08)),
    "box": Payload.box(0.1, 0.2, 0.3),
    "offset box": Payload.box(0.1, 0.2, 0.3, com=(0.04, 0.03, 0.2)),
    "cylinder": Payload.cylinder(0.05, 0.2),
    "sphere": Payload.sphere(0.06),
}


def with_body(urdf_text: str, frame_link: str, shape: Payload, mass: float) -> str:
    """The URDF with the payload as a link fixed to the payload frame's link."""
    root = ET.fromstring(urdf_text)
    link = ET.SubElement(root, "link", {"name": "the_payload"})
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", {"xyz": " ".join(repr(float(x)) for x in shape.com)})
    ET.SubElement(inertial, "mass", {"value": repr(mass)})
    tensor = mass * shape.gyration
    keys = {
        "ixx": (0, 0),
        "ixy": (0, 1),
        "ixz": (0, 2),
        "iyy": (1, 1),
        "iyz": (1, 2),
        "izz": (2, 2),
    }
    ET.SubElement(inertial, "inertia", {k: repr(float(tensor[i])) for k, i in keys.items()})
    joint = ET.SubElement(root, "joint", {"name": "the_payload_joint", "type": "fixed"})
    ET.SubElement(joint, "parent", {"link": frame_link})
    ET.SubElement(joint, "child", {"link": "the_payload"})
    return ET.tostring(root, encoding="unicode")


@pytest.mark.parametrize("robot", ["paper", "ur5"])
@pytest.mark.parametrize("name", sorted(SHAPES))
def test_dynamics_equal_pinocchio_with_the_body_in_the_urdf(tmp_path, robot, name, rng):
    shape, mass = SHAPES[name], 2.5
    base = Arm.paper(gravity=9.81) if robot == "paper" else Arm.from_example_robot_data("ur5")
    frame = base.payload_frame
    arm = Arm.from_urdf(base.source, frame, payload=shape)
    path = tmp_path / "with_body.urdf"
    path.write_text(with_body(base.urdf_xml, frame, shape, mass))
    reference = Arm.from_urdf(path, frame, lock={})
    for _ in range(10):
        q, v, a = rng.uniform(-2, 2, (3, arm.nv))
        for got, want in (
            (arm.inverse_dynamics(q, v, a, mass), reference.inverse_dynamics(q, v, a)),
            (arm.mass_matrix(q, mass), reference.mass_matrix(q)),
            (arm.coriolis(q, v, mass), reference.coriolis(q, v)),
            (arm.gravity_torque(q, mass), reference.gravity_torque(q)),
            (arm.nominal_torque(q, v, a) + mass * arm.payload_regressor(q, v, a),
             reference.inverse_dynamics(q, v, a)),
        ):  # fmt: skip
            scale = max(1.0, np.abs(want).max())
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * scale)


def test_a_point_at_the_frame_gives_the_point_mass_numbers_to_the_bit(rng):
    """The point mass of the paper (and of every earlier version): π₁ = (1, p, 0) in the
    joint frame, p the payload frame's position there."""
    arm = Arm.from_example_robot_data("ur5", payload=Payload.point())
    frame = arm.model.frames[arm.payload_frame_id]
    unit = point_mass_parameters(frame.placement.translation)
    nominal = arm.model.inertias[arm.payload_joint_id]
    for _ in range(5):
        q, v, a = rng.uniform(-2, 2, (3, 6))
        full = pin.computeJointTorqueRegressor(arm.model, arm.model.createData(), q, v, a)
        old = reduce_regressor(full, 6, arm.payload_joint_id, unit)
        np.testing.assert_array_equal(arm.payload_regressor(q, v, a), old)
        model = arm.model.copy()
        model.inertias[arm.payload_joint_id] = nominal + pin.Inertia(
            2.0, frame.placement.translation, np.zeros((3, 3))
        )
        want = pin.rnea(model, model.createData(), q, v, a)
        np.testing.assert_array_equal(arm.inverse_dynamics(q, v, a, 2.0), want)


@pytest.mark.parametrize(
    "shape, lever2",
    [
        (Payload.point(), 0.5**2),
        (Payload.point((0.1, 0.0, 0.0)), 0.6**2),
        # a box 0.2 x 0.1 x 0.06 centred 0.1 m beyond the tip: (ℓ + d)² + (a² + c²)/12
        (Payload.box(0.2, 0.1, 0.06, com=(0.1, 0.0, 0.0)), 0.6**2 + (0.04 + 0.0036) / 12),
    ],
)
def test_single_link_closed_form(tmp_path, shape, lever2):
    """One link (ℓ = 0.5 m) turning Δθ in T, no gravity, along the quintic:
    m = (U T² / (5.7735 Δθ) - J) / ((ℓ + d)² + k²), k² the payload's inertia per kg about
    its centre, around the joint axis."""
    length, mass, inertia, effort = 0.5, 2.0, 0.05, 10.0
    urdf = one_link_urdf(tmp_path, length, mass, inertia, effort)
    arm = Arm.from_urdf(urdf, gravity=0.0, payload=shape)
    J = inertia + mass * (length / 2) ** 2
    dtheta, T = 1.0, 1.0
    exact = (effort * T**2 / (QUINTIC_PEAK_ACCELERATION * dtheta) - J) / lever2
    found = quintic_capacity(arm, Task([0.0], [dtheta], T))
    assert found.capacity == pytest.approx(exact, rel=1e-9)


def test_the_four_parameter_estimate():
    """At one set point only the gravity torque Φ_g4(q_d) θ is learnt; after a sequence of
    set points that turn the wrist, θ̂ reaches (m, m c) to 1 % of ‖θ‖ and c to 5 mm."""
    shape = Payload.box(0.1, 0.1, 0.2, com=(0.03, -0.02, 0.1))
    ur5 = Arm.from_example_robot_data("ur5", payload=shape)
    m = 3.0
    truth = np.array([m, *(m * shape.com)])
    base = np.array([0.0, -1.0, 1.0, 0.0, 0.0, 0.0])
    gains = {"kp": [400] * 3 + [200] * 3, "kv": [80] * 3 + [8] * 3, "gamma": 20, "eps0": 2}
    law = AdaptivePD(**gains, estimate="moments", bounds=(0.0, 20.0))
    one = simulate(ur5, law, np.zeros(6), base, 8.0, payload=m)
    gravity = ur5.gravity_moment_regressor(base)
    np.testing.assert_allclose(gravity @ one.theta_hat[-1], gravity @ truth, atol=1e-3)
    assert np.abs(one.theta_hat[-1] - truth).max() > 0.05  # the centre of mass is not seen
    turns = [
        (0, 0, 0),
        (-1.5, 0, 0),
        (0, 1.5, 0),
        (0, -1.5, 0),
        (1.2, 0.8, 1.5),
        (-0.8, -1.2, -1.5),
    ]
    points = [base + np.r_[0.0, 0.0, 0.0, w] for w in turns] * 2
    reference = set_points(points, dwell=6.0, move=4.0)
    run = simulate(ur5, law, points[0], reference, reference.duration, payload=m)
    final = run.theta_hat[-1]
    assert np.abs(final - truth).max() <= 0.01 * np.linalg.norm(truth)
    assert np.abs(final[1:] / final[0] - shape.com).max() <= 0.005


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Payload.box(-0.1, 0.1, 0.1), r"a must be a length in \(0, 100\] m"),
        (lambda: Payload.sphere("big"), "radius must be a length"),
        (lambda: Payload.rigid(1.0, (0, 0, 0), np.diag([1.0, 0.1, 0.1])), "triangle"),
        (lambda: Payload.rigid(0.0, (0, 0, 0), np.eye(3)), "needs a mass > 0 kg"),
        (lambda: Payload.point((0, np.nan, 0)), "centre of mass must be 3 finite numbers"),
    ],
)
def test_unphysical_payloads_are_named(make, message):
    with pytest.raises(InvalidShape, match=message):
        make()


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_the_ten_parameter_regressor_in_the_payload_frame(name, rng):
    """τ = κ + Y_P π for the payload's ten parameters π in its own frame."""
    shape = SHAPES[name]
    ur5 = Arm.from_example_robot_data("ur5", payload=shape)
    pi = shape.inertia(2.5).toDynamicParameters()
    for _ in range(5):
        q, v, a = rng.uniform(-2, 2, (3, 6))
        got = ur5.nominal_torque(q, v, a) + ur5.payload_parameter_regressor(q, v, a) @ pi
        want = ur5.inverse_dynamics(q, v, a, 2.5)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * max(1, np.abs(want).max()))


def test_a_primitive_from_its_density():
    assert Payload.box(0.1, 0.2, 0.3).mass_of(1000.0) == pytest.approx(6.0)
    assert Payload.sphere(0.1).mass_of(7850.0) == pytest.approx(7850 * 4 / 3 * np.pi * 1e-3)
    with pytest.raises(InvalidShape, match="has no volume"):
        Payload.point().mass_of(1000.0)


def test_from_a_urdf_link():
    shape = Payload.from_urdf_link(bundled_urdf_path(), "link2")
    np.testing.assert_allclose(shape.com, [0.125, 0.0, 0.0])
    np.testing.assert_allclose(shape.gyration[1, 1], 0.205625 / 15.0)


@pytest.mark.slow
def test_the_cli_takes_a_shape_in_every_method(capsys):
    shape = ["--payload-shape", "box:0.1x0.1x0.2", "--payload-com", "0.05,0,0.1"]
    answers = {}
    for method in ("bisection", "trajectory", "path", "optimal"):
        assert main([*shape, "--method", method, "--json", "--resolution", "0.5"]) == 0
        import json

        data = json.loads(capsys.readouterr().out)
        assert data["arm"]["payload"].startswith("box 0.1 x 0.1 x 0.2 m")
        answers[method] = data["result"]["capacity"]
    assert answers["trajectory"] <= answers["path"] <= answers["optimal"] * 1.002
    assert main(["--payload-shape", "cube:1"]) == 2
    assert "payload shape must be box:AxBxC" in capsys.readouterr().err


def test_the_parameter_map_moves_a_body_as_pinocchio_does(rng):
    """robot.arm._parameter_map(placement) @ π = placement.act(body) in parameters, for
    random placements and bodies (the map is taken from ten fixed bodies)."""
    from robot.arm import _parameter_map

    for _ in range(20):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        a = rng.normal(size=(3, 3))
        body = pin.Inertia(rng.uniform(0.1, 10), rng.normal(size=3), a @ a.T + 0.1 * np.eye(3))
        want = placement.act(body).toDynamicParameters()
        got = _parameter_map(placement) @ body.toDynamicParameters()
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.abs(want).max())
