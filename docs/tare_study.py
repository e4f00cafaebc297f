"""The tare log against model error, at the identify issue's target (docs/identify.md).

For each arm and seed: the robot is its URDF with every link's mass and inertia off by up to
±5 % (uniform, per link), friction the model lacks (per joint: viscous U(0.1, 0.6) N m s/rad
and Coulomb U(0.3, 1.3) N m, smoothed as f_c tanh(q̇ / 0.05): the size of Gaz et al.'s
identified Panda friction), torque noise of 1 % of each joint's effort limit (and 1e-5 rad on
the positions). The same 20 s excitation is logged loaded (the load below, appended to the
payload frame's joint as a body by Pinocchio) and empty (shifted by 7.3 ms), at 500 Hz; the
load is identified against the nominal URDF from the loaded log alone and with the tare.

    python docs/tare_study.py            # ur5, panda, ur10; seeds 0-9 (about 2 minutes)
    python docs/tare_study.py --seeds 3  # fewer

Prints a row per arm: the worst mass error (%) and COG error (mm) over the seeds with the
tare, the statuses without it, and the worst mass error without it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from payload.identification import excitation, identify, log_from_arrays
from robot import Arm

MASS, COM = 1.8, np.array([0.02, -0.03, 0.09])
INERTIA = np.array([[0.021, 0.002, -0.001], [0.002, 0.032, 0.003], [-0.001, 0.003, 0.016]])
RATE, SHIFT, NOISE = 500.0, 0.0073, 0.01


def perturbed(arm: Arm, rng: np.random.Generator) -> pin.Model:
    """The arm's model with every link's mass and inertia off by up to ±5 %."""
    model = arm.model.copy()
    for j in range(1, model.njoints):
        body = model.inertias[j]
        scale = 1.0 + rng.uniform(-0.05, 0.05)
        model.inertias[j] = pin.Inertia(
            body.mass * scale, body.lever.copy(), np.asarray(body.inertia) * scale
        )
    return model


def logs(arm: Arm, motion, seed: int):
    """(loaded log, tare log) of the same excitation on a perturbed arm."""
    rng = np.random.default_rng(seed)
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    true = perturbed(arm, rng)
    loaded = true.copy()
    frame = loaded.frames[arm.payload_frame_id]
    loaded.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA), frame.placement)
    viscous = rng.uniform(0.1, 0.6, arm.nv)
    coulomb = rng.uniform(0.3, 1.3, arm.nv)
    friction = viscous * v + coulomb * np.tanh(v / 0.05) + arm.drives.friction(v)

    def torques(model: pin.Model) -> np.ndarray:
        data = model.createData()
        tau = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
        return tau + friction + rng.normal(size=tau.shape) * NOISE * arm.effort_limit

    def positions() -> np.ndarray:
        return q + rng.normal(scale=1e-5, size=q.shape)

    log = log_from_arrays(arm, t, positions(), torques(loaded))
    tare = log_from_arrays(arm, t + SHIFT, positions(), torques(true))
    return log, tare


def study(name: str, seeds: int) -> dict:
    arm = Arm.from_example_robot_data(name)
    motion = excitation(arm, 20.0, payload_guess=2.0)
    rows = []
    for seed in range(seeds):
        log, tare = logs(arm, motion, seed)
        alone = identify(arm, log)
        found = identify(arm, log, tare=tare)
        rows.append(
            (
                found.status,
                100 * abs(found.mass - MASS) / MASS if found.mass is not None else np.inf,
                1e3 * np.abs(found.com - COM).max() if found.com is not None else np.inf,
                alone.status,
                100 * abs(alone.mass - MASS) / MASS if alone.mass is not None else np.inf,
            )
        )
    return {
        "arm": name,
        "tare statuses": sorted({r[0] for r in rows}),
        "tare mass %": max(r[1] for r in rows),
        "tare COG mm": max(r[2] for r in rows),
        "alone statuses": sorted({r[3] for r in rows}),
        "alone mass %": max(r[4] for r in rows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--arms", default="ur5,panda,ur10")
    args = parser.parse_args()
    print(f"{'arm':6s} {'seeds':>5s} {'tare: status':>14s} {'mass %':>7s} {'COG mm':>7s} "
          f"{'alone: status':>26s} {'mass %':>7s} {'time':>6s}")  # fmt: skip
    for name in args.arms.split(","):
        start = time.perf_counter()
        r = study(name, args.seeds)
        print(f"{name:6s} {args.seeds:5d} {','.join(r['tare statuses']):>14s} "
              f"{r['tare mass %']:7.3f} {r['tare COG mm']:7.3f} "
              f"{','.join(r['alone statuses']):>26s} {r['alone mass %']:7.3f} "
              f"{time.perf_counter() - start:5.0f}s", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
