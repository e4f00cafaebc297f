"""Benchmark: the kernels stop 50 compiled, each against its Python form in the same run
(medians, and the median of the paired ratios): the trajectory method's torques
(``adaptive.native.torque_parts`` against ``Arm.torque_parts``, the whole UR5 quintic's
trajectory capacity) and the IK's iteration (``adaptive.native.ik_attempt`` against
``robot.ik``'s own, on goals a UR5 reaches and on goals it cannot reach with the start's
orientation).

    python benchmarks/kernels.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import statistics
import time
from contextlib import contextmanager

import numpy as np
import pinocchio as pin

from adaptive import native
from payload.config.setup import from_options
from payload.methods.registry import run
from robot.ik import inverse_kinematics

UR5_GOAL = [0.5, -1.2, 1.2, 0.3, 0.2, 0.1]


@contextmanager
def python_torques():
    """native.torque_parts replaced by the arm's own (two RNEA passes in Python)."""
    compiled = native.torque_parts
    native.torque_parts = lambda arm, q, v, a: arm.torque_parts(q, v, a)
    try:
        yield
    finally:
        native.torque_parts = compiled


def paired(first, second, repeats: int) -> tuple[float, float, float]:
    a, b = [], []
    for _ in range(repeats):
        for out, call in ((a, first), (b, second)):
            start = time.perf_counter()
            call()
            out.append(time.perf_counter() - start)
    ratio = statistics.median(x / y for x, y in zip(a, b, strict=True))
    return statistics.median(a), statistics.median(b), ratio


def trajectory(repeats: int) -> None:
    s = from_options(robot="ur5", qf=UR5_GOAL)
    got = {}

    def compiled():
        got["c"] = run(s, "trajectory").capacity

    def python():
        with python_torques():
            got["p"] = run(s, "trajectory").capacity

    compiled(), python()  # warm-up
    c, p, ratio = paired(compiled, python, repeats)
    print(f"UR5 quintic, trajectory capacity: compiled torques {c * 1e3:.2f} ms, Python "
          f"{p * 1e3:.2f} ms: {ratio:.2f}x; capacities {got['c']!r} / {got['p']!r}")  # fmt: skip


def ik(repeats: int) -> None:
    s = from_options(robot="ur5")
    arm = s.arm
    data = arm.model.createData()
    q0 = np.asarray(s.task.q0)
    pin.framesForwardKinematics(arm.model, data, q0)
    rotation = data.oMf[arm.payload_frame_id].rotation.copy()
    rng = np.random.default_rng(2)
    reached, missed = [], []
    while len(reached) < 10 or len(missed) < 10:
        target = rng.uniform(-0.9, 0.9, 3)
        found = inverse_kinematics(arm, target, q0, rotation, restarts=0)
        (reached if found.success else missed).append(target)
    attempt = native.ik_attempt(arm)
    for name, goals in (("reached", reached[:10]), ("not reached", missed[:10])):

        def compiled(goals=goals):
            for g in goals:
                inverse_kinematics(arm, g, q0, rotation, attempt=attempt)

        def python(goals=goals):
            for g in goals:
                inverse_kinematics(arm, g, q0, rotation)

        c, p, ratio = paired(compiled, python, repeats)
        print(f"UR5 IK with the start's orientation, 10 goals {name}: compiled "
              f"{c / 10 * 1e3:.2f} ms a goal, Python {p / 10 * 1e3:.2f} ms: "
              f"{ratio:.2f}x")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    trajectory(args.repeats)
    ik(max(3, args.repeats // 3))


if __name__ == "__main__":
    main()
