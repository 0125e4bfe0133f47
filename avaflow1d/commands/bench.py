"""``avaflow1d bench``: the work-precision table and plot (and the speed suite)."""

from __future__ import annotations

import os
import sys

NAME = "bench"


def register(sub):
    b = sub.add_parser("bench", help="work-precision benchmarks of every backend",
                       description="Run every backend and reconstruction over a ladder of resolutions on "
                                   "the problems with exact solutions; write a table (netCDF, CSV) and a "
                                   "log-log plot of error against wall time.")
    b.add_argument("-o", "--output", default="benchmarks/results", help="folder for the table and plot")
    b.add_argument("--problems", default="cap,shock", help="comma list of problems (cap, shock)")
    b.add_argument("--solvers", help="comma list of backends [default: all]")
    b.add_argument("--quick", action="store_true", help="two coarse resolutions only (a smoke test)")
    b.add_argument("--repeat", type=int, default=1, help="runs per case; the fastest is kept")
    b.add_argument("--speed", action="store_true",
                   help="also run benchmarks/speed.py (needs a source checkout and a C compiler)")
    b.set_defaults(func=main)


def main(args):
    from ..bench import work_precision, write_table
    from .common import prepare_folder

    prepare_folder(args.output)

    problems = [p.strip() for p in args.problems.split(",") if p.strip()]
    solvers = [s.strip() for s in args.solvers.split(",")] if args.solvers else None
    table = work_precision(problems, solvers, quick=args.quick, repeat=args.repeat,
                           progress=lambda line: print(line, flush=True))
    nc, csv_path = write_table(table, args.output)
    written = [nc, csv_path]
    try:
        from ..plot import plot_work_precision
    except ImportError:  # pragma: no cover - the plot lands with the plotting module
        plot_work_precision = None
    if plot_work_precision is not None:
        png = os.path.join(args.output, "work_precision.png")
        plot_work_precision(table, png)
        written.append(png)
    print("wrote " + ", ".join(written))
    if args.speed:
        import runpy

        script = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                              "benchmarks", "speed.py")
        if not os.path.exists(script):
            print(f"avaflow1d: error: {script} not found (the speed suite needs a source checkout)",
                  file=sys.stderr)
            return 2
        sys.argv = [script, "--quick"] if args.quick else [script, "-o", os.path.join(args.output, "speed.txt")]
        runpy.run_path(script, run_name="__main__")
    return 0
