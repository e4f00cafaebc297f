"""The same commands timed in this checkout and in another one, in turn, in one run: the
redesign's check that nothing got slower (medians of whole processes, and their ratio).

    python benchmarks/trees.py --baseline ../old-checkout [--repeats 5]

The baseline is a checkout of another commit whose compiled module sits in its
``adaptive/`` folder (copy it from that commit's install). Both trees are imported the same
way, from their folders ahead of the installed package (an editable install's finder set
aside; this checkout's compiled module is the installed one). Each command runs as
``python -c <runner> -m payload ARGS`` for both trees, alternately, after one warm-up each;
printed: the median wall time of each and the median of the pairwise ratios (this / baseline).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

UR5 = ["--robot", "ur5", "--q0=0,-1.57,1.57,0,0,0", "--qf=0.5,-1.2,1.2,0,0,0", "--duration", "2"]
COMMANDS = {
    "fig5 bisection (start-up and 18 compiled runs)": [],
    "fig5 bisection, the Python loop": ["--engine", "python"],
    "fig5 optimal (IPOPT, refined)": ["--method", "optimal"],
    "ur5 bisection, compiled loop": UR5,
    "ur5 dcal bisection, compiled loop": [*UR5, "--law", "dcal"],
    "ur5 slotine-li bisection, compiled loop": [*UR5, "--law", "slotine-li"],
    "ur5 path (toppra)": [*UR5, "--method", "path"],
    "workspace map 8x8, in process": ["map", "workspace", "--grid", "8x8", "--workers", "0"],
    "--list (start-up only)": ["--list"],
}

RUNNER = """
import runpy, sys
tree = sys.argv.pop(1)
if tree:
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__.lower()]
    sys.path.insert(0, tree)
sys.argv = ["payload"] + sys.argv[2:]
runpy.run_module("payload", run_name="__main__", alter_sys=True)
"""


def timed(tree: str, args: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", RUNNER, tree, "-m", *args],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, cwd="/tmp",
    )  # fmt: skip
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True)
    parser.add_argument("--repeats", type=int, default=5)
    options = parser.parse_args()
    baseline = str(options.baseline.resolve())
    here = str(Path(__file__).resolve().parents[1])
    print(f"{'command':50s} {'this [s]':>9s} {'baseline [s]':>12s} {'ratio':>6s}")
    for name, args in COMMANDS.items():
        timed(here, args), timed(baseline, args)  # warm-up: the file cache, the compiled module
        pairs = [(timed(here, args), timed(baseline, args)) for _ in range(options.repeats)]
        this = statistics.median(a for a, _ in pairs)
        base = statistics.median(b for _, b in pairs)
        ratio = statistics.median(a / b for a, b in pairs)
        print(f"{name:50s} {this:9.3f} {base:12.3f} {ratio:6.2f}")


if __name__ == "__main__":
    main()
