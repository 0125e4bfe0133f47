"""``avaflow1d rerun``: rerun a file's scene from its provenance and diff the result."""

from __future__ import annotations

import os
import sys

from ..errors import EXIT_DIFFERENT

NAME = "rerun"


#: What to do instead with a file rerun does not take.
_HINTS = {"sweep": "rerun a member with avaflow1d run and its scene_json",
          "diff": "rerun the runs it compares", "exact-diff": "rerun the run it compares"}


def register(sub):
    from .common import tolerance

    r = sub.add_parser(
        "rerun", help="rerun a run from the provenance in its file and diff against it",
        description="Rebuild the scene from OUT.nc's provenance, rerun it with the same solver and "
                    "options and compare h and m with the file; exit status 1 on a difference.")
    r.add_argument("file", metavar="OUT.nc", help="a run's netCDF file")
    r.add_argument("-o", "--output", metavar="RERUN.nc", help="also write the rerun's Dataset")
    r.add_argument("--tolerance", type=tolerance, metavar="X",
                   help="largest allowed difference of h and m [default: bitwise identical]")
    r.add_argument("-q", "--quiet", action="store_true", help="no table")
    r.set_defaults(func=main)


def rerun(ds, on_compile=None):
    """Run the scene of a run's Dataset again with the same solver and options.

    Parameters
    ----------
    ds : xarray.Dataset
        A run's Dataset with its provenance attributes.
    on_compile : callable, optional
        ``on_compile(estimated_seconds)`` when the run starts compiling kernels
        (`avaflow1d.run`).

    Returns
    -------
    xarray.Dataset
    """
    import json

    from ..driver import run
    from ..scene import load_scene_dict

    scene = load_scene_dict(json.loads(ds.attrs["scene_json"]))
    # Non-finite floats are kept as strings in the JSON (see output.dataset).
    options = {k: float(v) if v in ("inf", "-inf", "nan") else v
               for k, v in json.loads(ds.attrs["solver_options"]).items()}
    return run(scene, solver=ds.attrs["solver_name"], raise_on_failure=False, on_compile=on_compile,
               **options)


def main(args):
    from .._version import __version__
    from ..comparison import compare, format_table
    from ..compiling import announce
    from .common import prepare_output, read_kind, require_provenance

    ds = read_kind(args.file, ("run",), "avaflow1d rerun", _HINTS)
    require_provenance(ds, args.file, "a rerun needs")
    if args.output:
        prepare_output(args.output, "netCDF file")
    if ds.attrs.get("avaflow1d_version") != __version__:
        print(f"avaflow1d: warning: {args.file} was written by avaflow1d "
              f"{ds.attrs.get('avaflow1d_version')}, this is {__version__}", file=sys.stderr)
    again = rerun(ds, on_compile=None if args.quiet else announce)
    if args.output:
        from ..output.io import write_netcdf

        write_netcdf(again, args.output)
    again.attrs["title"] = f"rerun of {os.path.basename(args.file)}"
    diff = compare(args.file, again, tolerance=args.tolerance)
    if not args.quiet:
        print(format_table(diff))
    return EXIT_DIFFERENT if diff.attrs["tolerance_exceeded"] else 0
