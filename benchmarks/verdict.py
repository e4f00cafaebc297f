"""Benchmark: what a closed-loop verdict costs beside its compiled run, on Fig. 5 (the paper's
arm) or UR5: the compiled run alone (``_native.simulate`` with its settings made once), a
prepared run (``adaptive.simulate.Prepared.run``: the result made in Python) and the whole
verdict (``payload.methods.verdict.Judge``: the holding check, the payload frame's positions
after T, the limits), each the best of ``--repeats`` blocks of ``--calls`` calls.

    python benchmarks/verdict.py [--arm fig5|ur5] [--repeats 15] [--calls 100] [--tree DIR]

``--tree DIR``: import the toolkit from another checkout (its compiled module in its
``adaptive/`` folder, as ``benchmarks/trees.py`` takes it), to pair two commits by running
this script for each in turn (pinned to one core: ``taskset -c 1``).
"""

from __future__ import annotations

import argparse
import sys
import time


def best(fn, calls: int, repeats: int) -> float:
    """Microseconds a call: the best of ``repeats`` blocks of ``calls`` calls, after one."""
    fn()
    out = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        out = min(out, (time.perf_counter() - t0) / calls)
    return out * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm", choices=("fig5", "ur5"), default="fig5")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--calls", type=int, default=100)
    parser.add_argument("--tree", default=None)
    args = parser.parse_args()
    if args.tree:
        sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__]
        sys.path.insert(0, args.tree)
    from adaptive import native
    from payload.config.setup import build, from_options
    from payload.methods.verdict import Judge

    if args.arm == "fig5":
        setup, payload = build("fig5"), 5.0
    else:
        setup = from_options(robot="ur5", q0=[0.0, -1.57, 1.57, 0.0, 0.0, 0.0],
                             qf=[0.5, -1.2, 1.2, 0.0, 0.0, 0.0], duration=2.0)  # fmt: skip
        payload = 5.0
    problem = setup.problem
    judge = Judge(problem.arm, problem.law(20.0), problem.task, True, motor=problem.motors,
                  reference=problem.reference)  # fmt: skip
    loop = judge.prepared.loop
    form = loop.law.form()  # the compiled call's arguments made once (as in any commit)
    arguments = (
        native.native_arm(loop.arm), native._inertia_row(loop.arm.payload_body_inertia(payload)),
        native._law(form), native._reference(form.reference), native._motor(loop.motor),
        native._integrator(loop.integrator), native._sampling(loop), loop.x0, loop.duration,
        loop.dt,
    )  # fmt: skip
    compiled = best(lambda: native._native.simulate(*arguments), args.calls, args.repeats)
    prepared = best(lambda: judge.prepared.run(payload), args.calls, args.repeats)
    verdict = best(lambda: judge(payload), args.calls, args.repeats)
    import payload as package

    print(f"{args.arm}, {package.__file__}: the compiled call {compiled:.0f} us, a prepared run "
          f"{prepared:.0f} us, the verdict {verdict:.0f} us (Python's share "
          f"{verdict - compiled:.0f} us)")  # fmt: skip


if __name__ == "__main__":
    main()
