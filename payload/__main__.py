"""``python -m payload``: the ``max-payload`` command. An interrupt while the entry point
itself loads (before its handler exists) is answered as the entry point answers one: one
line, exit 130."""

try:
    from .cli.entry import main
except KeyboardInterrupt:
    import os
    import sys

    sys.stderr.write("max-payload: interrupted\n")
    sys.stderr.flush()
    os._exit(130)

raise SystemExit(main())
