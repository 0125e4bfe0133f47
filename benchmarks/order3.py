"""Figures of docs/third_order.md: the third-order interior against the second-order one.

    python benchmarks/order3.py [--quick] [--ritter]

1. Cost per step: CPU time per pair of substeps of `Noc.step` at N = 400 and 4096
   (the cap, t in [0, 1]), order 3 against order 2, as ratios measured in one run.
2. The exact-margin harness (``avaflow1d.solvers.exact_margins``) on the Table I cap:
   E(8) at 100/200/400 cells and the one-step interior errors.
3. The weights: linear, always nonlinear, and the smoothness switch, on the cap
   (harness) and the travelling shock.
4. Work-precision on the cap (captured margins) and the shock: E (84) at the final
   time against the CPU time of the whole run.
5. With ``--ritter``: Ritter's dam break, the last cell with h > 1e-3 m against the
   exact contour, at 400/1600/6400 cells (takes a few minutes).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import avaflow1d  # noqa: E402
from avaflow1d.exact import RitterDamBreak, exact_solution  # noqa: E402
from avaflow1d.scene import load_scene  # noqa: E402
from avaflow1d.solvers import kernels3  # noqa: E402
from avaflow1d.solvers.base import Problem  # noqa: E402
from avaflow1d.solvers.exact_margins import ExactMarginHarness  # noqa: E402
from avaflow1d.solvers.noc import Noc  # noqa: E402

CONFIGS = os.path.join(ROOT, "configs")
VARIANTS = [("2", "central"), ("2", "mc"), ("2", "weno3"), ("3", "weno3"), ("3", "central3")]


def scene(name, cells, order, reconstruction, extra=()):
    return load_scene(os.path.join(CONFIGS, name), [f"domain.cells={cells}", f"solver.order={order}",
                                                    f"solver.reconstruction={reconstruction}", *extra])


def cost_per_step(cells, repeat=3):
    """CPU seconds per `Noc.step` for each variant, best of `repeat`."""
    out = {}
    for order, rec in VARIANTS:
        sc = scene("parabolic_cap.toml", cells, order, rec)
        backend = Noc(Problem.from_scene(sc), **sc.solver.options)
        best = math.inf
        for _ in range(repeat):
            state = backend.initial_state()
            backend.step(state, 1e-4)        # compiled before timing
            steps, t0 = 0, time.process_time()
            t = 0.0
            while t < 1.0:
                dt = min(backend.max_step(state), 1.0 - t)
                state = backend.step(state, dt)
                t += dt
                steps += 1
            best = min(best, (time.process_time() - t0) / steps)
        out[order, rec] = best
    return out


def harness_table(cells=(100, 200, 400)):
    rows = {}
    for order, rec in (("2", "central"), ("3", "weno3"), ("3", "central3")):
        for n in cells:
            h = ExactMarginHarness(scene("parabolic_cap.toml", n, order, rec))
            run = h.run([4.0, 8.0])
            rows[order, rec, n] = (run.error, h.one_step_error(1.0))
    return rows


def shock_figures(cells, order="3", reconstruction="weno3"):
    sc = scene("shock.toml", cells, order, reconstruction)
    ds = avaflow1d.run(sc)
    ex = exact_solution(sc)
    h = ds.h.isel(time=-1).values
    x = ds.x.values
    level = 0.6
    j = np.flatnonzero(h > level)[0]
    pos = x[j - 1] + (level - h[j - 1]) / (h[j] - h[j - 1]) * (x[1] - x[0])
    dx = x[1] - x[0]
    return (pos - float(ex.position(6.0))) / dx, max(h.max() - 0.9, 0.0), max(0.3 - h.min(), 0.0)


def weights_table():
    rows = {}
    saved = kernels3.SWITCH
    try:
        for label, switch in (("linear (central3)", None), ("always nonlinear", 1e-300),
                              ("switch sigma_0 = 0.5", 0.5)):
            rec = "central3" if switch is None else "weno3"
            if switch is not None:
                kernels3.SWITCH = switch
            e = ExactMarginHarness(scene("parabolic_cap.toml", 400, "3", rec)).run([8.0]).error[-1]
            e100 = ExactMarginHarness(scene("parabolic_cap.toml", 100, "3", rec)).run([8.0]).error[-1]
            rows[label] = (e100, e, shock_figures(90, "3", rec), shock_figures(360, "3", rec))
    finally:
        kernels3.SWITCH = saved
    return rows


def work_precision(problem, ladder):
    rows = {}
    config, t_end = ("parabolic_cap.toml", 8.0) if problem == "cap" else ("shock.toml", 6.0)
    for order, rec in VARIANTS:
        for n in ladder:
            sc = scene(config, n, order, rec, (f"output.times=[0,{t_end}]",))
            avaflow1d.run(scene(config, 20, order, rec, ("output.times=[0,0.01]",)))   # compiled
            t0 = time.process_time()
            ds = avaflow1d.run(sc)
            cpu = time.process_time() - t0
            hbar, _ = exact_solution(sc).cell_averages(sc.domain.edges, t_end)
            e = float(np.abs(ds.h.isel(time=-1).values - hbar).sum() / hbar.sum())
            rows[order, rec, n] = (e, cpu)
    return rows


def ritter(cells, cfl, order, reconstruction):
    """configs/dam_break.toml with noc: how far the last cell with h > 1e-3 m lies behind
    the exact 1e-3 m contour at t = 20 s."""
    sc = load_scene(os.path.join(CONFIGS, "dam_break.toml"), [f"domain.cells={cells}", "solver.name=noc", f"solver.cfl={cfl}",
                                                 f"solver.order={order}", f"solver.reconstruction={reconstruction}",
                                                 'output.times=["0 s", "20 s"]'])
    ds = avaflow1d.run(sc)
    h = ds.h.isel(time=-1).values
    j = np.flatnonzero(h > 1e-3)[-1]
    return RitterDamBreak(10.0, 9.81).contour(1e-3, 20.0) - float(ds.x.values[j])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="smaller ladders")
    p.add_argument("--ritter", action="store_true", help="also Ritter's dam break (minutes)")
    a = p.parse_args(argv)

    print("## Cost per step (CPU s per Noc.step, ratios to order 2 central in the same run)\n")
    for cells in (400,) if a.quick else (400, 4096):
        c = cost_per_step(cells)
        base = c["2", "central"]
        print(f"N = {cells}: " + ", ".join(f"order {o} {r}: {v * 1e3:.3f} ms ({v / base:.2f})"
                                          for (o, r), v in c.items()))
    print("\n## Exact-margin harness, Table I cap\n")
    print("| order | reconstruction | N | E(4) | E(8) | one-step L1 | one-step max |")
    print("|---|---|---|---|---|---|---|")
    for (o, r, n), (e, (l1, mx, _)) in harness_table().items():
        print(f"| {o} | {r} | {n} | {e[0]:.3e} | {e[1]:.3e} | {l1:.3e} | {mx:.3e} |")
    print("\n## Weights\n")
    print("| weights | cap E(8, 100) | cap E(8, 400) | shock 90: pos (dx), over, under | shock 360 |")
    print("|---|---|---|---|---|")
    for label, (e100, e, s90, s360) in weights_table().items():
        fmt = lambda s: f"{s[0]:+.2f}, {s[1]:.1e}, {s[2]:.1e}"
        print(f"| {label} | {e100:.3e} | {e:.3e} | {fmt(s90)} | {fmt(s360)} |")
    for problem, ladder in (("cap", (100, 200, 400, 800)), ("shock", (90, 180, 360, 720))):
        if a.quick:
            ladder = ladder[:2]
        print(f"\n## Work-precision, {problem}: E (CPU s)\n")
        rows = work_precision(problem, ladder)
        print("| order | reconstruction | " + " | ".join(f"N = {n}" for n in ladder) + " |")
        print("|---|---|" + "---|" * len(ladder))
        for order, rec in VARIANTS:
            cells = " | ".join(f"{rows[order, rec, n][0]:.2e} ({rows[order, rec, n][1]:.3f})" for n in ladder)
            print(f"| {order} | {rec} | {cells} |")
    if a.ritter:
        print("\n## Ritter: last cell with h > 1e-3 m behind the exact contour (m)\n")
        print("| order | reconstruction | CFL | N = 400 | N = 1600 | N = 6400 |")
        print("|---|---|---|---|---|---|")
        for order, rec in (("2", "mc"), ("3", "weno3"), ("3", "central3")):
            for cfl in (0.4, 0.49):
                lags = [ritter(n, cfl, int(order), rec) for n in (400, 1600, 6400)]
                print(f"| {order} | {rec} | {cfl} | " + " | ".join(f"{v:.2f}" for v in lags) + " |")


if __name__ == "__main__":
    main()
