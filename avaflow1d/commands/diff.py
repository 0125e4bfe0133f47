"""``avaflow1d diff``: differences of two runs, or of a run and its exact solution."""

from __future__ import annotations

import sys

NAME = "diff"

#: Exit status when a difference exceeds the tolerance.
EXIT_DIFFERENT = 1


def register(sub):
    d = sub.add_parser(
        "diff", help="compare two runs (or a run and its exact solution)",
        description="Compare two runs on the coarser of their grids at their common output times "
                    "and print the differences; exit status 1 when one exceeds the tolerance.")
    d.add_argument("a", metavar="A.nc", help="a run's netCDF file")
    d.add_argument("b", metavar="B.nc", nargs="?", help="another run's netCDF file (not with --exact)")
    d.add_argument("-o", "--output", metavar="DIFF.nc", help="also write the diff Dataset (CF netCDF)")
    d.add_argument("--tolerance", type=float, metavar="X",
                   help="largest allowed difference of h and m (with --exact: of E (84)) "
                        "[default: runs must agree exactly; --exact never fails]")
    d.add_argument("--exact", action="store_true",
                   help="compare A with the exact solution of its scene (cap or shock)")
    d.add_argument("-q", "--quiet", action="store_true", help="no table")
    d.set_defaults(func=main)


def main(args):
    from ..cli import EXIT_BAD_INPUT

    if args.exact == (args.b is not None):
        print("avaflow1d: error: give A.nc and B.nc, or A.nc and --exact", file=sys.stderr)
        return EXIT_BAD_INPUT
    from ..comparison import compare, format_table

    try:
        diff = compare(args.a, args.b, tolerance=args.tolerance, exact=args.exact)
    except (ValueError, OSError, KeyError) as exc:
        print(f"avaflow1d: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.quiet:
        print(format_table(diff))
    if args.output:
        from ..output.io import write_netcdf

        write_netcdf(diff, args.output)
    return EXIT_DIFFERENT if diff.attrs["tolerance_exceeded"] else 0
