"""The ``max-payload`` entry point: Ctrl-C at any moment ends with one line and exit 130.

This module imports nothing heavy, so that an interrupt while Pinocchio and NumPy load is
caught here as well as one during the computation.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run :func:`payload.cli.main`; an interrupt prints one line and returns 130."""
    try:
        from .cli import main as run

        return run(argv)
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut this short
        sys.stderr.write("max-payload: interrupted\n")
        sys.stderr.flush()
        return EXIT_INTERRUPTED
