"""The modules' old names, kept importable: the package's root was sorted into folders
(:mod:`payload.config`, :mod:`payload.problem`, :mod:`payload.loads`, :mod:`payload.cycles`,
:mod:`payload.report`) in version 0.1. ``import payload.setup`` (any old name in
:data:`MOVED`) gives the module under its new name, with a :class:`DeprecationWarning` naming
it; the old names go in a later version."""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import warnings
from types import ModuleType

MOVED = {
    "payload.setup": "payload.config.setup",
    "payload.specs": "payload.config.specs",
    "payload.options": "payload.config.options",
    "payload.scenarios": "payload.config.scenarios",
    "payload.settings": "payload.problem.settings",
    "payload.task": "payload.problem.task",
    "payload.default_task": "payload.problem.default_task",
    "payload.limits": "payload.problem.limits",
    "payload.motion_file": "payload.problem.motion_file",
    "payload.capacity": "payload.problem.capacity",
    "payload.status": "payload.problem.status",
    "payload.thermal": "payload.problem.thermal",
    "payload.load_data": "payload.loads.rigid",
    "payload.load_file": "payload.loads.bodies",
    "payload.cycle": "payload.cycles.cycle",
    "payload.cycle_motion": "payload.cycles.motion",
    "payload.describe": "payload.report.describe",
    "payload.diagram": "payload.report.load_diagram",
    "payload.plots": "payload.report.time_plots",
    "payload._progress": "payload.progress",
    "payload.maps.progress": "payload.maps.progress_bar",
    "payload.maps.motors": "payload.maps.motor_scale",
    "payload.cli.report": "payload.cli.result_files",
}
"""Old module name: its new name."""


class _Finder:
    """Finds an old name and loads it as the module under its new name (a meta path finder
    and its loader, without ``importlib.abc``, which loads ``importlib.resources``: the
    start-up leaves it out)."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = MOVED[spec.name]
        warnings.warn(
            f"{spec.name} is now {new}; the old name goes in a later version",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the module is its new name's, already run."""


def install() -> None:
    """Put the finder on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
