"""The installed distribution's version (the CLI's ``--version`` and the maps' records)."""

from __future__ import annotations


def version() -> str:
    """``payload-capacity``'s version, or a note that it runs from a source tree."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("payload-capacity")
    except PackageNotFoundError:  # run from a source tree without installing
        return "unknown (not installed)"
