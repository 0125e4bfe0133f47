"""Compiling the numerical kernels: saying so, and timing it apart from the run.

The kernels are numba functions cached on disk (``cache=True``): the first run in
an environment compiles the ones it uses, later runs load them.  A run cannot
know beforehand whether numba's cache holds what it needs (numba checks the
source files, its own version, the CPU), so `CompileClock` does not guess: it
listens to numba's compile events (``numba.core.event``, numba's event API for
applications) while a run executes.  It sees a compile of any compiled module of
the package, says so when the first one starts, and adds up the time spent in
them, which the driver keeps out of the run's wall time.
"""

from __future__ import annotations

import functools
import sys
import threading
import time

__all__ = ["CompileClock", "ESTIMATE_S", "announce"]

#: Seconds a first run spends compiling: the README's cap with noc takes 8 to
#: 10 s on two cores (benchmarks/startup.py measures it).
ESTIMATE_S = 10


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
