"""The references of tests/test_front_tracking.py's tapered blocks.

A 10 m block on [-200, 200] m (flat, frictionless, K = 1) whose thickness falls
linearly to 0 over w beyond each end; the Lagrangian backend at 16 times the tested
cells, its front where h = 1e-6 h0 at t = 5, 10, 15 s, for tapers of 0.5 and 1 dx of
the tested grids (500, 1000, 2000 cells on [-1000, 1000] m), and noc-ft on the
tested grid beside it.  Also the 1 cm taper (the backend's own lag behind Ritter's
front) and the 8-dx taper at 1000 cells.

Usage: ``python benchmarks/taper_reference.py`` (about 10 minutes; the 32000-cell runs dominate).
"""

from __future__ import annotations

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

import avaflow1d  # noqa: E402
from avaflow1d.measures import extent  # noqa: E402
from test_front_tracking import H0, taper_block  # noqa: E402

TIMES = (5.0, 10.0, 15.0)


def fronts(ds, tracked):
    if tracked:
        return [float(ds.x_front.sel(time=t)) for t in TIMES]
    _, front = extent(ds.x.values, ds.h.values, 1e-6 * H0)
    return [float(front[list(ds.time.values).index(t)]) for t in TIMES]


def main():
    cases = [(cells, k) for cells in (500, 1000, 2000) for k in (0.5, 1.0)] + [(1000, 8.0), (1000, 0.005)]
    for cells, k in cases:
        width = k * 2000.0 / cells
        ref = fronts(avaflow1d.run(taper_block(width, 16 * cells, "lagrangian")), tracked=False)
        ft = fronts(avaflow1d.run(taper_block(width, cells)), tracked=True)
        dx = 2000.0 / cells
        print(f"{cells:5d} cells, taper {width:g} m ({k:g} dx): lagrangian x{16}: "
              + " ".join(f"{v:.3f}" for v in ref) + " | noc-ft: " + " ".join(f"{v:.3f}" for v in ft)
              + " | (noc-ft - ref) / dx: " + " ".join(f"{(a - b) / dx:+.2f}" for a, b in zip(ft, ref)), flush=True)


if __name__ == "__main__":
    main()
