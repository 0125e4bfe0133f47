"""``avaflow1d run``: run a scene and write its netCDF file (and a plot)."""

from __future__ import annotations

import os
import sys

from ..errors import EXIT_FAILED_RUN

NAME = "run"


def register(sub):
    r = sub.add_parser("run", help="run a scene and write its netCDF file",
                       description="Run a scene (TOML) and write a CF-annotated netCDF file.")
    r.add_argument("scene", help="scene file (TOML)")
    r.add_argument("-o", "--output", help="netCDF file to write [default: [output] path, else SCENE.nc]")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set material.basal_friction=30deg (repeatable)")
    r.add_argument("--solver", help="solver name (see `avaflow1d solvers`)")
    r.add_argument("--plot", nargs="?", const="", metavar="PNG",
                   help="also draw the thickness profiles [default file: OUTPUT with .png]")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    r.set_defaults(func=main)


def _progress():
    """The run's progress bar on a terminal (shown once a run takes over 2 s) and its callback."""
    from ..progress import ProgressBar

    bar = ProgressBar(delay=2.0)

    def show(t, t_end):
        bar.update(t / t_end if t_end > 0 else 1.0, lambda: f"t = {t:.4g} / {t_end:.4g}")

    return show, bar


def _output_path(args, scene):
    if args.output:
        return args.output
    if scene.output.path:
        return scene.output.path
    return os.path.splitext(os.path.basename(args.scene))[0] + ".nc"


def main(args):
    from ..compiling import announce
    from ..driver import run
    from ..errors import SimulationFailed
    from ..output.io import write_netcdf
    from ..scene import load_scene
    from .common import prepare_output

    overrides = list(args.overrides)
    if args.solver:
        # As an override, so that the scene's solver options are validated for it.
        overrides.append(f"solver.name={args.solver}")
    scene = load_scene(args.scene, overrides)
    out = prepare_output(_output_path(args, scene), "netCDF file")
    png = None
    if args.plot is not None:
        png = prepare_output(args.plot or os.path.splitext(out)[0] + ".png", "plot")
    progress, bar = (None, None) if args.quiet else _progress()
    status = 0
    try:
        ds = run(scene, progress=progress, on_compile=None if args.quiet else announce)
    except SimulationFailed as exc:
        ds = exc.dataset
        status = EXIT_FAILED_RUN
        print(f"avaflow1d: run failed: {exc}", file=sys.stderr)
    finally:
        if bar is not None:
            bar.close()
    write_netcdf(ds, out)
    written = [out]
    if png is not None:
        from ..plot import plot_profiles

        plot_profiles(ds, png)
        written.append(png)
    if status:
        print(f"avaflow1d: wrote what was computed up to t = {float(ds.time[-1]):.6g} to {out}", file=sys.stderr)
    elif not args.quiet:
        from ..budget import boundary_summary

        unit = ds["mass"].attrs.get("units", "1")
        compiled = ds.attrs.get("run_compile_time_s", 0.0)
        print(f"{ds.attrs['solver_name']}: {ds.sizes['x']} cells, t = {float(ds.time[-1]):.6g}, "
              f"{ds.attrs['run_steps']} steps, {ds.attrs['run_wall_time_s']:.2f} s"
              + (f" (and {compiled:.1f} s compiling)" if compiled else "") + "; "
              f"{boundary_summary(ds.attrs, '' if unit == '1' else unit)}; wrote {', '.join(written)}")
        if ds.attrs.get("run_stop_reason") == "rest":
            print(f"avaflow1d: {ds.attrs['run_message']}")
    if ds.attrs.get("run_stop_reason") == "t_max":
        # The last state is not a deposit: said even with --quiet.
        print(f"avaflow1d: warning: {ds.attrs['run_message']}", file=sys.stderr)
    return status


