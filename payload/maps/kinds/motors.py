"""The motors map: for each payload (kg), the torque per joint it needs along the task and
the smallest uniform scale of the motor capacity that carries it
(:mod:`payload.maps.motor_scale`)."""

from __future__ import annotations

from collections.abc import Sequence

from ...exceptions import PayloadError
from ..definition import MapDefinition
from ..motor_scale import MAX_SCALE, SCALE_TOLERANCE, required_motors
from ..registry import MapKind, register
from ..result import MapResult
from .common import base, define_and_run, definition, payload_values
from .duration import cell_text

MOTOR_METHODS = ("trajectory", "bisection")


def define_motors(
    methods: str | Sequence[str] = MOTOR_METHODS,
    *,
    payloads: str | Sequence[float] = (5.0,),
    scale_tolerance: float = SCALE_TOLERANCE,
    max_scale: float = MAX_SCALE,
    **arguments: object,
) -> MapDefinition:
    """For each payload (kg): the torque per joint it needs and the smallest uniform scale of
    the motor capacity that carries it (:mod:`payload.maps.motor_scale`)."""
    args, setup, text = base(arguments)
    values = payload_values(payloads)
    if not 1e-9 <= scale_tolerance <= 0.5 or not 1.0 <= max_scale <= 1e4:
        raise PayloadError(
            f"scale_tolerance must be in [1e-9, 0.5] and max_scale in [1, 1e4], got "
            f"{scale_tolerance!r} and {max_scale!r}"
        )
    spec = {"payloads": values, "search": {"tolerance": scale_tolerance, "max_scale": max_scale}}
    return definition("motors", args, methods, spec, setup, text)


def motors_map(methods: str | Sequence[str] = MOTOR_METHODS, **kwargs: object) -> MapResult:
    """Define (:func:`define_motors`) and run the motors needed for given payloads."""
    return define_and_run(define_motors, methods, **kwargs)


def _record(setup, cell: dict, definition) -> dict:
    search = definition.grid.get("search", {})
    need = required_motors(setup, cell["method"], cell["payload"], **search)
    return need.to_record()


def _figure(result: MapResult):
    from ..figures import plot_motors

    return plot_motors(result)


def _report(result: MapResult) -> list[str]:
    lines = [f"{'payload [kg]':>12s} {'method':>11s} {'scale':>8s}  peak torque per joint"]
    for _, row in result.frame.iterrows():
        torque = "-" if row["torque"] is None else ", ".join(f"{x:.2f}" for x in row["torque"])
        scale = cell_text(row["scale"], row["status"])
        lines.append(f"{row['payload']:12g} {row['method']:>11s} {scale:>8s}  {torque}")
    return lines


register(MapKind(
    "motors", "torque per joint a payload needs (--payloads), and the motor scale that "
    "carries it", define_motors, lambda grid: [{"payload": float(m)} for m in grid["payloads"]],
    lambda grid: len(grid["payloads"]), default_methods=MOTOR_METHODS, record=_record,
    options=(("--payloads", {"default": "5", "help": "payloads, kg, start:stop:step or "
                             "comma-separated (default 5)"}),),
    figure=_figure, report=_report,
))  # fmt: skip
