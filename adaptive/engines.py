"""The closed loop's two simulators behind one interface.

An :class:`Engine` integrates a :class:`Loop` (the arm, the bound law, the reference, the
payload, the motor, the start state, the grid and the integrator's settings) and returns a
:class:`LoopRun`: the state and the torque demand on the output grid, and how the run ended.
:class:`PythonEngine` is the reference implementation (:mod:`adaptive.integrators`,
:mod:`adaptive.plant`); :class:`CompiledEngine` is the same algorithm step for step in C++
(:mod:`adaptive.native`). :func:`resolve` turns the user's choice (:class:`EngineChoice`) into
the engine that runs, and says why ``auto`` chose the Python loop.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Protocol

import numpy as np

from robot import Arm

from . import native
from .exceptions import SimulationError
from .integrators import BLOWUP_BOUND, Bounds, Events, LoopRun, dopri5, rk4
from .integrators import blowup_check as _blowup_check
from .laws import ControlLaw
from .loop import Loop
from .plant import Plant


class EngineChoice(StrEnum):
    """``simulate(engine=...)``: the compiled loop where it can run the case (``auto``, the
    default), or one of the two (``compiled`` raises where it cannot)."""

    AUTO = "auto"
    COMPILED = "compiled"
    PYTHON = "python"

    @classmethod
    def of(cls, value: object, error: type[Exception] = SimulationError) -> EngineChoice:
        """The choice named ``value``; else ``error`` listing the choices."""
        try:
            return cls(value)
        except ValueError:
            names = ", ".join(c.value for c in cls)
            raise error(f"engine must be one of {names}, got {value!r}") from None


ENGINES = tuple(c.value for c in EngineChoice)
"""The engines' names as ``simulate(engine=...)`` takes them."""


class Engine(Protocol):
    """A simulator of the closed loop; ``run`` raises :class:`native.Unsupported` for a case
    it cannot run."""

    name: str

    def run(self, loop: Loop) -> LoopRun: ...


class PythonEngine:
    """The reference implementation: the closed loop integrated in Python."""

    name = "python"

    def run(self, loop: Loop) -> LoopRun:
        if loop.sampling is not None:
            return _run_sampled(loop)
        plant = Plant(loop.arm, loop.payload, loop.motor)
        law, settings = loop.law, loop.integrator
        rhs = plant.closed_loop(law)  # type: ignore[arg-type]
        check = _blowup_check(plant.nv, BLOWUP_BOUND)
        projection = law.projection()  # type: ignore[attr-defined]
        bounds = None
        if projection is not None:
            bounds = Bounds(2 * plant.nv + projection[0], *projection[1:])
        if settings.method == "dopri5":
            switch = plant.switch(law) if loop.motor is not None else None  # type: ignore[arg-type]
            events = Events(check, switch, loop.reference.kinks(), bounds)
            out = dopri5(
                rhs, loop.x0, loop.duration, loop.dt, rtol=settings.rtol, atol=settings.atol,
                max_step=settings.max_step, max_steps=settings.max_steps, events=events,
            )  # fmt: skip
        else:
            out = rk4(
                rhs, loop.x0, loop.duration, loop.dt, substeps=settings.substeps, check=check,
                bounds=bounds,
            )  # fmt: skip
        keep = finite_rows(out.x)
        demand = plant.demand(law, out.t[:keep], out.x[:keep])
        return LoopRun(
            out.t, out.x, demand, out.status, out.message, out.nfev, out.nsteps, out.nrejected
        )


def _run_sampled(loop: Loop) -> LoopRun:
    """The closed loop under a sampled controller (:mod:`adaptive.sampling`)."""
    from .sampling import Controller, check_grid, sampled_rhs, sampled_switch, samples

    plant = Plant(loop.arm, loop.payload, loop.motor)
    law, settings, sampling = loop.law, loop.integrator, loop.sampling
    assert sampling is not None
    check = _blowup_check(plant.nv, BLOWUP_BOUND)
    projection = law.projection()  # type: ignore[attr-defined]
    bounds = None
    if projection is not None:
        bounds = Bounds(2 * plant.nv + projection[0], *projection[1:])
    controller = Controller(loop, bounds)
    x0 = controller.sample(0.0, np.array(loop.x0, dtype=float))
    rhs = sampled_rhs(plant, controller)
    if settings.method == "dopri5":
        events = Events(check, sampled_switch(plant, controller),
                        samples(sampling, loop.duration), on_stop=controller.sample)  # fmt: skip
        out = dopri5(
            rhs, x0, loop.duration, loop.dt, rtol=settings.rtol, atol=settings.atol,
            max_step=settings.max_step, max_steps=settings.max_steps, events=events,
        )  # fmt: skip
    else:
        every = check_grid(sampling, settings, loop.dt)
        out = rk4(rhs, x0, loop.duration, loop.dt, substeps=settings.substeps, check=check,
                  every=every, on_stop=controller.sample)  # fmt: skip
    keep = finite_rows(out.x)
    demand = controller.demand(out.t[:keep])
    return LoopRun(
        out.t, out.x, demand, out.status, out.message, out.nfev, out.nsteps, out.nrejected
    )


class CompiledEngine:
    """The compiled loop (:mod:`adaptive.native`): the same algorithm in C++."""

    name = "compiled"

    def run(self, loop: Loop) -> LoopRun:
        return native.run(loop)


PYTHON = PythonEngine()
COMPILED = CompiledEngine()


def resolve(
    arm: Arm, choice: object = EngineChoice.AUTO, law: ControlLaw | None = None
) -> tuple[Engine, str]:
    """(the engine that ``choice`` runs on ``arm`` (with ``law``, when given), and why it is
    the Python loop when ``auto`` chose it, else ``""``)."""
    choice = EngineChoice.of(choice)
    if choice == EngineChoice.PYTHON:
        return PYTHON, ""
    if choice == EngineChoice.COMPILED:
        return COMPILED, ""
    if not native.available():
        return PYTHON, "the compiled loop is not built"
    try:
        native.native_arm(arm)
    except native.Unsupported as exc:
        return PYTHON, f"the compiled loop cannot build this arm: {exc}"
    if law is not None and not native.compiles(law, arm):
        return PYTHON, f"the law {type(law).__name__} has no compiled form"
    return COMPILED, ""


def check_available(choice: object, error: type[Exception]) -> EngineChoice:
    """``choice`` as an :class:`EngineChoice`; ``compiled`` where it is not built is
    ``error`` saying why."""
    choice = EngineChoice.of(choice, error)
    if choice == EngineChoice.COMPILED and not native.available():
        raise error(
            f"engine 'compiled': {native.BUILD_ERROR}; use 'auto' or 'python' (the Python loop)"
        )
    return choice


def finite_rows(x: np.ndarray) -> int:
    """How many leading rows of ``x`` are finite (a run stops at its first non-finite state)."""
    if np.isfinite(np.sum(x)):  # no NaN or infinity in x (a sum that overflows looks closer)
        return x.shape[0]
    finite = np.all(np.isfinite(x), axis=1)
    return int(np.argmin(finite)) if not finite.all() else x.shape[0]
