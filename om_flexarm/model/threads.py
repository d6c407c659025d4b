"""Single-threaded BLAS for the numbers to be independent of the machine's thread settings.

OpenBLAS splits larger matrix products across threads, and the order of the partial sums then depends
on ``OPENBLAS_NUM_THREADS`` (or the core count): the last digits of a run's numbers, and through SLSQP
sometimes its outcome, changed with the thread count.  The matrices here are small (tens to a few
thousand rows), where one thread is as fast, so :func:`om_flexarm.simulate` and
:func:`om_flexarm.run_problem` run inside :func:`single_threaded_blas` (``threadpoolctl``, a dependency):
their results are bitwise the same for any thread setting (``tests/test_determinism_threads.py``).
"""
from __future__ import annotations

import contextlib

try:
    from threadpoolctl import threadpool_limits
except ImportError:      # pragma: no cover - a dependency; without it the thread setting is the user's
    threadpool_limits = None


def single_threaded_blas():
    """A context in which BLAS and LAPACK use one thread (a no-op without threadpoolctl)."""
    if threadpool_limits is None:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")
