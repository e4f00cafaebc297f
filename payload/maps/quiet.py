"""The embedded cluster's workers keep Dask's own logging to themselves.

A worker process writes to the terminal's stderr (it inherits it), and its log lines are
Dask's internals, not the map's: at Ctrl-C, on a loaded machine, a worker whose scheduler has
just stopped logs "Failed to communicate with scheduler during heartbeat" with a traceback
under the command's one line. A batch that fails is recorded with its reason in the store,
so nothing the user needs is lost.
"""

from __future__ import annotations

import logging

from distributed.diagnostics.plugin import WorkerPlugin


class QuietLogs(WorkerPlugin):
    """Raise the worker's ``distributed`` loggers to CRITICAL (every worker, restarted ones
    too)."""

    name = "payload-quiet-logs"

    def setup(self, worker: object) -> None:
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
