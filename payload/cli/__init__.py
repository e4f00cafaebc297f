"""The command line: ``max-payload`` (:mod:`payload.cli.single`), ``max-payload map ...``
(:mod:`payload.cli.map`), ``max-payload identify`` and ``excite``
(:mod:`payload.cli.identify`), ``max-payload diagram`` (:mod:`payload.cli.diagram`), their
options (:mod:`payload.cli.args`, ``cli_options.toml``), what
they share (:mod:`payload.cli.common`) and their output sets (:mod:`payload.cli.result_files`).

This module imports nothing heavy: :func:`main` dispatches, and the entry point
(:mod:`payload.cli.entry`) catches an interrupt while the rest loads.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """``max-payload [map|diagram|identify|excite ...]``; returns its exit code (``--help``)."""
    raw = list(sys.argv[1:] if argv is None else argv)
    if raw[:1] == ["map"]:
        from .map import main as map_main

        return map_main(raw[1:])
    if raw[:1] == ["diagram"]:
        from .diagram import main as diagram_main

        return diagram_main(raw[1:])
    if raw[:1] == ["identify"]:
        from .identify import identify_main

        return identify_main(raw[1:])
    if raw[:1] == ["excite"]:
        from .identify import excite_main

        return excite_main(raw[1:])
    from .single import main as single_main

    return single_main(raw)
