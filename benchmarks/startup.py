"""Benchmark: the command's start-up against a bare ``import numpy, pinocchio``, in one run.

Each command is started as a process in turn with the bare import (A B A B ...), and the
ratio of wall times is taken pair by pair, so that a drift of the machine's speed moves both.
Prints the median and the spread of each ratio, and the medians of the times.

    python benchmarks/startup.py [--runs 21]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time

BARE = [sys.executable, "-c", "import numpy, pinocchio"]


def wall(command: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=21)
    args = parser.parse_args()
    program = shutil.which("max-payload")
    if program is None:
        raise SystemExit("max-payload is not on PATH: pip install . first")
    commands = {
        "max-payload (Fig. 5)": [program],
        "max-payload --help": [program, "--help"],
        "max-payload --version": [program, "--version"],
        "max-payload --list": [program, "--list"],
    }
    print(f"start-up against `{' '.join(BARE[1:])}`, {args.runs} pairs each, wall time")
    for name, command in commands.items():
        wall(command), wall(BARE)  # warm the file cache
        pairs = [(wall(command), wall(BARE)) for _ in range(args.runs)]
        ratios = sorted(a / b for a, b in pairs)
        a, b = (statistics.median(x) for x in zip(*pairs, strict=True))
        print(f"  {name}: {a * 1e3:.0f} ms against {b * 1e3:.0f} ms: "
              f"{statistics.median(ratios):.2f}x (quartiles {ratios[len(ratios) // 4]:.2f}-"
              f"{ratios[3 * len(ratios) // 4]:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
