"""``max-payload --cycle F --payload M [--fastest]``: the cycle time carrying M kg, by the
trajectory method (exact), the path method (toppra) or the closed loop (``--method
bisection``: :mod:`payload.methods.cycle_loop_times`), a row per segment."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

from ..config.scenarios import Scenario
from ..config.setup import Setup, build
from ..exceptions import PayloadError
from .common import setup_specs
from .result_files import to_json


def _checked(args: argparse.Namespace, cycle) -> float:
    """The payload of a cycle-time question (``--fastest``/``--payload M``), its options
    checked: M given, something to time, no ``--out`` (which writes a capacity's set)."""
    if args.out is not None:
        raise PayloadError("--out writes a cycle's capacity set; not with --fastest/--payload")
    if args.payload is None:
        raise PayloadError("--fastest and --payload M (kg) go together")
    if not args.fastest and not cycle.fastest:
        raise PayloadError(
            '--payload M with --cycle times the segments whose duration is "fastest"; this '
            "cycle has none: add --fastest for every segment at its shortest"
        )
    return float(args.payload)


def cycle_times(args: argparse.Namespace, setup: Setup, cycle, method: str) -> int:
    """``--cycle F --payload M``: the cycle time carrying M, its ``"fastest"`` segments at
    their shortest and the others at the file's durations (``--fastest``: every segment at
    its shortest), by the trajectory method (exact) or the path method."""
    from ..methods.cycle_capacity import cycle_cooling, cycle_fastest

    m = _checked(args, cycle)
    if method not in ("trajectory", "path"):
        raise PayloadError(f"a cycle's shortest durations are the trajectory method's (exact), "
                           f"the path method's (toppra) or the closed loop's (bisection); "
                           f"--method {method} is not built for them")  # fmt: skip
    arm = setup.arm
    if method == "path" and arm.drives.has_thermal:
        raise PayloadError("a cycle's heat is judged by the trajectory method; --method path "
                           "with continuous torques is not built")  # fmt: skip
    rows, period = cycle_fastest(arm, cycle, m, motor=setup.motor, limits=setup.task.limits,
                                 every=args.fastest, method=method)  # fmt: skip
    heat = None
    if period is not None and arm.drives.has_thermal:
        heat = _heat(*cycle_cooling(arm, rows, m), period)
    return _said(args, setup, cycle, rows, period, heat, f"the {method} method's")


def loop_times(args: argparse.Namespace, first: Setup, cycle, scenario: Scenario | None) -> int:
    """``--cycle F --method bisection --payload M``: each segment's shortest duration in the
    closed loop, in turn (:func:`payload.methods.cycle_loop_times.cycle_loop_fastest`), the
    law's gains from the setup's rule for the quickest carrying segment."""
    from ..methods.cycle_loop_times import loop_times_by_rule

    m = _checked(args, cycle)
    if args.method != "bisection":
        raise PayloadError(f"the closed loop's shortest cycle is a bisection on each segment's "
                           f"duration; --method {args.method} is for capacities")  # fmt: skip
    specs = {k: v for k, v in setup_specs(args).items() if k != "arm"}

    def rule(seg):
        task = dataclasses.replace(specs["task"], q0=list(seg.q0), qf=list(seg.qf),
                                   duration=seg.duration)  # fmt: skip
        return build(scenario, arm=first.arm, **{**specs, "task": task})

    found, seg, setup = loop_times_by_rule(first.arm, cycle, m, rule, motor=first.motor,
                                           limits=first.task.limits,
                                           every=args.fastest)  # fmt: skip
    heat = None
    if found.period is not None and setup.arm.drives.has_thermal:
        heat = _heat(found.rest, found.rest_joint, found.period)
    law = setup.law.replace("_", "-")
    return _said(args, setup, cycle, list(found.rows), found.period, heat,
                 f"the closed loop's (law {law}, its gains for segment {seg.name})")  # fmt: skip


def _heat(rest: float, joint: str | None, period: float) -> dict:
    return {"rest": rest if math.isfinite(rest) else None, "joint": joint,
            "period": period + rest if math.isfinite(rest) else None}  # fmt: skip


def _said(args: argparse.Namespace, setup: Setup, cycle, rows: list, period: float | None,
          heat: dict | None, whose: str) -> int:  # fmt: skip
    """The rows and the cycle time, as text or one JSON object; the exit code."""
    ok = period is not None and (heat is None or heat["period"] is not None)
    code = 0 if ok else 3
    if args.json:
        print(to_json({"status": "found" if ok else "infeasible",
                       "cycle": str(args.cycle), "payload": args.payload,
                       "period": period if heat is None else heat["period"],
                       "peak_period": period, "heat": heat,
                       "segments": [{"segment": s.name, "carry": s.carry, "dwell": s.dwell,
                                     **f.to_dict()} for s, f in rows]}))  # fmt: skip
        return code
    which = "shortest durations" if args.fastest else 'shortest durations where "fastest"'
    print(f"{setup.arm.name}: cycle {args.cycle}, carrying {args.payload:g} kg where it "
          f"carries; {whose} {which}")  # fmt: skip
    width = max(len(s.name) for s in cycle.segments)
    print(f"{'segment':{width}s}  {'carry':5s} {'shortest [s]':>13s} {'dwell':>6s}  binding")
    for s, f in rows:
        print(f"{s.name:{width}s}  {'yes' if s.carry else 'no':5s} {f.cell():>13s} "
              f"{s.dwell:6.3g}  {f.binding.short()}")  # fmt: skip
    if period is not None and heat is not None and heat["period"] is None:
        print(f"shortest cycle within the peak torques {period:.4f} s; resting at "
              f"{cycle.segments[-1].end} cannot cool {heat['joint']}: its holding torque there "
              "reaches its continuous torque", file=sys.stderr)  # fmt: skip
    elif period is not None and heat is not None:
        what = (f"a rest of {heat['rest']:.4f} s at {cycle.segments[-1].end} cools "
                f"{heat['joint']} to its continuous torque" if heat["rest"] > 0
                else "every joint's RMS torque within its continuous torque")  # fmt: skip
        print(
            f"shortest cycle within the peak torques {period:.4f} s; with the heat "
            f"{heat['period']:.4f} s ({what}; slower segments may cool in less time)"
        )
    elif period is not None and not cycle.fastest:
        print(f"shortest cycle {period:.4f} s (the file's: {cycle.period:g} s)")
    elif period is not None:
        print(f"cycle time {period:.4f} s ({len(cycle.fastest)} segments at their shortest)")
    else:
        bad = next(f for _, f in rows if f.duration is None)
        print(f"max-payload: infeasible: {bad.binding.reason}", file=sys.stderr)
    return code
