"""``avaflow1d sweep``: run a parameter sweep and write one netCDF file of all members."""

from __future__ import annotations

import os
import sys
import time

from ..errors import EXIT_FAILED_RUN, EXIT_INTERRUPTED

NAME = "sweep"

_EPILOG = """\
values: a:b:n is n values from a to b inclusive, units kept (25deg:35deg:11);
a comma list gives explicit values (noc,noc-ft).  domain.*, output.* and
scene.units cannot be varied: members share one grid and one set of output times.
Exit status: 0 when every member has a result (success, failed or invalid),
2 on bad input, 3 when some member could not be run (a rerun retries it),
130 when interrupted (a rerun resumes)."""


def register(sub):
    import argparse

    s = sub.add_parser("sweep", help="run a parameter sweep (an ensemble) of a scene",
                       description="Run a scene over the product (or zip) of varied keys; write one "
                                   "netCDF file with a member dimension.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("scene", help="scene file (TOML)")
    s.add_argument("--vary", action="append", default=[], required=True, metavar="KEY=VALUES",
                   help="a varied key, e.g. material.basal_friction=25deg:35deg:11 or "
                        "solver.name=noc,noc-ft (repeatable)")
    s.add_argument("--zip", action="store_true",
                   help="zip the value lists (equal lengths) instead of taking their Cartesian product")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="address of a running dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--workers", type=int, metavar="N",
                       help="workers of the local cluster [default: one per core]; 0 runs serially")
    s.add_argument("-o", "--output", help="netCDF file to write [default: SCENE_sweep.nc]")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the base scene (repeatable)")
    s.add_argument("--restart", action="store_true",
                   help="discard a stored sweep with a different definition instead of refusing")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    s.set_defaults(func=main)


def main(args):
    from ..compiling import announce
    from ..errors import SceneError
    from ..sweeps import sweep
    from .common import prepare_output

    if args.workers is not None and args.workers < 0:
        raise SceneError(None, f"--workers {args.workers}: expected 0 (serial) or more")
    out = prepare_output(args.output or os.path.splitext(os.path.basename(args.scene))[0] + "_sweep.nc",
                         "netCDF file")
    start = time.perf_counter()
    try:
        ds = sweep(args.scene, args.vary, zipped=args.zip, scheduler=args.scheduler, workers=args.workers,
                   output=out, progress=not args.quiet, restart=args.restart, overrides=args.overrides,
                   on_compile=None if args.quiet else announce)
    except KeyboardInterrupt:
        print(f"\navaflow1d: sweep interrupted; the finished members are kept in {out}.parts, "
              f"rerun the same command to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    status = [str(s) for s in ds["status"].values]
    if not args.quiet:
        print(f"sweep: {len(status)} members ({ds.attrs['sweep_status']}) in "
              f"{time.perf_counter() - start:.1f} s; wrote {out}")
    for i, (s, message) in enumerate(zip(status, ds["message"].values)):
        if s != "success" and not args.quiet:
            print(f"avaflow1d: member {i} {s}: {message}", file=sys.stderr)
    return EXIT_FAILED_RUN if "error" in status else 0
