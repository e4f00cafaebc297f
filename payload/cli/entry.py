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


AGAIN_AFTER = 0.1
"""s: an interrupt that landed in an import is raised again after this, should the import
have swallowed it."""


def _interrupt(signum: int, frame: object) -> None:
    """Python's own SIGINT handler, remembering that it ran: an interrupt that lands while a
    C extension imports (NumPy's ``PyCapsule_Import``) can come out as an ImportError, and
    one that an extension's initialisation clears (a C-level ``PyErr_Clear`` after a failed
    optional import) would vanish: one that lands in an import is raised again shortly
    (:func:`_raise_again`), where nothing is being cleaned up yet."""
    _INTERRUPTS.append(signum)
    if len(_INTERRUPTS) == 1 and _in_import(frame):
        _raise_again()
    raise KeyboardInterrupt


def _in_import(frame: object) -> bool:
    """Whether ``frame`` runs within an import (an ``importlib`` bootstrap frame below it)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):  # type: ignore[attr-defined]
            return True
        frame = frame.f_back  # type: ignore[attr-defined]
    return False


def _raise_again() -> None:
    """SIGINT to the main thread once more after :data:`AGAIN_AFTER` s (a real signal, so
    that it wakes a sleep or a system call as the first did), unless the first one has been
    answered by then (the answer ignores SIGINT)."""
    import threading

    main = threading.main_thread().ident

    def again() -> None:
        if signal.getsignal(signal.SIGINT) is _interrupt and main is not None:
            signal.pthread_kill(main, signal.SIGINT)

    timer = threading.Timer(AGAIN_AFTER, again)
    timer.daemon = True
    timer.start()


def main(argv: Sequence[str] | None = None) -> int:
    """Run :func:`payload.cli.main`; an interrupt prints one line and exits with 130 (also
    where the interrupt's exception was swallowed on its way: the run's own exit code is not
    the answer to a Ctrl-C)."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt)
    try:
        from . import main as run

        code = run(argv)
        return _interrupted("") if _INTERRUPTS else code
    except KeyboardInterrupt as stop:
        return _interrupted(str(stop))
    except Exception:
        # what an interrupt turned into on its way out of an import: an ImportError (a C
        # extension's), or importlib's own KeyError when it landed in a module lock's acquire
        # (CPython 3.11 then fails on the lock's bookkeeping, seen once in 1290 test runs)
        if not _INTERRUPTS:
            raise
        return _interrupted("")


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
