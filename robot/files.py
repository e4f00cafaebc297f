"""Atomic file writes: a file is either the old one or the whole new one, never half.

Used by the recorder and by :mod:`payload.output` (result sets); not part of :mod:`robot`'s
top-level API."""

from __future__ import annotations

import os
from pathlib import Path


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    import tempfile  # here: a command that writes nothing does not load it

    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a result file is ordinary
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def read_text_bounded(path: str | Path, limit: int, what: str, error: type[Exception]) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes (a leading BOM dropped),
    else ``error`` naming ``what``, the path and the cause: a FIFO, a device (``/dev/zero``)
    or a folder is refused before it is opened for reading, so no read blocks or grows
    without end."""
    import stat

    p = Path(path)
    try:
        info = os.stat(p)
    except OSError as exc:
        raise error(f"{what} {p}: cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{what} {p}: not a regular file (a folder, FIFO or device)")
    if info.st_size > limit:
        raise error(f"{what} {p}: {info.st_size} bytes, more than the {limit} accepted")
    try:
        with open(p, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{what} {p}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise error(f"{what} {p}: more than the {limit} bytes accepted")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def read_toml_bounded(path: str | Path, limit: int, what: str, error: type[Exception]) -> dict:
    """A TOML file read as :func:`read_text_bounded` reads it, parsed; ``error`` naming
    ``what`` and the path for text that is not TOML or is nested too deeply to parse."""
    return parse_toml(read_text_bounded(path, limit, what, error), path, what, error)


def parse_toml(text: str, source: str | Path, what: str, error: type[Exception]) -> dict:
    """TOML ``text`` parsed, else ``error`` naming ``what`` and ``source``: not TOML, or
    nested too deeply to parse."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} {source}: not TOML ({exc})") from None
    except RecursionError:
        raise error(f"{what} {source}: nested too deeply to be a {what}") from None
