"""Benchmark: cells per second of workspace maps on 1 and 2 workers, against a plain loop
over the same cells, medians over repeats in one run.

    python benchmarks/maps.py [--repeats 3] [--paper-grid 15x15] [--ur5-grid 6x6]

For each arm: the plain loop (``workers=0``: this process); the embedded pool of processes
forked from this one (the default on Linux, :mod:`payload.maps.local`) and Dask's embedded
``LocalCluster`` (the default elsewhere, and before the pool), each with 1 and with 2
workers (the call's whole wall time: the workers' start and stop included, as a user of
``max-payload map`` sees it); and a Dask cluster already running (``scheduler=`` its
address: the steady state of a long map, each worker building its arm once per map). The
overhead is a 1-worker time over the plain loop's; the speed-up a 1-worker time over the
2-worker time of the same kind.
"""

from __future__ import annotations

import argparse
import logging
import os

from timing import timed

from payload.maps import define_workspace, local, run_map

UR5_START = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]


def cluster(workers: int):
    """A cluster of one's own, with the embedded cluster's settings (no profiler)."""
    import dask
    from distributed import LocalCluster

    from payload.maps.execute import EMBEDDED_CONFIG

    with dask.config.set(EMBEDDED_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.ERROR)  # fmt: skip


def cluster_start_stop() -> None:
    from distributed import Client

    with cluster(2) as running, Client(running) as client:
        client.wait_for_workers(2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--paper-grid", default="15x15")
    parser.add_argument("--ur5-grid", default="6x6")
    args = parser.parse_args()
    cases = [
        ("paper's arm, Fig. 5 start, T 1.2 s", define_workspace(grid=args.paper_grid)),
        (
            "UR5, g 9.81, T 3 s, orientation kept",
            define_workspace(
                robot="ur5",
                q0=UR5_START,
                qf=UR5_START,
                duration=3.0,
                grid=args.ur5_grid,
                extent=[[-0.2, 0.5], [0.0, 0.7]],
            ),
        ),
    ]
    # first the rows without Dask: once a LocalCluster has run, distributed's event-loop
    # thread stays in this process and takes the GIL from a plain loop (1.4x slower here)
    plain_rows = {}
    for label, definition in cases:
        run_map(definition, workers=0)  # warm up: imports, example-robot-data's files
        plain, result = timed(lambda d=definition: run_map(d, workers=0), args.repeats)
        one, _ = timed(lambda d=definition: run_map(d, workers=1, progress=False), args.repeats)
        two, _ = timed(lambda d=definition: run_map(d, workers=2, progress=False), args.repeats)
        plain_rows[label] = (plain, one, two, result)
    start_stop, _ = timed(cluster_start_stop, args.repeats)
    print(f"machine: {os.cpu_count()} cores; closed-loop bisection cells; medians of "
          f"{args.repeats} runs; the embedded times include the workers' start and stop "
          f"(a LocalCluster's: {start_stop:.2f} s with 2 workers)")  # fmt: skip
    print(f"{'map':38s} {'cells':>5s} {'backend':>24s} {'time [s]':>9s} {'cells/s':>8s} "
          f"{'vs plain':>9s} {'vs 1 worker':>12s}")  # fmt: skip
    for label, definition in cases:
        plain, one, two, result = plain_rows[label]
        forks = local.available
        local.available = lambda: False  # Dask's LocalCluster, as where processes cannot fork
        try:
            dask_one, _ = timed(lambda d=definition: run_map(d, workers=1, progress=False),
                                args.repeats)  # fmt: skip
            dask_two, _ = timed(lambda d=definition: run_map(d, workers=2, progress=False),
                                args.repeats)  # fmt: skip
        finally:
            local.available = forks
        running = {}
        for workers in (1, 2):
            with cluster(workers) as up:
                address = up.scheduler_address
                running[workers], _ = timed(
                    lambda d=definition, a=address: run_map(d, scheduler=a, progress=False),
                    args.repeats,
                )
        n = definition.size
        rows = [
            ("plain loop", plain, one),
            ("forked pool, 1 worker", one, one),
            ("forked pool, 2 workers", two, one),
            ("LocalCluster, 1 worker", dask_one, dask_one),
            ("LocalCluster, 2 workers", dask_two, dask_one),
            ("running, 1 worker", running[1], running[1]),
            ("running, 2 workers", running[2], running[1]),
        ]
        for backend, t, base in rows:
            print(f"{label:38s} {n:5d} {backend:>24s} {t:9.2f} {n / t:8.1f} "
                  f"{t / plain:9.2f} {base / t:12.2f}")  # fmt: skip
        counts = ", ".join(f"{k}: {v}" for k, v in sorted(result.counts.items()))
        print(f"{'':38s} cells: {counts}")


if __name__ == "__main__":
    main()
