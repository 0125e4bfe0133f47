"""Table I of Tai et al. (2002), Lagrangian columns, side by side with the paper.

Runs the parabolic cap (docs/lagrangian.md, Table I) with the ``lagrangian`` backend,
16, 32 and 64 material cells, dt = 1e-3, and prints the error (84) on the material
cells two ways: against the exact cell averages over those cells (what (84) says) and
against the exact values at the cell centres (how the paper's columns come out).
Scale 1e-4.  ``--scheme paper`` runs the published scheme (``paper_scheme = true``),
``--scheme default`` the backend's default, ``both`` (the default) one after the other.

Usage::

    python benchmarks/table1_lagrangian.py [--dt 1e-3] [--cells 16 32 64] [--scheme both]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import time

from avaflow1d.comparison import material_cell_errors

CONFIG = pathlib.Path(__file__).resolve().parents[1] / "configs" / "parabolic_cap.toml"

TIMES = [1.0, 2.0, 4.0, 6.0, 8.0]
PAPER = {16: [17.130, 17.764, 18.888, 19.474, 19.526], 32: [2.937, 3.664, 4.413, 4.658, 4.830]}
PAPER_ORDER = [2.54, 2.28, 2.10, 2.06, 2.02]


def scene_for(cells, dt, paper=False):
    """The Table I cap (configs/parabolic_cap.toml) on `cells` material cells."""
    from avaflow1d.scene import load_scene

    return load_scene(CONFIG, ["domain.cells=100", "solver.name=lagrangian", f"solver.cells={cells}",
                               f"solver.dt={dt}", f"output.times={TIMES}",
                               f"solver.paper_scheme={'true' if paper else 'false'}"])


def errors(cells, dt, paper=False):
    """(E against cell averages, E against centre values, margin errors at t = 8, seconds)."""
    import avaflow1d

    scene = scene_for(cells, dt, paper)
    start = time.perf_counter()
    ds = avaflow1d.run(scene)
    seconds = time.perf_counter() - start
    cap = avaflow1d.exact_solution(scene)
    avg, ctr = material_cell_errors(ds, cap)
    t = TIMES[-1]
    margins = (float(ds.x_tail.sel(time=t)) - cap.tail(t), float(ds.x_front.sel(time=t)) - cap.front(t))
    return avg, ctr, margins, seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--cells", type=int, nargs="+", default=[16, 32, 64])
    parser.add_argument("--scheme", choices=("paper", "default", "both"), default="both")
    args = parser.parse_args(argv)
    for paper in {"paper": [True], "default": [False], "both": [True, False]}[args.scheme]:
        print(f"\n=== {'the published scheme (paper_scheme = true)' if paper else 'the default scheme'} ===")
        table(sorted(args.cells), args.dt, paper)


def table(cells, dt, paper):
    res = {n: errors(n, dt, paper) for n in cells}

    for label, k in (("centre values h(c_j) (the paper's measure)", 1), ("exact cell averages ((84))", 0)):
        print(f"\nE x 1e4 against {label}, dt = {dt:g}")
        head = f"{'t':>4} | " + " ".join(f"{'Lag(' + str(n) + ')':>10}" for n in cells)
        head += " | " + " ".join(f"{'ord ' + str(a) + '-' + str(b):>10}" for a, b in zip(cells, cells[1:]))
        head += " | " + " ".join(f"{'paper ' + str(n):>10}" for n in PAPER) + f" | {'paper ord':>9}"
        print(head)
        print("-" * len(head))
        for i, t in enumerate(TIMES):
            row = f"{t:4g} | " + " ".join(f"{res[n][k][i] * 1e4:10.4g}" for n in cells)
            row += " | " + " ".join(f"{math.log2(res[a][k][i] / res[b][k][i]):10.2f}"
                                    for a, b in zip(cells, cells[1:]))
            row += " | " + " ".join(f"{PAPER[n][i]:10.3f}" for n in PAPER) + f" | {PAPER_ORDER[i]:9.2f}"
            print(row)
    print(f"\nmargins at t = {TIMES[-1]:g} (numerical - exact), wall time")
    for n in cells:
        tail, front = res[n][2]
        print(f"  Lag({n}): tail {tail:+.3e}  front {front:+.3e}  ({res[n][3]:.1f} s)")


if __name__ == "__main__":
    main()
