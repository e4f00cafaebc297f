"""The ``max-payload`` entry point: Ctrl-C at any moment ends with one line and exit 130.

This module imports nothing heavy, so that an interrupt while Pinocchio and NumPy load is
caught here as well as one during the computation.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence

EXIT_INTERRUPTED = 130
_INTERRUPTS: list[int] = []


def _interrupt(signum: int, frame: object) -> None:
    """Python's own SIGINT handler, remembering that it ran: an interrupt that lands while a
    C extension imports (NumPy's ``PyCapsule_Import``) can come out as an ImportError."""
    _INTERRUPTS.append(signum)
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Run :func:`payload.cli.main`; an interrupt prints one line and exits with 130."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt)
    try:
        from . import main as run

        return run(argv)
    except ImportError:
        if not _INTERRUPTS:
            raise
        return _interrupted("")
    except KeyboardInterrupt as stop:
        return _interrupted(str(stop))


def _interrupted(said: str) -> int:  # type: ignore[return]
    """One line, and exit 130 at once (see below)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut this short
    said = f": {said}" if said else ""  # a map says what its store kept
    sys.stderr.write(f"max-payload: interrupted{said}\n")
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    # Exit now, with our code: an interrupt that landed while an extension ran Python
    # code (Boost.Python's exec, while Pinocchio loads) leaves CPython's "unhandled
    # KeyboardInterrupt" flag set, and a normal exit would then kill the process with
    # SIGINT (exit -2) although the interrupt was handled. Everything that needs
    # cleaning (partial output sets) was cleaned while the exception propagated.
    os._exit(EXIT_INTERRUPTED)
