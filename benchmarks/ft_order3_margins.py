"""One-substep errors of noc-ft at order 3 next to the margins (docs/front_tracking.md §9).

On the Table I cap (configs/parabolic_cap.toml, [0, 320/9], CFL 0.3, weno3), at every
driver step of a run whose start lies in [T0, T1], one substep (parity 0) is taken from
the exact cell averages and the exact margin positions and compared with the exact
cell averages on the staggered grid.  For each margin it prints the largest error over
those steps of h in the new cells 0 (the new margin cell), 1, 2 from the margin and of
m in the same cells, and the interior's largest h error; then the 50th/90th/99th
percentiles and the maximum of the margin cell's h error.

Usage: ``python benchmarks/ft_order3_margins.py [CELLS ...]`` (default 100 200 400 800).
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

import avaflow1d
from avaflow1d.exact import exact_solution
from avaflow1d.scene import load_scene
from avaflow1d.solvers.noc_ft import NocFt

CONFIG = pathlib.Path(__file__).resolve().parents[1] / "configs" / "parabolic_cap.toml"
T0, T1 = 3.0, 5.0


def one_substep_errors(cells):
    """{sigma: (h errors, m errors)} with one row (new cells 0..2, interior) per step."""
    sc = load_scene(CONFIG, [f"domain.cells={cells}", f"output.times=[0.0, {T1}]",
                             "solver.name=noc-ft", "solver.order=3", "solver.reconstruction=weno3"])
    cap = exact_solution(sc)
    edges, dx = sc.domain.edges, sc.domain.dx
    staggered = np.concatenate([[edges[0] - 0.5 * dx], 0.5 * (edges[1:] + edges[:-1]),
                                [edges[-1] + 0.5 * dx]])
    rows = {1: ([], []), -1: ([], [])}
    step = NocFt.step

    def measured_step(self, state, dt):
        if T0 <= state.t <= T1 and len(state.margins) == 2:
            t = state.t
            h, m = cap.cell_averages(edges, t)
            marg = state.margins.copy()
            for k in range(2):
                x = cap.front(t) if marg[k, 0] > 0 else cap.tail(t)
                marg[k, 1], marg[k, 2] = x, float(cap.u(np.array([x]), t)[0])
            out = self._F3.ft_substep3(h, m, 0, self._no_rest, False, marg, 2, t,
                                       self._coef_array[0], self._coef3[0], self._iopt3,
                                       self._fopt3, self._fto, self._ftf, 0.5 * dt)
            hx, mx = cap.cell_averages(staggered, t + 0.5 * dt)
            eh, em = out[1] - hx, out[2] - mx
            wet = np.flatnonzero(hx > 0)
            inside = np.abs(eh[wet[0] + 12:wet[-1] - 12]).max()
            for s, P in ((-1, wet[0]), (1, wet[-1])):
                rows[s][0].append([eh[P - s * k] for k in range(3)] + [inside])
                rows[s][1].append([em[P - s * k] for k in range(3)])
        return step(self, state, dt)

    NocFt.step = measured_step
    try:
        avaflow1d.run(sc)
    finally:
        NocFt.step = step
    return {s: (np.abs(np.array(a)), np.abs(np.array(b))) for s, (a, b) in rows.items()}


def main(argv=None):
    cells = [int(a) for a in (argv if argv is not None else sys.argv[1:])] or [100, 200, 400, 800]
    print("| cells | margin | h: cell 0, 1, 2 | m: cell 0, 1, 2 | interior h | "
          "cell 0 h: p50, p90, p99, max |")
    print("|---|---|---|---|---|---|")
    for n in cells:
        errors = one_substep_errors(n)
        for s, name in ((1, "front"), (-1, "tail")):
            eh, em = errors[s]
            top_h, top_m = eh.max(axis=0), em.max(axis=0)
            pct = [np.percentile(eh[:, 0], q) for q in (50, 90, 99, 100)]
            print(f"| {n} | {name} | " + ", ".join(f"{v:.1e}" for v in top_h[:3]) + " | "
                  + ", ".join(f"{v:.1e}" for v in top_m) + f" | {top_h[3]:.1e} | "
                  + ", ".join(f"{v:.1e}" for v in pct) + " |", flush=True)


if __name__ == "__main__":
    main()
