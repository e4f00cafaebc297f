"""The tracking laws on random rest-to-rest tasks: each law's closed-loop capacity with its
default gains as a share of the exact trajectory capacity of the same quintic.

Per arm, ``--tasks`` tasks drawn with a seeded generator: q0 and qf uniform in 10-90 % of each
joint's range (±π for a joint without limits), the duration twice the quintic's shortest
within the velocity limits (1.875 |Δ_i| / q̇max_i), at least 1 s; gravity on, the URDF's
motors and limits, ideal drives (the friction some URDFs carry set aside, as the README's
table does). For each task: the trajectory capacity, then DCAL's and Slotine-Li's closed-loop
capacity (``from_options(..., law=...)``, the default gain rule, resolution 0.01 kg).
Prints, per arm and law, the median and 10th percentile of the share, the tasks under 75 %
with what binds them, and the tasks the loop cannot do at zero payload where the
trajectory method can. ``--json FILE`` writes every row.

    python docs/random_tasks.py [--tasks 20] [--arms ur5 ur10 ...] [--json rows.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from payload.config.setup import from_options
from payload.methods.registry import run
from payload.problem.status import Status
from robot import Arm

ARMS = ("ur5", "ur10", "panda", "xarm7", "z1", "kinova")
LAWS = ("dcal", "slotine-li")
TARGET = 0.75
IDEAL = {"friction_viscous": [0.0], "friction_coulomb": [0.0]}


def draw(arm: Arm, rng: np.random.Generator) -> tuple[list, list, float]:
    """q0, qf in 10-90 % of the ranges and a duration from the velocity limits."""
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    span = upper - lower
    q0, qf = (lower + span * rng.uniform(0.1, 0.9, arm.nv) for _ in range(2))
    vmax = arm.velocity_limits
    fastest = np.where(np.isfinite(vmax), 1.875 * np.abs(qf - q0) / vmax, 0.0).max()
    return q0.tolist(), qf.tolist(), float(max(1.0, 2.0 * fastest))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=20)
    parser.add_argument("--arms", nargs="*", default=list(ARMS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write every row to this file")
    args = parser.parse_args()
    rows = []
    for name in args.arms:
        arm = Arm.from_example_robot_data(name)
        rng = np.random.default_rng(args.seed)
        for k in range(args.tasks):
            q0, qf, duration = draw(arm, rng)
            task = {"robot": name, "q0": q0, "qf": qf, "duration": duration, **IDEAL}
            traj = run(from_options(**task), "trajectory")
            row = {"arm": name, "task": k, "duration": duration, "trajectory": traj.capacity,
                   "trajectory_status": str(traj.status)}  # fmt: skip
            for law in LAWS:
                start = time.perf_counter()
                found = run(
                    from_options(**task, law=law.replace("-", "_"), resolution=0.01), "bisection"
                )
                row[law] = {"capacity": found.capacity, "status": str(found.status),
                            "binding": found.binding.reason[:120],
                            "seconds": time.perf_counter() - start}  # fmt: skip
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    print(report(rows))


def share(row: dict, law: str) -> float | None:
    """The law's capacity over the trajectory's (None where the trajectory has none)."""
    traj, got = row["trajectory"], row[law]
    if traj is None or row["trajectory_status"] != Status.FOUND or traj <= 0:
        return None
    return 0.0 if got["capacity"] is None else got["capacity"] / traj


def report(rows: list[dict]) -> str:
    lines = ["| arm | law | tasks | median | 10th percentile | >= 75 % | infeasible empty |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    notes = []
    for name in dict.fromkeys(r["arm"] for r in rows):
        mine = [r for r in rows if r["arm"] == name]
        for law in LAWS:
            shares = [s for r in mine if (s := share(r, law)) is not None]
            if not shares:
                continue
            empty = sum(1 for r in mine if share(r, law) is not None
                        and r[law]["status"] == Status.INFEASIBLE_AT_ZERO)  # fmt: skip
            met = sum(s >= TARGET for s in shares)
            lines.append(f"| {name} | {law} | {len(shares)} | {100 * np.median(shares):.0f} % | "
                         f"{100 * np.percentile(shares, 10):.0f} % | {met}/{len(shares)} | "
                         f"{empty} |")  # fmt: skip
            for r in mine:
                s = share(r, law)
                if s is not None and s < TARGET:
                    notes.append(f"{name} task {r['task']} {law}: {100 * s:.0f} % "
                                 f"({r[law]['status']}: {r[law]['binding']})")  # fmt: skip
    return "\n".join([*lines, "", *notes])


if __name__ == "__main__":
    main()
