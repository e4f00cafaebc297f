"""The embedded pool: a map's batches on worker processes forked from this one (Linux).

Forked, a worker starts with what this process has loaded (NumPy, Pinocchio, the toolkit,
the map's arm, built here once before the fork): no interpreter start, no imports, no
scheduler. On two cores a 16x16 bisection map of the paper's arm with two workers takes
about half the plain loop's time, where Dask's ``LocalCluster`` took 1.55 times it
(``benchmarks/maps.py``; docs/performance.md). The semantics are the embedded cluster's:

- a batch that raises outside a cell records its cells as ``error``;
- a worker that dies (a crash, ``os._exit``, the memory bound) breaks the pool: the batches
  that were in flight then run again, each alone on a fresh worker, and one that kills its
  worker alone records its cells as ``lost``; the other batches go on;
- the workers ignore Ctrl-C (a terminal sends it to the whole process group): this process
  stops them, and the store keeps every finished batch; they die with this process
  (``PR_SET_PDEATHSIG``), so a killed map leaves no worker behind holding its store;
- each worker's address space is bounded to its share of the machine's memory
  (``RLIMIT_AS``), as Dask's nanny bounds a worker: a cell that grows past it fails.

Where processes cannot be forked so (not Linux), the embedded Dask cluster runs instead
(:func:`payload.maps.execute.run_map`).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections import deque
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

Batch = list[dict]
MIN_MEMORY = 2 * 1024**3
"""Bytes: the least address space a worker gets, whatever its share."""


def available() -> bool:
    """True where the pool can run: fork and ``prctl`` (Linux)."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def memory_share(workers: int) -> int:
    """Bytes of address space for each of ``workers`` workers: the machine's memory shared
    among them (at least :data:`MIN_MEMORY`)."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return max(MIN_MEMORY, total // max(1, workers))


def _worker_start(memory: int, close: tuple[int, ...]) -> None:
    """In each worker: ignore Ctrl-C, die with the parent, bound the memory, and close the
    parent's descriptors that must not outlive it (the store's lock)."""
    import ctypes
    import resource

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    libc = ctypes.CDLL(None, use_errno=True)
    PR_SET_PDEATHSIG = 1
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard == resource.RLIM_INFINITY or memory < hard:
        resource.setrlimit(resource.RLIMIT_AS, (memory, hard))
    for fd in close:
        try:
            os.close(fd)
        except OSError:
            pass


class LocalPool:
    """``run(batches)``: ``function(text, cells, urdf_text)`` of each batch on ``workers``
    forked processes; each batch's records go to ``finished`` as it ends, and
    ``failed(cell, status, why)`` makes the record of a cell of a batch that raised
    (``error``) or killed its worker (``lost``). ``close``: descriptors the workers close."""

    def __init__(
        self,
        workers: int,
        function: Callable[[str, Batch, bytes | None], list[dict]],
        text: str,
        urdf_text: bytes | None,
        finished: Callable[[list[dict]], None],
        failed: Callable[[dict, str, str], dict],
        close: Iterable[int] = (),
    ) -> None:
        self.workers = max(1, workers)
        self.function, self.text, self.urdf_text = function, text, urdf_text
        self.finished, self.failed = finished, failed
        self.initargs = (memory_share(self.workers), tuple(close))

    def run(self, batches: Iterable[Batch]) -> None:
        queue = deque(batches)
        while queue:
            for cells in self._until_broken(queue):
                self._alone(cells)

    def _pool(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                   initializer=_worker_start, initargs=self.initargs)  # fmt: skip

    def _until_broken(self, queue: deque[Batch]) -> list[Batch]:
        """Run the queue's batches, at most one in flight per worker, until it is empty
        or a worker dies; the batches then in flight (the suspects)."""
        pool = self._pool(self.workers)
        flight: dict[Future, Batch] = {}
        try:
            while queue or flight:
                while queue and len(flight) < self.workers:
                    try:
                        future = pool.submit(self.function, self.text, queue[0], self.urdf_text)
                    except BrokenProcessPool:  # a worker died since the last wait: the
                        return list(flight.values())  # batch not taken stays queued
                    flight[future] = queue.popleft()
                done, _ = wait(flight, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        records = future.result()
                    except BrokenProcessPool:
                        return list(flight.values())
                    except Exception as exc:  # the batch's own code raised outside a cell
                        why = f"{type(exc).__name__}: {exc}"
                        records = [self.failed(c, "error", why) for c in flight[future]]
                    del flight[future]
                    self.finished(records)
            return []
        finally:
            _stop(pool)

    def _alone(self, cells: Batch) -> None:
        """One suspect batch on a worker of its own: lost if that worker dies too."""
        pool = self._pool(1)
        try:
            records = pool.submit(self.function, self.text, cells, self.urdf_text).result()
        except BrokenProcessPool as exc:
            why = f"the worker died running it: {exc}"
            records = [self.failed(c, "lost", why) for c in cells]
        except Exception as exc:
            records = [self.failed(c, "error", f"{type(exc).__name__}: {exc}") for c in cells]
        finally:
            _stop(pool)
        self.finished(records)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop the pool now: its queued work cancelled, its workers killed (an interrupt must
    not wait for a running batch; the pool keeps no public handle on them)."""
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.kill()
    for process in processes:
        process.join()
