"""Benchmark: the optimal program's cost against its knots, one mesh each (no refinement),
on a UR5 task and on Fig. 5, medians over repeats in one run; the ratios against 40 knots.

    python benchmarks/optimal_knots.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from payload import Task, get_scenario
from payload.methods.optimal import solve_mesh
from robot import Arm

UR5 = ([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [2.0, -0.6, 0.6, -1.2, -0.8, 1.0], 1.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    fig5 = get_scenario("fig5")
    cases = {
        "UR5": (Arm.from_example_robot_data("ur5"), Task(*UR5)),
        "Fig. 5": (fig5.arm(), fig5.task()),
    }
    print(f"one mesh per row, IPOPT; median of {args.repeats} runs; ratio against 40 knots")
    print(f"{'task':8s} {'knots':>5s} {'time [s]':>9s} {'ratio':>6s} {'iterations':>10s} "
          f"{'capacity [kg]':>14s} status")  # fmt: skip
    for name, (arm, task) in cases.items():
        base = None
        for knots in (40, 80, 160):
            times, result = [], None
            for _ in range(args.repeats):
                start = time.perf_counter()
                result = solve_mesh(arm, task, knots)
                times.append(time.perf_counter() - start)
            t = statistics.median(times)
            base = base or t
            cap = "-" if result.capacity is None else f"{result.capacity:.4f}"
            print(f"{name:8s} {knots:5d} {t:9.2f} {t / base:6.2f} {result.iterations:10d} "
                  f"{cap:>14s} {result.status.value}")  # fmt: skip


if __name__ == "__main__":
    main()
