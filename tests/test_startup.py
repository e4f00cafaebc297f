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
SPARED = ("importlib.metadata", "importlib.resources", "numpy.random", "tempfile", "email")
"""Left out of start-up: the version is read for ``--version`` alone, the bundled files
are read by path, the parameter map's bodies are written out (robot.arm), a result file's
temporary file is made when one is written."""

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
    # parser_output's temporary file for the URDF parser's output is the one tempfile a
    # run makes
    assert [m for m in SPARED if m in modules and not (m == "tempfile" and not argv)] == []
