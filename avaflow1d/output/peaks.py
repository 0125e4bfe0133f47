"""Per-step accumulators over the grid: peak thickness, peak speed, first arrival.

`Peaks` is handed to `avaflow1d.driver.integrate` as its ``on_step`` callback, so
it sees the initial state and the state after every accepted step, not only the
output times.  It takes the grid cell averages from `Backend.grid_state`, which
returns the state's own arrays where a backend keeps them on the grid (``noc``)
and the backend's gridded observation otherwise (the Lagrangian mesh is remapped
onto the grid every step).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["Peaks", "arrival_threshold"]


def arrival_threshold(backend):
    """The thickness above which a cell counts as reached: the run's margin threshold.

    The backend's `margin_threshold` where it has one (noc's default is 1e-3 of
    the largest initial thickness), else noc's default; never below the
    backend's dry threshold `h_dry`.
    """
    threshold = backend.margin_threshold
    if threshold is None:
        threshold = 1e-3 * backend.problem.h_scale
    return max(float(threshold), float(backend.h_dry))


class Peaks:
    """Running h_max, u_max (peak |u|) and t_arrival on the domain grid.

    Parameters
    ----------
    backend : Backend
        Its ``grid_state(state)`` gives (h, m) on the grid.
    """

    def __init__(self, backend):
        cells = backend.problem.cells
        self.backend = backend
        self.threshold = arrival_threshold(backend)
        self.h_dry = float(backend.h_dry)
        self.h_max = np.zeros(cells)
        self.u_max = np.zeros(cells)
        self.t_arrival = np.full(cells, np.nan)
        self.updates = 0

    def __call__(self, state, t):
        h, m = self.backend.grid_state(state)
        _accumulate(np.asarray(h, dtype=float), np.asarray(m, dtype=float), float(t),
                    self.threshold, self.h_dry, self.h_max, self.u_max, self.t_arrival)
        self.updates += 1


def _accumulate(h, m, t, threshold, h_dry, h_max, u_max, t_arrival):
    _kernel()(h, m, t, threshold, h_dry, h_max, u_max, t_arrival)


@functools.cache
def _kernel():
    # One compiled pass over the cells: the numpy version (seven array
    # operations) cost 10-40 % of a noc step on grids of 100-1600 cells.
    import numba

    @numba.njit(cache=True, nogil=True)
    def accumulate(h, m, t, threshold, h_dry, h_max, u_max, t_arrival):
        for i in range(h.size):
            hi = h[i]
            if hi > h_max[i]:
                h_max[i] = hi
            if hi > h_dry:
                speed = abs(m[i] / hi)
                if speed > u_max[i]:
                    u_max[i] = speed
            if hi > threshold and t_arrival[i] != t_arrival[i]:
                t_arrival[i] = t

    return accumulate
