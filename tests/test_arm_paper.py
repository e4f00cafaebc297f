"""The bundled arm against the paper's closed-form dynamics, eqs (7)-(18)."""

import numpy as np
import pytest
from conftest import assert_rel

from robot import Arm
from robot import paper_model as pm

N_STATES = 200
PAYLOADS = [0.0, 0.7, 5.5, 20.0]


def states(seed):
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        yield rng.uniform(-np.pi, np.pi, 2), rng.uniform(-4, 4, 2), rng.uniform(-20, 20, 2)


@pytest.fixture(scope="module", params=[0.0, 9.81], ids=["g0", "g9.81"])
def arm_g(request):
    return Arm.paper(gravity=request.param), request.param


def test_paper_parameters_in_the_urdf(paper_arm):
    assert paper_arm.nv == 2
    assert paper_arm.joint_names == ["joint1", "joint2"]
    np.testing.assert_array_equal(paper_arm.effort_limit, [25.0, 9.0])
    assert paper_arm.payload_frame == "payload"
    assert paper_arm.gravity == 0.0  # the paper's simulations
    masses = [paper_arm.model.inertias[j].mass for j in (1, 2)]
    np.testing.assert_array_equal(masses, [29.58, 15.0])


@pytest.mark.parametrize("mp", PAYLOADS)
def test_mass_coriolis_gravity(arm_g, mp):
    arm, g = arm_g
    for q, v, _ in states(1):
        M = arm.mass_matrix(q, mp)
        assert_rel(M, pm.mass_matrix(q, mp))
        assert_rel(M, M.T, rtol=0, scale=1.0)
        assert_rel(
            arm.coriolis(q, v, mp),
            pm.coriolis(q, v, mp),
            scale=np.linalg.norm(pm.mass_matrix(q, mp)) * (v @ v),
        )
        assert_rel(
            arm.gravity_torque(q, mp), pm.gravity(q, mp, g), scale=g * pm.a_params(mp)[3] + 1e-300
        )


@pytest.mark.parametrize("mp", PAYLOADS)
def test_inverse_dynamics_eqs_7_8(arm_g, mp):
    arm, g = arm_g
    for q, v, a in states(2):
        assert_rel(arm.inverse_dynamics(q, v, a, mp), pm.torque(q, v, a, mp, g))


def test_payload_regressor_and_nominal_eqs_16_18(arm_g):
    arm, g = arm_g
    for q, v, a in states(3):
        assert_rel(arm.payload_regressor(q, v, a), pm.payload_regressor(q, v, a, g))
        assert_rel(arm.nominal_torque(q, v, a), pm.nominal(q, v, a, g))
        z = np.zeros(2)
        assert_rel(
            arm.gravity_regressor(q), pm.payload_regressor(q, z, z, g), scale=g * 0.65 + 1e-300
        )
        assert_rel(arm.nominal_gravity(q), pm.nominal(q, z, z, g), scale=g * 15 + 1e-300)


@pytest.mark.parametrize("mp", PAYLOADS)
def test_payload_identity(arm_g, mp):
    arm, _ = arm_g
    for q, v, a in states(4):
        tau = arm.inverse_dynamics(q, v, a, mp)
        assert_rel(arm.nominal_torque(q, v, a) + mp * arm.payload_regressor(q, v, a), tau)


@pytest.mark.parametrize("mp", PAYLOADS)
def test_base_parameters_eqs_13_15(arm_g, mp):
    """tau = Y(q, v, a) [a1..a5] with a1..a5 of eq (9) reproduces Pinocchio's torque."""
    arm, g = arm_g
    theta = pm.a_params(mp)
    for q, v, a in states(5):
        assert_rel(pm.base_regressor(q, v, a, g) @ theta, arm.inverse_dynamics(q, v, a, mp))


def test_gravity_is_eq_12_direction(paper_arm_gravity):
    """Arm stretched along +x: the full weight moment on joint 1; pointing up: none."""
    arm = paper_arm_gravity
    mp = 2.0
    expected = 9.81 * (29.58 * 0.2 + (15 + mp) * 0.4 + 15 * 0.125 + mp * 0.25)
    np.testing.assert_allclose(arm.gravity_torque([0, 0], mp)[0], expected, rtol=1e-12)
    np.testing.assert_allclose(arm.gravity_torque([np.pi / 2, 0], mp), 0.0, atol=1e-12)


def test_forward_and_inverse_dynamics_invert(arm_g, rng):
    arm, _ = arm_g
    for _ in range(50):
        q, v, a = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-10, 10, 2)
        mp = rng.uniform(0, 10)
        tau = arm.inverse_dynamics(q, v, a, mp)
        assert_rel(arm.forward_dynamics(q, v, tau, mp), a)
        M = arm.mass_matrix(q, mp)
        assert np.linalg.eigvalsh(M).min() > 0
        assert_rel(M, M.T, rtol=0, scale=1.0)


def test_payload_not_baked_in(paper_arm):
    q, v, a = np.array([0.3, -0.4]), np.array([1.0, 2.0]), np.array([0.5, -1.0])
    t0 = paper_arm.inverse_dynamics(q, v, a, 0.0)
    t5 = paper_arm.inverse_dynamics(q, v, a, 5.0)
    assert np.linalg.norm(t5 - t0) > 0.1
    np.testing.assert_array_equal(paper_arm.inverse_dynamics(q, v, a, 0.0), t0)
    assert paper_arm.model.inertias[2].mass == 15.0


def test_payload_position_is_the_tip(paper_arm, rng):
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        assert_rel(paper_arm.payload_position(q), pm.tip(q))
    # q measured from the horizontal x axis, positive upward
    np.testing.assert_allclose(paper_arm.payload_position([np.pi / 2, 0]), [0, 0, 0.65], atol=1e-15)
