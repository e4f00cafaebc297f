"""Benchmark: refined workspace maps (``--refine``) against the uniform map of the same
grid, in one run: the cells computed, the wall time on 2 workers, and every cell's
agreement (status, capacity) with the uniform map's.

    python benchmarks/refine.py [--workers 2] [--cases paper ur5-plane ur5-box]

paper: the paper's arm, Fig. 5's start, 65x65, the closed loop (bisection); ur5-plane: UR5
from its default start, 65x65 on xz, the trajectory method; ur5-box: UR5, 17x17x17, the
trajectory method. One run each (a map is minutes; its cells are the repeats).
"""

from __future__ import annotations

import argparse
import time

from payload.maps import define_workspace, run_map
from payload.maps.refine import TOLERANCE, refine_map

CASES = {
    "paper": lambda: define_workspace(grid="65x65"),
    "ur5-plane": lambda: define_workspace("trajectory", robot="ur5", grid="65x65"),
    "ur5-box": lambda: define_workspace("trajectory", robot="ur5", grid="17x17x17"),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cases", nargs="*", default=list(CASES))
    parser.add_argument("--tolerance", type=float, default=TOLERANCE)
    args = parser.parse_args()
    for name in args.cases:
        definition = CASES[name]()
        t0 = time.perf_counter()
        uniform = run_map(definition, workers=args.workers, progress=False)
        t1 = time.perf_counter()
        refined = refine_map(definition, tolerance=args.tolerance, workers=args.workers,
                             progress=False)  # fmt: skip
        t2 = time.perf_counter()
        u = uniform.frame.set_index("cell")
        r = refined.frame.set_index("cell")
        same = r["status"] == u["status"]
        numeric = same & u["status"].isin(["found", "at_least"])
        error = (r["capacity"][numeric] - u["capacity"][numeric]).abs()
        computed = int((r["refined"] == "computed").sum())
        searched = u["status"].isin(["found", "at_least", "infeasible_at_zero"])
        searched_refined = int((searched & (r["refined"] == "computed")).sum())
        print(
            f"{name}: {definition.size} cells; uniform {t1 - t0:.1f} s; refined {t2 - t1:.1f} s "
            f"({(t2 - t1) / (t1 - t0):.2f}x), {computed} cells computed "
            f"({computed / definition.size:.2f}x; searched {searched_refined} of "
            f"{int(searched.sum())}); status differs at {int((~same).sum())}, capacity "
            f"within {error.max():.4f} kg (99 %: {error.quantile(0.99):.4f}; "
            f"{int((error > 0.05).sum())} cells off by more than 0.05 kg)",
            flush=True,
        )


if __name__ == "__main__":
    main()
