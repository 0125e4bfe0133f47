"""``avaflow1d plot``: the figures of a run, or of every paper problem."""

from __future__ import annotations

import os
import sys

NAME = "plot"


def register(sub):
    p = sub.add_parser(
        "plot", help="draw the figures of a run (or of the paper problems)",
        description="Draw a run's thickness profiles over the bed, its x-t diagram, its margin tracks "
                    "(against the exact solution where there is one) and an animation (GIF; MP4 too "
                    "when ffmpeg is there). With --paper, run every scene in configs/ and draw them all.")
    p.add_argument("file", metavar="OUT.nc", nargs="?", help="a run's netCDF file")
    p.add_argument("-o", "--output", metavar="STEM",
                   help="file stem of the figures [default: OUT without .nc]")
    p.add_argument("--paper", metavar="DIR",
                   help="run every configs/*.toml and write its figures (and run files) to DIR")
    p.add_argument("--configs", metavar="DIR", help="scene folder for --paper [default: the package's configs/]")
    p.add_argument("--runs", metavar="DIR", help="with --paper, also write the runs' netCDF files to DIR")
    p.add_argument("--no-animation", dest="animation", action="store_false", help="skip the animation")
    p.add_argument("--table", metavar="TABLE.nc",
                   help="draw the work-precision plot of a benchmark table (to STEM or TABLE.png)")
    p.set_defaults(func=main)


def configs_dir():
    """The repository's configs/ folder (beside the package)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return os.path.join(os.path.dirname(here), "configs")


def paper_figures(folder, configs=None, animation=True, frames=24, runs=None, progress=None,
                  on_compile=None):
    """Run every scene in `configs` and draw its figures into `folder`.

    Each scene runs as configured, but with `frames` + 1 evenly spaced output
    times to its last one, so that the x-t diagram and the animation have
    something to show.  With `runs`, the runs' netCDF files are written there;
    `progress` is called with a line per scene, `on_compile` as by `avaflow1d.run`.

    Returns
    -------
    files : dict
        Scene name -> list of files written.
    failed : dict
        Scene name -> message, for the runs that failed (their figures show
        what was computed).
    """
    import glob

    from ..driver import run
    from ..errors import SimulationFailed
    from ..output.io import write_netcdf
    from ..plot import plot_all
    from ..scene import load_scene

    configs = configs or configs_dir()
    os.makedirs(folder, exist_ok=True)
    out, failed = {}, {}
    for path in sorted(glob.glob(os.path.join(configs, "*.toml"))):
        name = os.path.splitext(os.path.basename(path))[0]
        scene = load_scene(path)
        t_end = scene.output.times[-1]
        times = ", ".join(repr(float(t)) for t in [t_end * i / frames for i in range(frames + 1)])
        scene = load_scene(path, [f"output.times=[{times}]"])
        try:
            ds = run(scene, on_compile=on_compile)
        except SimulationFailed as exc:
            ds = exc.dataset
            failed[name] = str(exc)
        files = []
        if runs:
            os.makedirs(runs, exist_ok=True)
            files.append(write_netcdf(ds, os.path.join(runs, name + ".nc")))
        files += plot_all(ds, os.path.join(folder, name), gif=animation)
        out[name] = files
        if progress:
            progress(f"{name}: {', '.join(os.path.basename(f) for f in files)}")
            if name in failed:
                progress(f"{name}: run failed, the figures show what was computed: {failed[name]}")
    return out, failed


#: What to do instead with a file plot does not take.
_HINTS = {
    "sweep": "plot one member: run it with avaflow1d run, or select it with xarray, ds.isel(member=i)",
    "table": "draw it with --table",
    "diff": "plot the runs it compares",
    "exact-diff": "plot the run it compares; its figures show the exact solution",
}
_TABLE_HINTS = {"run": "plot it without --table", "sweep": None}


def main(args):
    from ..compiling import announce
    from ..errors import EXIT_BAD_INPUT, EXIT_FAILED_RUN
    from .common import prepare_folder, prepare_output, read_kind

    if args.paper:
        prepare_folder(args.paper, "figure folder")
        if args.runs:
            prepare_folder(args.runs, "folder of the runs")
        _, failed = paper_figures(args.paper, args.configs, args.animation, runs=args.runs, progress=print,
                                  on_compile=announce)
        return EXIT_FAILED_RUN if failed else 0
    if args.table:
        from ..plot import plot_work_precision

        png = prepare_output((args.output or os.path.splitext(args.table)[0]) + ".png", "plot")
        table = read_kind(args.table, ("table",), "avaflow1d plot --table", _TABLE_HINTS)
        print(plot_work_precision(table, png))
        return 0
    if not args.file:
        print("avaflow1d: error: give OUT.nc, --table TABLE.nc or --paper DIR", file=sys.stderr)
        return EXIT_BAD_INPUT
    from ..plot import plot_all

    stem = args.output or os.path.splitext(args.file)[0]
    prepare_folder(os.path.dirname(stem) or ".", "figure folder")
    ds = read_kind(args.file, ("run",), "avaflow1d plot", _HINTS)
    for f in plot_all(ds, stem, gif=args.animation):
        print(f)
    return 0
