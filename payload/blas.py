"""numpy's BLAS on one thread where the toolkit's own linear algebra is small and repeated.

OpenBLAS's threads slow small factorisations on a loaded 2-core machine and take the other
core from a map's workers: an SVD of identify's 60000 x 10 regressor took 256 ms with them
and 17 ms on one thread. :func:`one_thread` limits numpy's BLAS to one thread for a block
(threadpoolctl), unless the environment sets its threads itself
(:data:`~payload.methods.optimal_ipopt.BLAS_THREADS`); CasADi's own OpenBLAS is set apart
(:mod:`payload.methods.optimal_ipopt`).
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Iterator

BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The environment variables by which one sets the BLAS threads oneself."""


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """numpy's BLAS on one thread inside the block (as it was after it)."""
    if any(name in os.environ for name in BLAS_THREADS):
        yield
        return
    controller = _controller()
    if controller is None:  # a dependency; without it, numpy's threads as they are
        yield
        return
    with controller.limit(limits=1, user_api="blas"):
        yield


@functools.cache
def _controller():
    """threadpoolctl's view of the loaded BLAS libraries, made once (making it scans the
    process's libraries: 3.6 ms, a twentieth of an identify); None without threadpoolctl."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:
        return None
    return ThreadpoolController()


def on_one_thread(function):
    """``function`` run inside :func:`one_thread` (a decorator)."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with one_thread():
            return function(*args, **kwargs)

    return wrapper
