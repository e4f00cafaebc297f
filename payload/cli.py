"""``max-payload``: the maximum payload of a point-to-point task (also ``python -m payload``).

Without arguments: the paper's arm on the Fig. 5 scenario, a short table with the paper's
number beside ours. See ``max-payload --help``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from adaptive import AdaptivePD
from robot import Arm, MotorLimits, RobotError, bundled_urdf_path
from robot.viewer import ViewerUnavailable

from .exceptions import InfeasibleAtZero, PayloadError
from .optimal import OptimalCapacity, optimal_capacity
from .report import plot_motion, plot_run, save_figure, save_json, to_json
from .scenarios import DEFAULT_SCENARIO, Scenario, get_scenario, load_scenarios
from .search import max_payload
from .task import Task
from .trajectory_capacity import TrajectoryCapacity, quintic_capacity

METHODS = ("bisection", "sweep", "trajectory", "optimal")


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line (no usage block) and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _floats(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    if not values or not all(math.isfinite(x) for x in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def _number(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return x


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="max-payload",
        description="Maximum payload (dynamic load-carrying capacity) of a point-to-point task "
        "under PD control with adaptive desired gravity compensation.",
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument("--scenario", help=f"a bundled scenario (default {DEFAULT_SCENARIO})")
    which.add_argument("--all", action="store_true", help="every bundled scenario, one table")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--method", choices=METHODS, default="bisection")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--urdf", type=Path, help="a URDF file (instead of the paper's arm)")
    src.add_argument("--robot", help="an example-robot-data robot, e.g. ur5")
    p.add_argument("--payload-frame", help="frame carrying the payload (default 'payload')")
    p.add_argument("--q0", type=_floats, help="start, comma-separated rad")
    p.add_argument("--qf", type=_floats, help="goal, comma-separated rad")
    p.add_argument("--duration", type=_number, help="T [s]")
    p.add_argument("--gravity", type=_number, help="m/s^2 along -z (paper: 0)")
    p.add_argument("--effort-limit", type=_floats, help="motor capacity per joint [N m]")
    p.add_argument(
        "--motor-slope", type=_floats, help="speed-torque slope K2 [N m s/rad]: tau <= U - K2 v"
    )
    p.add_argument("--kp", type=_floats, help="position gains [N m/rad]")
    p.add_argument("--kv", type=_floats, help="velocity gains [N m s/rad]")
    p.add_argument("--gamma", type=_number, help="adaptation gain")
    p.add_argument("--eps0", type=_number, help="epsilon_0 of the update law")
    p.add_argument("--tolerance", type=_number, help="goal tolerance [m] (default 0.005)")
    p.add_argument("--hold", type=_number, help="hold window after T [s] (default 0.3)")
    p.add_argument("--resolution", type=_number, help="search resolution [kg] (default 0.01)")
    p.add_argument("--upper", type=_number, help="largest payload tried [kg]")
    p.add_argument("--no-saturation", action="store_true", help="Korayem's form: |tau| <= U")
    p.add_argument("--json", action="store_true", help="machine-readable result on stdout")
    p.add_argument("--out", type=Path, help="write result.json and figures into DIR")
    return p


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
    frame = args.payload_frame or "payload"
    if args.urdf is not None:
        arm = Arm.from_urdf(args.urdf, frame, gravity=gravity)
    elif args.robot is not None:
        arm = Arm.from_example_robot_data(args.robot, frame, gravity=gravity)
    else:
        arm = Arm.from_urdf(bundled_urdf_path(), frame, gravity=gravity)
    n = arm.nv
    effort = _broadcast("effort-limit", args.effort_limit, n)
    if effort is not None:
        arm = arm.with_effort_limit(effort)
    slope = _broadcast("motor-slope", args.motor_slope, n)
    motor = MotorLimits.speed_torque(arm.require_effort_limit(), slope or 0.0)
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
    )
    # other arms: full motor capacity at 0.05 rad of error, and critical damping at the
    # goal's inertia with a 5 kg payload (the rule of the bundled scenarios)
    kp = np.asarray(
        _pick(_broadcast("kp", args.kp, n), base, "kp", motor.stall / 0.05), dtype=float
    )
    kv = _pick(_broadcast("kv", args.kv, n), base, "kv", None)
    if kv is None:
        kv = 2.0 * np.sqrt(kp * np.diag(arm.mass_matrix(task.qf, 5.0)))
    law = AdaptivePD(
        kp, kv, _pick(args.gamma, base, "gamma", 20.0), _pick(args.eps0, base, "eps0", 2.0)
    )
    return {
        "arm": arm,
        "controller": law,
        "task": task,
        "motor": motor,
        "upper": _pick(args.upper, base, "upper", 20.0),
        "resolution": _pick(args.resolution, base, "resolution", 0.01),
        "saturate": not args.no_saturation,
    }


def _run(setup: dict, method: str, progress: bool) -> dict:
    """One capacity computation; a dict of results (the heavy objects under '_')."""
    arm, task, motor = setup["arm"], setup["task"], setup["motor"]
    if method == "trajectory":
        tc = quintic_capacity(arm, task, motor=motor)
        return {
            "method": method,
            "max_payload": tc.capacity,
            "at_least": False,
            "n_simulations": 0,
            "wall_time": None,
            "trajectory": tc.to_dict(),
            "_": tc,
        }
    if method == "optimal":
        oc = optimal_capacity(arm, task, motor=motor, upper=max(setup["upper"], 1e3))
        return {
            "method": method,
            "max_payload": oc.capacity,
            "at_least": False,
            "n_simulations": 1,
            "wall_time": oc.wall_time,
            "optimal": oc.to_dict(),
            "_": oc,
        }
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
    )
    out = res.to_dict()
    out["_"] = res
    return out


def _describe(setup: dict) -> dict:
    arm, law = setup["arm"], setup["controller"]
    return {
        "arm": {
            "name": arm.name,
            "source": arm.source,
            "payload_frame": arm.payload_frame,
            "gravity": arm.gravity,
            "effort_limit": arm.effort_limit.tolist(),
            "motor": setup["motor"].describe(),
        },
        "controller": {
            "kp": law.kp.tolist(),  # as given: a scalar, the diagonal or the matrix
            "kv": law.kv.tolist(),
            "gamma": law.gamma,
            "eps0": law.eps0,
            "update": law.update,
        },
        "task": setup["task"].to_dict(),
        "saturate": setup["saturate"],
    }


def _fmt_capacity(row: dict) -> str:
    if row.get("infeasible"):
        return "infeasible"
    prefix = ">= " if row.get("at_least") else ""
    return f"{prefix}{row['max_payload']:.2f}"


def _write_out(out_dir: Path, data: dict, row: dict, setup: dict, title: str) -> list[Path]:
    """result.json and a figure of the motion at the capacity, written atomically."""
    written = [save_json(data, out_dir / "result.json")]
    result, arm = row.get("_"), setup["arm"]
    label = f"{title}: capacity {row['max_payload']:.2f} kg ({row['method']})"
    verdict = getattr(result, "capacity_verdict", None)
    fig = None
    if verdict is not None:
        fig = plot_run(verdict.simulation, label, task_duration=data["task"]["duration"])
    elif isinstance(result, OptimalCapacity | TrajectoryCapacity):
        bounds = setup["motor"].bounds(result.v)
        fig = plot_motion(result.t, result.q, result.v, result.tau, arm.joint_names, bounds, label)
    if fig is not None:
        written.append(save_figure(fig, out_dir / "capacity.png"))
    motion = _motion(result)
    if motion is not None:
        try:
            from robot.viewer import record_html

            rec = record_html(
                arm, motion[0], motion[1], out_dir / "motion.html", payload=row["max_payload"]
            )
            written.append(rec.path)
        except ViewerUnavailable as exc:
            print(f"max-payload: no motion.html: {exc}", file=sys.stderr)
    return written


def _motion(result: object) -> tuple[np.ndarray, np.ndarray] | None:
    """(t, q) of the motion at the capacity, if the result has one."""
    verdict = getattr(result, "capacity_verdict", None)
    if verdict is not None:
        return verdict.simulation.t, verdict.simulation.q
    if isinstance(result, OptimalCapacity | TrajectoryCapacity):
        return result.t, result.q
    return None


def _clean(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "_"}


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.list:
            for name, sc in sorted(load_scenarios().items()):
                print(f"{name:6s} {sc.title}")
            return 0
        if args.all:
            return _main_all(args)
        return _main_one(args)
    except InfeasibleAtZero as exc:
        hint = (
            "lower the gains (--kp --kv)"
            if "torque demand" in str(exc)
            else "try a longer --duration, other gains (--kp --kv --gamma --eps0) "
            "or a larger --tolerance"
        )
        print(f"max-payload: infeasible: {exc}; {hint}", file=sys.stderr)
        return 3
    except (RobotError, OSError) as exc:
        print(f"max-payload: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("max-payload: interrupted", file=sys.stderr)
        return 130


def _progress_wanted(args: argparse.Namespace) -> bool:
    return not args.json and sys.stderr.isatty()


def _main_one(args: argparse.Namespace) -> int:
    custom = args.urdf is not None or args.robot is not None
    scenario = None
    if not custom:
        scenario = get_scenario(args.scenario or DEFAULT_SCENARIO)
    elif args.scenario:
        raise PayloadError("--scenario is for the paper's arm; give --q0/--qf/--duration instead")
    setup = _setup(args, scenario)
    row = _run(setup, args.method, _progress_wanted(args))
    data = {
        "scenario": scenario.name if scenario else None,
        "title": scenario.title if scenario else f"{setup['arm'].name} task",
        "paper_capacity": scenario.paper_capacity if scenario else None,
        **_describe(setup),
        "result": _clean(row),
    }
    written = _write_out(args.out, data, row, setup, data["title"]) if args.out else []
    if args.json:
        print(to_json(data))
        return 0
    print(
        f"{data['title']} ({setup['arm'].name}, g = {setup['arm'].gravity:g} m/s^2, "
        f"{setup['motor'].describe()})"
    )
    _print_table([{"name": data["scenario"] or "-", **row, "paper": data["paper_capacity"]}])
    result = row.get("_")
    note = getattr(result, "non_monotonic_note", "")
    if note:
        print(f"note: {note}")
    if written:
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _print_table(rows: list[dict]) -> None:
    header = (
        f"{'scenario':9s} {'method':10s} {'capacity [kg]':>14s} {'paper [kg]':>11s} "
        f"{'simulations':>11s} {'time [s]':>9s}"
    )
    print(header)
    for r in rows:
        paper = "-" if r.get("paper") is None else f"{r['paper']:.1f}"
        wall = "-" if r.get("wall_time") is None else f"{r['wall_time']:.2f}"
        print(
            f"{r['name']:9s} {r['method']:10s} {_fmt_capacity(r):>14s} {paper:>11s} "
            f"{r.get('n_simulations', 0):>11d} {wall:>9s}"
        )


def _main_all(args: argparse.Namespace) -> int:
    if args.urdf is not None or args.robot is not None:
        raise PayloadError("--all runs the bundled scenarios of the paper's arm")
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
            try:
                entry[method] = _clean(_run(setup, method, False))
            except InfeasibleAtZero as exc:
                entry[method] = {"method": method, "infeasible": True, "reason": str(exc)}
        rows.append(entry)
    data = {"scenarios": rows}
    if args.out:
        save_json(data, args.out / "all.json")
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
            f"{e['scenario']:9s} {_fmt_capacity(e['bisection']):>12s} "
            f"{_fmt_capacity(e['trajectory']):>11s} {_fmt_capacity(e['optimal']):>9s} "
            f"{paper:>7s} {popt:>11s}  {e['title']}"
        )
    print("'infeasible': not feasible even without payload")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
