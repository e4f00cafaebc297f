"""The README's drives table: each method's capacity without and with the drive on three arms.

- ur5: example-robot-data's URDF (no drive data) with an *assumed* drive, stated as such:
  viscous 1 N m s/rad, Coulomb 2 % of the peak torque, rotor inertia 0.5 kg m² on the
  three large joints and 0.1 on the wrists (no published UR5 values);
- panda: the FR3's published reflected inertias (0.606, 0.606, 0.462, 0.462, 0.206 x3 kg m²)
  and Gaz et al. 2019's identified friction: their sigmoid φ1 / (1 + e^(-φ2 (q̇ + φ3))) less its
  value at rest is f_c tanh(φ2 (q̇ + φ3) / 2) + const with f_c = φ1 / 2; taken as f_c = φ1 / 2
  and v_s = 2 / φ2 per joint (the offset φ3, 0.004-0.046 rad/s, left out);
- xarm7: its URDF's own <dynamics> (viscous 2-10 N m s/rad, Coulomb 1 N m).

Each on its default task (payload.problem.default_task) run in 1 s (not 3 s: in 3 s holding the
payload at q0 binds every method on ur5 and panda), gravity on, the URDF's motors and limits;
the closed loop with DCAL along the quintic (the default gain rule), in continuous time and,
with the drive, sampled at the arm's controller rate with a zero-order hold (UR 500 Hz,
Franka 1 kHz, xArm 250 Hz; the gain rule bounded by the rate). The thermal columns: with a
continuous torque of half the peak (assumed) and the move repeated with a dwell of 1 s at its
end, the largest RMS over continuous torque at the trajectory capacity with the drive (above
1: the peak allows what the motor's heat does not), and the trajectory method's thermal
capacity.

    python docs/drives_table.py            # prints a Markdown table (about a minute)
"""

from __future__ import annotations

import sys

from payload.config.setup import from_options
from payload.methods.registry import run
from payload.problem.default_task import goal_from, middle
from payload.problem.thermal import thermal_report
from robot import Arm

GAZ_PHI1 = [0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489]
GAZ_PHI2 = [5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336]
FR3_ARMATURE = [0.606, 0.606, 0.462, 0.462, 0.206, 0.206, 0.206]
RATE = {"ur5": 500.0, "panda": 1000.0, "xarm7": 250.0}
"""Hz: each maker's controller rate (UR's RTDE 500 Hz, Franka's FCI 1 kHz, xArm 250 Hz)."""
METHODS = ("bisection", "trajectory", "path", "static", "optimal")


def drive_options(name: str, arm: Arm) -> dict:
    """The drive of the table's row (see the module), as options."""
    if name == "ur5":
        peak = arm.effort_limit
        return {"friction_viscous": [1.0], "friction_coulomb": list(0.02 * peak),
                "armature": [0.5, 0.5, 0.5, 0.1, 0.1, 0.1]}  # fmt: skip
    if name == "panda":
        return {"friction_coulomb": [p / 2 for p in GAZ_PHI1], "armature": FR3_ARMATURE,
                "friction_width": [2 / p for p in GAZ_PHI2]}  # fmt: skip
    return {}  # xarm7: its URDF's


def ideal_options(arm: Arm) -> dict:
    return {"friction_viscous": [0.0], "friction_coulomb": [0.0], "armature": [0.0]}


def row(name: str) -> str:
    arm = Arm.from_example_robot_data(name)
    start = middle(arm)
    task = {"q0": start.tolist(), "qf": goal_from(arm, start).tolist(), "duration": 1.0}
    cells = []
    for drive in (ideal_options(arm), drive_options(name, arm)):
        setup = from_options(robot=name, law="dcal", **task, **drive)
        cells.append({m: run(setup, m) for m in METHODS})
    sampled = from_options(robot=name, law="dcal", **task, **drive_options(name, arm),
                           control_rate=RATE[name])  # fmt: skip
    at_rate = run(sampled, "bisection")
    hot = from_options(robot=name, **task, **drive_options(name, arm),
                       continuous_torque=list(0.5 * arm.effort_limit), dwell=1.0)  # fmt: skip
    thermal = run(hot, "trajectory")
    motion = cells[1]["trajectory"].motion
    use = "-"
    if motion is not None:
        report = thermal_report(hot.arm, motion.t, motion.q, motion.tau, motion.payload, 1.0)
        use = f"{max(j['ratio'] for j in report['joints'].values()):.2f}"
    columns = [f"{a[m].cell()} → {b[m].cell()}" for m in METHODS for a, b in [cells]]
    columns.insert(1, f"{at_rate.cell()} ({RATE[name]:g} Hz)")
    return (f"| {name} | " + " | ".join(columns)
            + f" | {use} | {thermal.cell()} ({thermal.binding.kind}) |")  # fmt: skip


def main(names: list[str]) -> None:
    print("| arm | closed loop (dcal) | sampled, with the drive | trajectory | path | static | "
          "optimal | RMS use | thermal |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name in names or ("ur5", "panda", "xarm7"):
        print(row(name), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
