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
import json
import os

import numpy as np

__all__ = ["compare", "remap", "shock_position", "format_table", "exact_dataset",
           "material_cell_errors", "described_solution"]


def remap(values, edges_from, edges_to):
    """Conservative remap of cell averages to other cells.

    Parameters
    ----------
    values : ndarray, shape (..., n)
        Cell averages on the cells ``[edges_from[j], edges_from[j+1]]``.
    edges_from : ndarray, shape (n + 1,)
    edges_to : ndarray, shape (k + 1,)
        Increasing edges of the target cells.

    Returns
    -------
    ndarray, shape (..., k)
        Averages of the piecewise-constant source over the target cells; the
        source is 0 outside its cells, so the integral over target cells that
        cover the source equals the source's.
    """
    values = np.asarray(values, dtype=float)
    e_from = np.asarray(edges_from, dtype=float)
    e_to = np.asarray(edges_to, dtype=float)
    # The running integral of a piecewise-constant function is piecewise linear
    # between source edges, so linear interpolation of it is exact.
    cumulative = np.concatenate(
        [np.zeros(values.shape[:-1] + (1,)), np.cumsum(values * np.diff(e_from), axis=-1)], axis=-1
    )
    at = np.clip(e_to, e_from[0], e_from[-1])
    flat = cumulative.reshape(-1, cumulative.shape[-1])
    integral = np.stack([np.interp(at, e_from, row) for row in flat]).reshape(values.shape[:-1] + (len(e_to),))
    return np.diff(integral, axis=-1) / np.diff(e_to)


def shock_position(x, h, sharpness=0.3, window=3):
    """Position of the steepest jump of `h` between two wet states, or NaN.

    Parameters
    ----------
    x : ndarray
        Cell centres.
    h : ndarray
        Thickness at the centres.
    sharpness : float
        A jump counts as a shock when one interface carries at least this
        fraction of the change between the states `window` cells either side
        of it, that change is over a tenth of max h, and the profile beyond
        those states is at least three times flatter than the jump.
    window : int
        Half width (cells) of the smeared jump.

    Returns
    -------
    float
        Where h crosses the mean of those two states (linear between centres);
        NaN where there is no shock (a smooth profile, or a margin to vacuum).
    """
    h = np.asarray(h, dtype=float)
    x = np.asarray(x, dtype=float)
    n = h.size
    top = float(np.max(h)) if n else 0.0
    if n < 2 * window + 2 or not top > 0:
        return float("nan")
    jump = np.diff(h)
    # Only interfaces between wet cells: a margin to vacuum is not a shock.
    wet = (h[:-1] > 0.05 * top) & (h[1:] > 0.05 * top)
    if not wet.any():
        return float("nan")
    j = int(np.argmax(np.where(wet, np.abs(jump), -1.0)))
    lo, hi = j - window, j + 1 + window
    if lo < 0 or hi > n - 1:
        return float("nan")
    left, right = h[lo], h[hi]
    change = right - left
    # Wet states on both sides (a margin to vacuum is no shock), a large change
    # carried mostly by one interface, and flat beyond the smeared jump (a
    # steep but smooth slope, e.g. near a cap's margin, is no shock either).
    outside = max(abs(jump[lo - 1]) if lo >= 1 else 0.0, abs(jump[hi]) if hi <= n - 2 else 0.0)
    if (min(left, right) <= 0.05 * top or abs(change) < 0.1 * top or jump[j] * change <= 0
            or abs(jump[j]) < sharpness * abs(change) or abs(jump[j]) < 3.0 * outside):
        return float("nan")
    level = 0.5 * (left + right)
    seg_h, seg_x = h[lo:hi + 1], x[lo:hi + 1]
    # The crossing nearest the steepest interface.
    s = np.sign(seg_h - level)
    k = np.flatnonzero(s[:-1] * s[1:] <= 0)
    if k.size == 0:
        return float(0.5 * (x[j] + x[j + 1]))
    k = k[np.argmin(np.abs(k + lo - j))]
    h0, h1 = seg_h[k], seg_h[k + 1]
    frac = 0.5 if h1 == h0 else (level - h0) / (h1 - h0)
    return float(seg_x[k] + frac * (seg_x[k + 1] - seg_x[k]))


def _open(run):
    """A run's Dataset, loaded, from a Dataset or a path; and a label for it."""
    import xarray as xr
    if isinstance(run, xr.Dataset):
        return run, run.attrs.get("title", "dataset")
    with xr.open_dataset(os.fspath(run), engine="netcdf4") as ds:
        return ds.load(), os.path.basename(os.fspath(run))


def _edges(ds):
    if "x_bounds" in ds:
        b = ds["x_bounds"].values
        return np.concatenate([b[:, 0], b[-1:, 1]])
    x = ds["x"].values
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _scene(ds):
    from .scene import load_scene_dict

    return load_scene_dict(json.loads(ds.attrs["scene_json"]))


def exact_dataset(ds):
    """The exact solution of a run's scene as a run-like Dataset on the run's grid.

    Parameters
    ----------
    ds : xarray.Dataset
        A run's Dataset (its ``scene_json`` provenance is used).

    Returns
    -------
    xarray.Dataset
        h and m (exact cell averages), mass, x_front, x_tail and x_shock at the
        run's output times.

    Raises
    ------
    ValueError
        If the scene has no exact solution.
    """
    import xarray as xr

    from .exact import SimilarityCap, exact_solution

    times = ds["time"].values
    solution, reason = described_solution(_scene(ds), float(np.max(times, initial=0.0)))
    if solution is None:
        raise ValueError(f"no exact solution describes the scene of this run: {reason}")
    edges = _edges(ds)
    h, m = zip(*(solution.cell_averages(edges, t) for t in times)) if len(times) else ((), ())
    h, m = np.asarray(h).reshape(len(times), -1), np.asarray(m).reshape(len(times), -1)
    cap = isinstance(solution, SimilarityCap)
    nan = np.full(len(times), np.nan)
    out = xr.Dataset(
        {
            "h": (("time", "x"), h),
            "m": (("time", "x"), m),
            "mass": (("time",), (h * np.diff(edges)).sum(axis=1)),
            "x_front": (("time",), np.asarray(solution.front(times), float) if cap else nan),
            "x_tail": (("time",), np.asarray(solution.tail(times), float) if cap else nan),
            "x_shock": (("time",), nan if cap else np.asarray(solution.position(times), float)),
            "x_bounds": (("x", "nv"), np.stack([edges[:-1], edges[1:]], axis=1)),
        },
        coords={"x": ds["x"].values, "time": times},
    )
    out.attrs = {"title": f"exact solution ({'cap' if cap else 'shock'})",
                 "solver_name": "exact", "scene_units": ds.attrs.get("scene_units", "dimensionless")}
    return out


def described_solution(scene, t_end, samples=256):
    """The exact solution of `scene` if it describes the run up to `t_end`, and why not.

    `avaflow1d.exact.exact_solution` gives the similarity cap of any cap on a plane
    and the travelling shock of any Riemann release that satisfies the jump
    condition.  Both take Coulomb friction as a constant deceleration against
    downslope motion, which is the Savage-Hutter friction only where the material
    moves downslope: where u < 0 the friction turns round (and where u = 0 it is a
    threshold).  With a friction angle above 0 the solution therefore describes
    the scene only while u >= 0 throughout the material; a cap released at rest
    whose tail moves upslope is not described.

    Parameters
    ----------
    scene : Scene
    t_end : float
        The last time the comparison needs.
    samples : int
        Times in [0, t_end] at which the tail velocity of a cap is checked (on
        top of t_end itself).

    Returns
    -------
    solution : SimilarityCap or TravellingShock or None
    reason : str
        Why there is none ("" when there is one).
    """
    import math

    from .exact import SimilarityCap, exact_solution

    solution = exact_solution(scene)
    if solution is None:
        return None, ("only a cap on a plane (phi = delta or isotropic K, no basal topography) "
                      "or a travelling shock that satisfies the jump condition has one")
    if math.tan(scene.material.basal_friction) == 0.0:
        return solution, ""
    if isinstance(solution, SimilarityCap):
        times = np.linspace(0.0, t_end, samples + 1)
        tail = solution.centre_velocity(times) - np.asarray(solution.spread_rate(times))
        scale = max(float(np.max(np.abs(solution.centre_velocity(times)))),
                    float(np.max(np.abs(solution.spread_rate(times)))), 1e-300)
        bad = np.flatnonzero(tail < -1e-9 * scale)
        if bad.size:
            t = times[bad[0]]
            return None, (f"the cap's tail moves upslope (u = {tail[bad[0]]:.3g} at t = {t:.4g}), "
                          f"where friction acts the other way than the similarity solution assumes")
        return solution, ""
    rel = scene.release
    if min(rel.left_u, rel.right_u) < 0.0:
        return None, (f"material moves upslope (left_u = {rel.left_u:g}, right_u = {rel.right_u:g}), "
                      f"where friction acts the other way than the travelling shock assumes")
    return solution, ""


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
    ea, eb = _edges(da), _edges(db)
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


def material_cell_errors(ds, exact):
    """E (84) on a Lagrangian run's own material cells, per output time.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``lagrangian`` run (native ``node_x`` and ``cell_h``).
    exact : SimilarityCap
        The exact solution.

    Returns
    -------
    average, centre : ndarray
        Against the exact averages over the material cells, and against the exact
        values at their centres (the measure that reproduces the paper's columns).
    """
    average, centre = [], []
    for t in ds.time.values:
        b = ds.node_x.sel(time=t).values
        h = ds.cell_h.sel(time=t).values
        hbar, _ = exact.cell_averages(b, t)
        hc = exact.h(0.5 * (b[1:] + b[:-1]), t)
        average.append(np.abs(h - hbar).sum() / hbar.sum())
        centre.append(np.abs(h - hc).sum() / hc.sum())
    return np.array(average), np.array(centre)
