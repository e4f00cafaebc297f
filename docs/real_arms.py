"""The README's table of example-robot-data arms: one named task each, three capacities.

For each arm the task starts at the middle of every joint's range (0 where a joint has no
limit) and moves the three proximal joints by +0.5 rad each (-0.5 where +0.5 leaves the
range) in 3 s, with gravity, the URDF's motor capacity and its joint limits, the gripper
locked and the payload at the tip, ideal drives (the friction some URDFs carry, xarm7's and
z1's, set aside: docs/drives_table.py has the drives). The closed loop uses the default gain
rule (``adaptive.default_gains``, velocity-limited) with the estimate projected onto
[0, 1000] kg.

    python docs/real_arms.py [ARM ...]      # prints a Markdown table
    python docs/real_arms.py PATH/robot.xml  # an MJCF arm (robosuite's: docs/arms.md)

An argument ending in ``.xml`` is an MJCF model (its actuators' effort limits; ideal drives
here too, its damping and frictionloss set aside as a URDF's friction is).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from adaptive import default_gains
from payload import (
    InfeasibleAtZero,
    Task,
    feasibility,
    max_payload,
    optimal_capacity,
    quintic_capacity,
)
from payload.config.setup import from_options
from payload.methods.registry import run
from payload.problem.default_task import DURATION, goal_from, middle
from robot import Arm, Drives

ARMS = ("ur5", "ur10", "panda", "xarm7", "kinova", "z1")


def task_for(arm: Arm) -> Task:
    """The arm's default task (:mod:`payload.problem.default_task`, the rule this table made)."""
    start = middle(arm)
    return Task(start, goal_from(arm, start), DURATION)


IDEAL = {"friction_viscous": [0.0], "friction_coulomb": [0.0]}
"""The options that set a URDF's friction aside."""


def _source(name: str) -> dict:
    """The setup keywords of an arm: an MJCF file's path, or an example-robot-data name."""
    return {"mjcf": name} if name.endswith(".xml") else {"robot": name}


def _label(name: str) -> str:
    return f"{Path(name).parent.name} (MJCF)" if name.endswith(".xml") else name


def row(name: str) -> str:
    arm = Arm.from_mjcf(name) if name.endswith(".xml") else Arm.from_example_robot_data(name)
    arm = arm.with_drives(Drives.zero(arm.nv))
    task = task_for(arm)
    law = default_gains(arm, task.q0, task.qf).controller(bounds=(0.0, 1000.0))
    start = time.perf_counter()
    try:
        closed = max_payload(arm, law, task, upper=5.0, resolution=0.01)
        above = feasibility(arm, law, task, closed.bracket[1])
        closed_text = f"{closed.capacity:.2f}" + (" (>=)" if closed.at_least else "")
        closed_why = above.reason.split(";")[0]
    except InfeasibleAtZero as exc:
        closed_text, closed_why = "infeasible", str(exc).split(": ", 1)[-1][:60]
    try:
        traj = quintic_capacity(arm, task)
        traj_text, traj_why = (
            f"{traj.capacity:.2f}",
            f"{traj.binding_joint} at {traj.binding_time:.2f} s",
        )
    except InfeasibleAtZero as exc:
        traj_text, traj_why = "infeasible", str(exc)[:60]
    tracking = [_tracking(name, task, law) for law in ("dcal", "slotine_li")]
    opt = optimal_capacity(arm, task)
    if opt.capacity is not None:
        usage = np.abs(opt.tau) / arm.effort_limit
        k, i = np.unravel_index(np.argmax(usage), usage.shape)
        opt_text, opt_why = f"{opt.capacity:.2f}", f"{arm.joint_names[i]} at {opt.t[k]:.2f} s"
    else:
        opt_text, opt_why = opt.status.label, opt.reasons[0][:70]
    q0 = ", ".join(f"{x:.2f}" for x in task.q0)
    qf = ", ".join(f"{x:.2f}" for x in task.qf)
    wall = time.perf_counter() - start
    return (
        f"| {_label(name)} ({arm.nv}, {arm.payload_frame}) | ({q0}) → ({qf}) | {closed_text} | "
        f"{closed_why} | {tracking[0]} | {tracking[1]} | {traj_text} | {traj_why} | {opt_text} | "
        f"{opt_why} | {wall:.0f} s |"
    )


def _tracking(name: str, task: Task, law: str) -> str:
    """The closed-loop capacity of a tracking law along the quintic, with its share of the
    trajectory capacity."""
    setup = from_options(
        **_source(name), q0=task.q0.tolist(), qf=task.qf.tolist(), duration=task.duration, law=law,
        resolution=0.05, **IDEAL,
    )  # fmt: skip
    answer = run(setup, "bisection")
    return answer.cell()


def main(names: list[str]) -> None:
    print(
        "| arm (joints, payload frame) | q0 → qf [rad], 3 s | adaptive-pd [kg] | what stops it "
        "| dcal [kg] | slotine-li [kg] | trajectory [kg] | binding | optimal [kg] | binding "
        "| time |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in names or ARMS:
        print(row(name), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
