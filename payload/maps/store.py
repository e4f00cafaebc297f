"""A map's store on disk: a folder of Parquet files that pandas reads directly.

::

    STORE/_definition.json     the map's definition (payload.maps.definition)
    STORE/_manifest.json       each part's cells and sha256, rewritten atomically per batch
    STORE/part-000000-....parquet   the records of one finished batch, one per file

``pandas.read_parquet(STORE)`` (or ``pyarrow.dataset``) reads every record; files whose name
starts with ``_`` or ``.`` are not data to them. Each part is written to a hidden temporary
file and renamed into place, so a reader never sees half a batch, and a run stopped at any
moment (Ctrl-C, a kill) leaves a valid store: the next run with the same definition computes
only the cells not in it. A store made for another definition is refused, naming what
differs; two runs cannot write one store at once (a lock file).

Resuming trusts only what was written whole: a part whose bytes differ from its manifest
entry, or that does not read as a table of :data:`SCHEMA`'s columns (truncated, empty,
garbage, a column missing) is moved aside as ``.damaged-NAME`` and its cells computed again,
with one line in :attr:`MapStore.notes`; a part not in the manifest (a run killed between
the part's rename and the manifest's) is taken in if it reads whole. A cell recorded twice
(a part copied) is read once: the first part's record.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import json
import re
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from robot.files import write_bytes_atomic, write_text_atomic

from ..exceptions import PayloadError
from .definition import MapDefinition

DEFINITION = "_definition.json"
MANIFEST = "_manifest.json"
LOCK = ".lock"

_LIST = pa.list_(pa.float64())
SCHEMA = pa.schema(
    [
        ("cell", pa.int64()),
        ("method", pa.string()),
        ("x", pa.float64()),
        ("y", pa.float64()),
        ("z", pa.float64()),
        ("duration", pa.float64()),
        ("payload", pa.float64()),
        ("q0", _LIST),
        ("qf", _LIST),
        ("status", pa.string()),
        ("capacity", pa.float64()),
        ("at_least", pa.bool_()),
        ("scale", pa.float64()),
        ("torque", _LIST),
        ("speed", _LIST),
        ("power", _LIST),
        ("binding_joint", pa.string()),
        ("binding_time", pa.float64()),
        ("binding_reason", pa.string()),
        ("evaluations", pa.int64()),
        ("wall_time", pa.float64()),
        ("error", pa.string()),
        ("worker", pa.string()),
    ]
)
"""The columns of a map's records. ``status``: a :class:`payload.Status` value, or
``unreachable`` / ``outside_limits`` (a workspace goal), ``infeasible`` (a cycle-time cell:
no duration carries the payload), ``error`` (the cell raised:
``error``), ``lost`` (its worker died twice). ``capacity`` in kg (NaN without one);
``scale``, ``torque`` (N m), ``speed`` (rad/s) and ``power`` (W) per joint for motor maps;
``wall_time`` in s."""


def to_table(records: list[dict]) -> pa.Table:
    """Records as a table with :data:`SCHEMA` (missing fields are null)."""
    columns = {f.name: [r.get(f.name) for r in records] for f in SCHEMA}
    return pa.Table.from_pydict(columns, schema=SCHEMA)


class MapStore:
    """The store at ``path`` for ``definition`` (created if absent; see the module)."""

    def __init__(self, path: str | Path, definition: MapDefinition) -> None:
        self.path = Path(path)
        self.definition = definition
        if self.path.exists() and not self.path.is_dir():
            raise PayloadError(f"store {self.path} is a file; give a folder for the map's store")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._lock = open(self.path / LOCK, "a")  # held until close()
        except OSError as exc:
            raise PayloadError(
                f"cannot make the map's store {self.path}: {exc.strerror or exc}"
            ) from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise PayloadError(f"store {self.path} is being written by another run") from None
        try:
            self._check_or_create()
        except BaseException:
            self.close()
            raise

    def _check_or_create(self) -> None:
        self.notes: list[str] = []
        self._manifest: dict[str, dict] = {}
        file = self.path / DEFINITION
        if not file.is_file():
            others = [p.name for p in self.path.iterdir() if p.name != LOCK]
            if others:
                raise PayloadError(
                    f"{self.path} is not a map store (it holds {', '.join(sorted(others)[:3])}); "
                    "give an empty or new folder"
                )
            write_text_atomic(file, self.definition.to_json())
            self._save_manifest()
            return
        try:
            stored = MapDefinition.from_dict(json.loads(file.read_text(encoding="utf-8")))
        except (ValueError, TypeError, KeyError, UnicodeDecodeError) as exc:
            raise PayloadError(f"{file} is not a map definition ({exc})") from None
        differ = self.definition.differences(stored)
        if differ:
            raise PayloadError(
                f"store {self.path} holds another map (its {', '.join(differ)} differ); "
                "give a new --store folder, or the same map to resume it"
            )
        self._manifest = self._read_manifest()
        self._check_parts()

    def _read_manifest(self) -> dict[str, dict]:
        file = self.path / MANIFEST
        if not file.is_file():
            return {}  # a store of an earlier version: its parts are checked as they read
        try:
            parts = json.loads(file.read_text(encoding="utf-8"))["parts"]
            return {str(k): {"cells": list(v["cells"]), "sha256": str(v["sha256"])}
                    for k, v in parts.items()}  # fmt: skip
        except (ValueError, TypeError, KeyError, AttributeError, UnicodeDecodeError):
            self.notes.append(f"{file} is damaged: every part is checked again")
            return {}

    def _check_parts(self) -> None:
        """Keep the parts written whole; move the others aside (see the module)."""
        kept: dict[str, dict] = {}
        for part in sorted(self.path.glob("part-*.parquet")):
            data = part.read_bytes()
            digest = hashlib.sha256(data).hexdigest()
            entry = self._manifest.get(part.name)
            cells = _cells_of(data, self.definition.size)
            if entry is not None and entry["sha256"] == digest and cells is not None:
                # the part's own cell column, not the manifest's word for it (a manifest
                # whose cells were edited would otherwise skip cells that are not there)
                if sorted(set(entry["cells"])) != cells:
                    self.notes.append(
                        f"the manifest of {self.path} lists other cells for {part.name} than "
                        "it holds: its own cells are kept, the rest computed again"
                    )
                kept[part.name] = {"cells": cells, "sha256": digest}
                continue
            if entry is not None:
                cells = None
            if cells is None:
                aside = part.with_name(f".damaged-{part.name}")
                part.replace(aside)
                why = "its bytes changed since it was written" if entry else "it is not whole"
                self.notes.append(
                    f"part {part.name} of {self.path} was dropped ({why}; kept as {aside.name}): "
                    "its cells are computed again"
                )
                continue
            covered = {c for e in kept.values() for c in e["cells"]}
            if entry is None and set(cells) <= covered:
                aside = part.with_name(f".duplicate-{part.name}")
                part.replace(aside)
                self.notes.append(
                    f"part {part.name} of {self.path} repeats cells already stored: set aside "
                    f"as {aside.name}"
                )
                continue
            kept[part.name] = {"cells": cells, "sha256": digest}
        if kept != self._manifest:
            self._manifest = kept
            self._save_manifest()

    def _save_manifest(self) -> None:
        text = json.dumps({"parts": self._manifest}, sort_keys=True)
        write_text_atomic(self.path / MANIFEST, text)

    def parts(self) -> list[Path]:
        """The parts written whole (in the manifest), in order."""
        return [self.path / name for name in sorted(self._manifest)]

    def done(self) -> set[int]:
        """The cells recorded already."""
        return {cell for entry in self._manifest.values() for cell in entry["cells"]}

    def write(self, records: list[dict]) -> Path:
        """One batch's records as a new part, put in place atomically, then the manifest."""
        buffer = io.BytesIO()
        pq.write_table(to_table(records), buffer)
        data = buffer.getvalue()
        first = min(r["cell"] for r in records)
        name = f"part-{first:07d}-{uuid.uuid4().hex[:8]}.parquet"
        written = write_bytes_atomic(self.path / name, data)
        cells = sorted({int(r["cell"]) for r in records})
        self._manifest[name] = {"cells": cells, "sha256": hashlib.sha256(data).hexdigest()}
        self._save_manifest()
        return written

    def table(self) -> pa.Table:
        return _read_parts(self.parts())

    @property
    def lock_fd(self) -> int:
        """The lock file's descriptor (a forked worker closes its copy)."""
        return self._lock.fileno()

    def close(self) -> None:
        if not self._lock.closed:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def __enter__(self) -> MapStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


PART = re.compile(r"part-[0-9]{7}-[0-9a-f]{8}\.parquet")
"""The name of a store's part (:meth:`MapStore.write`)."""


def read_table(path: str | Path) -> pa.Table:
    """Every record of the store at ``path``, sorted by cell: the parts of its manifest
    (every part, for a store without one), a cell recorded twice read once."""
    file = Path(path) / MANIFEST
    try:
        names = sorted(json.loads(file.read_text(encoding="utf-8"))["parts"])
    except (OSError, ValueError, TypeError, KeyError):
        names = [p.name for p in Path(path).glob("part-*.parquet")]
    # only the store's own parts: a manifest naming "../x.parquet" or "/etc/passwd" reads
    # nothing outside the folder
    parts = [Path(path) / n for n in sorted(names) if isinstance(n, str) and PART.fullmatch(n)]
    return _read_parts([p for p in parts if p.is_file() and not p.is_symlink()])


def _read_parts(parts: list[Path]) -> pa.Table:
    if not parts:
        return to_table([])
    table = pa.concat_tables([pq.read_table(p, schema=SCHEMA) for p in parts])
    seen: set[tuple[int, str]] = set()
    keep = []
    for cell, method in zip(table.column("cell").to_pylist(), table.column("method").to_pylist(),
                            strict=True):  # fmt: skip
        keep.append((cell, method) not in seen)
        seen.add((cell, method))
    if not all(keep):
        table = table.filter(pa.array(keep))
    return table.sort_by("cell")


def _cells_of(data: bytes, size: int) -> list[int] | None:
    """The cells of a part's bytes if they read whole as a table of :data:`SCHEMA`'s columns
    with cells of the map, else None."""
    try:
        table = pq.read_table(pa.BufferReader(data))
        if not set(SCHEMA.names) <= set(table.column_names) or table.num_rows == 0:
            return None
        table = table.select(SCHEMA.names).cast(SCHEMA)
        cells = table.column("cell").to_pylist()
    except (pa.ArrowException, OSError, ValueError, TypeError):
        return None
    if any(c is None or not 0 <= c < size for c in cells):
        return None
    return sorted(set(cells))


def read_definition(path: str | Path) -> MapDefinition:
    """The definition of the store at ``path``."""
    file = Path(path) / DEFINITION
    if not file.is_file():
        raise PayloadError(f"{path} is not a map store (no {DEFINITION})")
    return MapDefinition.from_dict(json.loads(file.read_text(encoding="utf-8")))


__all__ = ["SCHEMA", "MapStore", "read_definition", "read_table", "to_table"]
