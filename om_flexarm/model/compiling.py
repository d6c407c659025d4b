"""The first compilation of the numba kernels: said once on stderr, and kept out of the simulation's time.

numba compiles a kernel on its first call (lazily: only the kernels a run calls, for the argument types it
calls them with) and keeps the machine code in its on-disk cache (``cache=True``; ``NUMBA_CACHE_DIR`` moves
it), so a fresh installation compiles once and every later process loads the code.  numba announces every
real compilation (a cache miss, never a cache hit) with its ``numba:compile`` event, in the compiling thread
and under its global compiler lock; :func:`watch` listens to it, and for the kernels of om_flexarm

* the first compilation of each kind (planar, spatial) in a process writes one line on stderr, before it
  starts (``compiling the spatial kernels once for this installation (about 25 s)``): a cold start is
  then not a silent one;
* the time of the outermost compilations is summed per thread (:func:`seconds`), so that a simulation can
  report its own time without the compilation's (:class:`Stopwatch`).  numba writes the compiled code to its
  cache after the event ends, still under its compiler lock (``numba:compiler_lock``, also an event): an
  outermost compilation's time runs on until that lock is released, so that the writing (seconds for a large
  kernel) is left out of the simulation's time too.

A kernel's kind is that of its module (``om_flexarm.model.spatial.*``: spatial, other ``om_flexarm.model``
modules: planar); a kernel shared by both kinds (:mod:`om_flexarm.model.integrators`) takes the kind of the
invariants it is compiled for.
"""
from __future__ import annotations

import sys
import threading
import time

PACKAGE = "om_flexarm."
SPATIAL = "om_flexarm.model.spatial"
# the cold compilation of each kind's kernels, CPU seconds of the whole command rounded up: the README's main
# command and the first SCARA simulation took 30.2 s and 35.5 s of CPU with a fresh cache at a load of 3 before
# issue 21's compile-time work (branch i21compile), which cut both by a third (46 -> 29 s and 55 -> 36 s, pairs
# back to back at a load of 4-6 on the shared 2-core machine: benchmarks/core_notes.md): about 20 s and 24 s
ESTIMATE_S = {"planar": 20, "spatial": 25}

_state = threading.local()       # per thread: compile seconds so far
_announced: set = set()          # kinds already announced in this process
_depth = [0]                     # nesting of compilations (one thread at a time: numba's compiler lock)
_started = [0.0]
_installed = [False]
_lock = threading.Lock()


def seconds() -> float:
    """Seconds this thread has spent in numba compilations so far (the outermost ones; in practice the
    kernels of om_flexarm, the only code a simulation compiles)."""
    return getattr(_state, "total", 0.0)


class Stopwatch:
    """Wall seconds since its creation, less the compilation in this thread meanwhile (:meth:`elapsed`)."""

    def __init__(self):
        self._start = time.perf_counter()
        self._compiled = seconds()

    def elapsed(self) -> float:
        return max(0.0, time.perf_counter() - self._start - (seconds() - self._compiled))


def kind_of(module: str, arg_classes=()) -> str | None:
    """``'planar'``, ``'spatial'`` or None (not a kernel of om_flexarm) for a kernel defined in ``module``;
    ``arg_classes``: the Python classes of its arguments' types (a shared kernel takes its invariants' kind)."""
    if not module.startswith(PACKAGE):
        return None
    kinds = {kind_of(getattr(c, "__module__", "")) for c in arg_classes} - {None}
    if module.startswith(SPATIAL) or "spatial" in kinds:
        return "spatial"
    return "planar"


def notice(kind: str) -> str:
    """The one line said before the first compilation of ``kind``'s kernels."""
    return f"om-flexarm: compiling the {kind} kernels once for this installation (about {ESTIMATE_S[kind]} s)"


def compile_started(module: str, arg_classes=(), stream=None) -> None:
    """A compilation starts (numba's event): announce its kind once, start the clock of the outermost one."""
    _depth[0] += 1
    if _depth[0] != 1:
        return
    if getattr(_state, "pending", None) is None:
        _started[0] = time.perf_counter()
    kind = kind_of(module, arg_classes)
    if kind is None:
        return
    with _lock:
        first = kind not in _announced
        _announced.add(kind)
    if first:
        print(notice(kind), file=sys.stderr if stream is None else stream, flush=True)


def compile_ended() -> None:
    """A compilation ends: the outermost one adds its time to this thread's :func:`seconds`, at once, or when
    numba's compiler lock is released if this thread holds it (numba then writes its cache)."""
    _depth[0] = max(0, _depth[0] - 1)
    if _depth[0] != 0:
        return
    if getattr(_state, "lock_depth", 0) > 0:
        if getattr(_state, "pending", None) is None:
            _state.pending = _started[0]
    else:
        _state.total = seconds() + (time.perf_counter() - _started[0])


def lock_acquired() -> None:
    """numba's compiler lock is taken (or waited for) in this thread."""
    _state.lock_depth = getattr(_state, "lock_depth", 0) + 1


def lock_released() -> None:
    """numba's compiler lock is released in this thread: a compilation that ended under it adds its time."""
    _state.lock_depth = max(0, getattr(_state, "lock_depth", 0) - 1)
    start = getattr(_state, "pending", None)
    if _state.lock_depth == 0 and start is not None:
        _state.pending = None
        _state.total = seconds() + (time.perf_counter() - start)


def _arg_classes(args) -> tuple:
    return tuple(c for c in (getattr(a, "instance_class", None) for a in args or ()) if c is not None)


def watch() -> None:
    """Listen to numba's compilations (once per process; nothing without numba)."""
    if _installed[0]:
        return
    _installed[0] = True
    try:
        from numba.core import event
    except ImportError:     # pragma: no cover - without numba nothing compiles
        return

    class _Listener(event.Listener):
        def on_start(self, ev):
            data = ev.data or {}
            disp = data.get("dispatcher")
            module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
            compile_started(module, _arg_classes(data.get("args")))

        def on_end(self, ev):
            compile_ended()

    class _Lock(event.Listener):
        def on_start(self, ev):
            lock_acquired()

        def on_end(self, ev):
            lock_released()

    event.register("numba:compile", _Listener())
    event.register("numba:compiler_lock", _Lock())


def entry(kernel, *args):
    """``kernel``'s compiled code for the types of ``args``, callable from Python without numba's per-call
    type dispatch: for a kernel called once per step by a Python integrator (``solve_ivp``).

    numba types the arguments of every call made through the dispatcher, and for the invariants' NamedTuples
    of arrays that costs tens of microseconds in a fresh process and grew to above a millisecond in a long
    one (the test suite: 35 us against 1.2 ms per call of the planar ``torque_rates``); the entry point only
    unboxes.  It checks nothing: the caller passes arrays of exactly the compiled types (C-contiguous, same
    dtype and rank; anything else is read as if it were).  Without numba (a pure-Python ``kernel``) the kernel itself is returned."""
    if not hasattr(kernel, "overloads"):
        return kernel
    from numba import typeof
    signature = tuple(typeof(a) for a in args)
    kernel.compile(signature)
    return kernel.overloads[signature].entry_point
