"""Benchmark: the simulations of the paper's bisection workspace maps, the search as it is
against the search that halved its bracket without guesses (before Speed II), in one run.

The count is the map's own (its cells' ``evaluations``): deterministic, so one run of each
is the figure. "Halving" is the same code with the verdicts' excess hidden from the search
(each step then halves the bracket, the plain bisection) and no neighbour's guess.

    python benchmarks/map_simulations.py [--grids 12x12 16x16 32x32]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import payload.maps.cells as cells
import payload.methods.search as searching
from payload.maps import define_workspace, run_map


def halving_map(definition):
    """The map with the search as it was: halving steps, no guesses."""
    signed, guess = searching._signed, cells._Neighbours.guess
    searching._signed = lambda verdict: -1.0 if verdict.feasible else 1.0
    cells._Neighbours.guess = lambda self, cell: None
    try:
        return run_map(definition, workers=0, progress=False).frame
    finally:
        searching._signed, cells._Neighbours.guess = signed, guess


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grids", nargs="+", default=["12x12", "16x16", "32x32"])
    args = parser.parse_args()
    print("the paper's arm, Fig. 5's start and 1.2 s, closed-loop bisection to 0.01 kg")
    print(f"{'grid':>6s} {'answers':>8s} {'halving':>8s} {'now':>6s} {'ratio':>6s} "
          f"{'largest change [kg]':>20s} {'same statuses':>14s} "
          f"{'time now/before':>16s}")  # fmt: skip
    for grid in args.grids:
        definition = define_workspace("bisection", grid=grid)
        start = time.perf_counter()
        now = run_map(definition, workers=0, progress=False).frame
        t_now = time.perf_counter() - start
        start = time.perf_counter()
        before = halving_map(definition)
        t_before = time.perf_counter() - start
        found = now["status"] == "found"
        change = np.abs(now["capacity"][found] - before["capacity"][found]).max()
        n_now, n_before = now["evaluations"].sum(), before["evaluations"].sum()
        same = bool((now["status"] == before["status"]).all())
        print(f"{grid:>6s} {int(found.sum()):8d} {int(n_before):8d} {int(n_now):6d} "
              f"{n_now / n_before:6.3f} {change:20.4f} {same!s:>14s} "
              f"{t_now / t_before:16.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
