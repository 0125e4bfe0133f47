"""Compiling the numerical kernels: saying so, and timing it apart from the run.

The kernels are numba functions cached on disk (``cache=True``): the first run in
an environment compiles the ones it uses, later runs load them.  A run cannot
know beforehand whether numba's cache holds what it needs (numba checks the
source files, its own version, the CPU), so `CompileClock` does not guess: it
listens to numba's compile events (``numba.core.event``, numba's event API for
applications) while a run executes.  It sees a compile of any compiled module of
the package, says so when the first one starts, and adds up the time spent in
them, which the driver keeps out of the run's wall time.

`with_stack_room` runs a call so that numba's compiler, which is Python, does
not trip over a defect of CPython's frame stack, and `prebuild` compiles a
backend's kernels on two cores (docs/performance.md, "The first run").
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import sys
import threading
import time
import types
from typing import NamedTuple

__all__ = ["CompileClock", "ESTIMATE_S", "Plan", "announce", "prebuild", "with_stack_room"]

#: Seconds a first run spends compiling: the README's cap with noc takes about
#: 6 s on two cores, a noc-ft run after it about 8 s (benchmarks/startup.py
#: measures both).
ESTIMATE_S = 8


#: Slots of the evaluation stack of the frame `with_stack_room` calls from: 8
#: bytes each, so that with CPython's 1000 slots of head room the frame asks for
#: just over 256 KiB and gets a 512 KiB chunk of the frame stack, about 270 KB
#: of it free above it.
_ROOM_SLOTS = 31_800


def with_stack_room(fn, /, *args, **kwargs):
    """Call ``fn(*args, **kwargs)`` from a frame with room above it on the frame stack.

    CPython up to 3.12 keeps Python frames in chunks of 16 KiB and frees a chunk
    as soon as the frame at its start returns (CPython issue gh-142183; 3.13 and
    later keep one spare chunk).  A loop deep in numba's compiler whose callee
    lands on a chunk boundary then maps and unmaps a chunk on every call: in a
    first run about a million ``mmap``/``munmap`` pairs and page faults, 3 to 4 s
    of system time on top of the compile itself.  A frame as large as this
    one's makes the interpreter give it a chunk of its own with about 270 KB
    free above it, more than the compiler's deepest stack needs, so no chunk
    boundary lies inside the compile.  The frame costs one mapping of 512 KiB
    per call (its stack slots are never touched); it changes nothing else.
    """
    return _roomy_caller()(fn, args, kwargs)


def _call(fn, args, kwargs):
    return fn(*args, **kwargs)


@functools.cache
def _roomy_caller():
    """`_call` with an evaluation stack of `_ROOM_SLOTS` slots.

    A frame's size is its locals plus its code's declared stack depth; a deeper
    declared stack than the code uses is only unused room
    (``CodeType.replace``, a public API; nothing is compiled or executed).
    """
    code = _call.__code__.replace(co_stacksize=_ROOM_SLOTS)
    return types.FunctionType(code, _call.__globals__, "call")


def announce(estimate, stream=None):
    """Print the line a run shows when it starts compiling (on stderr by default)."""
    stream = sys.stderr if stream is None else stream
    print(f"avaflow1d: compiling the numerical kernels (once per environment), about {estimate:.0f} s",
          file=stream, flush=True)


class CompileClock:
    """Context manager timing the numba compiles made in its block (by this thread).

    Compiles can only start once numba is imported; the package's backends
    import their kernels when they are built, so a clock entered after the
    backend sees every compile of the run.  Outside a numba process it measures
    nothing and costs nothing.

    Parameters
    ----------
    on_start : callable, optional
        Called as ``on_start(ESTIMATE_S)`` when the first compile starts.

    Attributes
    ----------
    seconds : float
        Wall time spent compiling (outermost compiles only: a kernel's callees
        compile inside it).
    compiles : int
        Number of outermost compiles.
    """

    def __init__(self, on_start=None):
        self.seconds = 0.0
        self.compiles = 0
        self._on_start = on_start
        self._listener = None

    def __enter__(self):
        if "numba" in sys.modules:
            from numba.core import event

            self._listener = _listener_class()(self, threading.get_ident())
            event.register("numba:compile", self._listener)
        return self

    def __exit__(self, exc_type, exc, tb):
        if self._listener is not None:
            from numba.core import event

            event.unregister("numba:compile", self._listener)
            self._listener = None
        return False

    def _started(self):
        if self.compiles == 0 and self._on_start is not None:
            on_start, self._on_start = self._on_start, None
            on_start(ESTIMATE_S)


@functools.cache
def _listener_class():
    """The numba event listener class (built on first use: it needs numba)."""
    from numba.core import event

    class Listener(event.Listener):
        def __init__(self, clock, thread):
            self.clock = clock
            self.thread = thread
            self.depth = 0
            self.start = 0.0

        def on_start(self, ev):
            if threading.get_ident() != self.thread:
                return
            if self.depth == 0:
                self.clock._started()
                self.start = time.perf_counter()
            self.depth += 1

        def on_end(self, ev):
            if threading.get_ident() != self.thread or self.depth == 0:
                return
            self.depth -= 1
            if self.depth == 0:
                self.clock.seconds += time.perf_counter() - self.start
                self.clock.compiles += 1

    return Listener


# -- compiling on two cores -------------------------------------------------------------

#: Environment variable: "0" compiles every kernel in the run's own process.
WORKER_VARIABLE = "AVAFLOW1D_COMPILE_WORKER"
#: Seconds a run waits for its compile worker before compiling the rest itself.
_WORKER_TIMEOUT = 300.0


class Plan(NamedTuple):
    """Where a backend's first run compiles its kernels (`prebuild`).

    Each entry is ``(module, function, argument codes)``: codes ``f``, ``i``,
    ``b`` are float64, int64 and bool scalars, ``f1``, ``i1``, ``b1``, ``f2``
    ... C-contiguous arrays of that type and number of dimensions, exactly the
    types the compiled step passes (a test compares them with a run's compiles).

    Attributes
    ----------
    probe : tuple
        A small kernel compiled first: if it has to be compiled rather than
        loaded from the cache, the cache is cold.
    here : tuple of tuple
        Kernels compiled in the run's process.
    worker : tuple of tuple
        Kernels compiled at the same time by a second process, into the on-disk
        cache, where the run's process then loads them.
    """

    probe: tuple
    here: tuple
    worker: tuple


def prebuild(plan, clock):
    """Compile `plan`'s kernels on two cores if the kernel cache is cold.

    numba compiles one function at a time (a lock per process), and a step's
    kernel compiles its callees inside it; the callees of the largest pieces
    are independent, so a second process compiles some of them into the shared
    on-disk cache while this one compiles the others.  The step's kernel, when
    the run first calls it, then only links them.  With the cache warm the
    probe loads and nothing else happens; with one core, or with
    ``AVAFLOW1D_COMPILE_WORKER=0``, the run compiles everything itself as it
    goes.  A worker that fails or hangs only costs time: what it did not
    compile, this process compiles when the run needs it.  Seconds waiting for
    the worker are added to ``clock.seconds``.
    """
    if plan is None:
        return
    before = clock.compiles
    _compile([plan.probe])
    if clock.compiles == before or os.environ.get(WORKER_VARIABLE, "1") == "0" or _cores() < 2:
        return
    worker = _start_worker(plan.worker)
    if worker is None:
        return                           # no second process: the run compiles as it goes
    import subprocess

    try:
        _compile(plan.here)
        start = time.perf_counter()
        worker.wait(timeout=_WORKER_TIMEOUT)
    except subprocess.TimeoutExpired:
        pass
    finally:
        if worker.poll() is None:        # timed out, or interrupted: never leave it running
            worker.kill()
            worker.wait()
    clock.seconds += time.perf_counter() - start


def _argtypes(codes):
    """The numba argument types of a `Plan` entry's codes."""
    from numba import types as nb

    scalar = {"f": nb.float64, "i": nb.int64, "b": nb.boolean}
    return tuple(nb.Array(scalar[c[0]], int(c[1:]), "C") if len(c) > 1 else scalar[c[0]]
                 for c in codes.split())


def _compile(entries):
    for module, name, codes in entries:
        kernel = getattr(importlib.import_module(module), name)
        if hasattr(kernel, "compile"):     # a plain function under NUMBA_DISABLE_JIT=1
            kernel.compile(_argtypes(codes))


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not on every platform
        return os.cpu_count() or 1


def _start_worker(entries):
    """A second interpreter compiling `entries` into the kernel cache, or None if it cannot start.

    It imports this very package (its parent directory first on its path), so
    it writes the cache entries of the same source files.
    """
    import subprocess

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "from avaflow1d.compiling import _work; _work(sys.argv[2])")
    try:
        return subprocess.Popen([sys.executable, "-c", code, root, json.dumps(entries)],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    except OSError:
        return None


def _work(entries):
    """The compile worker's job: the entries (JSON) compiled into the cache."""
    with_stack_room(_compile, [tuple(e) for e in json.loads(entries)])
