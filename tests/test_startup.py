"""What a command loads: the default run, ``--help``, ``--version`` and ``--list`` import
none of the libraries that only the maps and some methods need, nor the stdlib modules
left out for start-up's sake (the time itself: ``benchmarks/startup.py``)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("scipy", "dask", "distributed", "pandas", "pyarrow", "casadi", "toppra", "matplotlib")
"""Loaded only where a map, a plot or the optimal, path or trajectory method runs."""
SPARED = ("importlib.metadata", "importlib.resources", "numpy.random", "tempfile", "email",
          "shutil")  # fmt: skip
"""Left out of start-up: the version is read for ``--version`` alone, the bundled files
are read by path, the parameter map's bodies are written out (robot.arm), a result file's
temporary file is made when one is written, the URDF parser's messages go to a file in
memory (Linux), the help's width is asked of ``os``. (``pkgutil`` loads only when the
compiled module is not beside its package, which is so when the tests run from a checkout
ahead of the installed package, as in CI: not checked here.)"""

PROBE = """
import contextlib, io, json, sys
from payload.cli.entry import main
with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
    main({argv!r})
print(json.dumps(sorted(sys.modules)))
"""


def loaded(argv: list[str]) -> set[str]:
    run = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv)], capture_output=True,
                         text=True, check=True, timeout=120)  # fmt: skip
    return set(json.loads(run.stdout.splitlines()[-1]))


@pytest.mark.parametrize("argv", [[], ["--help"], ["--list"], ["--version"]])
def test_a_command_loads_only_what_it_needs(argv):
    modules = loaded(argv)
    assert not [m for m in HEAVY if m in modules]
    if argv == ["--version"]:  # reads the distribution's metadata, and what that loads
        assert "importlib.metadata" in modules
        return
    spared = SPARED if sys.platform == "linux" else tuple(m for m in SPARED if m != "tempfile")
    assert [m for m in spared if m in modules] == []
