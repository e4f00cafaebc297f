"""Property: whatever numbers, strings and lengths the numeric options get, the command ends
in bounded time with a documented exit code, at most one line on stderr, no traceback."""

import contextlib
import io
import math
import signal
import time

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload.cli import main
from payload.cli.args import EXIT_MEANINGS

NUMERIC = [
    "--duration", "--gravity", "--effort-limit", "--motor-slope", "--kp", "--kv", "--gamma",
    "--eps0", "--tolerance", "--hold", "--resolution", "--upper", "--max-upper", "--q0", "--qf",
]  # fmt: skip
TIME_LIMIT = 90.0
"""s: no single run may take longer (the alarm below turns a hang into a failure)."""


def _number_text(x: float) -> str:
    return repr(x) if math.isfinite(x) else str(x)


plausible = st.one_of(  # values a user might type: most runs then compute something
    st.floats(0.05, 50.0).map(_number_text),
    st.lists(st.floats(-3.0, 3.0).map(_number_text), min_size=2, max_size=2).map(",".join),
)
values = st.one_of(
    plausible,
    plausible,
    st.floats(allow_nan=True, allow_infinity=True).map(_number_text),
    st.floats(-1e3, 1e3).map(_number_text),
    st.lists(st.floats(-10, 10).map(_number_text), min_size=0, max_size=4).map(",".join),
    st.lists(st.floats().map(_number_text), min_size=1, max_size=3).map(",".join),
    st.text(max_size=12),
)
argv = st.tuples(
    st.sampled_from(["bisection", "trajectory"]),
    st.lists(st.tuples(st.sampled_from(NUMERIC), values), min_size=1, max_size=3),
)


class _TooLong(Exception):
    pass


def _alarm(signum, frame):
    raise _TooLong


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
@given(argv)
def test_numeric_options_never_crash(case):
    method, options = case
    args = ["--method", method, "--resolution", "0.5"]
    for option, value in options:
        args += [option, value]
    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT)
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(args)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.perf_counter() - start
    text = err.getvalue()
    assert code in EXIT_MEANINGS, (args, code, text)
    assert "Traceback" not in text and "Warning" not in text, (args, text)
    assert len(text.strip().splitlines()) <= 1, (args, text)
    # an answer is silent on stderr, except the line that says it is only a lower bound
    # (status at_least: the search's bound, exit 0); every other exit says why in one line
    quiet = text == "" or text.startswith("max-payload: at least ")
    assert (code == 0) == quiet, (args, code, text)
    assert elapsed < TIME_LIMIT
