"""Benchmark: identifying a payload from a 20 s log at 500 Hz on a UR5 (6 joints).

The log is simulated here (the load appended to the payload's joint with Pinocchio, the
toolkit's own excitation), with the issue's noise (torques 0.2 % of the effort limits,
positions 1e-5 rad), and identified from positions and torques alone (filtered and
differentiated) and with the log's velocities and accelerations. Prints the median wall time
over repeats and the errors, and the ratio of identify (with the log's velocities and
accelerations) to a plain numpy least squares on the same regressor (the payload's
regressor from Pinocchio, then ``np.linalg.lstsq``), with numpy's BLAS as it comes and on one
thread, interleaved in one run.

    python benchmarks/identify.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from payload.identification import excitation, identify, log_from_arrays
from robot import Arm

MASS, COM = 1.8, np.array([0.02, -0.03, 0.09])
INERTIA = np.array([[0.021, 0.002, -0.001], [0.002, 0.032, 0.003], [-0.001, 0.003, 0.016]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    arm = Arm.from_example_robot_data("ur5")
    start = time.perf_counter()
    motion = excitation(arm, 20.0, payload_guess=2.0)
    took = time.perf_counter() - start
    print(f"excitation (UR5, 20 s): {took:.2f} s, condition number {motion.condition:.3g}")
    t = motion.times(500.0)
    q, v, a = motion.sample(t)
    model = arm.model.copy()
    frame = model.frames[arm.payload_frame_id]
    model.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA), frame.placement)
    data = model.createData()
    tau = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
    rng = np.random.default_rng(0)
    noisy_q = q + rng.normal(scale=1e-5, size=q.shape)
    noisy_tau = tau + rng.normal(size=tau.shape) * 0.002 * arm.effort_limit
    cases = {
        "positions and torques (filtered)": log_from_arrays(arm, t, noisy_q, noisy_tau),
        "with velocities and accelerations": log_from_arrays(arm, t, q, noisy_tau, v, a),
    }
    print(f"log: {t.size} samples at 500 Hz, 6 joints; repeats {args.repeats} (median)")
    from payload.blas import one_thread

    def plain_fit() -> None:
        y = arm.payload_parameter_regressors(q, v, a).reshape(-1, 10)
        b = (noisy_tau - arm.torques(q, v, a)).reshape(-1)
        np.linalg.lstsq(y, b, rcond=None)

    def plain_one_thread() -> None:
        with one_thread():
            plain_fit()

    log = cases["with velocities and accelerations"]
    timed: dict[str, list[float]] = {"identify": [], "plain": [], "plain, one thread": []}
    runs = {"identify": lambda: identify(arm, log), "plain": plain_fit,
            "plain, one thread": plain_one_thread}  # fmt: skip
    for _ in range(args.repeats):
        for name, fn in runs.items():  # interleaved
            start = time.perf_counter()
            fn()
            timed[name].append(time.perf_counter() - start)
    mine = statistics.median(timed["identify"])
    for name in ("plain", "plain, one thread"):
        theirs = statistics.median(timed[name])
        print(f"  identify {mine:.3f} s against a {name} least squares {theirs:.3f} s: "
              f"{mine / theirs:.2f}x")  # fmt: skip
    for name, log in cases.items():
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            found = identify(arm, log)
            times.append(time.perf_counter() - start)
        print(
            f"  {name:34s} {statistics.median(times):.3f} s (spread {min(times):.3f}-"
            f"{max(times):.3f}); mass error {100 * abs(found.mass - MASS) / MASS:.3f} %, COG "
            f"error {1000 * np.abs(found.com - COM).max():.3f} mm, condition "
            f"{found.condition:.3g}"
        )


if __name__ == "__main__":
    main()
