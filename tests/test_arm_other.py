"""The same API on other URDFs: example-robot-data arms, a one-joint arm, an attached payload."""

from pathlib import Path

import numpy as np
import pytest
from conftest import assert_rel, one_link_urdf

from robot import Arm, bundled_urdf_path


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5", payload_frame="tool0")


@pytest.fixture(scope="module")
def double_pendulum():
    return Arm.from_example_robot_data("double_pendulum", "link2", effort_limit=[30.0, 12.0])


def identity_holds(arm, rng, n=100):
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, arm.nv)
        v = rng.uniform(-3, 3, arm.nv)
        a = rng.uniform(-10, 10, arm.nv)
        mp = rng.uniform(0, 10)
        tau = arm.inverse_dynamics(q, v, a, mp)
        assert_rel(arm.nominal_torque(q, v, a) + mp * arm.payload_regressor(q, v, a), tau)
        assert_rel(arm.forward_dynamics(q, v, tau, mp), a, rtol=1e-9)
        z = np.zeros(arm.nv)
        assert_rel(arm.gravity_regressor(q), arm.payload_regressor(q, z, z))
        assert_rel(
            arm.gravity_torque(q, mp),
            arm.nominal_gravity(q) + mp * arm.gravity_regressor(q),
            scale=np.linalg.norm(arm.gravity_torque(q, 0)) + 1.0,
        )


def test_ur5_tool0(ur5, rng):
    assert ur5.nv == 6
    np.testing.assert_array_equal(ur5.effort_limit, [150, 150, 150, 28, 28, 28])
    identity_holds(ur5, rng)


def test_ur5_gravity_regressor_is_weight_moment(ur5, rng):
    """Φ_g(q) = -J_p(q)^T m g e_z per kg: the virtual work of the payload's weight."""
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        expected = ur5.payload_jacobian(q).T @ np.array([0, 0, 9.81])
        assert_rel(ur5.gravity_regressor(q), expected)


def test_double_pendulum_with_effort_limit(double_pendulum, rng):
    np.testing.assert_array_equal(double_pendulum.effort_limit, [30.0, 12.0])
    identity_holds(double_pendulum, rng)


def test_double_pendulum_urdf_limits_are_zero():
    arm = Arm.from_example_robot_data("double_pendulum", "link2")
    np.testing.assert_array_equal(arm.effort_limit, [0.0, 0.0])


def test_one_joint_arm(tmp_path, rng):
    """nv = 1: Pinocchio returns the regressor as (10,); the API is the same."""
    length, mass, inertia, g = 0.5, 2.0, 0.05, 9.81
    arm = Arm.from_urdf(one_link_urdf(tmp_path, length, mass, inertia), gravity=g)
    assert arm.nv == 1
    J = inertia + mass * (length / 2) ** 2
    for _ in range(50):
        q, v, a = rng.uniform(-3, 3, 1), rng.uniform(-3, 3, 1), rng.uniform(-10, 10, 1)
        mp = rng.uniform(0, 5)
        phi = arm.payload_regressor(q, v, a)
        assert phi.shape == (1,)
        expected_phi = length**2 * a + g * length * np.cos(q)
        assert_rel(phi, expected_phi)
        expected = (J + mp * length**2) * a + g * np.cos(q) * (mass * length / 2 + mp * length)
        assert_rel(arm.inverse_dynamics(q, v, a, mp), expected)
        assert_rel(arm.mass_matrix(q, mp), [[J + mp * length**2]])


def test_attach_payload_link_matches_the_bundled_frame(tmp_path, rng):
    """A payload link attached with yourdfpy at the tip equals the URDF's own payload frame."""
    bundled = Arm.paper(gravity=9.81)
    attached = Arm.from_urdf(
        bundled_urdf_path(), "my_load", gravity=9.81, attach_to="link2", offset=(0.25, 0, 0)
    )
    assert "my_load" in attached.frame_names
    for _ in range(20):
        q, v, a = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-10, 10, 2)
        assert_rel(attached.payload_regressor(q, v, a), bundled.payload_regressor(q, v, a))
        assert_rel(attached.payload_position(q), bundled.payload_position(q))


def test_attach_payload_link_writes_a_file(tmp_path):
    from robot import attach_payload_link

    out = tmp_path / "with_load.urdf"
    attach_payload_link(bundled_urdf_path(), "link1", (0.1, 0, 0.05), name="mid", out_path=out)
    arm = Arm.from_urdf(out, "mid")
    np.testing.assert_allclose(arm.payload_position([0.0, 0.0]), [0.1, 0, 0.05], atol=1e-15)


def test_payload_at_a_mid_link_frame(rng):
    """Any existing frame can carry the payload: link1's origin is the joint-1 axis."""
    arm = Arm.from_urdf(bundled_urdf_path(), "link2", gravity=9.81)
    for _ in range(10):
        q = rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(
            arm.gravity_regressor(q), [9.81 * 0.4 * np.cos(q[0]), 0.0], atol=1e-12
        )


def test_gravity_terms_in_one_call(ur5, rng):
    """(Φ_g, G0) from one regressor evaluation equal the separate calls, and G0 + Φ_g m = G."""
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        phig, g0 = ur5.gravity_terms(q)
        assert_rel(phig, ur5.gravity_regressor(q))
        assert_rel(g0, ur5.nominal_gravity(q))
        assert_rel(g0 + 2.5 * phig, ur5.gravity_torque(q, 2.5))


def test_a_call_never_depends_on_the_previous_calls_payload(paper_arm, rng):
    """Calls with alternating payloads give, to the bit, what a fresh arm gives for each."""
    states = [rng.uniform(-2, 2, (3, 2)) for _ in range(6)]
    payloads = [3.0, 0.0, 7.5, 3.0, 0.0, 7.5]
    for (q, v, a), m in zip(states, payloads, strict=True):
        fresh = Arm.paper()
        np.testing.assert_array_equal(
            paper_arm.inverse_dynamics(q, v, a, m), fresh.inverse_dynamics(q, v, a, m)
        )
        np.testing.assert_array_equal(paper_arm.mass_matrix(q, m), fresh.mass_matrix(q, m))


def test_sample_forms_equal_the_one_sample_calls(rng):
    """Arm.torques, Arm.payload_regressors and Arm.torque_parts (checked once) equal the
    checked calls."""
    ur5 = Arm.from_example_robot_data("ur5")
    q, v, a = rng.uniform(-2, 2, (3, 7, 6))
    np.testing.assert_array_equal(
        ur5.torques(q, v, a, 1.5),
        np.array([ur5.inverse_dynamics(*s, 1.5) for s in zip(q, v, a, strict=True)]),
    )
    np.testing.assert_array_equal(
        ur5.payload_regressors(q, v, a),
        np.array([ur5.payload_regressor(*s) for s in zip(q, v, a, strict=True)]),
    )
    tau0, phi = ur5.torque_parts(q, v, a)  # two RNEA passes: equal to rounding
    np.testing.assert_array_equal(tau0, ur5.torques(q, v, a))
    np.testing.assert_allclose(phi, ur5.payload_regressors(q, v, a), rtol=0, atol=1e-12)
    np.testing.assert_allclose(tau0 + 1.5 * phi, ur5.torques(q, v, a, 1.5), rtol=0, atol=1e-12)
    derivatives = ur5.torque_derivatives(q, v, a, 1.5)
    for k, sample in enumerate(zip(q, v, a, strict=True)):
        for got, want in zip(
            derivatives, ur5.inverse_dynamics_derivatives(*sample, 1.5), strict=True
        ):
            np.testing.assert_array_equal(got[k], want)
    from robot import DimensionError

    with pytest.raises(DimensionError, match=r"shape \(N, 6\)"):
        ur5.torques(q[:, :5], v, a)


@pytest.mark.parametrize("name", ["ur5", "double_pendulum", "panda"])
def test_example_robot_data_paths_are_the_loaders_own(name):
    """The paths taken from a loader's class attributes (without building the robot) are
    the ones its constructor makes."""
    from example_robot_data import robots_loader as rl

    from robot.loaders import _example_robot_data_paths

    built = rl.ROBOTS[name]()
    assert _example_robot_data_paths(name) == (Path(built.df_path), Path(built.model_path))


def test_an_sdf_only_robot_says_so():
    from robot.exceptions import ModelError
    from robot.loaders import _example_robot_data_paths

    with pytest.raises(ModelError, match="'cassie' has no URDF"):
        _example_robot_data_paths("cassie")
