"""Running a map: its cells in batches, on worker processes forked from this one (the
default), on Dask (an existing scheduler), or in this process; each finished batch goes to
the store at once.

- ``workers=0``: a plain loop in this process (no Dask);
- ``scheduler=None`` (the default): ``workers`` processes (default one per core) forked
  from this one (:mod:`payload.maps.local`; where processes cannot be forked so, not on
  Linux: Dask's local cluster of that many processes, one thread each), started and
  stopped by the call;
- ``scheduler="tcp://host:8786"``: the cluster behind that scheduler (``dask scheduler``
  and ``dask worker`` on any machines that have the toolkit installed).

Each worker builds the arm once (from the map's definition; a URDF it does not have is sent
as text). A batch that raises records its cells as ``error``; one whose worker dies, and
dies again when tried once more, records them as ``lost``; the other batches go on.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from itertools import groupby
from pathlib import Path

import numpy as np

from robot.mjcf import description_bytes

from ..exceptions import MapInterrupted, PayloadError, StoreWarning
from . import local
from .cells import arm_for, base_record, compute_batch
from .definition import MapDefinition, described_file
from .progress_bar import MapProgress
from .result import MapResult
from .store import MapStore

MAX_BATCH = 32
"""The most cells in one task."""
BATCHES_PER_WORKER = 16
"""About this many tasks per worker: small enough to balance and to report progress, large
enough that Dask's overhead per task (about a millisecond) does not count."""
ALLOWED_FAILURES = 1
"""The embedded cluster gives a task whose worker died one more worker, then records its
cells as ``lost`` (Dask's default, 3, would restart workers four times for a cell that
kills them: a crash, or the memory limit of Dask's nanny, a share of this machine's)."""
EMBEDDED_CONFIG = {
    "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
    # Dask's statistical profiler samples every worker's stack each 10 ms: 10 % of a
    # capacity cell's time on this machine (benchmarks/maps.py); a map has no use for it
    "distributed.worker.profile.enabled": False,
    # one task per worker thread at a time, none queued on a worker: a worker that dies
    # takes only the batch it was running with it
    "distributed.scheduler.worker-saturation": 1.0,
}
"""The embedded cluster's Dask settings (a cluster of your own: its workers' settings)."""
CONNECT_TIMEOUT = 10.0
"""s: how long to wait for a scheduler given by address."""


def batch_size(cells: int, workers: int) -> int:
    """The default cells per task for ``cells`` cells on ``workers`` workers."""
    return max(1, min(MAX_BATCH, math.ceil(cells / (BATCHES_PER_WORKER * max(1, workers)))))


def _batches(cells: list[dict], size: int, definition: MapDefinition) -> Iterator[list[dict]]:
    """Batches of about ``size`` cells; a workspace map's grid rows are never split, so that
    each cell's bisection takes its guess from the same neighbour (the cell before it in its row,
    :class:`payload.maps.cells._Neighbours`) however the map is batched or resumed: the
    answers are the same, to the bit."""
    row = definition.map_kind.row
    if row is None:
        for k in range(0, len(cells), size):
            yield cells[k : k + size]
        return
    per_row = row(definition.grid) * len(definition.methods)
    batch: list[dict] = []
    for _, row in groupby(cells, key=lambda c: c["cell"] // per_row):
        batch.extend(row)
        if len(batch) >= size:
            yield batch
            batch = []
    if batch:
        yield batch


def run_map(
    definition: MapDefinition,
    *,
    store: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch: int | None = None,
    progress: bool | None = None,
    only: set[int] | None = None,
) -> MapResult:
    """Compute the cells of ``definition`` not yet in ``store`` (all of them without a
    store) and return every cell's record (see the module for the options); ``only``: just
    the cells of those numbers (a refined map's level, :mod:`payload.maps.refine`)."""
    only = _checked(definition, workers, scheduler, batch, only)
    if progress is None:
        progress = sys.stderr.isatty()
    urdf_text = _description(definition)
    start = time.perf_counter()
    opened = MapStore(store, definition) if store is not None else None
    for note in opened.notes if opened is not None else ():
        warnings.warn(note, StoreWarning, stacklevel=2)
    bar = None
    try:
        done = opened.done() if opened is not None else set()
        todo = [c for c in definition.cells() if c["cell"] not in done
                and (only is None or c["cell"] in only)]  # fmt: skip
        records: list[dict] = []
        size = definition.size if only is None else len(only)
        already = len(done) if only is None else len(done & only)
        bar = MapProgress(size, already, definition.kind) if progress else None

        def finished(batch_records: list[dict]) -> None:
            if opened is not None:
                opened.write(batch_records)
            else:
                records.extend(batch_records)
            if bar is not None:
                bar.update(len(batch_records))

        if todo:
            text = definition.to_json()
            if workers == 0:
                for cells in _batches(todo, batch or batch_size(len(todo), 1), definition):
                    finished(compute_batch(text, cells, urdf_text))
            elif scheduler is None and local.available():
                n = workers or os.cpu_count() or 1
                arm_for(definition, urdf_text)  # built here once: the workers fork with it
                lock = () if opened is None else (opened.lock_fd,)
                pool = local.LocalPool(n, compute_batch, text, urdf_text, finished, _failed, lock)
                pool.run(_batches(todo, batch or batch_size(len(todo), n), definition))
            else:
                _on_dask(text, todo, finished, scheduler, workers, batch, urdf_text, compute_batch,
                         definition)  # fmt: skip
        table = opened.table() if opened is not None else None
    except KeyboardInterrupt:
        if opened is None:
            raise
        kept = len(opened.done())
        raise MapInterrupted(
            f"the store {opened.path} keeps the {kept} finished cells of {definition.size}; "
            "the same command resumes the map"
        ) from None
    finally:
        if bar is not None:
            bar.close()  # also on Ctrl-C: the terminal's line is left clean
        if opened is not None:
            opened.close()
    return MapResult.of(definition, records, table, time.perf_counter() - start, len(done))


def _checked(definition, workers, scheduler, batch, only) -> set[int] | None:
    """:func:`run_map`'s arguments checked (a PayloadError naming the bad one); ``only`` as
    a set of the map's cell numbers."""
    if not isinstance(definition, MapDefinition):
        raise PayloadError(
            "definition must be a payload.maps.MapDefinition (define_workspace, "
            f"define_duration, define_pairs, define_motors), got {type(definition).__name__}"
        )
    if workers is not None and (not isinstance(workers, int) or not 0 <= workers <= 1024):
        raise PayloadError(
            f"workers must be a count from 0 (this process) to 1024, got {workers!r}"
        )
    if workers == 0 and scheduler is not None:
        raise PayloadError("workers=0 runs in this process; give no scheduler with it")
    if batch is not None and (not isinstance(batch, int) or not 1 <= batch <= 10_000):
        raise PayloadError(f"batch must be a number of cells from 1 to 10000, got {batch!r}")
    return None if only is None else _cell_numbers(only, definition.size)


def _cell_numbers(only: object, size: int) -> set[int]:
    """``only`` as a set of the map's cell numbers (0 to size - 1), else a PayloadError
    naming the first that is not one."""
    try:
        numbers = list(only)  # type: ignore[call-overload]
    except TypeError:
        raise PayloadError(f"only must be a set of cell numbers, got {only!r}") from None
    for n in numbers:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 0 <= n < size:
            raise PayloadError(
                f"only must hold cell numbers of the map, 0 to {size - 1}, got {n!r}"
            )
    return {int(n) for n in numbers}


def _description(definition: MapDefinition) -> bytes | None:
    """The map's URDF or MJCF file as bytes (sent to the workers: a worker may not have the
    file), checked against the hash the definition holds; None for a bundled arm."""
    described = described_file(definition.arguments)
    if described is None:
        return None
    key, path = described
    text = description_bytes(path)
    now = hashlib.sha256(text).hexdigest()
    if now != definition.source_sha256:
        raise PayloadError(
            f"the {key.upper()} {path} changed since the map was defined (sha256 "
            f"{definition.source_sha256[:12]} then, {now[:12]} now): define the map again"
        )
    return text


def _on_dask(text, todo, finished, scheduler, workers, batch, urdf_text, function,
             definition) -> None:  # fmt: skip
    """Run ``function(text, cells, urdf_text)`` on batches of ``todo`` on Dask; hand each
    batch's records to ``finished`` as it ends."""
    import dask
    from distributed import Client, KilledWorker, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler is None:
            # the workers ignore Ctrl-C (a terminal sends it to every process of the group):
            # this process stops them, after the store has every finished batch
            main = threading.current_thread() is threading.main_thread()
            handler = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
            try:
                with dask.config.set(EMBEDDED_CONFIG):
                    cluster = LocalCluster(
                        n_workers=workers or os.cpu_count() or 1,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.CRITICAL,
                    )
            finally:
                if main:
                    signal.signal(signal.SIGINT, handler)
            client = Client(cluster)
            from .quiet import QuietLogs

            client.register_plugin(QuietLogs())
        else:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise PayloadError(
                    f"cannot reach the Dask scheduler at {scheduler!r}: {exc}"
                ) from None
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    futures = []
    try:
        n = len(client.scheduler_info().get("workers", {})) or 1
        size = batch or batch_size(len(todo), n)
        shipped = client.scatter(urdf_text, broadcast=True) if urdf_text is not None else None
        cells_of = {}
        for cells in _batches(todo, size, definition):
            future = client.submit(function, text, cells, shipped, retries=1, pure=False)
            cells_of[future.key] = cells
            futures.append(future)
        for future in as_completed(futures):
            cells = cells_of[future.key]
            try:
                records = future.result()
            except KilledWorker as exc:
                records = [_failed(c, "lost", f"the worker died running it: {exc}") for c in cells]
            except Exception as exc:  # the batch's own code raised outside a cell
                records = [_failed(c, "error", f"{type(exc).__name__}: {exc}") for c in cells]
            finished(records)
            future.release()
    finally:
        # only what is still running is cancelled, in one message: a cancel per finished
        # future reaches a user's scheduler after the goodbye (its CommClosedError traceback)
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        client.close()
        if cluster is not None:
            cluster.close()


def _failed(cell: dict, status: str, why: str) -> dict:
    record = base_record(cell)
    record.update(status=status, error=why, wall_time=0.0)
    return record
