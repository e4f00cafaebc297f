"""One map cell, computed: the task it stands for, through the same code as a single call.

A cell's setup is :func:`payload.config.setup.from_options` of the map's arguments with the cell's
change (its goal, its pair, its T) and the arm built once per process (:func:`arm_for`); it is run
by :func:`payload.methods.registry.run`, exactly as ``max-payload`` runs one task. A cell that
raises records the error and does not stop the others.
"""

from __future__ import annotations

import atexit
import dataclasses
import hashlib
import json
import os
import shutil
import socket
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot import Arm, ModelWarning
from robot.mjcf import description_bytes

from ..config.scenarios import get_scenario
from ..config.setup import Setup, from_options, make_arm
from ..config.specs import ARM_FIELDS, ArmSpec
from ..methods.registry import run
from .definition import MapDefinition, described_file

_ARMS: dict[tuple[int, str], Arm] = {}
_LOCK = threading.Lock()


def arm_for(definition: MapDefinition, urdf_text: bytes | None = None) -> Arm:
    """The map's arm, built once per process and thread (a Pinocchio ``Data`` is not shared
    between threads). A URDF or MJCF file missing on this machine (a remote worker), or
    changed since the map was defined, is written from ``urdf_text`` (its bytes) into this
    process's own temporary folder first (:func:`_private_copy`)."""
    args = {k: definition.arguments.get(k) for k in ARM_FIELDS if k in definition.arguments}
    scenario = definition.arguments.get("scenario")
    described = json.dumps([scenario, args, definition.source_sha256], sort_keys=True)
    key = (threading.get_ident(), described)
    with _LOCK:
        arm = _ARMS.get(key)
    if arm is not None:
        return arm
    source = described_file(args)
    if source is not None and urdf_text is not None:
        name, path = source[0], Path(source[1])
        digest = _sha256(urdf_text)
        if not (path.is_file() and _sha256(description_bytes(path)) == digest):
            args[name] = str(_private_copy(urdf_text, digest, path.name))
    arm = make_arm(get_scenario(scenario) if scenario else None, ArmSpec(**args))
    with _LOCK:
        _ARMS[key] = arm
    return arm


def setup_for(definition: MapDefinition, arm: Arm, **change: object) -> Setup:
    """The setup of the map's base task with ``change`` (q0, qf, duration)."""
    args = dict(definition.arguments)
    scenario = args.pop("scenario", None)
    args.update(change)
    return from_options(get_scenario(scenario) if scenario else None, arm=arm, **args)


@dataclass(frozen=True, eq=False)
class MapBase:
    """What a cell varies: the map's ``definition`` and its ``arm`` (built once per worker);
    :meth:`moved` is the base problem along another task."""

    definition: MapDefinition
    arm: Arm

    def moved(self, **change: object) -> Setup:
        """The map's base setup with ``change`` (``q0``, ``qf``, ``duration``): its
        :class:`~payload.CapacityProblem` is ``.problem``, its law made by the specs' rule
        at that task (:func:`payload.maps.cells.setup_for`)."""
        return setup_for(self.definition, self.arm, **change)


def base_record(cell: dict) -> dict:
    """A cell's record as it starts: its number, method and point (a workspace target as
    its x, y, z columns)."""
    record = {k: v for k, v in cell.items() if k != "target"}
    if "target" in cell:
        record["x"], record["y"], record["z"] = cell["target"]
    return record


def compute_cell(
    definition: MapDefinition, cell: dict, arm: Arm, guess: float | None = None
) -> dict:
    """One cell's record (see :mod:`payload.maps.store` for the columns); ``guess`` (kg)
    which sets a bisection's first upper bound (:func:`payload.methods.search.search`)."""
    start = time.perf_counter()
    record = base_record(cell)
    kind = definition.map_kind
    try:
        setup = kind.vary(MapBase(definition, arm), cell, record)
        if setup is None:  # decided by the kind (a workspace goal out of reach)
            return _finish(record, start)
        record["q0"], record["qf"] = setup.task.q0.tolist(), setup.task.qf.tolist()
        record["duration"] = setup.task.duration
        if kind.record is not None:
            record.update(kind.record(setup, cell, definition))
        else:
            if guess is not None and cell["method"] == "bisection":
                setup = dataclasses.replace(
                    setup, search=dataclasses.replace(setup.search, guess=guess)
                )
            result = run(setup, cell["method"])
            binding = result.binding
            record.update(
                status=result.status.value,
                capacity=result.capacity,
                at_least=result.at_least,
                binding_joint=binding.joint,
                binding_time=binding.time,
                binding_reason=binding.reason,
                evaluations=result.evaluations,
            )
    except Exception as exc:  # one cell's failure is that cell's record, not the map's end
        record.update(status="error", error=f"{type(exc).__name__}: {exc}")
    return _finish(record, start)


def _finish(record: dict, start: float) -> dict:
    record["wall_time"] = time.perf_counter() - start
    record["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return record


def compute_batch(definition_json: str, cells: list[dict], urdf_text: bytes | None) -> list[dict]:
    """The records of a batch of cells (what a Dask task runs)."""
    import warnings

    definition = MapDefinition.from_dict(json.loads(definition_json))
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", ModelWarning)  # the map's command says them once
        arm = arm_for(definition, urdf_text)
        guesses = _Neighbours(definition)
        records = []
        for cell in cells:
            record = compute_cell(definition, cell, arm, guesses.guess(cell))
            guesses.add(cell, record)
            records.append(record)
        return records


class _Neighbours:
    """A workspace map's computed neighbours within a batch: a cell's bisection takes its
    first upper bound from the answer of the cell before it in its grid row (the last
    axis), or, where that cell is not in the batch (a refined map's level,
    :mod:`payload.maps.refine`), from the nearest cell before it in its row that is and has
    an answer. Batches never split a row (:func:`payload.maps.execute._batches`), so a
    cell's guess, and its answer, are the same however the map is batched, on however many
    workers, or resumed."""

    def __init__(self, definition: MapDefinition) -> None:
        row = definition.map_kind.row
        self.active = row is not None
        self.row = row(definition.grid) if row is not None else 0
        self.methods = len(definition.methods)
        self.found: dict[tuple[int, str], float] = {}
        self.seen: set[int] = set()
        self.last: dict[tuple[int, str], float] = {}  # (row, method): its latest answer

    def guess(self, cell: dict) -> float | None:
        if not self.active:
            return None
        point = cell["cell"] // self.methods
        if point % self.row == 0:  # the first of its row
            return None
        if point - 1 in self.seen:  # the cell before it: its answer or none
            return self.found.get((point - 1, cell["method"]))
        return self.last.get((point // self.row, cell["method"]))

    def add(self, cell: dict, record: dict) -> None:
        if not self.active:
            return
        point = cell["cell"] // self.methods
        self.seen.add(point)
        if record.get("status") == "found" and record.get("capacity"):
            self.found[(point, cell["method"])] = float(record["capacity"])
            self.last[(point // self.row, cell["method"])] = float(record["capacity"])


_PRIVATE: list[Path] = []


def _private_copy(data: bytes, digest: str, name: str) -> Path:
    """``data`` as a file in a folder of this process's own (``mkdtemp``: mode 0700, a name
    no one can predict, removed at exit), created exclusively and without following a
    symlink; the copy of an earlier batch is used again if its bytes are the same."""
    with _LOCK:
        if not _PRIVATE:
            _PRIVATE.append(Path(tempfile.mkdtemp(prefix="payload-map-")))
            atexit.register(shutil.rmtree, _PRIVATE[0], ignore_errors=True)
        path = _PRIVATE[0] / f"{digest[:16]}-{Path(name).name}"
        if path.is_file() and not path.is_symlink() and _sha256(path.read_bytes()) == digest:
            return path
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
        fd = os.open(path, flags, 0o600)
        with os.fdopen(fd, "wb") as file:
            file.write(data)
        return path


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()
