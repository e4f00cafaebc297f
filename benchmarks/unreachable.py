"""Benchmark: unreachable workspace cells cost next to nothing.

A 16x16 workspace map of the paper's arm lying wholly outside its reach (x, z in 2-3 m)
against the default 16x16 map (the base +- the reach, a third of it unreachable), the map's
own compute time (``MapResult.wall_time``: start-up excluded), plain loop, medians over
repeats in one run. Before the reach bound each unreachable cell cost about 54 ms of inverse
kinematics (the first solve and its restarts).

    python benchmarks/unreachable.py [--repeats 5] [--method bisection]
"""

from __future__ import annotations

import argparse
import statistics

from payload.maps import define_workspace, run_map


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--method", default="bisection")
    args = parser.parse_args()
    maps = {
        "default 16x16": define_workspace(args.method, grid="16x16"),
        "wholly outside the reach": define_workspace(
            args.method, grid="16x16", extent=[[2.0, 3.0], [2.0, 3.0]]
        ),
    }
    times = {}
    for name, definition in maps.items():
        run_map(definition, workers=0, progress=False)  # warm up
        runs = [run_map(definition, workers=0, progress=False) for _ in range(args.repeats)]
        times[name] = statistics.median(r.wall_time for r in runs)
        counts = ", ".join(f"{k}: {v}" for k, v in sorted(runs[-1].counts.items()))
        print(f"{name:26s} {times[name]:8.3f} s  ({counts})")
    ratio = times["wholly outside the reach"] / times["default 16x16"]
    print(f"ratio (outside / default, {args.method}, {args.repeats} repeats): {ratio:.3f}")


if __name__ == "__main__":
    main()
