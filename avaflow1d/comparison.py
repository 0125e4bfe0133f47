"""Dataset diffs: two runs, or a run and its exact solution, on a common grid.

`compare` aligns two runs (conservative remap of h and m to the coarser grid,
common output times) and returns a CF-annotated diff Dataset with, per time, the
L1 and largest differences of h and m, the mass difference, the front, tail and
shock positions of both and their differences.

>>> import avaflow1d
>>> diff = avaflow1d.compare("a.nc", "b.nc")            # doctest: +SKIP
>>> float(diff.h_max.max()), diff.attrs["tolerance_exceeded"]  # doctest: +SKIP
"""

from __future__ import annotations

import datetime as _dt
import os

import numpy as np

from .exact_runs import described_solution, exact_dataset, material_cell_errors
from .measures import remap, run_edges, shock_position

__all__ = ["compare", "remap", "shock_position", "format_table", "exact_dataset",
           "material_cell_errors", "described_solution"]


def _open(run):
    """A run's Dataset, loaded, from a Dataset or a path; and a label for it."""
    import xarray as xr
    if isinstance(run, xr.Dataset):
        return run, run.attrs.get("title", "dataset")
    with xr.open_dataset(os.fspath(run), engine="netcdf4") as ds:
        return ds.load(), os.path.basename(os.fspath(run))


def _common_times(ta, tb):
    """Index pairs of the times the two runs share (to rounding)."""
    scale = max(np.max(np.abs(ta), initial=0.0), np.max(np.abs(tb), initial=0.0), 1.0)
    ia, ib = [], []
    for i, t in enumerate(ta):
        j = np.flatnonzero(np.abs(tb - t) <= 1e-9 * scale)
        if j.size:
            ia.append(i)
            ib.append(int(j[0]))
    return np.asarray(ia, dtype=int), np.asarray(ib, dtype=int)


def _shocks(ds, index):
    if "x_shock" in ds:
        return ds["x_shock"].values[index]
    x, h = ds["x"].values, ds["h"].values
    return np.array([shock_position(x, h[i]) for i in index])


def compare(a, b=None, tolerance=None, exact=False):
    """Differences between two runs, or between a run and its exact solution.

    Parameters
    ----------
    a, b : xarray.Dataset or path
        Runs (Datasets of `avaflow1d.run`, or their netCDF files).  `b` is not
        given when `exact` is True.
    tolerance : float, optional
        Largest allowed difference: of the cell values of h and m (max over
        cells and times) between two runs, of E (84) (the relative L1
        thickness error, max over times) against an exact solution.  Without
        it two runs must agree exactly and an exact comparison never fails.
    exact : bool
        Compare `a` with the exact solution of its scene (cap or shock),
        rebuilt from the file's provenance, on `a`'s grid.

    Returns
    -------
    xarray.Dataset
        Dimensions time (the common output times) and x (the coarser grid);
        attributes ``max_difference``, ``tolerance`` and ``tolerance_exceeded``
        (0 or 1).

    Raises
    ------
    ValueError
        If the runs share no output time, mix physical and dimensionless
        units, or the scene has no exact solution.
    """
    import xarray as xr

    from ._version import __version__
    from .output.attrs import CONVENTIONS, REFERENCES, attributes
    from .variables import DIFF

    da, label_a = _open(a)
    if exact:
        if b is not None:
            raise ValueError("give one run to compare with its exact solution, not two")
        db, label_b = exact_dataset(da), "exact solution"
    else:
        if b is None:
            raise ValueError("give two runs, or exact=True")
        db, label_b = _open(b)
    units_a = da.attrs.get("scene_units", "dimensionless")
    units_b = db.attrs.get("scene_units", "dimensionless")
    if units_a != units_b:
        raise ValueError(f"cannot compare a {units_a} run with a {units_b} one")
    physical = units_a == "physical"

    stop_note, stopped_differently = _stop_note(da, db, label_a, label_b)
    ia, ib = _common_times(da["time"].values, db["time"].values)
    if ia.size == 0:
        raise ValueError("the two runs share no output time")
    times = da["time"].values[ia]
    ea, eb = run_edges(da), run_edges(db)
    same_grid = ea.shape == eb.shape and np.array_equal(ea, eb)
    # The coarser grid: remapping a fine field onto coarse cells is conservative
    # and loses nothing the coarse run could resolve.
    coarse_is_a = same_grid or np.mean(np.diff(ea)) >= np.mean(np.diff(eb))
    edges = ea if coarse_is_a else eb

    def fields(ds, index, own_edges):
        h, m = ds["h"].values[index], ds["m"].values[index]
        if same_grid or own_edges is edges:
            return h, m
        return remap(h, own_edges, edges), remap(m, own_edges, edges)

    ha, ma = fields(da, ia, ea)
    hb, mb = fields(db, ib, eb)
    width = np.diff(edges)
    dh, dm = ha - hb, ma - mb
    h_l1 = (np.abs(dh) * width).sum(axis=1)
    m_l1 = (np.abs(dm) * width).sum(axis=1)
    h_max = np.abs(dh).max(axis=1)
    m_max = np.abs(dm).max(axis=1)
    norm = (np.abs(hb) * width).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        h_rel = np.where(norm > 0, h_l1 / np.where(norm > 0, norm, 1.0), np.where(h_l1 > 0, np.inf, 0.0))

    def per_time(ds, name, index):
        return ds[name].values[index] if name in ds else np.full(index.size, np.nan)

    mass_a, mass_b = per_time(da, "mass", ia), per_time(db, "mass", ib)
    front_a, front_b = per_time(da, "x_front", ia), per_time(db, "x_front", ib)
    tail_a, tail_b = per_time(da, "x_tail", ia), per_time(db, "x_tail", ib)
    shock_a, shock_b = _shocks(da, ia), _shocks(db, ib)

    def A(name):
        return attributes(name, physical, DIFF)

    data = {
        "h_a": (("time", "x"), ha), "h_b": (("time", "x"), hb),
        "h_diff": (("time", "x"), dh), "m_diff": (("time", "x"), dm),
        "h_l1": (("time",), h_l1), "h_max": (("time",), h_max),
        "m_l1": (("time",), m_l1), "m_max": (("time",), m_max),
        "h_rel_l1": (("time",), h_rel),
        "mass_a": (("time",), mass_a), "mass_b": (("time",), mass_b),
        "mass_diff": (("time",), mass_a - mass_b),
        "x_front_a": (("time",), front_a), "x_front_b": (("time",), front_b),
        "x_front_diff": (("time",), front_a - front_b),
        "x_tail_a": (("time",), tail_a), "x_tail_b": (("time",), tail_b),
        "x_tail_diff": (("time",), tail_a - tail_b),
        "x_shock_a": (("time",), shock_a), "x_shock_b": (("time",), shock_b),
        "x_shock_diff": (("time",), shock_a - shock_b),
    }
    centres = 0.5 * (edges[:-1] + edges[1:])
    out = xr.Dataset(
        {k: (dims, np.asarray(v, dtype=float), A(k)) for k, (dims, v) in data.items()},
        coords={"x": ("x", centres, {**A("x"), "bounds": "x_bounds"}), "time": ("time", times, A("time"))},
    )
    out["x_bounds"] = (("x", "nv"), np.stack([edges[:-1], edges[1:]], axis=1))

    measure = h_rel if exact else np.maximum(h_max, m_max)
    worst = float(np.nanmax(measure)) if measure.size else 0.0
    if tolerance is None:
        exceeded = (not exact) and worst > 0.0
    else:
        exceeded = worst > float(tolerance)
    # Runs that stopped at different times differ, whatever their common times show.
    exceeded = exceeded or stopped_differently
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    what = "E (84), the relative L1 thickness error" if exact else "largest difference of h and m"
    out.attrs = {
        "Conventions": CONVENTIONS,
        "title": f"avaflow1d diff: {label_a} - {label_b}",
        "institution": "avaflow1d",
        "source": f"avaflow1d {__version__} compare",
        "history": f"{now}: avaflow1d {__version__} diff of {label_a} and {label_b}",
        "references": REFERENCES,
        "comment": ("a minus b on the coarser grid (conservative remap), at the common output times; "
                    "shock positions are those of the steepest thickness jump between wet cells"),
        "scene_units": units_a,
        "run_a": label_a,
        "run_b": label_b,
        "solver_a": str(da.attrs.get("solver_name", "")),
        "solver_b": str(db.attrs.get("solver_name", "")),
        "scene_sha256_a": str(da.attrs.get("scene_sha256", "")),
        "scene_sha256_b": str(db.attrs.get("scene_sha256", "")),
        "grid": "a" if coarse_is_a else "b",
        "remapped": "none" if same_grid else ("b" if coarse_is_a else "a"),
        "compared_measure": what,
        "max_difference": worst,
        "tolerance": float(tolerance) if tolerance is not None else (float("nan") if exact else 0.0),
        "tolerance_exceeded": int(exceeded),
        "exact": int(bool(exact)),
        "run_status_a": str(da.attrs.get("run_status", "success")),
        "run_status_b": str(db.attrs.get("run_status", "success")),
        "stopped_differently": int(stopped_differently),
        "stop_note": stop_note,
    }
    out.encoding["unlimited_dims"] = {"time"}
    for name in out.variables:
        out[name].encoding["_FillValue"] = None if name in ("x", "time", "x_bounds") else np.nan
    return out


def _how_it_stopped(ds):
    """How a run ended, for the message of a diff."""
    status = ds.attrs.get("run_status", "success")
    if status != "success":
        return f"{status} ({ds.attrs.get('run_message', '')})"
    reason = ds.attrs.get("run_stop_reason", "end")
    return {"rest": "stopped at rest", "t_max": "stopped at its safety end time, not at rest"}.get(
        reason, "ran to its last output time")


def _stop_note(da, db, label_a, label_b):
    """Whether two runs stopped alike: ("", False), or a sentence and whether that makes them differ.

    Runs that stopped at different times, or one failed and one not, differ
    whatever their common times show.  Two runs that failed alike (a rerun of a
    failed run) are noted, and compared as usual.
    """
    ta, tb = da["time"].values, db["time"].values
    end_a = float(ta[-1]) if ta.size else float("nan")
    end_b = float(tb[-1]) if tb.size else float("nan")
    scale = max(abs(end_a), abs(end_b), 1.0)
    same_end = abs(end_a - end_b) <= 1e-9 * scale
    failed_a = da.attrs.get("run_status", "success") != "success"
    failed_b = db.attrs.get("run_status", "success") != "success"
    if same_end and not (failed_a or failed_b):
        return "", False
    how = f"a ({label_a}) {_how_it_stopped(da)}, b ({label_b}) {_how_it_stopped(db)}"
    if same_end and failed_a and failed_b:
        return f"both runs failed at t = {end_a:.6g}: {how}", False
    if same_end:
        return f"one run failed and the other did not, both at t = {end_a:.6g}: {how}", True
    return (f"the runs stopped at different times: a at t = {end_a:.6g}, b at t = {end_b:.6g} "
            f"({how}); only their common times are compared"), True


def format_table(diff):
    """A short text table of a diff Dataset, one line per time."""
    head = (f"{'t':>8} {'L1(h)':>10} {'max|dh|':>10} {'L1(m)':>10} {'max|dm|':>10} "
            f"{'E(84)':>10} {'d mass':>10} {'d front':>10} {'d tail':>10} {'shock a':>9} {'shock b':>9}")
    lines = [f"a = {diff.attrs['run_a']} ({diff.attrs['solver_a']}), "
             f"b = {diff.attrs['run_b']} ({diff.attrs['solver_b']})", head]

    def f(v, w=10):
        return f"{'-':>{w}}" if not np.isfinite(v) else f"{v:>{w}.3e}"

    def p(v):
        return f"{'-':>9}" if not np.isfinite(v) else f"{v:>9.4f}"

    for i, t in enumerate(diff["time"].values):
        g = {k: float(diff[k].values[i]) for k in ("h_l1", "h_max", "m_l1", "m_max", "h_rel_l1", "mass_diff",
                                                    "x_front_diff", "x_tail_diff", "x_shock_a", "x_shock_b")}
        lines.append(f"{t:>8.4g} {f(g['h_l1'])} {f(g['h_max'])} {f(g['m_l1'])} {f(g['m_max'])} "
                     f"{f(g['h_rel_l1'])} {f(g['mass_diff'])} {f(g['x_front_diff'])} {f(g['x_tail_diff'])} "
                     f"{p(g['x_shock_a'])} {p(g['x_shock_b'])}")
    tol = diff.attrs["tolerance"]
    if diff.attrs.get("stop_note"):
        lines.append(diff.attrs["stop_note"])
    # The measure against the tolerance (a stop note above is a difference of its own).
    verdict = "exceeds" if diff.attrs["max_difference"] > tol else "within"
    lines.append(f"{diff.attrs['compared_measure']}: {diff.attrs['max_difference']:.3e} "
                 f"({verdict} tolerance {tol:g})" if np.isfinite(tol) else
                 f"{diff.attrs['compared_measure']}: {diff.attrs['max_difference']:.3e}")
    return "\n".join(lines)


