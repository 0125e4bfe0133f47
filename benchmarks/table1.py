"""Table I of Tai et al. (2002) reproduced with noc-ft, beside the paper's figures.

Runs the parabolic cap (docs/theory.md, "The paper's test problems", 2) on [0, 320/9] with 100, 200 and 400 cells (the
paper's dx = 32/90, 32/180, 32/360), CFL 0.3, unlimited central slopes inside, and
prints the error (84) against exact cell averages and against exact centre values
at t = 1, 2, 4, 6, 8, with the orders, in the paper's unit of 1e-4.  Then: the
margins at t = 8, noc-ft against noc (cut-off and thin layer) at 400 cells, the
crest oscillation of limited slopes and weno3, and the third-order stretch variant.

Usage: ``python benchmarks/table1.py [--quick]`` (``--quick`` skips the comparisons).
"""

from __future__ import annotations

import math
import pathlib
import sys
import time

import numpy as np

import avaflow1d
from avaflow1d.exact import exact_solution
from avaflow1d.scene import load_scene

TIMES = [1.0, 2.0, 4.0, 6.0, 8.0]
#: Table I of the paper (scale 1e-4): NFT(90), NFT(180), NFT(360), order.
PAPER = {1.0: (6.429, 1.023, 0.150, 2.77), 2.0: (16.521, 2.217, 0.303, 2.87),
         4.0: (23.625, 2.776, 0.331, 3.07), 6.0: (23.641, 2.680, 0.318, 3.07),
         8.0: (22.648, 2.620, 0.311, 3.07)}
CELLS = (100, 200, 400)

#: The Table I cap: configs/parabolic_cap.toml (domain [0, 320/9], CFL 0.3, central slopes).
CONFIG = pathlib.Path(__file__).resolve().parents[1] / "configs" / "parabolic_cap.toml"


def scene(cells, **solver):
    """The cap on `cells` cells with noc-ft (or the backend and options in `solver`)."""
    options = {"name": "noc-ft", **solver}
    return load_scene(CONFIG, [f"domain.cells={cells}", f"output.times={[0.0] + TIMES}"]
                      + [f"solver.{k}={v}" for k, v in options.items()])


def run(cells, **solver):
    sc = scene(cells, **solver)
    start = time.perf_counter()
    ds = avaflow1d.run(sc, raise_on_failure=False)
    return sc, ds, time.perf_counter() - start


def measures(sc, ds):
    """E (84) against cell averages and against centre values at each of TIMES."""
    cap = exact_solution(sc)
    avg, centre = [], []
    for t in TIMES:
        h = ds.h.sel(time=t).values
        hbar, _ = cap.cell_averages(sc.domain.edges, t)
        hc = cap.h(sc.domain.centres, t)
        avg.append(np.abs(h - hbar).sum() / hbar.sum())
        centre.append(np.abs(h - hc).sum() / hc.sum())
    return np.array(avg), np.array(centre)


def margins(sc, ds, t=8.0):
    cap = exact_solution(sc)
    dx = sc.domain.dx
    return ((float(ds.x_front.sel(time=t)) - cap.front(t)) / dx,
            (float(ds.x_tail.sel(time=t)) - cap.tail(t)) / dx)


def table(results, title):
    print(f"\n{title} (errors x 1e-4; paper NFT(90/180/360) beside)")
    head = " t | " + " | ".join(f"E({n:3d})" for n in CELLS) + " | ord 100-200 | ord 200-400 || paper 90 | 180 | 360 | ord"
    print(head)
    print("-" * len(head))
    for i, t in enumerate(TIMES):
        e = [results[n][i] for n in CELLS]
        o1, o2 = math.log2(e[0] / e[1]), math.log2(e[1] / e[2])
        p = PAPER[t]
        print(f" {t:.0f} | " + " | ".join(f"{1e4 * x:7.3f}" for x in e)
              + f" | {o1:11.2f} | {o2:11.2f} || {p[0]:8.3f} | {p[1]:.3f} | {p[2]:.3f} | {p[3]:.2f}")


def crest(sc, ds, t=8.0):
    cap = exact_solution(sc)
    inside = np.abs((sc.domain.centres - cap.centre(t)) / cap.half_length(t)) < 0.5
    h = ds.h.sel(time=t).values[inside]
    hbar = cap.cell_averages(sc.domain.edges, t)[0][inside]
    d = np.diff(h)
    return int(np.count_nonzero((d[:-1] > 0) & (d[1:] < 0))), np.abs(d).sum() - np.abs(np.diff(hbar)).sum()


def main(quick=False):
    runs = {n: run(n) for n in CELLS}
    avg = {n: measures(*runs[n][:2])[0] for n in CELLS}
    cen = {n: measures(*runs[n][:2])[1] for n in CELLS}
    print("noc-ft on the Table I cap: domain [0, 320/9], CFL 0.3, central slopes inside")
    for n in CELLS:
        sc, ds, wall = runs[n]
        # What left through the domain's ends counts: at 100 cells the front leaves before t = 8.
        b = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
        f, tl = margins(sc, ds)
        print(f"  {n} cells: {ds.attrs['run_status']}, {wall:.2f} s, max |mass budget residual|/mass "
              f"{float(np.abs(b).max() / ds.mass[0]):.1e} (left the domain: "
              f"{float(-(ds.mass_inflow_left + ds.mass_inflow_right)[-1] / ds.mass[0]) + 0.0:.1e}), "
              f"min h {float(ds.h.min()):.1e}, "
              f"margins at t = 8: front {f:+.3f} dx, tail {tl:+.3f} dx")
    table(avg, "E (84) against exact cell averages")
    table(cen, "E against exact centre values h(x_j)")
    if quick:
        return

    print("\nnoc-ft against noc on the cap at 400 cells, t = 8 (wall times from this run)")
    base = runs[400]
    rows = [("noc-ft (central)", base)]
    for vacuum in ("cut-off", "thin-layer"):
        rows.append((f"noc {vacuum} (central)", run(400, name="noc", vacuum=vacuum)))
    t_ft = base[2]
    print("  solver                 | E(84)      | front/dx | tail/dx  | wall   | wall/noc-ft")
    for name, (sc, ds, wall) in rows:
        e = measures(sc, ds)[0][-1]
        f, tl = margins(sc, ds)
        print(f"  {name:22s} | {e:.3e} | {f:+8.3f} | {tl:+8.3f} | {wall:5.2f}s | {wall / t_ft:.2f}")
    print("  (noc margins: where h crosses its margin_threshold, 1e-3 by default)")

    print("\nCrest of the cap at t = 8, 400 cells, |eta| < 1/2 (paper Figs. 12-13)")
    for solver in ("noc-ft", "noc"):
        for recon in ("minmod", "mc", "weno2", "weno3", "central"):
            sc, ds, _ = run(400, name=solver, reconstruction=recon)
            n_max, excess = crest(sc, ds)
            print(f"  {solver:6s} {recon:8s}: {n_max} local maxima, TV excess {excess:+.2e}, "
                  f"E {measures(sc, ds)[0][-1]:.2e}")

    print("\nStretch: quadratic interior (point-value fluxes, second-order predictor)")
    for recon in ("weno3", "central3"):
        e = {n: measures(*run(n, reconstruction=recon)[:2])[0] for n in (200, 400)}
        print(f"  {recon:8s}: E(8) 200 = {e[200][-1]:.3e}, 400 = {e[400][-1]:.3e}, order "
              f"{math.log2(e[200][-1] / e[400][-1]):.2f} (target 3.1e-5, order 2.8)")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
