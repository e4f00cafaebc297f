"""Benchmark: the time and the number of simulations to find a capacity to 0.01 kg,
bisection against Korayem's incremental sweep, medians over repeats in one run.

    python benchmarks/max_payload.py [--scenario fig5] [--repeats 5] [--sweep-repeats 3]
"""

from __future__ import annotations

import argparse

from timing import timed

from payload import get_scenario, max_payload


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="fig5")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sweep-repeats", type=int, default=3)
    parser.add_argument("--resolution", type=float, default=0.01)
    args = parser.parse_args()

    sc = get_scenario(args.scenario)
    arm, law, task = sc.arm(), sc.controller(), sc.task()

    def run(method):
        return lambda: max_payload(
            arm, law, task, upper=sc.upper, resolution=args.resolution, method=method
        )

    run("bisection")()  # warm up
    t_bis, bis = timed(run("bisection"), args.repeats)
    t_sw, sw = timed(run("sweep"), args.sweep_repeats)
    print(f"{sc.title}; resolution {args.resolution} kg, upper {sc.upper} kg")
    print(
        f"{'method':10s} {'capacity [kg]':>14s} {'simulations':>12s} {'time [s]':>9s} "
        f"{'per sim [ms]':>13s} {'ratio':>7s}"
    )
    for name, t, r in (("bisection", t_bis, bis), ("sweep", t_sw, sw)):
        print(
            f"{name:10s} {r.max_payload:14.3f} {r.n_simulations:12d} {t:9.3f} "
            f"{t / r.n_simulations * 1e3:13.2f} {t / t_bis:7.1f}"
        )
    print(
        f"medians of {args.repeats} (bisection) and {args.sweep_repeats} (sweep) runs; "
        f"bisection includes 2 bracket checks and 3 monotonicity checks"
    )


if __name__ == "__main__":
    main()
