"""noc at dry fronts: the figures of docs/numerics.md ("Measured at dry fronts").

Ritter's dam break (flat, frictionless, K = 1, g = 9.81, h0 = 10 m onto a dry bed,
[-500, 1500] m, t = 20 s) and Stoker's (10 m | 1 m) with minmod and MC at 400, 1600
and 6400 cells; the Table I cap (configs/parabolic_cap.toml) with every
reconstruction at 200, 400, 800 cells (E (84) at t = 8 and its order), and the step
count at 1000-8000 cells with its log-log slope.

Usage: ``python benchmarks/dry_fronts.py [--quick]`` (``--quick`` stops the step
count at 4000 cells).
"""

from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

import avaflow1d
from avaflow1d.exact import RitterDamBreak, exact_solution, stoker_state
from avaflow1d.scene import load_scene

G, H0, T = 9.81, 10.0, 20.0
CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "configs"
CAP, DAM_BREAK = CONFIGS / "parabolic_cap.toml", CONFIGS / "dam_break.toml"
RITTER = RitterDamBreak(H0, G)
RECONSTRUCTIONS = ("minmod", "mc", "vanleer", "superbee", "central", "weno2", "weno3", "central3")


def dam_break(cells, reconstruction, right_h=0.0):
    """configs/dam_break.toml with noc onto right_h, output at t = 0 and 20 s."""
    scene = load_scene(DAM_BREAK, [f"domain.cells={cells}", "solver.name=noc", f"solver.reconstruction={reconstruction}",
                                   f"release.right_h={right_h} m", f'output.times=["0 s", "{T} s"]'])
    return scene, avaflow1d.run(scene)


def ritter():
    contour = RITTER.contour(1e-3, T)
    print(f"Ritter at t = {T:g} s: exact 1e-3 m contour {contour:.2f} m from the dam")
    print(" reconstruction | cells | lag of the last cell with h > 1e-3 m [m] (dx) | u/u_exact - 1 | L1(h)")
    for r in ("minmod", "mc"):
        for n in (400, 1600, 6400):
            scene, ds = dam_break(n, r)
            x = scene.domain.centres
            h, u = ds.h.sel(time=T).values, ds.u.sel(time=T).values
            j = int(np.flatnonzero(h > 1e-3)[-1])
            hbar, _ = RITTER.cell_averages(scene.domain.edges, T)
            ue = float(RITTER.u(x[j], T))
            print(f" {r:14s} | {n:5d} | {contour - x[j]:7.2f} ({(contour - x[j]) / scene.domain.dx:5.1f}) "
                  f"| {u[j] / ue - 1:+.3f} | {np.abs(h - hbar).sum() / hbar.sum():.2e}")


def stoker():
    hm, um, s = stoker_state(H0, 1.0, G)
    print(f"\nStoker at t = {T:g} s: h_m = {hm:.4f} m, u_m = {um:.4f} m/s, shock speed {s:.4f} m/s")
    print(" reconstruction | cells | shock - exact [dx] | max |h/h_m - 1| | max |u/u_m - 1|")
    for r in ("minmod", "mc"):
        for n in (400, 1600, 6400):
            scene, ds = dam_break(n, r, right_h=1.0)
            x, dx = scene.domain.centres, scene.domain.dx
            h, u = ds.h.sel(time=T).values, ds.u.sel(time=T).values
            level = 0.5 * (hm + 1.0)
            j = int(np.flatnonzero(h > level)[-1])
            shock = x[j] + (h[j] - level) / (h[j] - h[j + 1]) * dx
            a, b = (um - math.sqrt(G * hm)) * T, s * T
            inside = (x > a + 0.1 * (b - a)) & (x < b - 0.1 * (b - a))
            print(f" {r:14s} | {n:5d} | {(shock - s * T) / dx:+.2f} | {np.abs(h[inside] / hm - 1).max():.1e} "
                  f"| {np.abs(u[inside] / um - 1).max():.1e}")


def cap(cells, reconstruction):
    scene = load_scene(CAP, [f"domain.cells={cells}", "output.times=[0.0, 8.0]",
                             f"solver.reconstruction={reconstruction}"])
    ds = avaflow1d.run(scene, raise_on_failure=False)
    if ds.attrs["run_status"] != "success":
        return math.nan, ds.attrs["run_steps"], float(ds.time[-1])
    hbar, _ = exact_solution(scene).cell_averages(scene.domain.edges, 8.0)
    return np.abs(ds.h.sel(time=8.0).values - hbar).sum() / hbar.sum(), ds.attrs["run_steps"], 8.0


def cap_table():
    print("\nTable I cap (noc): E (84) at t = 8 and its order from 200 to 800 cells")
    for r in RECONSTRUCTIONS:
        e = [cap(n, r) for n in (200, 400, 800)]
        order = math.log2(e[0][0] / e[2][0]) / 2
        print(f" {r:9s} " + " ".join(f"{v[0]:.2e}" for v in e) + f"  order {order:.2f}")


def step_counts(cells):
    print(f"\nTable I cap (noc): steps to t = 8 at {', '.join(map(str, cells))} cells and the log-log slope")
    for r in RECONSTRUCTIONS:
        steps = np.array([cap(n, r)[1] for n in cells], dtype=float)
        slope = np.polyfit(np.log(cells), np.log(steps), 1)[0]
        print(f" {r:9s} " + " ".join(f"{int(s):6d}" for s in steps) + f"  slope {slope:.3f}")


if __name__ == "__main__":
    ritter()
    stoker()
    cap_table()
    step_counts((1000, 2000, 4000) if "--quick" in sys.argv else (1000, 2000, 4000, 8000))
