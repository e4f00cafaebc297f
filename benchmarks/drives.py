"""Benchmark: the compiled closed loop with a drive (friction and rotor inertia), and with the
drive and a sampled controller (1 kHz and 500 Hz, zero-order hold), against the same loop
without either, on a UR5, interleaved in one run.

One 1.8 s run along a quintic (UR5, 1.5 s, 3 kg) under DCAL and under the paper's law; the
drive: viscous 0.5 N m s/rad, Coulomb 1 N m (v_s 0.05 rad/s) and 0.3 kg m² of rotor inertia
on every joint. Prints the median wall time over repeats and the right-hand-side
evaluations, by fixed-step RK4 (1 ms: the same evaluations with and without, so the ratio is
the drive's cost per evaluation; the issue's figure: within 1.5x) and by Dormand-Prince (the
default; there the drive changes the steps the error control takes: the rotor inertia makes
the light wrists slower, the friction near rest stiffer).

    python benchmarks/drives.py [--repeats 21]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from adaptive import AdaptivePD, Sampling, quintic, simulate
from adaptive.tracking import DesiredCompensation
from robot import Arm, Drives

Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
QF = Q0 + np.array([0.6, 0.4, -0.4, 0.3, 0.2, 0.5])
DURATION, PAYLOAD = 1.5, 3.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    base = Arm.from_example_robot_data("ur5")
    n = base.nv
    drive = Drives.zero(n)
    for field, value in (("viscous", 0.5), ("coulomb", 1.0), ("armature", 0.3)):
        drive = drive.set(field, dict.fromkeys(range(n), value), "option")
    driven = base.with_drives(drive)
    configs = {
        "ideal": (base, None),
        "drive": (driven, None),
        "drive 1 kHz": (driven, Sampling(1000.0)),
        "drive 500 Hz": (driven, Sampling(500.0)),
    }
    laws = {
        "dcal": DesiredCompensation(np.full(n, 300.0), np.full(n, 40.0), np.full(n, 5.0), 0.5),
        "adaptive-pd": AdaptivePD(np.full(n, 400.0), np.full(n, 60.0), 0.5, 1.0),
    }
    ref = quintic(Q0, QF, DURATION)
    print(f"UR5, {DURATION + 0.3:g} s along a quintic, {PAYLOAD:g} kg; repeats {args.repeats}")
    for method in ("rk4", "dopri5"):
        for name, law in laws.items():
            times: dict[str, list[float]] = {k: [] for k in configs}
            nfev = {}
            for _ in range(args.repeats):
                for key, (arm, sampling) in configs.items():  # interleaved
                    start = time.perf_counter()
                    run = simulate(arm, law, Q0, ref, DURATION + 0.3, payload=PAYLOAD,
                                   engine="compiled", method=method, sampling=sampling)  # fmt: skip
                    times[key].append(time.perf_counter() - start)
                    nfev[key] = run.nfev
            ideal = statistics.median(times["ideal"])
            cells = [f"ideal {1e3 * ideal:6.2f} ms ({nfev['ideal']} evaluations)"]
            for key in list(configs)[1:]:
                value = statistics.median(times[key])
                cells.append(f"{key} {1e3 * value:6.2f} ms ({nfev[key]}): {value / ideal:.2f}x")
            print(f"  {method:6s} {name:12s} " + "; ".join(cells))


if __name__ == "__main__":
    main()
