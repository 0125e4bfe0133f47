"""A run as GIS layers: its track, one point per cell and the run-out (docs/gis.md).

`run_layers` turns a map run's Dataset into layers, `write_layers` writes them
to a GeoPackage or GeoJSON files with pyogrio (``avaflow1d[gis]``), atomically;
``avaflow1d export`` is the command.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from .errors import SceneError
from .output.io import atomic_path
from .wkb import wkb_linestring, wkb_point

__all__ = ["PEAK_VARIABLES", "DRIVERS", "run_layers", "layer_paths", "write_layers"]

#: Per-step variables a run's file needs for its layers.
PEAK_VARIABLES = ("h_max", "u_max", "t_arrival")


def run_layers(ds, name="the run"):
    """The GIS layers of a map run's Dataset (docs/gis.md).

    Returns
    -------
    layers : dict
        ``{layer: (geometry type, list of WKB, {field: array})}`` for
        ``"track"`` (the computed track as one line, with the run-out),
        ``"cells"`` (one point per cell at its centre, fields x, easting,
        northing, z_b, h_max, u_max, h_final, t_arrival, x_runout) and
        ``"runout"`` (the furthest front as a point).
    crs : str
        The scene's CRS (WKT).

    Raises
    ------
    SceneError
        For a run without map coordinates, without a CRS or without the
        per-step variables (a file written before they existed).
    """
    if "easting" not in ds.variables or "track_geometry" not in ds.variables:
        raise SceneError(None, f"{name} has no map coordinates (its track is {_track_kind(ds)}): a GIS "
                               "export needs a profile in map coordinates or a DEM track")
    if "crs" not in ds.variables:
        raise SceneError(None, f"{name} has map coordinates but no CRS (set topography.crs of its "
                               "profile): a layer without one would be placed nowhere")
    missing = [v for v in PEAK_VARIABLES if v not in ds.variables]
    if missing:
        raise SceneError(None, f"{name} has no {', '.join(missing)} (written by an avaflow1d before "
                               "they existed): rerun it with avaflow1d rerun FILE -o NEW.nc")
    crs = ds["crs"].attrs.get("crs_wkt") or ds["crs"].attrs["crs_input"]
    x = ds["x"].values
    east, north = ds["easting"].values, ds["northing"].values
    h = ds["h"].values
    cells = {
        "x": x,
        "easting": east,
        "northing": north,
        "z_b": ds["z_b"].values,
        "h_max": ds["h_max"].values,
        "u_max": ds["u_max"].values,
        "h_final": h[-1] if len(h) else np.full(len(x), np.nan),
        "t_arrival": ds["t_arrival"].values,
    }
    points = [wkb_point(e, n) for e, n in zip(east, north)]
    line_e, line_n = ds["track_node_easting"].values, ds["track_node_northing"].values
    length = float(np.hypot(np.diff(line_e), np.diff(line_n)).sum())
    front = ds["x_front"].values
    if np.any(np.isfinite(front)):
        k = int(np.nanargmax(front))
        x_runout, t_runout = float(front[k]), float(ds["time"].values[k])
        runout_e, runout_n = _along(x, east, north, x_runout)
    else:
        x_runout = t_runout = runout_e = runout_n = math.nan
    # The same on every cell, so that a cell layer alone can be filtered by it.
    cells["x_runout"] = np.full(len(x), x_runout)
    bounds = ds["x_bounds"].values
    track = {
        "title": np.array([str(ds.attrs.get("title", ""))], dtype=object),
        "solver": np.array([str(ds.attrs.get("solver_name", ""))], dtype=object),
        "scene_sha256": np.array([str(ds.attrs.get("scene_sha256", ""))], dtype=object),
        "x_min": np.array([float(bounds[0, 0])]),
        "x_max": np.array([float(bounds[-1, 1])]),
        "length": np.array([length]),
        "x_runout": np.array([x_runout]),
        "t_runout": np.array([t_runout]),
    }
    runout = {"x_runout": np.array([x_runout]), "t_runout": np.array([t_runout]),
              "easting": np.array([runout_e]), "northing": np.array([runout_n])}
    layers = {
        "track": ("LineString", [wkb_linestring(line_e, line_n)], track),
        "cells": ("Point", points, cells),
    }
    if math.isfinite(x_runout):
        layers["runout"] = ("Point", [wkb_point(runout_e, runout_n)], runout)
    return layers, crs


def _track_kind(ds):
    try:
        return f'kind = "{json.loads(ds.attrs["scene_json"])["topography"]["kind"]}" without map points'
    except (KeyError, ValueError, TypeError):
        return "in x only"


def _along(x, east, north, where):
    """Map position at arc length `where` from the cell centres (linear, extended at the ends)."""
    if len(x) == 1:
        return float(east[0]), float(north[0])
    k = int(np.clip(np.searchsorted(x, where) - 1, 0, len(x) - 2))
    w = (where - x[k]) / (x[k + 1] - x[k])
    return (float(east[k] + w * (east[k + 1] - east[k])),
            float(north[k] + w * (north[k + 1] - north[k])))


#: File suffix -> OGR driver of the exported layers.
DRIVERS = {".gpkg": "GPKG", ".geojson": "GeoJSON", ".json": "GeoJSON"}


def layer_paths(path):
    """Where each layer goes: all in one GeoPackage, one GeoJSON file per layer.

    GeoJSON holds one layer per file: the cells go to `path`, the track and the
    run-out to ``STEM.track.geojson`` and ``STEM.runout.geojson`` beside it.
    """
    path = os.fspath(path)
    stem, suffix = os.path.splitext(path)
    driver = DRIVERS.get(suffix.lower())
    if driver is None:
        raise SceneError(None, f"{path}: cannot tell the format from the suffix {suffix!r}; use "
                               ".gpkg (GeoPackage) or .geojson")
    if driver == "GPKG":
        return driver, {"track": path, "cells": path, "runout": path}
    return driver, {"cells": path, "track": f"{stem}.track{suffix}", "runout": f"{stem}.runout{suffix}"}


def write_layers(layers, crs, path):
    """Write `layers` (from `run_layers`) to a GeoPackage or GeoJSON file(s), atomically.

    Returns
    -------
    list of str
        The files written.
    """
    import pyogrio   # optional (avaflow1d[gis])

    driver, paths = layer_paths(path)
    suffix = os.path.splitext(os.fspath(path))[1]
    order = [name for name in ("track", "cells", "runout") if name in layers]
    written = []
    for target in dict.fromkeys(paths[name] for name in order):
        with atomic_path(target, suffix=suffix) as tmp:
            first = True
            for name in order:
                if paths[name] != target:
                    continue
                geometry_type, geometry, fields = layers[name]
                pyogrio.raw.write(tmp, np.array(geometry, dtype=object), list(fields.values()),
                                  list(fields), layer=name, driver=driver, geometry_type=geometry_type,
                                  crs=crs, append=not first, nan_as_null=True)
                first = False
        written.append(target)
    return written
