"""The bundled scenarios (the paper's Figs. 4-7) and their loader.

The data and the reasons for each choice are in ``payload/config/scenarios.toml``.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adaptive import AdaptivePD
from robot import Arm, bundled_urdf_path

from ..exceptions import PayloadError, ScenarioNotFound
from ..problem import settings
from ..problem.task import Task

DEFAULT_SCENARIO = "fig5"


@dataclass(frozen=True, eq=False)
class Scenario:
    """A named task with its arm settings, gains and the paper's number."""

    name: str
    title: str
    q0: np.ndarray
    qf: np.ndarray
    duration: float
    gravity: float
    kp: np.ndarray
    kv: np.ndarray
    gamma: float
    eps0: float
    tolerance: float
    hold: float
    upper: float
    resolution: float
    paper_capacity: float | None
    paper_optimal: float | None
    note: str

    def arm(self, payload_frame: str | None = None, gravity: object = None, **options) -> Arm:
        """The paper's arm with this scenario's gravity (or ``gravity``); other options go
        to :meth:`robot.Arm.from_urdf` (``mount``, ``lock``, ...)."""
        g = self.gravity if gravity is None else gravity
        return Arm.from_urdf(bundled_urdf_path(), payload_frame or "payload", gravity=g, **options)

    def controller(
        self, bounds: tuple[float, float] | None = None, estimate: str = "mass"
    ) -> AdaptivePD:
        """The scenario's adaptive PD (``bounds``: the estimate's projection, kg)."""
        return AdaptivePD(self.kp, self.kv, self.gamma, self.eps0, bounds=bounds, estimate=estimate)

    def task(self, limits: bool = True) -> Task:
        return Task(self.q0, self.qf, self.duration, self.tolerance, self.hold, limits)


def _source() -> str:
    # beside this file (the package is installed as files; importlib.resources costs 7 ms)
    return Path(__file__).with_name("scenarios.toml").read_text(encoding="utf-8")


@functools.cache
def _bundled() -> dict:
    """The bundled file's table, parsed once per process (a map's every cell asks for its
    scenario: 1-2 ms of parsing each); the scenarios are made from it afresh each time."""
    return tomllib.loads(_source())


def load_scenarios(path: str | Path | None = None) -> dict[str, Scenario]:
    """All scenarios of ``path`` (default: the bundled ``scenarios.toml``), by name."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8")) if path else _bundled()
    except tomllib.TOMLDecodeError as exc:
        raise PayloadError(f"cannot parse scenarios {path or 'scenarios.toml'}: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        why = getattr(exc, "strerror", None) or exc
        raise PayloadError(f"cannot read scenarios {path}: {why}") from None
    unknown = sorted(set(data) - {"defaults", "scenario"})
    if unknown or not isinstance(data.get("scenario"), dict) or not data["scenario"]:
        raise PayloadError(
            f"scenarios {path or 'scenarios.toml'}: give [scenario.NAME] tables (and "
            f"[defaults]); " + (f"got {', '.join(map(repr, unknown))}" if unknown else
                                "there are none")
        )  # fmt: skip
    defaults = data.get("defaults", {})
    out = {}
    for name, entry in data.get("scenario", {}).items():
        d = {**defaults, **entry}
        try:
            out[name] = Scenario(
                name=name,
                title=d.get("title", name),
                q0=np.asarray(d["q0"], dtype=float),
                qf=np.asarray(d["qf"], dtype=float),
                duration=float(d["duration"]),
                gravity=float(d.get("gravity", 0.0)),
                kp=np.asarray(d["kp"], dtype=float),
                kv=np.asarray(d["kv"], dtype=float),
                gamma=float(d["gamma"]),
                eps0=float(d["eps0"]),
                tolerance=float(d.get("tolerance", settings.TOLERANCE)),
                hold=float(d.get("hold", settings.HOLD)),
                upper=float(d.get("upper", settings.UPPER)),
                resolution=float(d.get("resolution", settings.RESOLUTION)),
                paper_capacity=d.get("paper_capacity"),
                paper_optimal=d.get("paper_optimal"),
                note=d.get("note", ""),
            )
        except KeyError as exc:
            raise PayloadError(f"scenario {name!r} lacks {exc.args[0]!r}") from exc
        except (TypeError, ValueError) as exc:  # a value that is not a number or numbers
            raise PayloadError(f"scenario {name!r}: a value is not a number: {exc}") from None
    return out


def get_scenario(name: str) -> Scenario:
    scenarios = load_scenarios()
    if name not in scenarios:
        raise ScenarioNotFound(name, sorted(scenarios))
    return scenarios[name]
