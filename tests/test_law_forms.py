"""Every form of a law agrees with its plain evaluation: the affine form (c, K), the batch
form, the plant's fused right-hand side, its switching functions and its reported demand."""

import numpy as np
import pinocchio as pin
import pytest

from adaptive import AdaptivePD, Estimating, PDGravity, Plant, as_reference, quintic
from adaptive.integrators import LinearSwitch
from robot import Arm, MotorLimits

Q0, QF = np.array([0.54245, 1.88862]), np.array([1.327848, 1.88862])


def laws():
    kp, kv = [500.0, 180.0], [100.0, 23.0]
    return {
        "pd": PDGravity(kp, kv, payload_guess=1.2),
        "adaptive": AdaptivePD(kp, kv, 20.0, 2.0, theta0=0.5),
        "adaptive eq35": AdaptivePD(kp, kv, 20.0, 2.0, update="eq35"),
        "adaptive projected": AdaptivePD(kp, kv, 20.0, 2.0, theta0=1.0, bounds=(1.0, 3.0)),
        "adaptive moments": AdaptivePD(
            kp, kv, 20.0, 2.0, theta0=[0.5, 0.01, 0.0, 0.02], estimate="moments"
        ),
    }


MOTORS = {
    "constant": MotorLimits.constant([60.0, 25.0]),
    "line": MotorLimits.speed_torque([60.0, 25.0], [5.0, 2.0], drive="line"),
    "current limited": MotorLimits.speed_torque([60.0, 25.0], [5.0, 2.0]),
}


def plain_rhs(arm, payload, law, motor, t, x):
    """x' from the law's plain torque and rate, numpy's clip and the plant's own ABA."""
    n = arm.nv
    q, v, z = x[:n], x[n : 2 * n], x[2 * n :]
    u = law.torque(t, q, v, z)
    lo, hi = motor.bounds(v)
    model = arm.model_with_payload(payload)
    acc = pin.aba(model, model.createData(), q, v, np.clip(u, lo, hi))
    return np.concatenate((v, acc, np.asarray(law.rate(t, x), dtype=float)))


@pytest.mark.parametrize("reference", ["set point", "quintic"])
@pytest.mark.parametrize("motor_name", sorted(MOTORS))
@pytest.mark.parametrize("law_name", sorted(laws()))
def test_every_form_agrees_with_the_plain_evaluation(law_name, motor_name, reference, rng):
    arm = Arm.paper(gravity=9.81)
    ref = as_reference(QF, 2) if reference == "set point" else quintic(Q0, QF, 1.0)
    law = laws()[law_name].bind(arm, ref)
    motor = MOTORS[motor_name]
    plant = Plant(arm, 2.0, motor)
    rhs, switch = plant.closed_loop(law), plant.switch(law)
    nz = law.z0.shape[0]
    states = [
        np.concatenate((rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2), rng.uniform(0, 4, nz)))
        for _ in range(20)
    ]
    times = rng.uniform(0, 1.5, 20)
    for t, x in zip(times, states, strict=True):
        q, v, z = x[:2], x[2:4], x[4:]
        u = law.torque(t, q, v, z)
        affine = law.affine()
        if affine is not None:
            c, K = affine
            np.testing.assert_allclose(c + K @ x, u, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(
            rhs(t, x), plain_rhs(arm, 2.0, law, motor, t, x), rtol=1e-12, atol=1e-9
        )
        # the switching functions: each line of each bound against the demand (and q̇ for
        # the current-limited drive, where the active line changes)
        k1, k2 = motor.stall, motor.slope
        expected = [k1 - k2 * v - u, u + k1 + k2 * v]
        if motor.drive == "current_limited" and not motor.is_constant:
            expected += [k1 - u, u + k1, v[k2 > 0]]
        np.testing.assert_allclose(switch(t, x), np.concatenate(expected), rtol=1e-12, atol=1e-9)
        assert isinstance(switch, LinearSwitch) == (affine is not None)
    T = np.asarray(times)
    X = np.array(states)
    batch = law.torque_batch(T, X[:, :2], X[:, 2:4], X[:, 4:])
    one_by_one = np.array([law.torque(t, x[:2], x[2:4], x[4:]) for t, x in zip(T, X, strict=True)])
    np.testing.assert_allclose(batch, one_by_one, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(plant.demand(law, T, X), one_by_one, rtol=1e-12, atol=1e-9)
    assert isinstance(law, Estimating) == law_name.startswith("adaptive")


def test_a_law_without_an_estimate_reports_none(paper_arm):
    from adaptive import simulate

    run = simulate(paper_arm, PDGravity([500.0, 180.0], [100.0, 23.0]), Q0, QF, 0.5)
    assert run.theta_hat is None
    run = simulate(paper_arm, AdaptivePD([500.0, 180.0], [100.0, 23.0], 20, 2), Q0, QF, 0.5)
    assert run.theta_hat.shape == run.t.shape
