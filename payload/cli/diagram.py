"""``max-payload diagram``: the load diagram, the capacity against the payload's COG offset
(:mod:`payload.report.load_diagram`), static (the worst pose over the joint ranges) and, on a task,
dynamic. A table, ``--json`` (``{"points": [{"offset", "method", "capacity", "binding",
"pose"}, ...]}``) and with ``--out DIR`` the figure (diagram.png) and diagram.json."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ..problem.status import Status
from .args import Parser, _options, add_options, count, floats, number, within
from .common import EXIT_CODES, run_command, say_warnings, scenario_name, setup_specs


def build_diagram_parser() -> Parser:
    from ..methods.registry import METHODS

    p = Parser(
        prog="max-payload diagram",
        description="The load diagram: capacity [kg] against the payload's centre-of-gravity "
        "offset from the payload frame, like the UR payload chart. static: the worst pose over "
        "the joint ranges (always); with a task (--q0/--qf/--duration) also the task methods "
        "(default trajectory). The load file's fixed bodies (--load) are included.",
    )
    p.add_argument("--scenario", help="a bundled scenario of the paper's arm (default fig5)")
    p.add_argument(
        "--offsets", type=floats, default=[0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3],
        help="m: the COG offsets (default 0,0.05,...,0.3)",
    )  # fmt: skip
    p.add_argument(
        "--direction", default="axial",
        help="axial (the payload frame's z, default), radial (its x) or x,y,z",
    )  # fmt: skip
    p.add_argument(
        "--method", action="extend", type=lambda t: t.split(","),
        help="methods (comma-separated): static and any of " + ", ".join(METHODS),
    )  # fmt: skip
    p.add_argument("--rated", type=number, help="kg: the rated payload, drawn as a line")
    p.add_argument(
        "--pairs", type=Path,
        help="a set of tasks (JSON [[q0, qf], ...], as max-payload map pairs takes, each in "
        "--duration): a task method's point is the smallest capacity over them",
    )  # fmt: skip
    p.add_argument("--samples", type=within(count, 1, MAX_SAMPLES), default=256,
                   help=f"random poses of the static worst-pose search, 1 to {MAX_SAMPLES} "
                   "(default 256)")  # fmt: skip
    p.add_argument(
        "--plane", action="store_true",
        help="KUKA's form: the capacity over the plane of the COG's radial (L_xy, the payload "
        "frame's x) and axial (L_z, its z) offsets, both over --offsets, drawn as contours",
    )  # fmt: skip
    p.add_argument("--out", dest="diagram_out", type=Path,
                   help="write diagram.png and diagram.json into DIR, as one set")  # fmt: skip
    skip = {"--out", "--meshes-anywhere"}  # its own --out: the diagram's set
    add_options(p, [o for o in _options() if o.flag not in skip])
    return p


def main(argv: Sequence[str]) -> int:
    return run_command(build_diagram_parser(), list(argv), _diagram, "max-payload diagram")


def _diagram(args: argparse.Namespace) -> int:
    from ..config.scenarios import get_scenario
    from ..config.setup import build
    from ..config.specs import TaskSpec
    from ..methods.registry import run
    from ..progress import ProgressLine
    from ..report.load_diagram import direction_of, load_diagram

    tasks, task_given, methods = _checked(args)
    name = scenario_name(args)
    scenario = None if name is None else get_scenario(name)
    specs = setup_specs(args)
    setup = build(scenario, **specs)
    say_warnings(setup.arm.warnings, "max-payload diagram")
    if args.diagram_out is not None:
        from .output import ResultSet

        ResultSet(args.diagram_out).check()

    rest = {k: v for k, v in specs.items() if k != "arm"}

    def dynamic(arm, method):
        if tasks is None:
            return run(build(scenario, arm=arm, **rest), method)
        answers = []  # the load must be carried on every task: the smallest answer
        for q0, qf in tasks:
            task = dataclasses.replace(rest.get("task", TaskSpec()), q0=q0, qf=qf)
            answers.append(run(build(scenario, arm=arm, **{**rest, "task": task}), method))
        return min(answers, key=lambda a: -1.0 if a.capacity is None else a.capacity)

    line = ProgressLine() if not args.json and sys.stderr.isatty() else None
    if args.plane:
        return _plane(args, setup, methods, dynamic if task_given or scenario is not None
                      else None, line, task_given)  # fmt: skip
    points = load_diagram(
        setup.arm, setup.motor, args.offsets, direction_of(args.direction), methods,
        dynamic if task_given or scenario is not None else None, args.samples,
        progress=(lambda text: line(text)) if line else None,
    )  # fmt: skip
    answered = all(p.status in ("found", "unbounded", "at_least") for p in points)
    status = "found" if answered else _worst_status(points)
    data = {"status": status, "arm": setup.arm.name, "payload_frame": setup.arm.payload_frame,
            "direction": direction_of(args.direction).tolist(), "rated": args.rated,
            "task": setup.task.to_dict() if task_given and tasks is None else None,
            "pairs": None if tasks is None else [[a, b] for a, b in tasks],
            "points": [p.to_dict() for p in points]}  # fmt: skip
    _save(args.diagram_out, data, _figure)
    code = 0 if answered else EXIT_CODES[Status(status)]
    if not answered:
        bad = next(p for p in points if p.status == status)
        print(f"max-payload diagram: {status.replace('_', ' ')} at offset {1000 * bad.offset:g} "
              f"mm ({bad.method}): {bad.binding}", file=sys.stderr)  # fmt: skip
    if args.json:
        print(json.dumps(data))
        return code
    _print_table(args, setup, points, tasks, task_given)
    return code


def _checked(args: argparse.Namespace) -> tuple[list | None, bool, list[str]]:
    """(the tasks of --pairs or None, whether a task is given, the methods), the options
    checked: a bad one is one line naming it."""
    from ..exceptions import PayloadError
    from ..methods.registry import METHODS

    task_given = any(getattr(args, k) is not None for k in ("q0", "qf", "duration"))
    if len(args.offsets) > MAX_OFFSETS:
        raise PayloadError(
            f"--offsets has {len(args.offsets)} values, more than the {MAX_OFFSETS} accepted"
        )
    tasks = _pairs(args.pairs) if args.pairs is not None else None
    if tasks is not None and (args.q0 is not None or args.qf is not None):
        raise PayloadError("give --pairs or --q0/--qf, not both")
    task_given = task_given or tasks is not None
    methods = args.method or (["static", "trajectory"] if task_given else ["static"])
    for m in methods:
        if m != "static" and m not in METHODS:
            raise PayloadError(f"no method {m!r}; methods: static, {', '.join(METHODS)}")
    if args.rated is not None and not args.rated > 0:
        raise PayloadError(f"--rated {args.rated:g}: must be > 0 kg")
    return tasks, task_given, methods


def _print_table(args, setup, points, tasks, task_given: bool) -> None:
    """The diagram as a table: one row per offset and method."""
    over = (
        ""
        if not task_given
        else (f"; the worst of {len(tasks)} tasks (--pairs)" if tasks else f"; task {setup.title}")
    )
    print(f"load diagram: {setup.arm.name}, payload at {setup.arm.payload_frame}, COG along "
          f"{args.direction}{over}")  # fmt: skip
    print(f"{'offset [mm]':>11s} {'method':10s} {'capacity [kg]':>14s}  binding")
    for p in points:
        cap = p.status.replace("_", " ") if p.capacity is None else f"{p.capacity:.2f}"
        print(f"{1000 * p.offset:11.1f} {p.method:10s} {cap:>14s}  {p.binding}")
    if args.diagram_out is not None:
        print(f"wrote {args.diagram_out}")


MAX_PLANE_CELLS = 400
"""The most cells of a plane diagram (--offsets squared)."""


def _plane(args: argparse.Namespace, setup, methods: list, dynamic, line, task_given) -> int:
    """``diagram --plane``: the capacity over (L_xy, L_z), a table per method, its JSON and
    (with --out) the contour figure."""
    from ..exceptions import PayloadError
    from ..report.load_diagram import plane_diagram

    if len(args.offsets) ** 2 > MAX_PLANE_CELLS:
        raise PayloadError(f"--plane with {len(args.offsets)} --offsets is "
                           f"{len(args.offsets) ** 2} cells, more than the {MAX_PLANE_CELLS} "
                           "accepted")  # fmt: skip
    if any(d < 0 for d in args.offsets):
        raise PayloadError("--plane takes offsets >= 0 m (L_xy and L_z are distances)")
    cells = plane_diagram(
        setup.arm, setup.motor, args.offsets, methods, dynamic, args.samples,
        progress=(lambda text: line(text)) if line else None,
    )  # fmt: skip
    points = [c.point for c in cells]
    answered = all(p.status in ("found", "unbounded", "at_least") for p in points)
    status = "found" if answered else _worst_status(points)
    data = {"status": status, "arm": setup.arm.name, "payload_frame": setup.arm.payload_frame,
            "rated": args.rated, "task": setup.task.to_dict() if task_given else None,
            "plane": {"lxy": list(args.offsets), "lz": list(args.offsets)},
            "points": [c.to_dict() for c in cells]}  # fmt: skip
    _save(args.diagram_out, data, _plane_figure)
    code = 0 if answered else EXIT_CODES[Status(status)]
    if not answered:
        bad = next(c for c in cells if c.point.status == status)
        print(f"max-payload diagram: {status.replace('_', ' ')} at L_xy {1000 * bad.lxy:g} mm, "
              f"L_z {1000 * bad.lz:g} mm ({bad.point.method}): {bad.point.binding}",
              file=sys.stderr)  # fmt: skip
    if args.json:
        print(json.dumps(data))
        return code
    print(f"load diagram: {setup.arm.name}, payload at {setup.arm.payload_frame}, capacity [kg] "
          "over the COG's radial (L_xy) and axial (L_z) offsets")  # fmt: skip
    for method in methods:
        print(f"{method}: L_z [mm] down, L_xy [mm] across")
        print(f"{'':>8s}" + "".join(f"{1000 * d:>9.0f}" for d in args.offsets))
        for lz in args.offsets:
            row = [c.point for c in cells if c.lz == lz and c.point.method == method]
            text = ["-" if p.capacity is None else f"{p.capacity:.2f}" for p in row]
            print(f"{1000 * lz:>8.0f}" + "".join(f"{x:>9s}" for x in text))
    if args.diagram_out is not None:
        print(f"wrote {args.diagram_out}")
    return code


def _plane_figure(data: dict, path: Path) -> None:
    """Contours of the capacity over (L_xy, L_z), one panel per method (KUKA's form), the
    rated payload's contour dashed."""
    import matplotlib

    matplotlib.use("Agg")  # a command, not a notebook
    import matplotlib.pyplot as plt
    import numpy as np

    lxy = 1000 * np.asarray(data["plane"]["lxy"])
    lz = 1000 * np.asarray(data["plane"]["lz"])
    methods = list(dict.fromkeys(p["method"] for p in data["points"]))
    fig, axes = plt.subplots(1, len(methods), figsize=(5 * len(methods), 4), squeeze=False)
    for ax, m in zip(axes[0], methods, strict=True):
        grid = np.full((lz.size, lxy.size), np.nan)
        for p in data["points"]:
            if p["method"] == m and p["capacity"] is not None:
                i = int(np.argmin(np.abs(lz - 1000 * p["lz"])))
                j = int(np.argmin(np.abs(lxy - 1000 * p["lxy"])))
                grid[i, j] = p["capacity"]
        if lxy.size > 1 and lz.size > 1 and np.isfinite(grid).sum() >= 4:
            filled = ax.contourf(lxy, lz, grid, levels=12, cmap="viridis")
            lines = ax.contour(lxy, lz, grid, levels=6, colors="w", linewidths=0.7)
            ax.clabel(lines, fmt="%.1f", fontsize=7)
            fig.colorbar(filled, ax=ax, label="capacity [kg]")
            rated = data["rated"]
            if rated is not None and np.nanmin(grid) < rated < np.nanmax(grid):
                ax.contour(lxy, lz, grid, levels=[rated], colors="k", linestyles="--")
        ax.set_xlabel("L_xy: radial COG offset [mm]")
        ax.set_ylabel("L_z: axial COG offset [mm]")
        ax.set_title(f"{'static (worst pose)' if m == 'static' else m}")
    fig.suptitle(f"load diagram: {data['arm']} ({data['payload_frame']})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _save(out: Path | None, data: dict, figure) -> None:
    """diagram.json and ``figure``'s diagram.png into ``out`` as one set (nothing without
    --out)."""
    if out is None:
        return
    from .output import ResultSet
    from .result_files import save_json

    with ResultSet(out) as result:
        save_json(data, result.path / "diagram.json")  # type: ignore[operator]
        figure(data, result.path / "diagram.png")  # type: ignore[operator]


def _worst_status(points: list) -> str:
    """The status of a diagram some of whose points are no answer: the first such."""
    return next(p.status for p in points if p.status not in ("found", "unbounded", "at_least"))


MAX_SAMPLES = 100_000
"""The most random poses of the static worst-pose search."""
MAX_OFFSETS = 200
"""The most COG offsets of one diagram."""
MAX_PAIRS = 1000
"""The most tasks of --pairs."""


def _pairs(path: Path) -> list[tuple[list[float], list[float]]]:
    from robot.files import read_text_bounded

    from ..exceptions import PayloadError

    text = read_text_bounded(path, 10_000_000, "--pairs", PayloadError)
    try:
        listed = json.loads(text)
        pairs = [([float(x) for x in a], [float(x) for x in b]) for a, b in listed]
    except RecursionError:
        raise PayloadError(f"--pairs {path}: nested too deeply for [[q0, qf], ...]") from None
    except (ValueError, TypeError) as exc:
        raise PayloadError(
            f"--pairs {path}: a JSON list [[q0, qf], ...] is needed ({exc})"
        ) from None
    if not pairs:
        raise PayloadError(f"--pairs {path}: no pairs")
    if len(pairs) > MAX_PAIRS:
        raise PayloadError(
            f"--pairs {path}: {len(pairs)} pairs, more than the {MAX_PAIRS} accepted"
        )
    return pairs


def _figure(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")  # a command, not a notebook
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    methods = list(dict.fromkeys(p["method"] for p in data["points"]))
    for m in methods:
        pts = [p for p in data["points"] if p["method"] == m and p["capacity"] is not None]
        label = "static (worst pose)" if m == "static" else m
        ax.plot([1000 * p["offset"] for p in pts], [p["capacity"] for p in pts], "o-",
                label=label)  # fmt: skip
    if data["rated"] is not None:
        ax.axhline(data["rated"], color="k", ls="--", label=f"rated {data['rated']:g} kg")
    ax.set_xlabel("COG offset from the payload frame [mm]")
    ax.set_ylabel("payload [kg]")
    ax.set_title(f"load diagram: {data['arm']} ({data['payload_frame']})")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
