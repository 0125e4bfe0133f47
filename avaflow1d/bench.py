"""Work-precision benchmarks: what an accuracy costs in time.

`work_precision` runs every registered backend (and each reconstruction a backend
offers) over a ladder of resolutions on the problems with exact solutions and
returns one table; `write_table` writes it as netCDF and CSV.  Timings are wall
times of whole runs measured in one process, to be read as ratios.

Equal degrees of freedom: at resolution N every backend computes with N cells.  For
the Eulerian backends these are the N cells of the domain grid; a backend with its
own ``cells`` option (the Lagrangian one: material cells, which cover only the
release and move with it) runs with ``cells = N`` on the same N-cell output grid, so
N is the number of cells it updates.  The ``resolution`` column says which.
"""

from __future__ import annotations

import csv
import os
import time

import numpy as np

__all__ = ["PROBLEMS", "work_precision", "write_table", "cases", "resolution"]

#: Benchmark problems: scene file (under configs/), solver options fixed for all
#: backends, and the resolutions of the ladder.
PROBLEMS = {
    "cap": dict(config="parabolic_cap.toml", ladder=(100, 200, 400, 800), quick=(50, 100),
                overrides=("output.times=[0,8]",)),
    "shock": dict(config="shock.toml", ladder=(90, 180, 360, 720), quick=(45, 90),
                  overrides=("output.times=[0,6]",)),
}


def _configs_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.join(os.path.dirname(here), "configs")


def cases(solvers=None):
    """(solver, reconstruction or "") pairs: each backend with each reconstruction it offers."""
    from .solvers import solvers as registry

    out = []
    for name in solvers or list(registry):
        backend = registry.get(name)
        keys = {k.name: k for k in backend.OPTIONS}
        if "reconstruction" in keys:
            out += [(name, r) for r in keys["reconstruction"].choices]
        else:
            out.append((name, ""))
    return out


def resolution(solver):
    """What N counts for a backend: ``"material cells"`` if it has its own ``cells`` option
    (it then runs with ``cells = N``), else ``"grid cells"``."""
    from .solvers import solvers as registry

    return "material cells" if "cells" in registry.get(solver).option_names() else "grid cells"


def _measure(problem, ds, scene):
    """Errors of a run against the exact solution at its final time."""
    from .exact import exact_solution

    exact = exact_solution(scene)
    t = float(ds.time[-1])
    hbar, mbar = exact.cell_averages(scene.domain.edges, t)
    h, m = ds.h.isel(time=-1).values, ds.m.isel(time=-1).values
    err = float(np.abs(h - hbar).sum() / hbar.sum())
    err_m = float(np.abs(m - mbar).sum() / np.abs(mbar).sum())
    margin = shock = np.nan
    if problem == "cap":
        margin = max(abs(float(ds.x_front[-1]) - exact.front(t)), abs(float(ds.x_tail[-1]) - exact.tail(t)))
    if problem == "shock":
        x = ds.x.values
        level = 0.5 * (exact.h_left + exact.h_right)
        j = np.flatnonzero(h > level)
        if j.size and j[0] > 0:
            j = j[0]
            pos = x[j - 1] + (level - h[j - 1]) / (h[j] - h[j - 1]) * (x[1] - x[0])
            shock = abs(pos - float(exact.position(t)))
    return err, err_m, margin, shock


def work_precision(problems=("cap", "shock"), solvers=None, quick=False, repeat=1, progress=None):
    """Run the ladder and return the work-precision table.

    Parameters
    ----------
    problems : sequence of str
        Keys of `PROBLEMS`.
    solvers : sequence of str, optional
        Backend names (default: all registered).
    quick : bool
        Use the two coarsest resolutions only (a smoke test).
    repeat : int
        Runs per case; the fastest wall time is kept.
    progress : callable, optional
        Called with a one-line description of each run.

    Returns
    -------
    xarray.Dataset
        Dimension ``run``; variables problem, solver, reconstruction, cells, error
        (E (84) at the final time), error_m (relative L1 of m), margin_error,
        shock_error, wall_time (s), steps, cell_updates_per_second, status, and
        resolution (what ``cells`` counts: "grid cells" or "material cells", see the
        module docstring).
    """
    from .driver import run
    from .errors import SimulationFailed
    from .scene import load_scene

    rows = []
    warm = set()
    for problem in problems:
        spec = PROBLEMS[problem]
        path = os.path.join(_configs_dir(), spec["config"])
        for solver, recon in cases(solvers):
            if solver not in warm:
                # Untimed: the first run of a backend loads its compiled kernels.
                warm.add(solver)
                try:
                    run(load_scene(path, [f"domain.cells={spec['quick'][0]}", f"solver.name={solver}",
                                          "output.times=[0,0.1]"]))
                except SimulationFailed:
                    pass
            counts = resolution(solver)
            for cells in spec["quick"] if quick else spec["ladder"]:
                overrides = list(spec["overrides"]) + [f"domain.cells={cells}", f"solver.name={solver}"]
                if counts == "material cells":
                    overrides.append(f"solver.cells={cells}")
                scene = load_scene(path, overrides)
                options = {"reconstruction": recon} if recon else {}
                best, ds, status = np.inf, None, "success"
                for _ in range(repeat):
                    start = time.perf_counter()
                    try:
                        ds = run(scene, **options)
                    except SimulationFailed as exc:
                        ds, status = exc.dataset, "failed"
                    best = min(best, time.perf_counter() - start)
                err, err_m, margin, shock = _measure(problem, ds, scene)
                steps = int(ds.attrs["run_steps"])
                rows.append(dict(problem=problem, solver=solver, reconstruction=recon, cells=cells,
                                 error=err, error_m=err_m, margin_error=margin, shock_error=shock,
                                 wall_time=best, steps=steps,
                                 cell_updates_per_second=steps * cells / ds.attrs["run_wall_time_s"],
                                 status=status, resolution=counts))
                if progress:
                    progress(f"{problem:6s} {solver:10s} {recon or '-':9s} {cells:5d} {counts:14s}  "
                             f"E = {err:.3e}  {best:7.3f} s")
    import xarray as xr

    from .output.table import annotate_table

    columns = {k: [r[k] for r in rows] for k in rows[0]} if rows else {}
    table = xr.Dataset({k: ("run", np.asarray(v)) for k, v in columns.items()})
    return annotate_table(
        table, title="avaflow1d work-precision table",
        comment="wall times of whole runs measured in one process; compare them as ratios; "
                "at each N every backend updates N cells (column resolution: grid cells of the "
                "domain, or material cells of a Lagrangian backend on the same N-cell grid)",
    )


def write_table(table, folder, stem="work_precision"):
    """Write the table as ``STEM.nc`` and ``STEM.csv`` in `folder` (atomically)."""
    from .output.io import atomic_path, write_netcdf

    os.makedirs(folder, exist_ok=True)
    nc = write_netcdf(table, os.path.join(folder, stem + ".nc"))
    path = os.path.join(folder, stem + ".csv")
    names = [n for n in table.data_vars]
    with atomic_path(path, suffix=".csv") as tmp:
        with open(tmp, "w", newline="", encoding="ascii") as fh:
            writer = csv.writer(fh)
            writer.writerow(names)
            for i in range(table.sizes["run"]):
                writer.writerow([_cell(table[n].values[i]) for n in names])
    return nc, path


def _cell(v):
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.6e}"
    return str(v)
