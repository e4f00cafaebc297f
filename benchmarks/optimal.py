"""Benchmark: the optimal-control capacity by SLSQP and by IPOPT (CasADi, sparse Jacobian,
limited-memory Hessian), on the bundled scenarios, a UR5 and a Panda task, and the paper's
arm's hardest workspace goals, medians over repeats in one run.

    python benchmarks/optimal.py [--knots 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from payload import Task, get_scenario, load_scenarios, optimal_capacity
from robot import Arm

UR5 = ("ur5", [0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [2.0, -0.6, 0.6, -1.2, -0.8, 1.0], 1.5)
PANDA = (
    "panda", [0, -0.5, 0, -2.0, 0, 1.6, 0.8], [1.5, 0.5, 0.8, -1.0, 1.0, 2.5, -0.5], 1.5,
)  # fmt: skip
HARD = [[3.33239773, 0.46092267], [-2.5357686, 0.20796793]]
"""Goals from Fig. 5's start where SLSQP does not converge at 20 knots (workspace map)."""


def _cell(res) -> str:
    """The capacity, or the status when there is none (a failed solve is no number)."""
    return f"{res.capacity:.6f}" if res.capacity is not None else res.status.label


def cases():
    for name in sorted(load_scenarios()):
        sc = get_scenario(name)
        yield name, sc.arm(), sc.task()
    for name, q0, qf, duration in (UR5, PANDA):
        arm = Arm.from_example_robot_data(name)
        for T in (duration, 3.5):  # the Speed issue's 3-4 s tasks too
            yield f"{name} {T:g} s", arm, Task(q0, qf, T)
    fig5 = get_scenario("fig5")
    for k, qf in enumerate(HARD):
        yield f"fig5 hard {k}", fig5.arm(), Task(fig5.q0, qf, fig5.duration)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--knots", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    import casadi  # noqa: F401  (imported before timing)

    print(f"optimal-control capacity, {args.knots} knots, median of {args.repeats} runs "
          "(solve and open-loop check)")  # fmt: skip
    head = f"{'task':14s} {'solver':6s} {'capacity [kg]':>15s} {'iterations':>10s} "
    print(
        head + f"{'violation [N m]':>15s} {'residual [m]':>12s} {'time [s]':>9s} {'vs slsqp':>9s}"
    )
    for label, arm, task in cases():
        base = None
        for solver in ("slsqp", "ipopt"):
            times, res = [], None
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                res = optimal_capacity(arm, task, knots=args.knots, solver=solver, progress=False)
                times.append(time.perf_counter() - t0)
            t = statistics.median(times)
            base = base or t
            residual = "-" if res.residual is None else f"{res.residual:.1e}"
            line = f"{label:14s} {solver:6s} {_cell(res):>15s} {res.iterations:10d} "
            print(line + f"{res.max_violation:15.1e} {residual:>12s} {t:9.2f} {t / base:9.2f}")


if __name__ == "__main__":
    main()
