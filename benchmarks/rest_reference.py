"""The captured references of tests/test_rest_margins.py: reservoirs emptying onto flat ground.

Plain noc with MC slopes (vacuum threshold 1e-6 h0) at 2000 to 32000 cells, and
noc-ft at 500 cells with every reconstruction the test uses; the deposit's margin is
where h = 1e-3 h0 (`avaflow1d.measures.extent`).  Prints one table per reservoir with
the successive differences and the observed order where three refinements allow one.

Usage: ``python benchmarks/rest_reference.py [--quick]`` (``--quick`` stops at 8000 cells).
"""

from __future__ import annotations

import math
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

import avaflow1d  # noqa: E402
from avaflow1d.measures import extent  # noqa: E402
from test_rest_margins import RESERVOIRS, reservoir  # noqa: E402


def margin(name, ds):
    h0, _, _, wall, _ = RESERVOIRS[name]
    tail, front = extent(ds.x.values, ds.h.values, 1e-3 * h0)
    return float(front[-1] if wall == "left" else tail[-1])


def main(quick=False):
    cells = [2000, 4000, 8000] + ([] if quick else [16000, 32000])
    for name in RESERVOIRS:
        h0 = RESERVOIRS[name][0]
        values = []
        print(f"\n{name}: noc, MC, h_min = 1e-6 h0")
        for n in cells:
            scene = reservoir(name, "mc", cells=n, every="10 s", until="20 s")
            ds = avaflow1d.run(scene, solver="noc", h_min=1e-6 * h0)
            values.append(margin(name, ds))
            line = f"  {n:6d} cells: {values[-1]:9.3f} m"
            if len(values) >= 3:
                d1, d2 = values[-2] - values[-3], values[-1] - values[-2]
                order = math.log2(d1 / d2) if d1 * d2 > 0 else float("nan")
                line += f"   differences {d1:+.3f} {d2:+.3f}, observed order {order:.2f}"
            print(line, flush=True)
        for reconstruction, order in (("mc", 2), ("minmod", 2), ("weno3", 3)):
            ds = avaflow1d.run(reservoir(name, reconstruction, order=order))
            print(f"  noc-ft {reconstruction} (order {order}), 500 cells: {margin(name, ds):9.3f} m", flush=True)


if __name__ == "__main__":
    main("--quick" in sys.argv[1:])
