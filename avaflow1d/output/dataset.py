"""Building the CF-annotated Dataset of a run (the only place attributes are set)."""

from __future__ import annotations

import datetime as _dt
import functools
import json
import math
import sys

import numpy as np

from .._version import __version__
from .attrs import CONVENTIONS, REFERENCES, attributes

__all__ = ["build_dataset", "software_versions"]


def software_versions():
    """'name version' of the package and its numerical dependencies."""
    return _software_versions()


@functools.cache
def _software_versions():
    # Cached: the versions cannot change within a process, and reading package
    # metadata costs ~10 ms a run (a sweep builds one Dataset per member).
    out = [f"avaflow1d {__version__}"]
    for n in ("numpy", "xarray", "netCDF4", "pint", "scipy", "numba"):
        version = _version(n)
        if version is not None:
            out.append(f"{n} {version}")
    return ", ".join(out)


def _version(name):
    """The installed version of distribution `name`, or None if it is not installed.

    A package already imported answers with its ``__version__``, which for these
    packages is the version their metadata records (tests/test_startup.py checks
    that); only the others have their metadata read, since parsing it is the cost.
    """
    module = sys.modules.get(name)
    version = getattr(module, "__version__", None)
    if isinstance(version, str) and version:
        return version
    import importlib.metadata as md

    try:
        return md.version(name)
    except md.PackageNotFoundError:
        return None


def _json(value):
    def plain(v):
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        return v

    return json.dumps({k: plain(v) for k, v in value.items()}, sort_keys=True, ensure_ascii=True)


def build_dataset(scene, backend, record, peaks=None):
    """The Dataset of a run.

    Parameters
    ----------
    scene : Scene
    backend : Backend
        The backend that ran (for its grid, options and extra outputs).
    record : RunRecord
    peaks : Peaks, optional
        The run's per-step accumulator (`avaflow1d.output.peaks`); gives the
        variables h_max, u_max and t_arrival.

    Returns
    -------
    xarray.Dataset
    """
    import pandas as pd
    import xarray as xr

    problem = backend.problem
    physical = scene.physical
    physics = problem.physics
    track = physics.track
    x = problem.centres
    edges = problem.edges
    obs = record.observations
    times = np.asarray(record.times, dtype=float)
    nt = len(times)

    def A(name):
        return attributes(name, physical)

    h = np.stack([o.h for o in obs]) if nt else np.zeros((0, len(x)))
    m = np.stack([o.m for o in obs]) if nt else np.zeros((0, len(x)))
    h_dry = backend.h_dry
    wet = h > h_dry
    u = np.where(wet, m / np.where(wet, h, 1.0), 0.0)
    dx = problem.dx

    data = {
        "h": (("time", "x"), h, A("h")),
        "m": (("time", "x"), m, A("m")),
        "u": (("time", "x"), u, {**A("u"), "comment": f"0 where h <= {h_dry:.3g}"}),
        "x_front": (("time",), [o.x_front for o in obs], A("x_front")),
        "x_tail": (("time",), [o.x_tail for o in obs], A("x_tail")),
        "mass": (("time",), h.sum(axis=1) * dx, A("mass")),
        "mass_inflow_left": (("time",), [o.mass_inflow_left for o in obs], A("mass_inflow_left")),
        "mass_inflow_right": (("time",), [o.mass_inflow_right for o in obs], A("mass_inflow_right")),
        "zeta": (("x",), np.degrees(track.zeta(x)), A("zeta")),
        "kappa": (("x",), track.kappa(x), A("kappa")),
        "z_b": (("x",), track.bed_elevation(x), A("z_b")),
    }
    if track.has_basal:
        data["b"] = (("x",), track.b(x), A("b"))
    if peaks is not None:
        every = f"accumulated over {peaks.updates} states (the initial one and every step)"
        data["h_max"] = (("x",), peaks.h_max, {**A("h_max"), "comment": every})
        data["u_max"] = (("x",), peaks.u_max, {**A("u_max"), "comment": f"|m/h| where h > {h_dry:.3g}; {every}"})
        data["t_arrival"] = (("x",), peaks.t_arrival,
                             {**A("t_arrival"), "comment": f"h > {peaks.threshold:.6g}; {every}"})
    for var in backend.output_variables():
        if var.dims == ("time",):
            data[var.name] = (var.dims, [o.scalars.get(var.name, np.nan) for o in obs], A(var.name))
        elif obs:
            data[var.name] = (var.dims, np.stack([o.native[var.name] for o in obs]), A(var.name))

    # The dimension coordinates are handed over as the pandas indexes xarray
    # makes of them: converting an array itself, xarray first asks pint whether
    # it is a quantity, which imports pint (a tenth of a second of a
    # dimensionless run, which needs no units).
    coords = {
        "x": ("x", pd.Index(x, name="x"), {**A("x"), "bounds": "x_bounds"}),
        "time": ("time", pd.Index(times, dtype=float, name="time"), A("time")),
    }
    ds = xr.Dataset(
        {k: (dims, np.asarray(v, dtype=float), attrs) for k, (dims, v, attrs) in data.items()},
        coords=coords,
    )
    ds["x_bounds"] = (("x", "nv"), np.stack([edges[:-1], edges[1:]], axis=1))
    ds["x_bounds"].attrs = {}
    if track.has_map:
        _add_map_coordinates(ds, track, scene.topography.crs, physical)
    ds.attrs = _global_attributes(scene, backend, record)
    ds.attrs.update(record.attributes(float(ds["mass"].values[-1]) if nt else float("nan")))
    # time is the record dimension; CF checkers then accept x (an axis of no CF
    # type) to its right.
    ds.encoding["unlimited_dims"] = {"time"}
    for name in list(ds.variables):
        no_fill = name in ("x", "time", "x_bounds", "easting", "northing", "crs", "track_geometry",
                           "track_node_easting", "track_node_northing", "track_node_count")
        ds[name].encoding["_FillValue"] = None if no_fill else np.nan
    return ds


def _add_map_coordinates(ds, track, crs, physical):
    """Easting and northing as auxiliary coordinates of x, and the CRS as a grid mapping.

    xarray writes the CF ``coordinates`` attribute of every variable on x itself.
    """
    east, north = track.easting_northing(ds["x"].values)
    ds.coords["easting"] = ("x", np.asarray(east, dtype=float), attributes("easting", physical))
    ds.coords["northing"] = ("x", np.asarray(north, dtype=float), attributes("northing", physical))
    _add_track_geometry(ds, track, physical)
    if crs:
        from .attrs import crs_attributes

        ds["crs"] = ((), np.int32(0), crs_attributes(crs))
        for name, var in ds.data_vars.items():
            if "x" in var.dims and name != "x_bounds":
                var.attrs["grid_mapping"] = "crs"
        ds["track_geometry"].attrs["grid_mapping"] = "crs"


def _add_track_geometry(ds, track, physical):
    """The computed track, x_min to x_max, as a CF line geometry (CF 7.5).

    Node coordinates (the domain's ends and the path vertices between them) and a
    node count on the instance dimension ``track`` (one line): plain arrays that
    tools reading CF 1.8 geometries (cf-xarray, GDAL) turn into a line.
    """
    edges = ds["x_bounds"].values
    east, north = track.map_line(edges[0, 0], edges[-1, 1])
    ds["track_node_easting"] = ("track_node", np.asarray(east, float), attributes("track_node_easting", physical))
    ds["track_node_northing"] = ("track_node", np.asarray(north, float), attributes("track_node_northing", physical))
    ds["track_node_count"] = ("track", np.array([len(east)], dtype=np.int32), attributes("track_node_count", physical))
    ds["track_geometry"] = ((), np.int32(0), attributes("track_geometry", physical))


def _global_attributes(scene, backend, record):
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    physics = backend.problem.physics
    inactive = [E.name for E in _all_effects() if E.name not in physics.active_effects]
    attrs = {
        "Conventions": CONVENTIONS,
        "title": scene.title or f"avaflow1d run of {scene.source or 'a scene'}",
        "institution": "avaflow1d",
        "source": f"avaflow1d {__version__}, solver {backend.name}",
        "history": f"{now}: avaflow1d {__version__} run of {scene.source or '<scene>'} with solver {backend.name}",
        "references": REFERENCES,
        "comment": "Savage-Hutter depth-averaged granular flow along a 1-D track",
        "scene_units": scene.units,
        "scene_json": scene.to_json(),
        "scene_sha256": scene.sha256,
        "avaflow1d_version": __version__,
        "software_versions": software_versions(),
        "solver_name": backend.name,
        "solver_cfl": float(backend.problem.cfl),
        "solver_options": _json(backend.options),
        "active_effects": " ".join(physics.active_effects),
        "inactive_effects": " ".join(inactive),
        "earth_pressure_k_act": float(physics.k_act),
        "earth_pressure_k_pass": float(physics.k_pass),
        "run_status": record.status,
        "run_message": record.message,
        "run_steps": int(record.steps),
        "run_rejected_steps": int(record.rejected),
        "run_wall_time_s": float(record.wall_time),
        "run_compile_time_s": float(record.compile_time),
    }
    attrs.update(backend.run_attributes())
    if record.last_good:
        attrs["run_last_good_time"] = float(record.times[-1])
    if not scene.physical:
        attrs["scaling"] = (
            "dimensionless: x = L x', h = H h', t = sqrt(L/g) t', u = sqrt(g L) u'; "
            f"eps = H/L = {scene.eps:g}, lambda = L/R = {scene.lam:g}"
        )
    return attrs


def _all_effects():
    from ..physics import EFFECTS

    return EFFECTS
