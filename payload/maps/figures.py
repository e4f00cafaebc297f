"""Figures of maps: the workspace heat map, the capacity against T, the motors needed.

Each returns a matplotlib Figure made with pyplot under the session's own backend (a
notebook keeps its inline figures; ``max-payload map`` selects Agg itself).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .result import MapResult


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def plot_workspace(
    result: MapResult,
    methods: Sequence[str] | None = None,
    contours: Sequence[float] = (),
    vmax: float | None = None,
    shared_scale: bool = False,
):
    """The capacity (kg) over the plane of a workspace map, one panel per method, each with
    its own colour scale (``shared_scale``: one for all) up to ``vmax``, default the 95th
    percentile of the panel's cells (the cells next to the start carry far more than the
    rest).

    Cells the arm cannot reach (or only outside its joint limits) are white, cells infeasible
    even without payload dark grey, cells without an answer (not converged, out of budget,
    failed) hatched, as the legend says; the reach boundary is the black line around the
    reachable cells, the start is the white star; ``contours`` (kg) are drawn as labelled
    lines.
    """
    plt = _pyplot()
    definition = result.definition
    methods = list(methods or definition.methods)
    grid = definition.grid
    fig, axes = plt.subplots(
        1, len(methods), figsize=(4.6 * len(methods) + 0.8, 4.4), squeeze=False,
        constrained_layout=True,
    )  # fmt: skip
    planes = [result.plane(m) for m in methods]

    def top_of(chosen) -> float:  # a few huge cells near the start: the 95th percentile
        values = np.concatenate([c[np.isfinite(c)] for _, _, c, _ in chosen] + [np.zeros(1)])
        return vmax or max(1e-3, float(np.percentile(values, 95)))

    shared = top_of(planes)
    axis_names = grid["axes"]
    start = grid["start_position"]
    index = {"x": 0, "y": 1, "z": 2}
    image = None
    for ax, method, (u, v, capacity, status) in zip(axes[0], methods, planes, strict=True):
        reachable = ~np.isin(status, ["unreachable", "outside_limits", "missing"])
        shown = np.where(status == "infeasible_at_zero", np.nan, capacity)
        top = shared if shared_scale else top_of([(u, v, capacity, status)])
        image = ax.pcolormesh(u, v, shown, shading="nearest", cmap="viridis", vmin=0, vmax=top)
        if not shared_scale:
            fig.colorbar(image, ax=ax, label="capacity [kg]", shrink=0.9, extend="max")
        grey = np.where(status == "infeasible_at_zero", 1.0, np.nan)
        ax.pcolormesh(u, v, grey, shading="nearest", cmap="Greys", vmin=0, vmax=1.6)
        failed = reachable & np.isnan(capacity) & (status != "infeasible_at_zero")
        if failed.any():
            ax.contourf(
                u, v, failed.astype(float), levels=[0.5, 1.5], colors="none", hatches=["xx"]
            )
        if reachable.any() and not reachable.all():
            ax.contour(u, v, reachable.astype(float), levels=[0.5], colors="k", linewidths=1.2)
        finite = np.where(np.isfinite(shown), shown, 0.0)
        if contours and np.isfinite(shown).any():
            lines = ax.contour(u, v, finite, levels=sorted(contours), colors="w", linewidths=1.0)
            ax.clabel(lines, fmt="%g kg", fontsize=8)
        _computed_marks(ax, result, method, u, v)
        ax.plot(
            start[index[axis_names[0]]],
            start[index[axis_names[1]]],
            "*",
            ms=14,
            mfc="w",
            mec="k",
            label="start",
        )
        ax.set_aspect("equal")
        ax.set_xlabel(f"{axis_names[0]} [m]")
        ax.set_ylabel(f"{axis_names[1]} [m]")
        ax.set_title(f"{method}")
    if shared_scale:
        fig.colorbar(image, ax=list(axes[0]), label="capacity [kg]", shrink=0.9, extend="max")
    _cell_legend(fig)
    gap = "\n" if len(methods) == 1 else " "  # one panel is too narrow for one line
    fig.suptitle(
        f"{definition.arm}: capacity from the start (star){gap}to each goal in "
        f"{definition.start[2]:g} s"
    )
    return fig


def _computed_marks(ax, result: MapResult, method: str, u: np.ndarray, v: np.ndarray) -> None:
    """A refined map's computed cells as small dots (the others are interpolated,
    :mod:`payload.maps.refine`); nothing on a uniform map."""
    rows = result.method(method).set_index("cell")
    if "refined" not in rows:
        return
    k = len(result.definition.methods)
    cells = np.arange(u.size * v.size) * k + result.definition.methods.index(method)
    computed = (rows["refined"].reindex(cells) == "computed").to_numpy()
    mask = computed.reshape(u.size, v.size).T
    uu, vv = np.meshgrid(u, v)
    ax.plot(uu[mask], vv[mask], ".", ms=1.5, color="w", alpha=0.7,
            label="computed (refined map)")  # fmt: skip


def _cell_legend(fig) -> None:
    """What the cells without a colour are, below the panels."""
    from matplotlib.patches import Patch

    keys = [Patch(facecolor="white", edgecolor="0.5", label="unreachable or outside the limits"),
            Patch(facecolor="0.35", label="infeasible without payload"),
            Patch(facecolor="white", edgecolor="0.3", hatch="xx", label="no answer")]  # fmt: skip
    fig.legend(handles=keys, loc="outside lower center", ncol=3, fontsize=8, frameon=False)


def plot_duration(result: MapResult, methods: Sequence[str] | None = None):
    """The capacity (kg) against the motion time T (s), every method on one plot; filled
    markers are answers, an open marker at the bottom a T infeasible even without payload,
    a cross a T without an answer (not converged, out of budget, failed)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2), constrained_layout=True)
    frame = result.frame
    for method in methods or result.definition.methods:
        rows = frame[frame["method"] == method].sort_values("duration")
        answered = rows[rows["capacity"].notna()]
        (line,) = ax.plot(answered["duration"], answered["capacity"], "o-", ms=4, label=method)
        infeasible = rows[rows["status"] == "infeasible_at_zero"]
        ax.plot(
            infeasible["duration"],
            np.zeros(len(infeasible)),
            "o",
            mfc="none",
            color=line.get_color(),
        )
        none = rows[rows["capacity"].isna() & (rows["status"] != "infeasible_at_zero")]
        ax.plot(none["duration"], np.zeros(len(none)), "x", color=line.get_color())
    ax.set_xlabel("motion time T [s]")
    ax.set_ylabel("capacity [kg]")
    ax.set_ylim(
        bottom=-0.02 * max(1.0, float(np.nanmax(frame["capacity"].to_numpy(float), initial=1.0)))
    )
    ax.grid(alpha=0.3)
    ax.legend()
    q0, qf = result.definition.start[:2]
    ax.set_title(f"{result.definition.arm}: capacity against T, {_vector(q0)} to {_vector(qf)} rad")
    return fig


def plot_motors(result: MapResult, payloads: Sequence[float] | None = None):
    """What each payload needs, one column per payload (all of the map's by default): the
    peak torque per joint by method beside the motor capacity, the peak speed beside the
    velocity limits, and the peak mechanical power |τ q̇|."""
    plt = _pyplot()
    frame = result.frame
    chosen = sorted(set(frame["payload"])) if payloads is None else list(payloads)
    base = _base_setup(result)
    capacity, names = base.motor.stall, base.arm.joint_names
    limits = base.arm.velocity_limits
    methods = list(result.definition.methods)
    width = 0.8 / (len(methods) + 1)
    x = np.arange(len(names))
    fig, axes = plt.subplots(
        3, len(chosen), figsize=(max(6.0, 1.1 * len(names) + 2) * len(chosen), 9.0),
        squeeze=False, constrained_layout=True,
    )  # fmt: skip
    rows = (("torque", "peak torque [N m]", capacity, "motor capacity"),
            ("speed", "peak speed [rad/s]", limits, "velocity limit"),
            ("power", "peak power |τ q̇| [W]", None, None))  # fmt: skip
    for col, m in enumerate(chosen):
        cells = frame[frame["payload"] == m]
        for row, (key, label, reference, reference_label) in enumerate(rows):
            ax = axes[row][col]
            if reference is not None:
                shown = np.where(np.isfinite(reference), reference, 0.0)
                ax.bar(x, shown, width, color="0.75", label=reference_label)
            for k, method in enumerate(methods, start=1):
                cell = cells[cells["method"] == method]
                if cell.empty or key not in cell or cell.iloc[0][key] is None:
                    continue
                r = cell.iloc[0]
                bad = r["scale"] is None or np.isnan(r["scale"])
                scale = "" if bad else f" (scale {r['scale']:.3g})"
                ax.bar(x + k * width, np.asarray(r[key], float), width, label=f"{method}{scale}")
            ax.set_xticks(x + 0.4 - width / 2, names, rotation=20, fontsize=8)
            ax.set_ylabel(label)
            ax.legend(fontsize=7)
            if row == 0:
                ax.set_title(f"the motors {m:g} kg needs")
    fig.suptitle(f"{result.definition.arm}: what each payload needs, by method")
    return fig


def _base_setup(result: MapResult):
    """The map's base setup: its arm and its motors."""
    from .cells import arm_for, setup_for

    return setup_for(result.definition, arm_for(result.definition))


def _vector(q: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:.3g}" for x in q) + ")"
