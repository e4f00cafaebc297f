"""``max-payload``: the maximum payload of a point-to-point task (also ``python -m payload``).

Without arguments: the paper's arm on the Fig. 5 scenario, a short table with the paper's
number beside ours. See ``max-payload --help``; the options and their parsing are in
:mod:`payload.cli.args`. Every run prints an answer or says why there is none: a table row
(``>= 60.00`` at the search's bound, ``not converged``, ``out of budget``, ``infeasible``),
with ``--json`` exactly one JSON object with a ``status``, and exits with the code of its
status (:data:`payload.cli.common.EXIT_CODES`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence

import numpy as np

from adaptive.registry import PAPER_LAW

from ..config.scenarios import Scenario, get_scenario, load_scenarios
from ..config.setup import Setup, build
from ..exceptions import PayloadError
from ..methods.registry import METHODS, run
from ..problem.capacity import Binding, Capacity
from ..problem.status import Status
from ..problem.task import ReferenceKind
from ..progress import ProgressLine, Tracker
from .args import build_parser
from .common import EXIT_CODES, run_command, say_warnings, scenario_name, setup_specs
from .cycle_times import cycle_times, loop_times
from .output import ResultSet
from .result_files import prepare_set, save_json, to_json, write_set

ALL_METHODS = {name: entry.column for name, entry in METHODS.items() if entry.column}
"""The columns of ``--all``: the registered methods that have one."""


def _setup(args: argparse.Namespace, scenario: Scenario | None, progress: bool = True) -> Setup:
    """The setup the options ask for (:func:`payload.config.setup.build`), its warnings said; its
    searches draw their progress on stderr when it is a terminal (and ``progress``)."""
    progress = ProgressLine() if progress and not args.json and sys.stderr.isatty() else None
    setup = build(scenario, **setup_specs(args), progress=progress)
    say_warnings(setup.arm.warnings, "max-payload")
    return setup


def main(argv: Sequence[str] | None = None) -> int:
    """``max-payload``; returns its exit code (see ``max-payload --help``)."""
    raw = list(sys.argv[1:] if argv is None else argv)
    return run_command(build_parser(), raw, _main, "max-payload")


def _main(args: argparse.Namespace) -> int:
    explicit = args.method is not None
    if not explicit:
        args.method = "bisection"
    if args.list:
        scenarios = sorted(load_scenarios().items())
        if args.json:
            listed = [{"name": name, "title": sc.title} for name, sc in scenarios]
            print(to_json({"status": "found", "scenarios": listed}))
            return 0
        for name, sc in scenarios:
            print(f"{name:6s} {sc.title}")
        return 0
    if args.describe:
        return _describe(args)
    if args.all:
        return _main_all(args)
    if args.cycle is not None:
        return _main_cycle(args, explicit)
    if args.collision_pairs is not None or args.no_collision_check:
        raise PayloadError("--collision-pairs and --no-collision-check are for a cycle (--cycle)")
    if args.fastest or args.payload is not None:
        return _main_fastest(args)
    if args.method == "all":
        return _main_methods(args)
    if not explicit and scenario_name(args) is None and args.out is None:
        return _main_methods(args, optimal=False)  # a real arm's first answer: every method
    return _main_one(args)


def _main_cycle(args: argparse.Namespace, explicit: bool = False) -> int:
    """``--cycle FILE``: the cycle's capacity, a row per segment (:mod:`payload.cycles.cycle`);
    by default the trajectory method's, the closed loop's along the whole cycle with
    ``--method bisection`` (or ``sweep``) given."""
    from ..cycles.cycle import read_cycle
    from ..methods.cycle_capacity import cycle_capacity

    given = [f for f in ("q0", "qf", "duration", "goal", "start", "trajectory")
             if getattr(args, f, None)]  # fmt: skip
    if given:
        raise PayloadError(f"--cycle gives the motion; --{given[0]} is for a single move")
    if explicit and args.method in ("bisection", "sweep"):
        return _cycle_loop(args)
    method = "trajectory" if args.method == "bisection" else args.method
    name = scenario_name(args)
    setup = _setup(args, None if name is None else get_scenario(name))
    cycle = read_cycle(args.cycle, setup.arm, _collisions(args))
    if args.fastest or args.payload is not None:
        return cycle_times(args, setup, cycle, method)
    out, no_motion = _cycle_out(args, setup)
    found = cycle_capacity(
        setup.arm, cycle, method, motor=setup.motor, limits=setup.task.limits,
        resolution=setup.search.resolution,
    )  # fmt: skip
    code = EXIT_CODES[found.status]
    if _cycle_written(args, (out, no_motion), setup, cycle, found, {}):
        return code
    print(f"{setup.arm.name}: cycle {args.cycle} ({len(cycle.segments)} segments, "
          f"{cycle.period:g} s a cycle); method {method}")  # fmt: skip
    width = max(len(s.name) for s in cycle.segments)
    print(f"{'segment':{width}s}  {'T [s]':>6s} {'carry':5s} {'capacity [kg]':>14s}  binding")
    for seg, c in found.rows:
        value = c.cell() if seg.carry else ("ok empty" if c.status.is_answer else c.cell())
        print(f"{seg.name:{width}s}  {seg.duration:6.3g} {'yes' if seg.carry else 'no':5s} "
              f"{value:>14s}  {c.binding.short() if c.status.is_answer else '-'}")  # fmt: skip
    if found.status.is_answer:
        least = ">= " if found.status == Status.AT_LEAST else ""
        print(f"cycle capacity {least}{found.capacity:.2f} kg ({found.binding.reason})")
    else:
        print(f"max-payload: {found.status.label}: {found.binding.reason}", file=sys.stderr)
    return code


def _collisions(args: argparse.Namespace) -> object:
    """What a cycle's self-collision check uses (:func:`payload.cycles.cycle.cycle_from_data`)."""
    if args.no_collision_check:
        if args.collision_pairs is not None:
            raise PayloadError("--collision-pairs is for the collision check; not with "
                               "--no-collision-check")  # fmt: skip
        return False
    return True if args.collision_pairs is None else args.collision_pairs


def _cycle_loop(args: argparse.Namespace) -> int:
    """``--cycle F --method bisection``: the closed loop along the whole cycle
    (:mod:`payload.methods.cycle_loop`), its law's gains from the setup's rule for the
    segment that binds the cycle's trajectory capacity (the gains given replace the rule's);
    a row per segment at the capacity."""
    from ..config.options import ClosedLoopOptions
    from ..cycles.cycle import read_cycle
    from ..cycles.cycle_problem import CycleProblem
    from ..methods.cycle_loop import binding_segment, cycle_loop_capacity

    name = scenario_name(args)
    scenario = None if name is None else get_scenario(name)
    first = _setup(args, scenario, progress=False)
    cycle = read_cycle(args.cycle, first.arm, _collisions(args))
    if args.fastest or args.payload is not None:
        return loop_times(args, first, cycle, scenario)
    if cycle.fastest:
        raise PayloadError(
            f'segment {cycle.fastest[0].name}\'s duration is "fastest": the closed loop runs '
            'a cycle of given durations (--payload M gives the cycle time, its "fastest" '
            "segments at their shortest)"
        )
    resolution = first.options_for(ClosedLoopOptions).resolution  # type: ignore[attr-defined]
    seg, along = binding_segment(CycleProblem.along(first.problem, cycle), resolution)
    specs = {k: v for k, v in setup_specs(args).items() if k != "arm"}
    specs["task"] = dataclasses.replace(specs["task"], q0=list(seg.q0), qf=list(seg.qf),
                                        duration=seg.duration)  # fmt: skip
    setup = build(scenario, arm=first.arm, progress=first.progress, **specs)
    out, no_motion = _cycle_out(args, setup)
    found = cycle_loop_capacity(
        CycleProblem.along(setup.problem, cycle),
        setup.options_for(ClosedLoopOptions),  # type: ignore[arg-type]
        method=args.method, along=along,
    )  # fmt: skip
    code = EXIT_CODES[found.status]
    more = {"controller": setup.to_dict()["controller"], "gains_for": seg.name}
    if _cycle_written(args, (out, no_motion), setup, cycle, found, more):
        return code
    law = setup.law.replace("_", "-")
    print(f"{setup.arm.name}: cycle {args.cycle} ({len(cycle.segments)} segments, "
          f"{cycle.period:g} s a cycle); the closed loop ({args.method}), law {law} along "
          f"each segment, its gains for segment {seg.name}")  # fmt: skip
    if found.details:
        width = max(len(s.name) for s in cycle.segments)
        print(f"{'segment':{width}s}  {'T [s]':>6s} {'carry':5s} {'estimate [kg]':>14s} "
              f"{'peak torque':>12s}  (at the capacity)")  # fmt: skip
        for d in found.details:
            est = "-" if d["estimate"] is None else f"{d['estimate']:.3f}"
            use = "-" if d["usage"] is None else f"{100 * d['usage']:.0f} %"
            print(f"{d['segment']:{width}s}  {d['duration']:6.3g} "
                  f"{'yes' if d['carry'] else 'no':5s} {est:>14s} {use:>12s}")  # fmt: skip
    if found.status.is_answer:
        print(f"cycle capacity {found.capacity:.2f} kg ({found.binding.reason}; "
              f"{found.search.n_simulations} simulations)")  # fmt: skip
    else:
        print(f"max-payload: {found.status.label}: {found.binding.reason}", file=sys.stderr)
    return code


def _cycle_out(args: argparse.Namespace, setup: Setup):
    """``--out``'s set, checked before any computation, and why it will have no motion.html
    (or None): as a move's (:func:`payload.cli.result_files.prepare_set`)."""
    if args.out is None:
        return None, None
    out, no_motion = prepare_set(args.out, setup.arm, args.meshes_anywhere)
    if no_motion:
        print(f"max-payload: note: no motion.html: {no_motion}", file=sys.stderr)
    return out, no_motion


def _cycle_written(args, where, setup: Setup, cycle, found, more: dict) -> bool:
    """A cycle's answer as ``--json`` gives it (``more`` its extra keys), written as a set
    with ``--out`` (``where``: the set and why it has no recording, :func:`_cycle_out`);
    True when it was printed as JSON (nothing else to print)."""
    out, no_motion = where
    data = {"status": found.status.value, "cycle": str(args.cycle), "period": cycle.period,
            **more, "result": found.to_dict()}  # fmt: skip
    if out is not None:
        _cycle_set(out, data, setup, found, cycle, no_motion is None, args.meshes_anywhere)
    if args.json:
        print(to_json(data))
    return bool(args.json)


def _cycle_set(out: ResultSet, data: dict, setup: Setup, found, cycle, record: bool = False,
               anywhere: bool = False) -> None:  # fmt: skip
    """``--cycle F --out DIR``: result.json and, by the trajectory method or the closed
    loop with an answer, cycle.png (the cycle's motion at its capacity, the segments
    marked) and, with ``record``, that motion as motion.html; one set, in place in one
    step."""
    import matplotlib

    matplotlib.use("Agg")  # a command, not a notebook: no display
    from ..cycles.motion import cycle_motion, loop_motion, plot_cycle
    from ..report.time_plots import save_figure

    answer = found.status.is_answer and math.isfinite(found.capacity)
    drawn = answer and (found.method == "trajectory" or found.motion is not None)
    with out:
        assert out.path is not None
        save_json(data, out.path / "result.json")
        if drawn:
            motion = (cycle_motion(found.rows, found.capacity) if found.motion is None
                      else loop_motion(found.motion, cycle, found.capacity))  # fmt: skip
            title = f"{setup.arm.name}: cycle at {found.capacity:.2f} kg ({found.binding.reason})"
            save_figure(plot_cycle(motion, setup.arm, setup.motor, title[:120]),
                        out.path / "cycle.png")  # fmt: skip
            if record:
                from robot.viewer import record_html

                record_html(setup.arm, motion.t, motion.q, out.path / "motion.html",
                            payload=found.capacity, meshes_anywhere=anywhere)  # fmt: skip
    if not drawn:
        print("max-payload: note: no cycle.png: the cycle's motion is drawn from the trajectory "
              "method's or the closed loop's answer", file=sys.stderr)  # fmt: skip


SIDE_BY_SIDE = ("bisection", "trajectory", "path", "static", "optimal")
"""``--method all``'s rows, in the order of the freedom each method leaves the motion (the
bare ``max-payload --robot X``: all but the optimal, which takes seconds)."""


def _main_methods(args: argparse.Namespace, optimal: bool = True) -> int:
    """Every method on one arm and task, one table: the closed loop with the setup's law
    (and with the paper's law when that is not it), trajectory, path, static and (with
    ``optimal``) optimal, each one's share of the trajectory capacity, and a line on what
    the spread means. ``--method all`` (exit 3 unless every row is an answer) and the bare
    command on an arm other than the paper's (``optimal`` False; its exit code the first
    row's, whose result ``--json`` also gives as ``result``)."""
    if args.out is not None and optimal:
        raise PayloadError("--method all prints a table; --out writes one method's result set")
    name = scenario_name(args)
    setup = _setup(args, None if name is None else get_scenario(name))
    rows = [(setup.law.replace("_", "-"), run(setup, "bisection"))]
    if setup.law != PAPER_LAW:  # the paper's law beside the default one
        rows.append(("adaptive-pd", _paper_law_run(args, name, setup)))
    methods = [m for m in SIDE_BY_SIDE[1:] if optimal or m != "optimal"]
    methods = [m for m in methods if m != "optimal" or setup.task.motion is None]
    rows += [(None, run(setup, m)) for m in methods]  # a given motion: not the optimal's own
    trajectory = next(r for law, r in rows if r.method == "trajectory").capacity

    def share(result: Capacity) -> float | None:
        ok = result.status.is_answer and trajectory is not None and trajectory > 0
        ok = ok and result.capacity is not None and math.isfinite(result.capacity)
        return float(result.capacity / trajectory) if ok else None

    first = rows[0][1]
    every = all(r.status.is_answer for _, r in rows)
    code = (0 if every else 3) if optimal else EXIT_CODES[first.status]
    if args.json:
        table = [{**r.to_dict(), "law": law, "share_of_trajectory": share(r)} for law, r in rows]
        data = {"status": "found" if every else "partial", **setup.to_dict(), "results": table}
        if not optimal:
            data = {**data, "status": first.status.value, "result": _result_data(setup, first)}
        print(to_json(data))
        return code
    print(setup.header())
    print(f"{'method':11s} {'law':12s} {'capacity [kg]':>14s} {'share':>6s} {'time [s]':>9s}  "
          "binding")  # fmt: skip
    for law, r in rows:
        label = "closed loop" if r.method == "bisection" else r.method
        part = share(r)
        cell = "-" if part is None else f"{100 * part:.0f} %"
        binding = r.binding.short() if r.status.is_answer else r.binding.reason
        print(f"{label:11s} {law or '-':12s} {r.cell():>14s} {cell:>6s} {r.wall_time:>9.2f}  "
              f"{binding}")  # fmt: skip
    print(
        "the spread: closed loop against trajectory is the cost of control (the law, its "
        "gains, the estimate learning the payload); trajectory against path the timing (the "
        "quintic's against the time-optimal one); path against optimal the motion's freedom "
        "(the straight path against any); static bounds them all (holding at rest)"
        + ("" if optimal else "; --method all adds the optimal, --method NAME gives one")
    )
    if first.status.is_answer and first.capacity and math.isfinite(first.capacity):
        load = setup.load_at(first.capacity)
        print(f"the load at the closed loop's capacity, KUKA: {load.kuka_line()}")
        print(f"the load at the closed loop's capacity, UR:   {load.ur()}")
    return code


def _paper_law_run(args: argparse.Namespace, name: str | None, setup: Setup) -> Capacity:
    """The closed loop with the paper's law (adaptive-pd, its step) on the same arm (the
    setup's, not loaded again) and task; its error as the row's reason where these options
    do not suit it."""
    import time

    other = argparse.Namespace(**{**vars(args), "law": "adaptive-pd"})
    start = time.perf_counter()
    try:
        specs = {k: v for k, v in setup_specs(other).items() if k != "arm"}
        paper = build(None if name is None else get_scenario(name), arm=setup.arm, **specs)
    except PayloadError as exc:
        return Capacity.infeasible("bisection", f"not run: {exc}", time.perf_counter() - start)
    return run(paper, "bisection")


def _result_data(setup: Setup, result: Capacity) -> dict:
    """A result's ``--json`` entry: its own, the motors' utilisation, the load and the RMS
    torques at the capacity."""
    data = result.to_dict()
    data["utilisation"] = result.utilisation(setup.motor, setup.arm.joint_names)
    data["load"] = _load_at(setup, result)
    data["thermal"] = _thermal_at(setup, result)
    return data


def _main_fastest(args: argparse.Namespace) -> int:
    """``--fastest --payload M``: the shortest duration by each method (module
    :mod:`payload.methods.fastest`)."""
    import time

    from ..config.options import ClosedLoopOptions
    from ..methods.fastest import Outcome, fastest_path, fastest_trajectory, search_duration
    from ..methods.verdict import Judge

    if not args.fastest or args.payload is None:
        raise PayloadError("--fastest and --payload M (kg) go together: the shortest duration "
                           "of the move carrying M kg")  # fmt: skip
    if getattr(args, "trajectory", None) is not None:
        raise PayloadError("--fastest times a move from q0 to qf anew; a trajectory file "
                           "fixes its timing")  # fmt: skip
    if args.method not in ("bisection", "trajectory", "path"):
        raise PayloadError(f"--fastest runs the trajectory, path or closed-loop (bisection) "
                           f"method, not {args.method}")  # fmt: skip
    name = scenario_name(args)
    scenario = None if name is None else get_scenario(name)
    setup = _setup(args, scenario)
    m, task = float(args.payload), setup.task
    rows = []
    if args.method in ("bisection", "trajectory"):
        rows.append(fastest_trajectory(setup.arm, task.q0, task.qf, m, setup.motor, task.limits))
    if args.method in ("bisection", "path"):
        rows.append(fastest_path(setup.arm, task, m, setup.motor))
    if args.method == "bisection":
        specs = setup_specs(args)
        start, calls, below = time.perf_counter(), [0], {}

        def feasible(duration: float) -> bool:
            calls[0] += 1
            task_spec = dataclasses.replace(specs["task"], duration=duration)
            trial = build(scenario, **{**specs, "task": task_spec})
            opts = trial.options_for(ClosedLoopOptions)
            judge = Judge(trial.arm, trial.controller, trial.task, opts.saturate,
                          motor=trial.motor, reference=trial.reference, engine=opts.engine,
                          sampling=trial.sampling)  # fmt: skip
            verdict = judge(m)
            if not verdict.feasible and duration > below.get("t", -1.0):
                below.update(t=duration, why=verdict.reason, kind=verdict.kind)
            return verdict.feasible

        guess = rows[0].duration if rows[0].duration is not None else task.duration
        if rows[0].status == Outcome.INFEASIBLE:
            rows.append(dataclasses.replace(rows[0], method="closed loop", wall_time=0.0))
        else:
            law = setup.law.replace("_", "-")

            def why() -> Binding:
                if not below:
                    return Binding(None, None, "the closed loop's verdict")
                return Binding(None, None, f"just faster ({below['t']:.4g} s): {below['why']}",
                               below["kind"])  # fmt: skip

            rows.append(search_duration(f"closed loop ({law})", m, feasible, guess, start, why,
                                        lambda: calls[0], tolerance=1e-3))  # fmt: skip
    found = all(r.status == Outcome.FOUND for r in rows)
    if args.json:
        data = {"status": "found" if found else "infeasible", **setup.to_dict(),
                "result": {"payload": m, "durations": [r.to_dict() for r in rows]}}  # fmt: skip
        print(to_json(data))
        return 0 if found else 3
    print(setup.header().replace(f" in {task.duration:g} s", "", 1) + f"; carrying {m:g} kg")
    print(f"{'method':24s} {'shortest [s]':>13s} {'time [s]':>9s}  binding")
    for r in rows:
        print(f"{r.method:24s} {r.cell():>13s} {r.wall_time:9.2f}  {r.binding.short()}")
    for r in rows:
        if r.status != Outcome.FOUND:
            print(f"max-payload: {r.method}: {r.status}: {r.binding.reason}", file=sys.stderr)
    return 0 if found else 3


def _describe(args: argparse.Namespace) -> int:
    """``--describe``: the arm, not a capacity."""
    import json

    from ..report.describe import describe, describe_text
    from .common import arm_of

    name = scenario_name(args)
    arm = arm_of(args, None if name is None else get_scenario(name), "max-payload")
    if args.json:
        print(json.dumps(describe(arm)))
    else:
        print("\n".join(describe_text(arm)))
    return 0


def _hint(result: Capacity, setup: Setup) -> str:
    if result.status == Status.INFEASIBLE_AT_ZERO:
        if result.method not in ("bisection", "sweep"):  # no controller in these methods
            return "; try a longer --duration or stronger motors (--effort-limit)"
        if "torque demand" in result.binding.reason:
            return "; lower the gains (--kp --kv)"
        if setup.reference == ReferenceKind.STEP:  # a step, not the time, is the problem
            return (
                "; the paper's law steps to qf: try --law slotine-li or --law dcal (they "
                "track a quintic), or --reference quintic"
            )
        return "; try a longer --duration, other gains (--kp --kv --gamma) or a larger --tolerance"
    if result.status == Status.OUT_OF_BUDGET:
        return "; lower the gains (--kp --kv --gamma) or --motor-slope"
    return ""


def _main_one(args: argparse.Namespace) -> int:
    name = scenario_name(args)
    setup = _setup(args, None if name is None else get_scenario(name))
    anywhere = args.meshes_anywhere
    out, no_motion = prepare_set(args.out, setup.arm, anywhere) if args.out else (None, None)
    if no_motion:
        print(f"max-payload: note: no motion.html: {no_motion}", file=sys.stderr)
    result = run(setup, args.method)
    data = {"status": result.status.value, **setup.to_dict(),
            "result": _result_data(setup, result)}  # fmt: skip
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")  # a command, not a notebook: no display
        record = not no_motion
        written = write_set(out, data, result, setup.arm, setup.motor, record, anywhere)
    if not result.status.is_answer:
        word = "infeasible" if result.status == Status.INFEASIBLE_AT_ZERO else result.cell()
        print(
            f"max-payload: {word}: {result.binding.reason}{_hint(result, setup)}", file=sys.stderr
        )
    elif result.status == Status.AT_LEAST:  # an answer, but not the maximum: say why
        print(f"max-payload: at least {result.capacity:.2f} kg: {result.binding.reason}",
              file=sys.stderr)  # fmt: skip
    if args.json:
        print(to_json(data))
        return EXIT_CODES[result.status]
    print(setup.header())
    _print_table([(data["scenario"] or "-", result, data["paper_capacity"])])
    note = getattr(result.result, "non_monotonic_note", "")
    if note:
        print(f"note: {note}")
    thermal = data["result"]["thermal"]
    if thermal is not None and setup.arm.drives.has_thermal:
        print(_thermal_line(thermal))
    if setup.scenario is None and result.status.is_answer and data["result"]["load"]:
        load = setup.load_at(result.capacity)  # the controller's lines, as identify prints
        print(f"the load at the capacity, KUKA: {load.kuka_line()}")
        print(f"the load at the capacity, UR:   {load.ur()}")
    if out is not None:
        print(f"wrote {written}")
    return EXIT_CODES[result.status]


def _load_at(setup: Setup, result: Capacity) -> dict | None:
    """The load at the capacity (the payload's shape at that mass, with the load file's
    fixed bodies) and its KUKA and UR load data; None without a finite capacity."""
    if result.capacity is None or not math.isfinite(result.capacity) or result.capacity <= 0:
        return None
    return setup.load_at(result.capacity).to_dict()


def _thermal_at(setup: Setup, result: Capacity) -> dict | None:
    """Each joint's RMS torque over the cycle (the motion at the capacity and the task's
    dwell) against its continuous torque (:mod:`payload.problem.thermal`); None without a motion."""
    motion = result.motion
    if motion is None or motion.t.size < 2:
        return None
    from ..problem.thermal import thermal_report

    return thermal_report(setup.arm, motion.t, motion.q, motion.tau, motion.payload,
                          setup.task.dwell)  # fmt: skip


def _thermal_line(thermal: dict) -> str:
    parts = [
        f"{name} {j['rms']:.3g}/{j['continuous']:g} N m ({100 * j['ratio']:.0f} %)"
        for name, j in thermal["joints"].items()
        if j["continuous"] is not None
    ]
    text = f"RMS torque over the {thermal['cycle']:.3g} s cycle: " + ", ".join(parts)
    if thermal["over"]:
        text += f"; over the continuous torque: {', '.join(thermal['over'])}"
    return text


def _print_table(rows: list[tuple[str, Capacity, float | None]]) -> None:
    print(
        f"{'scenario':9s} {'method':10s} {'capacity [kg]':>14s} {'paper [kg]':>11s} "
        f"{'simulations':>11s} {'time [s]':>9s}  binding"
    )
    for name, result, paper in rows:
        paper_text = "-" if paper is None else f"{paper:.1f}"
        simulations = result.evaluations if result.method in ("bisection", "sweep") else 0
        binding = result.binding.short() if result.status.is_answer else "-"
        print(
            f"{name:9s} {result.method:10s} {result.cell():>14s} {paper_text:>11s} "
            f"{simulations:>11d} {result.wall_time:>9.2f}  {binding}"
        )


def _physics(scenario) -> tuple:
    """What a scenario's answers depend on: every field but its name and the paper's words
    and numbers."""
    words = ("name", "title", "paper_capacity", "paper_optimal", "note")
    return tuple(
        (f.name, np.asarray(getattr(scenario, f.name)).tobytes())
        for f in dataclasses.fields(scenario)
        if f.name not in words
    )


def _main_all(args: argparse.Namespace) -> int:
    if any(x is not None for x in (args.urdf, args.mjcf, args.robot)):
        raise PayloadError("--all runs the bundled scenarios of the paper's arm")
    if args.out is not None:
        ResultSet(args.out).check()
    rows = []
    scenarios = sorted(load_scenarios().items())
    line = ProgressLine() if not args.json and sys.stderr.isatty() else None
    bar = Tracker(line, len(scenarios) * len(ALL_METHODS), "--all") if line else None
    solved: dict[tuple, dict] = {}  # Fig. 4 is Fig. 5's task (the paper's two numbers)
    for _, scenario in scenarios:
        setup = _setup(args, scenario, progress=False)  # one line for the whole table
        key = _physics(scenario)
        results = solved.get(key, {})
        for m in ALL_METHODS:
            if bar is not None:
                bar.update(f"{scenario.name}: {m}")
            if m not in results:
                results[m] = run(setup, m)
        solved[key] = results
        rows.append((scenario, setup, results))
    if bar is not None:
        bar.close()
    data = {
        "status": "found",
        "scenarios": [
            {
                **setup.to_dict(),
                "paper_optimal": scenario.paper_optimal,
                **{m: r.to_dict() for m, r in results.items()},
            }
            for scenario, setup, results in rows
        ],
    }
    if args.out:
        with ResultSet(args.out) as out:
            save_json(data, out.path / "all.json")  # type: ignore[operator]
    if args.json:
        print(to_json(data))
        return 0
    print(
        "capacities [kg] on the paper's arm, by method: "
        + "; ".join(f"{column}: {METHODS[m].description}" for m, column in ALL_METHODS.items())
    )
    widths = [max(9, len(column)) for column in ALL_METHODS.values()]
    print(
        f"{'scenario':9s} "
        + " ".join(f"{c:>{w}s}" for c, w in zip(ALL_METHODS.values(), widths, strict=True))
        + f" {'paper':>7s} {'paper opt.':>11s}  task"
    )
    for scenario, _, results in rows:
        paper = "-" if scenario.paper_capacity is None else f"{scenario.paper_capacity:.1f}"
        popt = "-" if scenario.paper_optimal is None else f"{scenario.paper_optimal:.1f}"
        cells = [results[m].cell() for m in ALL_METHODS]
        print(
            f"{scenario.name:9s} "
            + " ".join(f"{c:>{w}s}" for c, w in zip(cells, widths, strict=True))
            + f" {paper:>7s} {popt:>11s}  {scenario.title}"
        )
    print(
        "'infeasible': not feasible even without payload; '>= x': feasible at the search's "
        "bound; 'not converged', 'out of budget': no answer"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
