"""xacro descriptions: a ``.xacro`` file expanded to URDF text by the PyPI ``xacro`` package,
without ROS.

ROS resolves ``$(find PKG)`` through its package index; here a package is found, in order,
in ``packages`` (``{"ur_description": "/path/to/ur_description"}``, the CLI's
``--package-dir PKG=PATH``), as ``DIR/PKG`` under a folder of ``package_dirs`` (a folder
holding packages, as for ``package://`` meshes), or as the package the file itself is in (the
nearest folder above it with a ``package.xml`` naming it). ``args`` are xacro's
``NAME:=VALUE`` arguments. An argument the root element's own attributes use (``<robot
name="$(arg name)">``, before xacro has read the ``<xacro:arg>`` defaults) takes its literal
default from the file.

The expansion runs in a forked child process (Linux) bounded in time (:data:`TIMEOUT`),
address space and output size, so a description that recurses without end or grows without
bound is refused like any other bad input; where processes cannot be forked it runs in this
process. Every failure is a :class:`robot.URDFParseError` naming the file and xacro's first
line.
"""

from __future__ import annotations

import os
import re
import select
import signal
import sys
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .exceptions import ModelError, URDFParseError

TIMEOUT = 30.0
"""Seconds an expansion may take."""
MAX_OUTPUT = 32 * 1024 * 1024
"""Bytes of URDF an expansion may write."""
MAX_MEMORY = 2 * 1024**3
"""Bytes of address space the expanding child may map beyond what it was forked with."""
SUFFIXES = (".xacro",)
"""A description file is expanded when its name ends so (``ur.urdf.xacro``, ``arm.xacro``)."""

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_LOCK = threading.Lock()  # xacro keeps its state in module globals


def is_xacro(path: str | Path) -> bool:
    """True for a file name ending in ``.xacro``."""
    return str(path).endswith(SUFFIXES)


@dataclass(frozen=True)
class Expansion:
    """A xacro file's URDF ``text``, the ``args`` it was expanded with (the given ones and
    the root's defaults taken) and the ``packages`` it found (name: folder)."""

    text: str
    args: Mapping[str, str] = field(default_factory=dict)
    packages: Mapping[str, str] = field(default_factory=dict)

    def describe(self) -> str:
        """``ur_type:=ur5e name:=ur``, for the header and ``--describe``."""
        return " ".join(f"{k}:={v}" for k, v in self.args.items()) or "no arguments"


def parse_args(items: Sequence[str] | Mapping[str, str] | None) -> dict[str, str]:
    """xacro arguments from ``NAME:=VALUE`` strings (or a mapping), checked."""
    if items is None:
        return {}
    if isinstance(items, Mapping):
        pairs = list(items.items())
    elif isinstance(items, str):
        raise ModelError(f"xacro arguments must be a list of NAME:=VALUE, got {items!r}")
    else:
        pairs = []
        for item in items:
            if not isinstance(item, str) or ":=" not in item:
                raise ModelError(f"xacro argument {item!r} is not NAME:=VALUE (e.g. ur_type:=ur5e)")
            name, value = item.split(":=", 1)
            pairs.append((name.strip(), value))
    out = {}
    for name, value in pairs:
        if not isinstance(name, str) or not _NAME.match(name) or not isinstance(value, str):
            raise ModelError(
                f"xacro argument {name!r}:={value!r}: a name is letters, digits and _, a value text"
            )
        out[name] = value
    return out


def parse_packages(items: Sequence[str]) -> tuple[dict[str, str], list[str]]:
    """``--package-dir`` values: ``PKG=PATH`` (one package's folder) or ``PATH`` (a folder
    holding packages); (the named packages, the plain folders)."""
    named, plain = {}, []
    for item in items:
        name, sep, path = item.partition("=")
        if sep and _NAME.match(name.strip()):
            named[name.strip()] = path
        else:
            plain.append(item)
    return named, plain


def own_package(path: Path) -> tuple[str, str] | None:
    """(name, folder) of the ROS package ``path`` is in: the nearest ``package.xml`` above."""
    for folder in path.resolve().parents:
        manifest = folder / "package.xml"
        if manifest.is_file() and manifest.stat().st_size < 1_000_000:
            try:
                name = ET.parse(manifest).getroot().findtext("name")
            except ET.ParseError:
                return None
            return (name.strip(), str(folder)) if name else None
    return None


class _Finder:
    """``$(find PKG)`` without ROS: the folder of package PKG (module docstring's order)."""

    def __init__(self, source: Path, packages: Mapping[str, str], dirs: Sequence[str]) -> None:
        self.packages = {k: str(Path(v).expanduser()) for k, v in packages.items()}
        self.dirs = list(dirs)
        own = own_package(source)
        if own is not None:
            self.packages.setdefault(*own)
        self.found: dict[str, str] = {}
        self.missing = ""

    def __call__(self, package: str) -> str:
        folder = self.packages.get(package)
        if folder is None:
            for d in self.dirs:
                if (Path(d) / package).is_dir():
                    folder = str(Path(d) / package)
                    break
        if folder is None or not Path(folder).is_dir():
            known = ", ".join(sorted(self.packages)) or "none"
            self.missing = (
                f"$(find {package}): package {package!r} not found (give --package-dir "
                f"{package}=PATH; packages known: {known})"
            )
            raise LookupError(self.missing)
        self.found[package] = folder
        return folder


def _root_defaults(path: Path, args: Mapping[str, str]) -> dict[str, str]:
    """The literal ``<xacro:arg>`` defaults of the root file that its root element's
    attributes use and ``args`` does not give: xacro evaluates those attributes before it
    reads the defaults (``<robot name="$(arg name)">`` fails without ``name:=...``)."""
    from .files import read_text_bounded

    text = read_text_bounded(path, MAX_OUTPUT, "xacro file", ModelError)
    try:
        root = ET.fromstring(text.lstrip("\ufeff \t\r\n"))
    except ET.ParseError:
        return {}  # xacro itself reports the file's problem
    used = set()
    for value in root.attrib.values():
        used |= set(re.findall(r"\$\(arg\s+([A-Za-z_][A-Za-z0-9_]*)\s*\)", value))
    out = {}
    for child in root:
        if not isinstance(child.tag, str) or not child.tag.endswith("}arg"):
            continue
        name, default = child.get("name"), child.get("default")
        if name in used and name not in args and default is not None and "$" not in default:
            out[name] = default
    return out


def _expand_here(path: Path, args: dict[str, str], finder: _Finder) -> str:
    """The expansion in this process (xacro's globals patched for ``$(find)``, restored)."""
    import xacro
    import xacro.substitution_args as substitution

    with _LOCK:
        saved = substitution._eval_find, substitution._eval_dict.get("find")
        substitution._eval_find = finder
        substitution._eval_dict["find"] = finder
        old_stdout = sys.stdout
        try:
            doc = xacro.process_file(str(path), mappings=dict(args))
            return doc.toprettyxml(indent="  ")
        finally:
            sys.stdout = old_stdout
            substitution._eval_find, substitution._eval_dict["find"] = saved
            xacro.substitution_args_context["arg"] = {}


def _message(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    if isinstance(exc, RecursionError):
        text = "the macros recurse without end"
    if isinstance(exc, MemoryError):
        text = f"more than {MAX_MEMORY // 1024**3} GB of memory"
    return text.splitlines()[0].strip()


def _bound_memory(resource) -> None:
    """Let the child grow by at most MAX_MEMORY beyond the address space it was forked with
    (a process that imported much, a Jupyter kernel or a test worker, may already map more
    than MAX_MEMORY: a bound on the total would fail the first allocation)."""
    try:
        with open("/proc/self/statm") as statm:
            mapped = int(statm.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        mapped = 0
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = mapped + MAX_MEMORY
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    if soft == resource.RLIM_INFINITY or limit < soft:
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _expand_forked(path: Path, args: dict[str, str], finder: _Finder, timeout: float) -> str:
    """The expansion in a forked child: bounded in time, memory and output."""
    import resource

    import xacro  # noqa: F401  (imported before the fork: the child need not import)

    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: expand, write "0" + text or "1" + message, and leave
        status = 0
        try:
            os.close(read)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            _bound_memory(resource)
            sys.stderr = sys.stdout = open(os.devnull, "w")  # xacro prints its warnings
            try:
                data = b"0" + _expand_here(path, args, finder).encode()
                found = "\n".join(f"{k}={v}" for k, v in finder.found.items())
                data += b"\0" + found.encode()
            except BaseException as exc:
                data = b"1" + (finder.missing or _message(exc)).encode()
            view = memoryview(data)
            while view:
                view = view[os.write(write, view[: 1 << 16]) :]
        except BaseException:
            status = 1
        finally:
            os._exit(status)
    os.close(write)
    chunks, size, deadline = [], 0, time.monotonic() + timeout
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise URDFParseError(str(path), f"xacro took more than {timeout:g} s to expand it")
            ready, _, _ = select.select([read], [], [], min(left, 0.5))
            if not ready:
                continue
            chunk = os.read(read, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
            if size > MAX_OUTPUT + 1:
                raise URDFParseError(
                    str(path), f"xacro wrote more than {MAX_OUTPUT} bytes of URDF for it"
                )
    finally:
        os.close(read)
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        os.waitpid(pid, 0)
    data = b"".join(chunks)
    if not data:
        raise URDFParseError(str(path), "xacro's expansion died (no output)")
    if data[:1] == b"1":
        raise URDFParseError(str(path), "xacro: " + data[1:].decode(errors="replace"))
    text, _, found = data[1:].partition(b"\0")
    for line in found.decode().splitlines():
        name, _, folder = line.partition("=")
        finder.found[name] = folder
    return text.decode()


def expand_xacro(
    path: str | Path,
    args: Sequence[str] | Mapping[str, str] | None = None,
    packages: Mapping[str, str] | None = None,
    package_dirs: Sequence[str] = (),
    timeout: float = TIMEOUT,
) -> Expansion:
    """The URDF text of the xacro file ``path`` expanded with ``args`` (``NAME:=VALUE``
    strings or a mapping), ``$(find PKG)`` resolved through ``packages`` (name: folder),
    ``package_dirs`` (folders holding packages) and the file's own package."""
    p = Path(path)
    if not p.is_file():
        from .exceptions import URDFNotFound

        raise URDFNotFound(str(path), "xacro")
    given = parse_args(args)
    if not isinstance(timeout, int | float) or not 0 < timeout <= 3600:
        raise URDFParseError(str(path), f"timeout must be in (0, 3600] s, got {timeout!r}")
    given = {**_root_defaults(p, given), **given}
    finder = _Finder(p, dict(packages or {}), package_dirs)
    try:
        import xacro  # noqa: F401
    except ImportError:  # pragma: no cover - a dependency
        why = "the xacro package is not installed (pip install xacro)"
        raise URDFParseError(str(path), why) from None
    if sys.platform.startswith("linux"):
        text = _expand_forked(p, given, finder, float(timeout))
    else:  # pragma: no cover - no fork
        try:
            text = _expand_here(p, given, finder)
        except Exception as exc:
            why = finder.missing or _message(exc)
            raise URDFParseError(str(path), "xacro: " + why) from None
    if len(text.encode()) > MAX_OUTPUT:
        raise URDFParseError(str(path), f"xacro wrote more than {MAX_OUTPUT} bytes of URDF")
    return Expansion(text=text, args=given, packages=dict(finder.found))
