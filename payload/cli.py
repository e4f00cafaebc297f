"""``max-payload``: the maximum payload of a point-to-point task (also ``python -m payload``).

Without arguments: the paper's arm on the Fig. 5 scenario, a short table with the paper's
number beside ours. See ``max-payload --help``; the options and their parsing are in
:mod:`payload.cli_args`. Every run prints an answer or says why there is none: a table row
(``>= 60.00`` at the search's bound, ``not converged``, ``out of budget``, ``infeasible``),
with ``--json`` exactly one JSON object with a ``status``, and exits with the code of its
status (:data:`payload.cli_args.EXIT_CODES`).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from adaptive import AdaptivePD, default_gains
from robot import Arm, MotorLimits, RobotError, bundled_urdf_path
from robot.viewer import ViewerUnavailable

from .cli_args import DRIVES, build_parser, join_negative_values, value_options
from .closed_loop import MAX_UPPER, max_payload
from .exceptions import InfeasibleAtZero, PayloadError
from .optimal import OptimalCapacity, optimal_capacity
from .output import ResultSet
from .scenarios import DEFAULT_SCENARIO, Scenario, get_scenario, load_scenarios
from .status import Status
from .task import Task
from .trajectory import TrajectoryCapacity, quintic_capacity

EXIT_BAD_INPUT = 2
_EXIT = {
    Status.FOUND: 0,
    Status.AT_LEAST: 0,
    Status.UNBOUNDED: 0,
    Status.UNVERIFIED: 0,
    Status.INFEASIBLE_AT_ZERO: 3,
    Status.NOT_CONVERGED: 4,
    Status.OUT_OF_BUDGET: 5,
}


@dataclass
class _Outcome:
    """One method's answer as the CLI shows it."""

    method: str
    status: Status
    capacity: float | None
    n_simulations: int
    wall_time: float | None
    reason: str
    details: dict
    result: object = field(default=None, repr=False)

    def cell(self) -> str:
        if self.status == Status.INFEASIBLE_AT_ZERO:
            return "infeasible"
        if self.status == Status.UNBOUNDED:
            return "unbounded"
        if self.capacity is None:
            return self.status.label
        prefix = ">= " if self.status == Status.AT_LEAST else ""
        return f"{prefix}{self.capacity:.2f}"

    def title(self) -> str:
        if self.capacity is None or self.status == Status.UNBOUNDED:
            return self.cell()
        sign = ">= " if self.status == Status.AT_LEAST else ""
        return f"capacity {sign}{self.capacity:.2f} kg"

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "status": self.status.value,
            "capacity": self.capacity,
            "at_least": self.status == Status.AT_LEAST,
            "n_simulations": self.n_simulations,
            "wall_time": self.wall_time,
            "reason": self.reason,
            **self.details,
        }


def _broadcast(name: str, values: list[float] | None, n: int) -> list[float] | None:
    if values is None:
        return None
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise PayloadError(f"--{name} has {len(values)} values, the arm has {n} joints")
    return values


def _pick(value: object, base: Scenario | None, attr: str, default: object) -> object:
    """The option if given, else the scenario's value, else the default for other arms."""
    if value is not None:
        return value
    return getattr(base, attr) if base is not None else default


def _setup(args: argparse.Namespace, scenario: Scenario | None) -> dict:
    """Arm, controller, task and search settings from a scenario and the options."""
    custom = args.urdf is not None or args.robot is not None
    base = None if custom else scenario
    gravity = _pick(args.gravity, base, "gravity", 9.81)
    if args.gravity_vector is not None:
        if args.gravity is not None or args.mount is not None:
            raise PayloadError("give --gravity-vector, or --gravity with --mount, not both")
        gravity = args.gravity_vector
    frame = args.payload_frame or ("payload" if not custom else None)
    options = {"lock": args.lock, "package_dirs": args.package_dir or (), "mount": args.mount}
    if args.urdf is not None:
        arm = Arm.from_urdf(args.urdf, frame, gravity=gravity, **options)
    elif args.robot is not None:
        arm = Arm.from_example_robot_data(args.robot, frame, gravity=gravity, **options)
    else:
        arm = Arm.from_urdf(bundled_urdf_path(), frame, gravity=gravity, **options)
    n = arm.nv
    effort = _broadcast("effort-limit", args.effort_limit, n)
    if effort is not None:
        arm = arm.with_effort_limit(effort)
    slope = _broadcast("motor-slope", args.motor_slope, n)
    motor = MotorLimits.speed_torque(
        arm.require_effort_limit(), slope or 0.0, drive=DRIVES[args.motor_drive]
    )
    q0 = _pick(args.q0, base, "q0", None)
    qf = _pick(args.qf, base, "qf", None)
    duration = _pick(args.duration, base, "duration", None)
    if q0 is None or qf is None or duration is None:
        raise PayloadError("--q0, --qf and --duration are needed with --urdf or --robot")
    for name, value in (("q0", q0), ("qf", qf)):
        if len(value) != n:
            raise PayloadError(
                f"--{name} has {len(value)} values, {arm.name} has {n} joints "
                f"({', '.join(arm.joint_names)})"
            )
    task = Task(
        q0,
        qf,
        duration,
        _pick(args.tolerance, base, "tolerance", 0.005),
        _pick(args.hold, base, "hold", 0.3),
        limits=not args.ignore_limits,
    )
    task.check(arm)
    # the scenarios' gains, else the rule's (adaptive.gains) for what is not given
    rule = default_gains(arm, task.q0, task.qf, args.gains.replace("-", "_"))
    kp = _pick(_broadcast("kp", args.kp, n), base, "kp", rule.kp)
    kv = _pick(_broadcast("kv", args.kv, n), base, "kv", rule.kv)
    upper = _pick(args.upper, base, "upper", 20.0)
    max_upper = args.max_upper if args.max_upper is not None else max(upper, MAX_UPPER)
    law = AdaptivePD(
        kp,
        kv,
        _pick(args.gamma, base, "gamma", rule.gamma),
        _pick(args.eps0, base, "eps0", rule.eps0),
        bounds=None if args.no_projection else (0.0, max_upper),
    )
    return {
        "arm": arm,
        "controller": law,
        "task": task,
        "motor": motor,
        "upper": upper,
        "max_upper": max_upper,
        "resolution": _pick(args.resolution, base, "resolution", 0.01),
        "saturate": not args.no_saturation,
    }


def _run(setup: dict, method: str, progress: bool) -> _Outcome:
    """One capacity computation as an :class:`_Outcome` (infeasible at zero included)."""
    arm, task, motor = setup["arm"], setup["task"], setup["motor"]
    try:
        if method == "trajectory":
            tc = quintic_capacity(arm, task, motor=motor)
            capacity = tc.capacity if tc.status == Status.FOUND else None
            return _Outcome(
                method, tc.status, capacity, 0, None, "", {"trajectory": tc.to_dict()}, tc
            )
        if method == "optimal":
            oc = optimal_capacity(arm, task, motor=motor, upper=max(setup["max_upper"], 1e3))
            return _Outcome(
                method,
                oc.status,
                oc.capacity,
                1,
                oc.wall_time,
                "; ".join(oc.reasons),
                {"optimal": oc.to_dict()},
                oc,
            )
        res = max_payload(
            arm,
            setup["controller"],
            task,
            upper=setup["upper"],
            resolution=setup["resolution"],
            method=method,
            saturate=setup["saturate"],
            progress=progress,
            motor=motor,
            max_upper=setup["max_upper"],
        )
    except InfeasibleAtZero as exc:
        return _Outcome(method, Status.INFEASIBLE_AT_ZERO, None, 0, None, str(exc), {})
    reason = "" if res.status.is_answer else res.stop_reason
    details = {k: v for k, v in res.to_dict().items() if k not in ("status", "capacity")}
    return _Outcome(
        method, res.status, res.capacity, res.n_simulations, res.wall_time, reason, details, res
    )


def _describe(setup: dict) -> dict:
    arm, law = setup["arm"], setup["controller"]
    return {
        "arm": {
            "name": arm.name,
            "source": arm.source,
            "payload_frame": arm.payload_frame,
            "gravity": arm.gravity,
            "gravity_vector": arm.gravity_vector.tolist(),
            "effort_limit": arm.effort_limit.tolist(),
            "effort_units": arm.effort_units,
            "motor": setup["motor"].describe(arm.effort_units),
            "locked": arm.locked,
            "limits": {
                "enforced": setup["task"].limits,
                "position": [list(b) for b in zip(*arm.position_limits, strict=True)],
                "velocity": arm.velocity_limits.tolist(),
                "description": arm.describe_limits(),
            },
        },
        "controller": {
            "kp": law.kp.tolist(),  # as given: a scalar, the diagonal or the matrix
            "kv": law.kv.tolist(),
            "gamma": law.gamma,
            "eps0": law.eps0,
            "update": law.update,
            "estimate_bounds": law.bounds,
        },
        "task": setup["task"].to_dict(),
        "saturate": setup["saturate"],
    }


def _motion(result: object) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(t, q, payload) of the motion behind a result, if it has one."""
    verdict = getattr(result, "capacity_verdict", None)
    if verdict is not None:
        return verdict.simulation.t, verdict.simulation.q, verdict.payload
    if isinstance(result, OptimalCapacity):
        return result.t, result.q, result.payload
    if isinstance(result, TrajectoryCapacity) and np.isfinite(result.capacity):
        return result.t, result.q, result.capacity
    return None


def _prepare_out(args: argparse.Namespace, setup: dict) -> ResultSet | None:
    """Everything --out needs, checked before any computation."""
    if args.out is None:
        return None
    out = ResultSet(args.out)
    out.check()
    try:
        from robot.viewer import check_recordable

        check_recordable(setup["arm"])
        setup["recordable"] = True
    except ViewerUnavailable as exc:
        print(f"max-payload: note: no motion.html: {exc}", file=sys.stderr)
        setup["recordable"] = False
    import matplotlib

    matplotlib.use("Agg")  # a command, not a notebook: no display
    return out


def _write_out(out: ResultSet, data: dict, outcome: _Outcome, setup: dict, title: str) -> Path:
    """result.json, a figure of the motion behind the answer and motion.html, as one set."""
    from .report import plot_motion, plot_run, save_figure, save_json

    arm, result = setup["arm"], outcome.result
    with out:
        folder = out.path
        assert folder is not None
        save_json(data, folder / "result.json")
        label = f"{title}: {outcome.title()} ({outcome.method})"
        verdict = getattr(result, "capacity_verdict", None)
        fig = None
        if verdict is not None:
            fig = plot_run(verdict.simulation, label, task_duration=data["task"]["duration"])
        elif _motion(result) is not None:
            bounds = setup["motor"].bounds(result.v)  # type: ignore[attr-defined]
            fig = plot_motion(
                result.t,  # type: ignore[attr-defined]
                result.q,  # type: ignore[attr-defined]
                result.v,  # type: ignore[attr-defined]
                result.tau,  # type: ignore[attr-defined]
                arm.joint_names,
                bounds,
                label,
            )
        if fig is not None:
            save_figure(fig, folder / "capacity.png")
        motion = _motion(result)
        if motion is not None and setup.get("recordable"):
            from robot.viewer import record_html

            record_html(arm, motion[0], motion[1], folder / "motion.html", payload=motion[2])
    return out.target


_API_WORDS = [
    (re.compile(r"pass effort_limit=\.\.\."), "give --effort-limit"),
    (re.compile(r"\(--package-dir / package_dirs=\)"), "(--package-dir)"),
    (re.compile(r"\(ignore the limits with limits=False\)"), "(or give --ignore-limits)"),
    (re.compile(r"lock=\{([^}]*)\}"), None),
]


def _cli_words(message: str) -> str:
    """Hints in the API's words (``effort_limit=``, ``lock={...}``) in the CLI's."""
    for pattern, words in _API_WORDS:
        if words is not None:
            message = pattern.sub(words, message)
            continue
        message = pattern.sub(
            lambda m: (
                "--lock "
                + ",".join(
                    f"{k.strip().strip(chr(39))}={v.strip()}"
                    for k, _, v in (p.partition(":") for p in m.group(1).split(","))
                )
            ),
            message,
        )
    return message.replace("\n", " ")


def main(argv: Sequence[str] | None = None) -> int:
    """The command; returns its exit code (see ``max-payload --help``)."""
    parser = build_parser()
    raw = list(sys.argv[1:] if argv is None else argv)
    parser.wants_json = "--json" in raw  # type: ignore[attr-defined]
    try:
        args = parser.parse_args(join_negative_values(raw, value_options(parser)))
    except SystemExit as stop:  # a bad option (one line printed), --help or --version
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # inputs are checked up front and results carry their status: numerical warnings
        # from inside a failing method would only repeat that, in a traceback's words
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            if args.list:
                for name, sc in sorted(load_scenarios().items()):
                    print(f"{name:6s} {sc.title}")
                return 0
            if args.all:
                return _main_all(args)
            return _main_one(args)
        except (RobotError, OSError) as exc:
            message = _cli_words(str(exc))
            print(f"max-payload: error: {message}", file=sys.stderr)
            if args.json:
                print(json.dumps({"status": "error", "error": message}))
            return EXIT_BAD_INPUT


def _progress_wanted(args: argparse.Namespace) -> bool:
    return not args.json and sys.stderr.isatty()


def _hint(outcome: _Outcome) -> str:
    if outcome.status == Status.INFEASIBLE_AT_ZERO:
        if "torque demand" in outcome.reason:
            return "; lower the gains (--kp --kv)"
        return (
            "; try a longer --duration, other gains (--kp --kv --gamma --eps0) "
            "or a larger --tolerance"
        )
    if outcome.status == Status.OUT_OF_BUDGET:
        return "; lower the gains (--kp --kv --gamma) or --motor-slope"
    return ""


def _main_one(args: argparse.Namespace) -> int:
    from .report import to_json

    custom = args.urdf is not None or args.robot is not None
    scenario = None
    if not custom:
        scenario = get_scenario(args.scenario or DEFAULT_SCENARIO)
    elif args.scenario:
        raise PayloadError("--scenario is for the paper's arm; give --q0/--qf/--duration instead")
    setup = _setup(args, scenario)
    out = _prepare_out(args, setup)
    outcome = _run(setup, args.method, _progress_wanted(args))
    data = {
        "status": outcome.status.value,
        "scenario": scenario.name if scenario else None,
        "title": scenario.title if scenario else _task_title(setup),
        "paper_capacity": scenario.paper_capacity if scenario else None,
        **_describe(setup),
        "result": outcome.to_dict(),
    }
    written = _write_out(out, data, outcome, setup, data["title"]) if out else None
    if not outcome.status.is_answer:
        word = "infeasible" if outcome.status == Status.INFEASIBLE_AT_ZERO else outcome.cell()
        print(f"max-payload: {word}: {outcome.reason}{_hint(outcome)}", file=sys.stderr)
    if args.json:
        print(to_json(data))
        return _EXIT[outcome.status]
    print(_header(data["title"], setup))
    _print_table([(data["scenario"] or "-", outcome, data["paper_capacity"])])
    note = getattr(outcome.result, "non_monotonic_note", "")
    if note:
        print(f"note: {note}")
    if written is not None:
        print(f"wrote {written}")
    return _EXIT[outcome.status]


def _task_title(setup: dict) -> str:
    task = setup["task"]
    q0, qf = (",".join(f"{x:g}" for x in q) for q in (task.q0, task.qf))
    return f"{setup['arm'].name}: {q0} to {qf} in {task.duration:g} s"


def _header(title: str, setup: dict) -> str:
    """The task's line above a table: arm, payload frame, gravity, motors, what is locked,
    and the limits (or that they are ignored)."""
    arm = setup["arm"]
    parts = [f"{arm.name}, payload at {arm.payload_frame}", f"g = {arm.gravity:g} m/s^2"]
    if arm.mount is not None:
        parts.append(f"mounted {arm.mount}")
    parts.append(setup["motor"].describe(arm.effort_units))
    if arm.locked:
        parts.append("locked " + ", ".join(f"{k} = {v:g}" for k, v in arm.locked.items()))
    parts.append(arm.describe_limits() if setup["task"].limits else "joint limits ignored")
    return f"{title} ({'; '.join(parts)})"


def _print_table(rows: list[tuple[str, _Outcome, float | None]]) -> None:
    print(
        f"{'scenario':9s} {'method':10s} {'capacity [kg]':>14s} {'paper [kg]':>11s} "
        f"{'simulations':>11s} {'time [s]':>9s}"
    )
    for name, o, paper in rows:
        paper_text = "-" if paper is None else f"{paper:.1f}"
        wall = "-" if o.wall_time is None else f"{o.wall_time:.2f}"
        print(
            f"{name:9s} {o.method:10s} {o.cell():>14s} {paper_text:>11s} "
            f"{o.n_simulations:>11d} {wall:>9s}"
        )


def _main_all(args: argparse.Namespace) -> int:
    from .report import save_json, to_json

    if args.urdf is not None or args.robot is not None:
        raise PayloadError("--all runs the bundled scenarios of the paper's arm")
    if args.out is not None:
        ResultSet(args.out).check()
    rows = []
    for name, scenario in sorted(load_scenarios().items()):
        setup = _setup(args, scenario)
        entry = {
            "scenario": name,
            "title": scenario.title,
            "paper_capacity": scenario.paper_capacity,
            "paper_optimal": scenario.paper_optimal,
            **_describe(setup),
        }
        for method in ("bisection", "trajectory", "optimal"):
            entry[method] = _run(setup, method, False)
        rows.append(entry)
    data = {
        "status": "found",
        "scenarios": [
            {k: (v.to_dict() if isinstance(v, _Outcome) else v) for k, v in e.items()} for e in rows
        ],
    }
    if args.out:
        with ResultSet(args.out) as out:
            save_json(data, out.path / "all.json")  # type: ignore[operator]
    if args.json:
        print(to_json(data))
        return 0
    print(
        "capacities [kg] on the paper's arm. closed loop: PD with adaptive desired gravity "
        "compensation, bisection; trajectory: exact, along the quintic rest-to-rest path; "
        "optimal: any torque history within the motor capacity"
    )
    print(
        f"{'scenario':9s} {'closed loop':>12s} {'trajectory':>11s} {'optimal':>9s} "
        f"{'paper':>7s} {'paper opt.':>11s}  path"
    )
    for e in rows:
        paper = "-" if e["paper_capacity"] is None else f"{e['paper_capacity']:.1f}"
        popt = "-" if e["paper_optimal"] is None else f"{e['paper_optimal']:.1f}"
        print(
            f"{e['scenario']:9s} {e['bisection'].cell():>12s} "
            f"{e['trajectory'].cell():>11s} {e['optimal'].cell():>9s} "
            f"{paper:>7s} {popt:>11s}  {e['title']}"
        )
    print(
        "'infeasible': not feasible even without payload; '>= x': feasible at the search's "
        "bound; 'not converged', 'out of budget': no answer"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
