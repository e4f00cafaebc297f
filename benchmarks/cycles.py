"""Benchmark: a 6-segment UR5 pick-and-place cycle's capacity by the trajectory and the path
method, and its cycle-time map of 21 payloads by every method but optimal, medians over
repeats in one run.

    python benchmarks/cycles.py [--repeats 7] [--map-repeats 3] [--workers 2]

The cycle (``docs/examples/pick_place.toml``: three joint and three linear segments, 1 ms
samples on the lines) is read once (its linear segments' IK: timed apart); each capacity is
then a call of ``cycle_capacity`` (ideal drives, the joint limits checked), against one joint move's
trajectory capacity in the same run (the baseline). The map is ``max-payload map
cycle-time --payloads 0:20:1`` by trajectory, path and the closed loop (bisection) as a
user runs it (``cycle_time_map``: the workers' start and stop included).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from timing import timed

from payload.cycles.cycle import read_cycle
from payload.maps.kinds import cycle_time_map
from payload.methods.cycle_capacity import cycle_capacity
from payload.methods.trajectory import quintic_capacity
from payload.problem.task import Task
from robot import Arm

CYCLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "pick_place.toml"
"""The cycle (docs/examples/pick_place.toml)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--map-repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    arm = Arm.from_example_robot_data("ur5")
    read, cycle = timed(lambda: read_cycle(CYCLE, arm), args.repeats)
    move = Task([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [0.6, -1.0, 1.2, -1.8, -1.57, 0.0], 1.2)
    base, _ = timed(lambda: quintic_capacity(arm, move), args.repeats)
    print(f"UR5 pick-and-place, {len(cycle.segments)} segments ({cycle.period:g} s), "
          f"medians of {args.repeats}")  # fmt: skip
    print(f"  read (the lines' IK)        {read:8.3f} s")
    print(f"  one joint move, trajectory  {base:8.3f} s   1.00x")
    for method in ("trajectory", "path"):
        t, found = timed(lambda m=method: cycle_capacity(arm, cycle, m), args.repeats)
        print(f"  cycle capacity, {method:11s} {t:8.3f} s {t / base:6.1f}x  "
              f"({found.capacity:.2f} kg, {found.status})")  # fmt: skip
    methods = ("trajectory", "path", "bisection")
    t, result = timed(lambda: cycle_time_map(methods, robot="ur5", cycle=str(CYCLE),
                                             payloads="0:20:1", workers=args.workers,
                                             progress=False), args.map_repeats)  # fmt: skip
    frame = result.frame
    found = int((frame["status"] == "found").sum())
    print(
        f"  cycle-time map, 21 payloads x {len(methods)} methods, {args.workers} workers: "
        f"{t:.1f} s (median of {args.map_repeats}; {found} of {len(frame)} cells found)"
    )


if __name__ == "__main__":
    main()
