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
import sys

try:
    from threadpoolctl import ThreadpoolController
except ImportError:      # pragma: no cover - a dependency; without it the thread setting is the user's
    ThreadpoolController = None

_controller = None       # (number of imported modules when it was made, the ThreadpoolController)


def single_threaded_blas():
    """A context in which BLAS and LAPACK use one thread (a no-op without threadpoolctl).

    Finding the loaded BLAS libraries costs ~0.3-2.5 ms (threadpoolctl scans every shared object), more than
    a simulation's integration: the controller is kept and made again only when modules have been imported
    since (a new extension module may bring its own BLAS); setting the limit then costs ~10 us."""
    global _controller
    if ThreadpoolController is None:
        return contextlib.nullcontext()
    if _controller is None or _controller[0] != len(sys.modules):
        _controller = (len(sys.modules), ThreadpoolController())
    return _controller[1].limit(limits=1, user_api="blas")
