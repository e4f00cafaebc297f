"""A map's store on disk: a folder of Parquet files that pandas reads directly.

::

    STORE/_definition.json     the map's definition (payload.maps.definition)
    STORE/part-000000-....parquet   the records of one finished batch, one per file

``pandas.read_parquet(STORE)`` (or ``pyarrow.dataset``) reads every record; files whose name
starts with ``_`` or ``.`` are not data to them. Each part is written to a hidden temporary
file and renamed into place, so a reader never sees half a batch, and a run stopped at any
moment (Ctrl-C, a kill) leaves a valid store: the next run with the same definition computes
only the cells not in it. A store made for another definition is refused, naming what
differs; two runs cannot write one store at once (a lock file).
"""

from __future__ import annotations

import fcntl
import io
import json
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from robot.files import write_bytes_atomic, write_text_atomic

from ..exceptions import PayloadError
from .definition import MapDefinition

DEFINITION = "_definition.json"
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
``unreachable`` / ``outside_limits`` (a workspace goal), ``error`` (the cell raised:
``error``), ``lost`` (its worker died twice). ``capacity`` in kg (NaN without one);
``scale`` and ``torque`` (N m per joint) for motor maps; ``wall_time`` in s."""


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
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.path / LOCK, "a")  # held until close()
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
        file = self.path / DEFINITION
        if not file.is_file():
            others = [p.name for p in self.path.iterdir() if p.name != LOCK]
            if others:
                raise PayloadError(
                    f"{self.path} is not a map store (it holds {', '.join(sorted(others)[:3])}); "
                    "give an empty or new folder"
                )
            write_text_atomic(file, self.definition.to_json())
            return
        try:
            stored = MapDefinition.from_dict(json.loads(file.read_text(encoding="utf-8")))
        except (ValueError, TypeError, KeyError) as exc:
            raise PayloadError(f"{file} is not a map definition ({exc})") from exc
        differ = self.definition.differences(stored)
        if differ:
            raise PayloadError(
                f"store {self.path} holds another map (its {', '.join(differ)} differ); "
                "give a new --store folder, or the same map to resume it"
            )

    def parts(self) -> list[Path]:
        return sorted(self.path.glob("part-*.parquet"))

    def done(self) -> set[int]:
        """The cells recorded already."""
        out: set[int] = set()
        for part in self.parts():
            out.update(pq.read_table(part, columns=["cell"]).column("cell").to_pylist())
        return out

    def write(self, records: list[dict]) -> Path:
        """One batch's records as a new part, put in place atomically."""
        buffer = io.BytesIO()
        pq.write_table(to_table(records), buffer)
        first = min(r["cell"] for r in records)
        name = f"part-{first:07d}-{uuid.uuid4().hex[:8]}.parquet"
        return write_bytes_atomic(self.path / name, buffer.getvalue())

    def table(self) -> pa.Table:
        return read_table(self.path)

    def close(self) -> None:
        if not self._lock.closed:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def __enter__(self) -> MapStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_table(path: str | Path) -> pa.Table:
    """Every record of the store at ``path``, sorted by cell."""
    parts = sorted(Path(path).glob("part-*.parquet"))
    if not parts:
        return to_table([])
    table = pa.concat_tables([pq.read_table(p, schema=SCHEMA) for p in parts])
    return table.sort_by("cell")


def read_definition(path: str | Path) -> MapDefinition:
    """The definition of the store at ``path``."""
    file = Path(path) / DEFINITION
    if not file.is_file():
        raise PayloadError(f"{path} is not a map store (no {DEFINITION})")
    return MapDefinition.from_dict(json.loads(file.read_text(encoding="utf-8")))


__all__ = ["SCHEMA", "MapStore", "read_definition", "read_table", "to_table"]
