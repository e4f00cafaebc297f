"""The README's map figures: the paper's arm over its workspace for Fig. 5's duration (three
methods, the paper's capacities as contours), its capacity against T (all methods) and the
motors three payloads need (torque, speed, power per joint).

    python docs/make_maps.py [--optimal]   # map_workspace.png, map_duration.png, map_motors.png

The workspace figure shows the closed loop and the trajectory capacity; ``--optimal`` adds
the optimal method (its refined meshes make the 961-cell map take well over 15 minutes on
2 cores).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

from payload.maps import duration_map, motors_map, workspace_map
from payload.maps.figures import plot_duration, plot_motors, plot_workspace
from payload.report.time_plots import save_figure

HERE = Path(__file__).resolve().parent


def main() -> None:
    matplotlib.use("Agg")
    methods = ("bisection", "trajectory") + (("optimal",) if "--optimal" in sys.argv else ())
    ws = workspace_map(methods, grid="31x31")
    print("workspace:", ws.status, ws.counts, f"{ws.wall_time:.1f} s")
    save_figure(plot_workspace(ws, contours=(2.5, 5.0, 5.5, 5.9), vmax=60),
                HERE / "map_workspace.png", dpi=90)  # fmt: skip
    du = duration_map(durations="0.6:3:0.1")
    print("duration:", du.status, du.counts, f"{du.wall_time:.1f} s")
    for method in du.definition.methods:
        print(f"  {method}: falls at {du.decreases(method) or 'nowhere'}")
    save_figure(plot_duration(du), HERE / "map_duration.png", dpi=90)
    mo = motors_map(("trajectory", "bisection"), payloads=[2.0, 5.0, 10.0])
    print("motors:", mo.status, mo.counts, f"{mo.wall_time:.1f} s")
    save_figure(plot_motors(mo), HERE / "map_motors.png", dpi=70)


if __name__ == "__main__":
    main()
