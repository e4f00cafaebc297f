"""Regenerate the README's figures: ``python docs/make_figures.py``.

- ``docs/fig5_capacity.png``: q, q̇, τ and θ̂ at the closed-loop capacity of Fig. 5's path.
- ``docs/capacities.png``: closed-loop, quintic-trajectory, path and optimal capacities of every
  scenario beside the paper's numbers.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a script writing files

import matplotlib.pyplot as plt
import numpy as np

from payload import load_scenarios
from payload.methods.registry import capacity
from payload.report.time_plots import plot_run, save_figure

HERE = Path(__file__).parent


def main() -> None:
    scenarios = load_scenarios()
    sc = scenarios["fig5"]
    res = capacity(sc.arm(), sc.task(), "bisection", controller=sc.controller(), upper=sc.upper)
    fig = plot_run(
        res.motion.simulation,
        f"{sc.title}: closed-loop {res.title()} (paper: {sc.paper_capacity})",
        task_duration=sc.duration,
    )
    print(save_figure(fig, HERE / "fig5_capacity.png"))

    names = sorted(scenarios)
    rows = []
    for name in names:
        s = scenarios[name]
        answers = [
            capacity(s.arm(), s.task(), method, controller=s.controller(), upper=s.upper)
            for method in ("bisection", "trajectory", "path", "optimal")
        ]
        values = [a.capacity if a.status != "infeasible_at_zero" else 0.0 for a in answers]
        rows.append((*values, s.paper_capacity))
    fig, ax = plt.subplots(figsize=(7.5, 3.8), constrained_layout=True)
    x = np.arange(len(names))
    labels = [
        "closed loop (adaptive PD)",
        "quintic trajectory",
        "time-optimal path (toppra)",
        "optimal control",
        "paper",
    ]
    for k, label in enumerate(labels):
        values = [r[k] for r in rows]
        bars = ax.bar(x + (k - 2) * 0.16, values, 0.16, label=label)
        for b, val in zip(bars, values, strict=True):
            if val == 0:
                ax.text(
                    b.get_x() + b.get_width() / 2,
                    0.6,
                    "infeasible",
                    rotation=90,
                    ha="center",
                    va="bottom",
                    fontsize=7,
                )
    ax.set_xticks(x, [scenarios[n].title.split(":")[0] for n in names])
    ax.set(ylabel="maximum payload [kg]", yscale="log", ylim=(0.5, 400))
    ax.legend(fontsize=8, ncols=2)
    ax.grid(axis="y", alpha=0.3)
    print(save_figure(fig, HERE / "capacities.png"))


if __name__ == "__main__":
    main()
