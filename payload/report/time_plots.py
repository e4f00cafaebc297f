"""Figures of a run at the capacity (q, q̇, τ, θ̂ against time, like the paper's Figs. 4-7)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from adaptive import SimulationResult
from robot.files import write_bytes_atomic

from ..exceptions import PayloadError


def _pyplot():
    """pyplot, with whatever backend the session has: a notebook keeps its inline figures
    (the ``max-payload`` command selects Agg itself, before any figure)."""
    import matplotlib.pyplot as plt

    return plt


def plot_run(run: SimulationResult, title: str = "", task_duration: float | None = None):
    """A 4-panel matplotlib figure of a simulation: q, q̇, τ (with the capacity), θ̂."""
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9.0), sharex=True, constrained_layout=True)
    names = run.arm.joint_names
    bounds = run.motor.bounds(run.v) if run.motor is not None else None
    for i, name in enumerate(names):
        axes[0].plot(run.t, run.q[:, i], label=name)
        axes[1].plot(run.t, run.v[:, i], label=name)
        line = axes[2].plot(run.t, run.tau[:, i], label=f"{name} applied")[0]
        if bounds is not None:
            for b in bounds:
                axes[2].plot(run.t, b[:, i], ":", color=line.get_color(), lw=0.8)
    qd = run.reference.sample(run.t)[0]
    for i in range(len(names)):
        axes[0].plot(run.t, qd[:, i], "--", color="0.5", lw=0.8)
    if run.theta_hat is not None:
        axes[3].plot(run.t, run.theta_hat, label="estimate θ̂")
    axes[3].axhline(run.payload, color="0.3", ls="--", lw=0.8, label=f"true {run.payload:.3g} kg")
    labels = ["q [rad]", "q̇ [rad/s]", "τ [N m]", "θ̂ [kg]"]
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if task_duration is not None:
            ax.axvline(task_duration, color="0.6", lw=0.8)
    axes[0].legend(loc="best", fontsize=8)
    axes[2].legend(loc="best", fontsize=8)
    axes[3].legend(loc="best", fontsize=8)
    axes[3].set_xlabel("t [s]")
    fig.suptitle(title or f"payload {run.payload:.3g} kg")
    return fig


def plot_motion(
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    joint_names: list[str],
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    title: str = "",
):
    """A 3-panel figure (q, q̇, τ against t) of a planned motion (optimal or quintic)."""
    t = np.asarray(t, dtype=float)
    q, v, tau = (np.asarray(x, dtype=float) for x in (q, v, tau))
    want = (t.shape[0] if t.ndim == 1 else -1, len(joint_names))
    series = {"q": q, "v": v, "tau": tau}
    if bounds is not None:
        series |= {
            "the lower bound": np.asarray(bounds[0]),
            "the upper bound": np.asarray(bounds[1]),
        }
    for name, x in series.items():
        if t.ndim != 1 or x.shape != want:
            raise PayloadError(
                f"{name} must have shape (len(t), joints) = {want} for t of shape {t.shape}, "
                f"got {x.shape}"
            )
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.0), sharex=True, constrained_layout=True)
    for i, name in enumerate(joint_names):
        axes[0].plot(t, q[:, i], label=name)
        axes[1].plot(t, v[:, i], label=name)
        line = axes[2].plot(t, tau[:, i], label=name)[0]
        if bounds is not None:
            for b in bounds:
                axes[2].plot(t, b[:, i], ":", color=line.get_color(), lw=0.8)
    for ax, label in zip(axes, ["q [rad]", "q̇ [rad/s]", "τ [N m]"], strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[2].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure atomically (PNG by the suffix) and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi)
    _pyplot().close(fig)
    return write_bytes_atomic(path, buf.getvalue())
