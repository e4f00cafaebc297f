"""A set of result files that readers only ever see whole.

:class:`ResultSet` writes every file of a set into a fresh sibling directory of the target
and then puts it in place in one step: an atomic exchange of the two directories
(``renameat2(RENAME_EXCHANGE)`` on Linux) when the target exists, a plain rename when it does
not. A reader sees the old set or the new one, never a mix; two runs into the same target
each leave a whole set (the last one to finish wins); an interrupted run leaves the old set
untouched and removes its own partial directory.

A target that holds files the toolkit did not write is never replaced (a set lists its
files in its marker, so a set with a file of the user's added is refused too); a target that
is a symbolic link, a mount point or the current folder is refused: the check runs before
any computation (:meth:`ResultSet.check`). A set that cannot be written whole (a full disk)
leaves nothing behind.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from robot.files import write_bytes_atomic, write_text_atomic

from ..exceptions import PayloadError

__all__ = ["MARKER", "ResultSet", "write_bytes_atomic", "write_text_atomic"]

MARKER = "max-payload.set"
"""A file in every result set: the target may be replaced only if it has one (or is empty),
and holds nothing but the files it lists."""
_WRITTEN = frozenset(
    {"result.json", "capacity.png", "motion.html", "all.json", "map.json", "map.png",
     "cells.csv", MARKER}
)  # fmt: skip
"""What the toolkit writes into a set: the files of a set whose marker lists none (older)."""

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directories atomically (Linux renameat2); False where it is not available."""
    import ctypes  # here, as tempfile below: a run that writes no set does not load them
    import ctypes.util

    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    renameat2.restype = ctypes.c_int
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):  # this file system cannot
        return False
    raise OSError(err, os.strerror(err), str(b))


class ResultSet:
    """``with ResultSet(target) as out: out.path / "result.json" ...``; in place on exit.

    Files are written into ``out.path`` (a fresh directory beside ``target``); on a clean
    exit the set replaces ``target`` in one step; on an exception (an interrupt included)
    the partial directory is removed and ``target`` is left as it was.
    """

    def __init__(self, target: str | Path) -> None:
        self.target = Path(target)
        self.path: Path | None = None

    def check(self, probe: bool = True) -> None:
        """Raise :class:`PayloadError` unless the target can take a result set (``probe``:
        try making the scratch folder there too, as :meth:`__enter__` does in any case)."""
        t = self.target
        if t.name in ("", ".", "..") or Path(os.path.abspath(t)) == Path.cwd():
            raise PayloadError(
                f"--out {t} names the current folder or its parent; give a new folder for the set"
            )
        if t.is_symlink():
            raise PayloadError(f"--out {t} is a symbolic link; give the folder itself")
        if t.is_dir() and os.path.ismount(t):
            raise PayloadError(f"--out {t} is a mount point; give a folder inside it")
        if t.exists() and not t.is_dir():
            raise PayloadError(f"--out {t} exists and is not a directory")
        if t.is_dir():
            entries = [p.name for p in t.iterdir()]
            listed = _listed(t / MARKER) if MARKER in entries else set()
            others = sorted(set(entries) - listed) if MARKER in entries else sorted(entries)
            if others:
                shown = ", ".join(others[:5]) + (", ..." if len(others) > 5 else "")
                raise PayloadError(
                    f"--out {t} holds files max-payload did not write ({shown}); "
                    "give a new or empty directory"
                )
        parent = t.resolve().parent
        if not parent.is_dir():
            try:
                parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise PayloadError(f"cannot create the folder of --out {t}: {exc}") from exc
        if not os.access(parent, os.W_OK):
            raise PayloadError(f"cannot write beside --out {t}: {parent} is not writable")
        if probe:  # what the folder's file system allows, tried before any work
            os.rmdir(self._scratch(parent))

    def _scratch(self, parent: Path) -> Path:
        """A new hidden folder beside the target (where the set is written before it is
        moved in place), or a PayloadError saying why there can be none (a file system that
        takes no folders, such as /proc, though the permissions say it is writable)."""
        import tempfile

        try:
            return Path(tempfile.mkdtemp(prefix=f".{self.target.name}.new-", dir=parent))
        except OSError as exc:
            raise PayloadError(
                f"cannot write beside --out {self.target}: {exc.strerror or exc} in {parent}"
            ) from None

    def __enter__(self) -> ResultSet:
        self.check(probe=False)  # the scratch folder made next is the probe
        parent = self.target.resolve().parent
        self.path = self._scratch(parent)
        try:
            os.chmod(self.path, 0o777 & ~_umask())
            (self.path / MARKER).write_text(_NOTE)
        except BaseException:  # a full disk, an interrupt: nothing left behind
            _rmtree(self.path)
            raise
        return self

    def __exit__(self, kind, value, traceback) -> None:
        assert self.path is not None
        if kind is not None:
            _rmtree(self.path)
            return
        self.commit()

    def commit(self) -> None:
        """Put the new set in place of the target in one step; remove the old set."""
        new, target = self.path, self.target
        assert new is not None
        try:
            names = sorted(p.name for p in new.iterdir())
            (new / MARKER).write_text(_NOTE + "".join(f"{name}\n" for name in names))
            for _ in range(5):  # another run may put its set in place between two steps
                if target.is_dir():
                    if _exchange(new, target):
                        _rmtree(new)  # now holds the old set
                        _sweep(target)
                        return
                    # no atomic exchange on this file system: move the old set aside first
                    import tempfile

                    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=new.parent))
                    try:
                        os.rename(target, old / "set")
                    except FileNotFoundError:
                        pass
                    finally:
                        _rmtree(old)
                try:
                    os.rename(new, target)
                    _sweep(target)
                    return
                except OSError as exc:
                    if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                        raise
            raise PayloadError(f"could not put the results in place at {target}")
        except BaseException:
            _rmtree(new)
            raise


_NOTE = "written by max-payload; replaced whole by the next run. Its files:\n"
STALE = 3600.0
"""s: a staging folder of this set untouched for this long was left by a killed run."""


def _sweep(target: Path) -> None:
    """Remove the staging folders (``.NAME.new-*``, ``.NAME.old-*``) of ``target`` that a
    killed run left, once a run has put a whole set in place: those untouched for
    :data:`STALE` s (a younger one may be another run's, still writing)."""
    import time

    now = time.time()
    for pattern in (f".{target.name}.new-*", f".{target.name}.old-*"):
        for folder in target.parent.glob(pattern):
            try:
                if (
                    folder.is_dir()
                    and not folder.is_symlink()
                    and now - folder.stat().st_mtime > STALE
                ):
                    _rmtree(folder)
            except OSError:
                continue


def _listed(marker: Path) -> set[str]:
    """The files a set's marker lists (an older marker lists none: what sets hold)."""
    try:
        lines = marker.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return {MARKER}
    names = {line.strip() for line in lines[1:] if line.strip()}
    return (names | {MARKER}) if names else set(_WRITTEN)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _rmtree(path: Path) -> None:
    """``shutil.rmtree(path, ignore_errors=True)``, imported when a set is replaced
    (``shutil`` brings the archive modules: start-up)."""
    import shutil

    shutil.rmtree(path, ignore_errors=True)
