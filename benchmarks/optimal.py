"""Benchmark: the optimal-control capacity of every bundled scenario, time per scenario.

python benchmarks/optimal.py [--knots 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from payload import get_scenario, load_scenarios, optimal_capacity


def _cell(res) -> str:
    """The capacity, or the status when there is none (a failed solve is no number)."""
    return f"{res.capacity:.3f}" if res.capacity is not None else res.status.label


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--knots", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"optimal-control capacity, {args.knots} knots, median of {args.repeats} runs")
    print(
        f"{'scenario':9s} {'capacity [kg]':>14s} {'iterations':>11s} {'violation [N m]':>16s} "
        f"{'residual [m]':>13s} {'solve [s]':>10s} {'with check [s]':>15s}"
    )
    for name in sorted(load_scenarios()):
        sc = get_scenario(name)
        arm, task = sc.arm(), sc.task()
        solve, total, res = [], [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            optimal_capacity(arm, task, knots=args.knots, check=False)
            solve.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            res = optimal_capacity(arm, task, knots=args.knots)
            total.append(time.perf_counter() - t0)
        print(
            f"{name:9s} {_cell(res):>14s} {res.iterations:11d} {res.max_violation:16.1e} "
            f"{res.residual:13.1e} {statistics.median(solve):10.2f} "
            f"{statistics.median(total):15.2f}"
        )


if __name__ == "__main__":
    main()
