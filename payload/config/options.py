"""Each capacity method's options, as its own frozen dataclass (qpsolvers' model): the
registry names a method's class, and a call is checked against it (an option another method
takes, or none takes, is a :class:`~payload.exceptions.PayloadError` naming the method's).

:class:`MethodOptions` holds what every method takes (progress), and the classes below add
theirs: the searches' bracket (:class:`SearchOptions`), the closed loop's saturation and
engine (:class:`ClosedLoopOptions`), the optimal program's mesh, gap and solver
(:class:`OptimalOptions`). They say how a method answers; what it answers, the arm, the task,
the motors and the closed loop's law, is the problem
(:class:`~payload.CapacityProblem`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TypeVar

from adaptive import EngineChoice
from robot.checks import number, whole

from ..exceptions import PayloadError
from ..problem import settings
from ..problem.capacity import Solver
from ..progress import ProgressCallback, callback

O = TypeVar("O", bound="MethodOptions")  # noqa: E741


@dataclass(frozen=True)
class MethodOptions:
    """Every method's: ``progress`` (a function of a :class:`~payload.progress.Step`, True
    for a line on stderr, None for nothing). What is asked (the arm, the task, the motors, the
    controller) is the :class:`~payload.CapacityProblem`, not an option."""

    progress: ProgressCallback | bool | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "progress", callback(self.progress))
        except TypeError as exc:
            raise PayloadError(str(exc)) from None

    @classmethod
    def of(cls: type[O], **options: object) -> O:
        """Options from keywords; an unknown one is a :class:`PayloadError` naming the
        method's."""
        known = [f.name for f in fields(cls)]
        unknown = [k for k in options if k not in known]
        if unknown:
            raise PayloadError(f"no option {unknown[0]!r}; options: {', '.join(known)}")
        return cls(**options)  # type: ignore[arg-type]

    @classmethod
    def pick(cls: type[O], values: dict[str, object]) -> O:
        """The options among ``values`` that this class has (the rest left out)."""
        return cls(**{f.name: values[f.name] for f in fields(cls) if f.name in values})


@dataclass(frozen=True)
class TrajectoryOptions(MethodOptions):
    """The trajectory capacity's (:mod:`payload.methods.trajectory`): nothing of its own."""


@dataclass(frozen=True)
class SearchOptions(MethodOptions):
    """A payload search's bracket: the first ``upper`` bound, its cap ``max_upper`` (default
    the larger of ``upper`` and :data:`~payload.problem.settings.MAX_UPPER`), the ``resolution``,
    and a ``guess`` to start from, kg."""

    upper: float = settings.UPPER
    max_upper: float | None = None
    resolution: float = settings.RESOLUTION
    guess: float | None = None
    """kg: a near answer, which sets a bisection's first upper bound (a map's neighbouring
    answers), or None."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("upper", "resolution") + (("max_upper",) if self.max_upper else ()):
            value = getattr(self, name)
            number(name, value, 0.0, settings.MAX_PAYLOAD, PayloadError, "kg", low_open=True)
        if self.guess is not None:
            number("guess", self.guess, 0.0, settings.MAX_PAYLOAD, PayloadError, "kg")

    @property
    def search_cap(self) -> float:
        """kg: the largest payload a method may report (the grown bracket's cap)."""
        return self.max_upper if self.max_upper is not None else max(self.upper, settings.MAX_UPPER)


@dataclass(frozen=True)
class PathOptions(SearchOptions):
    """The path capacity's (:mod:`payload.methods.path`): the search's bracket."""


@dataclass(frozen=True)
class ClosedLoopOptions(SearchOptions):
    """The closed loop's (bisection, sweep): ``saturate`` (False: Korayem's |τ| <= U
    throughout) and the ``engine`` (:class:`adaptive.EngineChoice`). Its controller,
    reference and sampling are the problem's (:class:`~payload.CapacityProblem`)."""

    saturate: bool = True
    engine: EngineChoice = EngineChoice.AUTO

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.saturate, bool):
            raise PayloadError(f"saturate must be True or False, got {self.saturate!r}")
        object.__setattr__(self, "engine", EngineChoice.of(self.engine, PayloadError))


@dataclass(frozen=True)
class OptimalOptions(SearchOptions):
    """The optimal program's (:mod:`payload.methods.optimal`): its first mesh of ``knots``,
    the estimated gap to the optimum at which its refinement stops (``optimal_gap``; 0 solves
    one mesh) and its NLP ``solver`` (:class:`~payload.problem.capacity.Solver`)."""

    knots: int = 20
    optimal_gap: float = settings.OPTIMAL_GAP
    solver: Solver = Solver.IPOPT

    def __post_init__(self) -> None:
        super().__post_init__()
        whole("knots", self.knots, 3, 400, PayloadError)
        number("optimal_gap", self.optimal_gap, 0.0, 0.5, PayloadError)
        try:
            object.__setattr__(self, "solver", Solver(self.solver))
        except ValueError:
            choices = ", ".join(s.value for s in Solver)
            raise PayloadError(f"solver must be one of {choices}, got {self.solver!r}") from None
