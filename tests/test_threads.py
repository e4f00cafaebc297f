"""One Arm shared by threads gives the answers it gives sequentially (issue 20: the optimal
capacity from 4 threads was 69.92 kg against 68.96)."""

from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from payload import Task
from payload.methods.registry import capacity
from robot import Arm


@pytest.fixture(autouse=True)
def switch_often():
    """Threads switch every microsecond (not 5 ms): a race shows in every run."""
    before = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    yield
    sys.setswitchinterval(before)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["trajectory", "path", "optimal", "bisection"])
def test_a_shared_arm_answers_as_sequentially(method):
    arm = Arm.from_example_robot_data("ur5")
    tasks = [
        Task([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [0.4 + 0.2 * k, -0.9, 1.2, -1.5, -1.2, 0.3], 2.0)
        for k in range(4)
    ]
    options = {"upper": 5.0} if method == "bisection" else {}
    alone = [capacity(arm, task, method, **options).capacity for task in tasks]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda task: capacity(arm, task, method, **options), tasks))
    assert [c.capacity for c in together] == alone


def test_dynamics_from_many_threads_with_different_payloads():
    """Batches of RNEA with a payload each, four threads at once, as the optimal program's
    iterations call them: each batch with its own payload throughout."""
    arm = Arm.paper(gravity=9.81)
    rng = np.random.default_rng(7)
    q, v, a = (rng.uniform(-2, 2, (2000, 2)) for _ in range(3))
    masses = [1.0, 5.0, 10.0, 20.0] * 4
    expected = [arm.torques(q, v, a, m) for m in masses]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda m: arm.torques(q, v, a, m), masses))
    for mine, alone in zip(got, expected, strict=True):
        np.testing.assert_array_equal(mine, alone)


def test_an_arm_pickles_to_the_same_dynamics():
    """An Arm crosses a process boundary (pickle) without its per-thread data and computes
    the same torques, to the bit, drives and payload shape included."""
    import pickle

    from payload.config.setup import from_options
    from robot.payloads import Payload

    ur5 = Arm.from_example_robot_data("ur5")
    driven = from_options(robot="ur5", friction_viscous=[0.5], friction_coulomb=[1.0],
                          armature=[0.2]).arm  # fmt: skip
    arms = [ur5, ur5.with_payload(Payload.box(0.1, 0.2, 0.3)), Arm.paper(), driven]
    rng = np.random.default_rng(3)
    for arm in arms:
        again = pickle.loads(pickle.dumps(arm))
        q, v, a = (rng.uniform(-1, 1, (5, arm.nv)) for _ in range(3))
        assert np.array_equal(again.motor_torques(q, v, a, 2.5), arm.motor_torques(q, v, a, 2.5))
        assert again.joint_names == arm.joint_names and again.name == arm.name
