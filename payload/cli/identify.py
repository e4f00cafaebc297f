"""``max-payload identify``: the payload's mass, centre of gravity and inertia from a log of
joint positions and torques; ``max-payload excite``: a motion to log for it
(:mod:`payload.identification`).

The arm options are ``max-payload``'s (``--robot``, ``--urdf``, ``--payload-frame``,
``--lock``, ...; without them the paper's arm). One line on a bad input or log (exit 2).
``identify`` exits 0 when every parameter is identified and 3 when the log leaves some
unidentified (they are named, and not given).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .args import Parser, _options, add_options, count, floats, number, within
from .common import arm_of, run_command

EXIT_PARTIAL = 3


def _arm_parser(prog: str, description: str) -> Parser:
    p = Parser(prog=prog, description=description)
    add_options(p, [o for o in _options() if o.spec and o.spec.startswith("arm.")])
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    return p


def _arm(args: argparse.Namespace, prog: str):
    from ..config.scenarios import DEFAULT_SCENARIO, get_scenario

    custom = any(x is not None for x in (args.urdf, args.mjcf, args.robot))
    return arm_of(args, None if custom else get_scenario(DEFAULT_SCENARIO), prog)


def build_identify_parser() -> Parser:
    p = _arm_parser(
        "max-payload identify",
        "Identify the payload (mass, centre of gravity, inertia about it, in the payload "
        "frame) from a log of the arm's motion: a CSV with t, one column per joint (its "
        "position), tau_<joint> and optionally v_<joint>, a_<joint>. Exit 0 identified, 2 bad "
        "input, 3 partial (some parameters not identifiable, too few samples) or model "
        "mismatch (the log shows torque the model cannot explain: no answer).",
    )
    p.add_argument(
        "--log", type=Path, required=True,
        help="the log: the toolkit's CSV, a ROS 2 bag (folder, .mcap or .db3: /joint_states) "
        "or a UR RTDE recording (told apart by what they are)",
    )  # fmt: skip
    p.add_argument("--topic", help="a ROS 2 bag's JointState topic (default /joint_states)")
    p.add_argument("--torque-constant", type=floats,
                   help="an RTDE log's torque from actual_current_<i> times these N m/A (one "
                   "per joint, or one for all; default: target_moment_<i>)")  # fmt: skip
    p.add_argument("--describe-log", action="store_true",
                   help="print what the log holds (format, joints, rate, duration, gaps) "
                   "and stop")  # fmt: skip
    p.add_argument(
        "--cutoff", type=number,
        help="Hz: the low-pass filter's cut-off where velocities and accelerations are "
        "estimated (default: 10 Hz, at most a tenth of the sampling rate)",
    )  # fmt: skip
    p.add_argument(
        "--friction", action="store_true",
        help="fit a viscous and a Coulomb friction coefficient and a rotor inertia per joint "
        "alongside",
    )  # fmt: skip
    p.add_argument(
        "--model-error", type=within(number, 0.0, 1.0, ""), default=None, metavar="SHARE",
        help="without --tare: the share by which each link's mass and inertia may be off the "
        "URDF's (one σ), counted in the σ (default 0.02; 0: the noise's alone)",
    )  # fmt: skip
    p.add_argument(
        "--tare", type=Path,
        help="the same excitation logged without the load (a CSV as --log): the payload is "
        "fitted to the difference, where the model's error and the friction cancel",
    )  # fmt: skip
    return p


def build_excite_parser() -> Parser:
    p = _arm_parser(
        "max-payload excite",
        "An exciting motion for identifying the payload (a windowed Fourier series per "
        "joint, at rest at both ends, within the position, velocity and torque limits), "
        "written as CSV (t, <joint>, v_<joint>, a_<joint>) to run on the robot and log.",
    )
    p.add_argument("--duration", type=within(number, 0.1, 3600.0, "s"), default=20.0,
                   help="s, 0.1 to 3600 (default 20)")  # fmt: skip
    p.add_argument("--out", type=Path, required=True, help="the CSV to write")
    p.add_argument("--rate", type=within(number, 1.0, 10_000.0, "Hz"), default=500.0,
                   help="Hz: its samples, 1 to 10000 (default 500)")  # fmt: skip
    p.add_argument(
        "--payload-guess", type=number, default=0.0,
        help="kg at the payload frame the torque limits are checked with (default 0)",
    )  # fmt: skip
    p.add_argument("--harmonics", type=within(count, 1, 50), default=4,
                   help="per joint, 1 to 50 (default 4)")  # fmt: skip
    p.add_argument("--seed", type=within(count, 0, 2**32 - 1), default=0,
                   help="of the random search, 0 to 2^32 - 1 (default 0)")  # fmt: skip
    p.add_argument(
        "--urscript",
        type=Path,
        help="also write the motion as a UR program (movej to the start, a servoj "
        "per controller cycle) to run it twice, without and with the payload",
    )
    p.add_argument("--ur-rate", type=number, default=500.0,
                   help="Hz: the UR controller's cycle for --urscript, 500 (e-Series, the "
                        "default) or 125 (CB3)")  # fmt: skip
    return p


def identify_main(argv: Sequence[str]) -> int:
    return run_command(build_identify_parser(), list(argv), _identify, "max-payload identify")


def excite_main(argv: Sequence[str]) -> int:
    return run_command(build_excite_parser(), list(argv), _excite, "max-payload excite")


def _identify(args: argparse.Namespace) -> int:
    from ..identification import identify
    from ..identification.formats import read_any, summary

    arm = _arm(args, "max-payload identify")
    options = {"topic": args.topic, "torque_constant": args.torque_constant}
    log = read_any(args.log, arm, **options)
    if args.describe_log:
        print("\n".join(summary(args.log, arm, log).lines()))
        return 0
    tare = None if args.tare is None else read_any(args.tare, arm, **options)
    more = {} if args.model_error is None else {"model_error": args.model_error}
    found = identify(arm, log, friction=args.friction, cutoff=args.cutoff, tare=tare, **more)
    code = 0 if found.identified else EXIT_PARTIAL
    if args.json:
        print(json.dumps({"arm": arm.name, "payload_frame": arm.payload_frame,
                          **found.to_dict()}))  # fmt: skip
        return code
    print(f"{arm.name}, payload at {arm.payload_frame}: {found.samples} samples"
          + (f", filtered at {found.cutoff:g} Hz" if found.cutoff else "")
          + (", less the tare log" if found.mode == "tare" else "")
          + f", condition number {found.condition:.3g} (columns scaled to unit norm; "
          f"{found.condition_unscaled:.3g} unscaled)")  # fmt: skip
    for line in _table(found):
        print(line)
    for note in found.notes:
        print(f"note: {note}")
    if found.mismatch:
        print("model mismatch: " + "; ".join(found.mismatch))
    for limit in found.limits:
        print(f"partial: {limit}")
    if found.not_identifiable:
        print("not identifiable from this log: " + ", ".join(found.not_identifiable)
              + " (a motion that moves more joints excites them: max-payload excite)")  # fmt: skip
    load = found.load()
    if load is not None:
        print(f"KUKA: {load.kuka_line()}")
        print(f"UR:   {load.ur()}")
    return code


def _table(found) -> list[str]:
    def value(x, s, digits):
        if x is None:
            return "not identified"
        return f"{x:.{digits}f} ± {s:.{digits}f}"

    rows = [("mass [kg]", value(found.mass, found.std["mass"], 4))]
    axes = ("x", "y", "z")
    for i, a in enumerate(axes):
        c = None if found.com is None else 1000.0 * found.com[i]
        s = None if found.std["com"] is None else 1000.0 * found.std["com"][i]
        rows.append((f"com {a} [mm]", value(c, s, 2)))
    for i, name in enumerate(("ixx", "iyy", "izz", "ixy", "ixz", "iyz")):
        c = None if found.inertia is None else found.inertia[i]
        s = None if found.std["inertia"] is None else found.std["inertia"][i]
        rows.append((f"{name} [kg m^2]", value(c, s, 6)))
    for joint, rms in found.residual_rms.items():
        rows.append((f"residual rms {joint}", f"{rms:.4g}"))
    if found.friction:
        armature = found.armature or {}
        for joint, (fv, fc) in found.friction.items():
            ja = armature.get(joint)
            rotor = "not excited" if ja is None else f"{ja:.4g} kg m^2"
            rows.append((f"friction {joint}",
                         f"viscous {fv:.4g}, Coulomb {fc:.4g}; rotor inertia {rotor}"))  # fmt: skip
    width = max(len(r[0]) for r in rows)
    return [f"{k:<{width}s}  {v}" for k, v in rows]


MAX_EXCITE_SAMPLES = 1_000_000
"""The most samples ``excite`` writes (as a log may hold: a 500 Hz excitation of 33 min)."""


def _excite(args: argparse.Namespace) -> int:
    from ..exceptions import PayloadError
    from ..identification import excitation, write_log

    arm = _arm(args, "max-payload excite")
    for flag, out in (("--out", Path(args.out)), ("--urscript", args.urscript)):
        if out is None:
            continue
        if out.is_dir():
            raise PayloadError(f"{flag} {out} is a folder; give the file to write")
        if not out.parent.is_dir():
            raise PayloadError(f"{flag} {out}: no folder {out.parent} (it is not created)")
    if args.urscript is not None and arm.nv != 6:
        raise PayloadError(f"--urscript drives the six joints of a UR arm; {arm.name} has "
                           f"{arm.nv}")  # fmt: skip
    if args.urscript is not None and args.ur_rate not in (125.0, 500.0):
        raise PayloadError(f"--ur-rate must be 125 (CB3) or 500 (e-Series) Hz, got "
                           f"{args.ur_rate:g}")  # fmt: skip
    if args.duration * args.rate > MAX_EXCITE_SAMPLES:
        raise PayloadError(
            f"--duration {args.duration:g} s at --rate {args.rate:g} Hz is "
            f"{args.duration * args.rate:.3g} samples, more than the {MAX_EXCITE_SAMPLES} accepted"
        )
    motion = excitation(arm, args.duration, harmonics=args.harmonics,
                        payload_guess=args.payload_guess, seed=args.seed)  # fmt: skip
    t = motion.times(args.rate)
    q, v, a = motion.sample(t)
    write_log(args.out, arm, t, q, v=v, a=a)
    if args.urscript is not None:
        from robot.files import write_text_atomic

        from ..identification.urscript import ur_script

        write_text_atomic(args.urscript, ur_script(arm, motion.sample, motion.duration,
                                                   args.ur_rate))  # fmt: skip
    speed = float(np.max(np.abs(v) / arm.velocity_limits))
    effort = float(np.max(np.abs(arm.torques(q, v, a, args.payload_guess)) / arm.effort_limit))
    summary = {"out": str(args.out), "samples": int(t.size), "duration": motion.duration,
               "condition": motion.condition, "peak_speed_usage": speed,
               "peak_effort_usage": effort,
               "urscript": None if args.urscript is None else str(args.urscript)}  # fmt: skip
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {args.out}: {t.size} samples over {motion.duration:g} s; condition "
              f"number {motion.condition:.3g}; peak speed {100 * speed:.0f} % and effort "
              f"{100 * effort:.0f} % of the limits (with {args.payload_guess:g} kg)")  # fmt: skip
        if args.urscript is not None:
            print(f"wrote {args.urscript}: the UR program of the same motion, a servoj every "
                  f"{1000 / args.ur_rate:g} ms")  # fmt: skip
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(identify_main(sys.argv[1:]))
