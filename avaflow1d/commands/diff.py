"""``avaflow1d diff``: differences of two runs, or of a run and its exact solution."""

from __future__ import annotations

import sys

from ..errors import EXIT_BAD_INPUT, EXIT_DIFFERENT

NAME = "diff"

#: What to do instead with a file diff does not take.
_HINTS = {
    "sweep": "compare two members by running them with avaflow1d run",
    "diff": "diff the runs it compares",
    "exact-diff": "diff the run it compares with --exact",
}


def register(sub):
    from .common import tolerance

    d = sub.add_parser(
        "diff", help="compare two runs (or a run and its exact solution)",
        description="Compare two runs on the coarser of their grids at their common output times "
                    "and print the differences; exit status 1 when one exceeds the tolerance or the "
                    "runs stopped at different times (a failed run against a successful one).")
    d.add_argument("a", metavar="A.nc", help="a run's netCDF file")
    d.add_argument("b", metavar="B.nc", nargs="?", help="another run's netCDF file (not with --exact)")
    d.add_argument("-o", "--output", metavar="DIFF.nc", help="also write the diff Dataset (CF netCDF)")
    d.add_argument("--tolerance", type=tolerance, metavar="X",
                   help="largest allowed difference of h and m (with --exact: of E (84)), a finite "
                        "number >= 0 [default: runs must agree exactly; --exact never fails]")
    d.add_argument("--exact", action="store_true",
                   help="compare A with the exact solution of its scene (a cap on a plane whose "
                        "material moves downslope throughout, or a travelling shock)")
    d.add_argument("-q", "--quiet", action="store_true", help="no table")
    d.set_defaults(func=main)


def main(args):
    if args.exact == (args.b is not None):
        print("avaflow1d: error: give A.nc and B.nc, or A.nc and --exact", file=sys.stderr)
        return EXIT_BAD_INPUT
    from ..comparison import compare, format_table
    from .common import prepare_output, read_kind, require_provenance

    if args.output:
        prepare_output(args.output, "netCDF file")
    a = read_kind(args.a, ("run",), "avaflow1d diff", _HINTS)
    b = None if args.exact else read_kind(args.b, ("run",), "avaflow1d diff", _HINTS)
    if args.exact:
        require_provenance(a, args.a, "the exact solution is rebuilt from")
    try:
        diff = compare(_labelled(a, args.a), None if b is None else _labelled(b, args.b),
                       tolerance=args.tolerance, exact=args.exact)
    except ValueError as exc:
        print(f"avaflow1d: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.quiet:
        print(format_table(diff))
    elif diff.attrs.get("stopped_differently"):
        print(f"avaflow1d: {diff.attrs['stop_note']}", file=sys.stderr)
    if args.output:
        from ..output.io import write_netcdf

        write_netcdf(diff, args.output)
    return EXIT_DIFFERENT if diff.attrs["tolerance_exceeded"] else 0


def _labelled(ds, path):
    """`ds` with its file name as the label a diff shows."""
    import os

    ds.attrs["title"] = os.path.basename(path)
    return ds
