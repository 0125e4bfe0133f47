"""The exact-margin harness: a staggered interior scheme measured without its margins.

On the parabolic cap (paper's problem 2, `avaflow1d.exact.SimilarityCap`) the cells
near the two margins are overwritten with the exact cell averages after every
substep, so the error that remains is the interior scheme's alone.  This is how
docs/third_order.md measures the third-order interior (`kernels3`), and the same
harness takes a margin treatment next: pass a ``substep`` that does the margins
and a smaller `width` (0: impose only the dry cells beyond the margins).

Everything is on the staggered grids of `Noc`: parity 0 on the cells of
``[domain]``, parity 1 on the n + 1 cells centred on their faces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exact import exact_solution
from ..exact.cap import SimilarityCap
from .base import Problem

__all__ = ["ExactMarginHarness", "HarnessRun"]


@dataclass(frozen=True)
class HarnessRun:
    """Errors of a harness run at its output times.

    Attributes
    ----------
    times : ndarray
    error : ndarray
        E (84): sum |h - hbar| / sum hbar against exact cell averages.
    error_m : ndarray
        The same for m.
    substeps : int
    """

    times: np.ndarray
    error: np.ndarray
    error_m: np.ndarray
    substeps: int


class ExactMarginHarness:
    """Run a staggered scheme with exact cells imposed near the margins every substep.

    Parameters
    ----------
    scene : Scene
        A cap released on a plane (its exact solution must be a `SimilarityCap`);
        its ``[solver]`` table gives the CFL number and the options of `Noc`.
    width : float
        A cell is computed by the scheme only if its centre is more than
        ``width`` cells inside the exact support at the end of the substep;
        every other cell takes the exact average.  The default 4 keeps every
        computed cell's stencil (and its smoothness switch's) off the margin
        cells.
    substep : callable, optional
        ``substep(h, m, parity, dt) -> (h, m)``, one staggered step; default the
        scene's `Noc` backend's own substep (order 2 or 3 as the scene says).
    """

    def __init__(self, scene, width=4.0, substep=None):
        from .noc import Noc, NocState

        cap = exact_solution(scene)
        if not isinstance(cap, SimilarityCap):
            raise ValueError("the exact-margin harness needs a cap on a plane (a SimilarityCap)")
        self.scene = scene
        self.cap = cap
        self.problem = Problem.from_scene(scene)
        self.backend = Noc(self.problem, **scene.solver.options)
        self.width = float(width)
        self.dx = self.problem.dx
        self._state = NocState
        if substep is None:
            def substep(h, m, parity, dt):
                new = self.backend._substep(NocState(h, m, parity), dt)
                return new.h, new.m
        self._substep = substep

    # -- grids ---------------------------------------------------------------
    def edges(self, parity):
        """Cell edges of the grid of `parity`."""
        p = self.problem
        if parity == 0:
            return p.edges
        return p.x_min - 0.5 * self.dx + np.arange(p.cells + 2) * self.dx

    def centres(self, parity):
        e = self.edges(parity)
        return 0.5 * (e[1:] + e[:-1])

    def exact(self, parity, t):
        """Exact cell averages (h, m) on the grid of `parity` at time t."""
        return self.cap.cell_averages(self.edges(parity), t)

    def interior(self, parity, t):
        """Cells computed by the scheme (True) at time t."""
        x = self.centres(parity)
        reach = self.width * self.dx
        return (x - reach > float(self.cap.tail(t))) & (x + reach < float(self.cap.front(t)))

    def impose(self, h, m, parity, t):
        """h, m with every non-interior cell set to its exact average at t."""
        he, me = self.exact(parity, t)
        keep = self.interior(parity, t)
        return np.where(keep, h, he), np.where(keep, m, me)

    # -- measurements ------------------------------------------------------------
    def max_step(self, h, m):
        """Stable duration of a pair of substeps (the backend's own rule)."""
        return self.backend.max_step(self._state(h, m, 0))

    def run(self, times):
        """Errors E (84) of h and m at `times` (starting from exact data at t = 0)."""
        times = np.asarray(times, float)
        h, m = self.exact(0, 0.0)
        t = 0.0
        err, err_m = [], []
        count = 0
        for target in times:
            while t < target:
                remaining = target - t
                steps = max(1, math.ceil(remaining / self.max_step(h, m) * (1.0 - 1e-12)))
                dt = remaining / steps
                half = 0.5 * dt
                h, m = self.impose(*self._substep(h, m, 0, half), 1, t + half)
                t_new = target if steps == 1 else t + dt
                h, m = self.impose(*self._substep(h, m, 1, half), 0, t_new)
                t = t_new
                count += 2
            he, me = self.exact(0, t)
            err.append(np.abs(h - he).sum() / he.sum())
            err_m.append(np.abs(m - me).sum() / np.abs(me).sum())
        return HarnessRun(times, np.array(err), np.array(err_m), count)

    def one_step_error(self, t, cfl=None, parity=0):
        """Local error of one substep from exact data at t, over the interior cells.

        The substep's length is ``cfl dx / speed`` (speed the largest wave speed of
        the exact state; cfl the scene's by default), so that it shrinks with dx.

        Returns
        -------
        l1, linf : float
            dx sum |h - hbar| over the interior cells, and max |h - hbar|.
        dt : float
        """
        cfl = self.problem.cfl if cfl is None else cfl
        h, m = self.exact(parity, t)
        dt = 0.5 * self.max_step(*self.exact(0, t)) * cfl / self.problem.cfl
        hn, mn = self._substep(h, m, parity, dt)
        he, _ = self.exact(1 - parity, t + dt)
        keep = self.interior(1 - parity, t + dt)
        diff = np.abs(hn - he)[keep]
        return float(self.dx * diff.sum()), float(diff.max()), dt
