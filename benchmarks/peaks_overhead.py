"""Cost of the per-step accumulators (h_max, u_max, t_arrival), as ratios in one run.

    python benchmarks/peaks_overhead.py [--repeats 5] [--solvers noc lagrangian]

For every registered backend and a few grid sizes, the parabolic cap is
integrated by `avaflow1d.driver.integrate` without and with the `Peaks`
accumulator, in alternating pairs; the table gives the median CPU time
(``time.process_time``) per step of each and their ratio.  ``noc`` hands its own
arrays to the accumulator; the other backends are asked through their observation
(the Lagrangian one remaps its mesh onto the grid every step).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def _backend(name, cells):
    from avaflow1d.scene import load_scene_dict
    from avaflow1d.solvers import Problem, get_solver

    with open(os.path.join(ROOT, "configs", "parabolic_cap.toml"), "rb") as fh:
        doc = tomllib.load(fh)
    doc["domain"]["cells"] = cells
    doc["output"] = {"times": [0.0, 2.0]}
    scene = load_scene_dict(doc)
    cls = get_solver(name)
    options = {k: v for k, v in scene.solver.options.items() if k in cls.option_names()}
    return scene, lambda: cls(Problem.from_scene(scene), **options)


def _time(make, times, with_peaks):
    from avaflow1d.driver import integrate
    from avaflow1d.output.peaks import Peaks

    backend = make()
    on_step = Peaks(backend) if with_peaks else None
    start = time.process_time()
    record = integrate(backend, times, on_step=on_step)
    return (time.process_time() - start) / max(record.steps, 1)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--solvers", nargs="*", help="backends to time [default: all]")
    args = parser.parse_args(argv)
    sys.path.insert(0, ROOT)
    from avaflow1d.solvers import solvers

    print(f"{'backend':12} {'cells':>6} {'without us/step':>16} {'with us/step':>13} {'ratio':>6}")
    for name in args.solvers or solvers:
        for cells in (100, 400, 1600):
            scene, make = _backend(name, cells)
            _time(make, scene.output.times, True)   # compile and warm up
            plain, peaks = [], []
            for _ in range(args.repeats):
                plain.append(_time(make, scene.output.times, False))
                peaks.append(_time(make, scene.output.times, True))
            a, b = statistics.median(plain), statistics.median(peaks)
            print(f"{name:12} {cells:6d} {a * 1e6:16.1f} {b * 1e6:13.1f} {b / a:6.2f}")


if __name__ == "__main__":
    main()
