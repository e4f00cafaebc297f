"""A cycle's motion at a payload, end to end: each segment's samples from its trajectory
answer (τ = κ + Φ m where it carries, κ where it does not), each dwell at rest at the
segment's end holding what the segment held, the segments' spans kept for the figure
(:func:`plot_cycle`, ``--cycle F --out DIR``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot import Arm, MotorLimits

from .cycle import Segment


@dataclass(frozen=True, eq=False)
class CycleMotion:
    """``t`` (N,) s from the cycle's start (non-decreasing: a waypoint's time twice where
    the torque jumps, picking or placing), ``q``, ``v``, ``tau`` (N, nv), the ``payload``
    (kg) carried, and ``spans``: (start, end, segment) of each segment's motion (its dwell
    follows, to the next span's start)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    payload: float
    spans: tuple[tuple[float, float, Segment], ...]


def cycle_motion(rows, payload: float, dwell_dt: float = 1e-2) -> CycleMotion:
    """The motion of a cycle's trajectory rows (``CycleCapacity.rows`` by the trajectory
    method) carrying ``payload`` kg on its carrying segments."""
    ts, qs, vs, taus, spans = [], [], [], [], []
    start = 0.0
    for seg, found in rows:
        tc = found.result
        if tc is None or not hasattr(tc, "kappa"):
            raise ValueError("a cycle's motion is drawn from its trajectory method's answer")
        tau = tc.kappa + (tc.phi * payload if seg.carry else 0.0)
        t = tc.t - tc.t[0] + start
        ts.append(t)
        qs.append(tc.q)
        vs.append(tc.v)
        taus.append(tau)
        end = float(t[-1])
        spans.append((start, end, seg))
        if seg.dwell > 0.0:  # at rest at the end, holding what the segment held
            n = max(2, int(np.ceil(seg.dwell / dwell_dt)) + 1)
            rest = np.linspace(end, end + seg.dwell, n)[1:]
            ts.append(rest)
            qs.append(np.repeat(tc.q[-1:], rest.size, axis=0))
            vs.append(np.zeros((rest.size, tc.q.shape[1])))
            taus.append(np.repeat(tau[-1:], rest.size, axis=0))
        start = end + seg.dwell
    return CycleMotion(np.concatenate(ts), np.concatenate(qs), np.concatenate(vs),
                       np.concatenate(taus), float(payload), tuple(spans))  # fmt: skip


def loop_motion(run, cycle, payload: float) -> CycleMotion:
    """The closed loop's run along ``cycle`` at ``payload`` kg (an
    :class:`adaptive.SimulationResult` end to end, its dwells simulated) as a
    :class:`CycleMotion`: the segments' spans from their durations."""
    spans, start = [], 0.0
    for seg in cycle.segments:
        spans.append((start, start + seg.duration, seg))
        start += seg.duration + seg.dwell
    return CycleMotion(run.t, run.q, run.v, run.tau, float(payload), tuple(spans))


def plot_cycle(motion: CycleMotion, arm: Arm, motor: MotorLimits, title: str = ""):
    """The cycle's q, q̇ and τ against t with the motor bounds, each segment's start
    marked and named, the carrying segments shaded."""
    from ..report.time_plots import plot_motion

    bounds = motor.bounds(motion.v)
    fig = plot_motion(motion.t, motion.q, motion.v, motion.tau, arm.joint_names, bounds, title)
    axes = fig.axes
    for start, end, seg in motion.spans:
        for ax in axes:
            ax.axvline(start, color="0.5", lw=0.6, ls="--")
            if seg.carry:
                ax.axvspan(start, end, color="C1", alpha=0.08, lw=0)
        axes[0].annotate(f"{seg.index + 1}", (start, 1.0), xycoords=("data", "axes fraction"),
                         xytext=(3, -12), textcoords="offset points", fontsize=8)  # fmt: skip
    return fig


__all__ = ["CycleMotion", "cycle_motion", "loop_motion", "plot_cycle"]
