"""Synthetic DEMs of known surfaces for the DEM-track and GIS tests.

The main surface is an inclined plane running into a flat run-out through a
circular arc (the ``runout`` geometry: zeta falls linearly in arc length over the
arc), laid in EPSG:2056 along a direction ALPHA from east and constant across it.
"""

from __future__ import annotations

import math

import numpy as np

E0, N0 = 2_600_000.0, 1_200_000.0   # start of the path
ALPHA = math.radians(30.0)          # path direction, from east
Z0 = 2000.0                         # elevation at the start
ZETA0 = math.radians(30.0)          # inclination of the plane
R = 200.0                           # radius of the arc into the flat
D1 = 400.0                          # horizontal distance where the arc starts
LENGTH = 800.0                      # horizontal length of the path
D2 = D1 + R * math.sin(ZETA0)       # where the flat starts
Z_FLAT = Z0 - D1 * math.tan(ZETA0) - R * (1.0 - math.cos(ZETA0))
S_TOTAL = D1 / math.cos(ZETA0) + R * ZETA0 + (LENGTH - D2)


def along(east, north):
    """Horizontal distance along the path direction from its start."""
    return (np.asarray(east) - E0) * math.cos(ALPHA) + (np.asarray(north) - N0) * math.sin(ALPHA)


def path_end(d=LENGTH):
    return E0 + d * math.cos(ALPHA), N0 + d * math.sin(ALPHA)


def z_runout(d):
    """Elevation of the plane-arc-flat surface at horizontal distance d."""
    d = np.asarray(d, float)
    arc = Z_FLAT + R - np.sqrt(np.maximum(R * R - (d - D2) ** 2, 0.0))
    return np.where(d < D1, Z0 - d * math.tan(ZETA0), np.where(d < D2, arc, Z_FLAT))


def arc_length(d):
    """Exact arc length of the surface's track at horizontal distance d."""
    d = np.asarray(d, float)
    zeta = np.arcsin(np.clip((D2 - d) / R, 0.0, 1.0))
    return np.where(d < D1, d / math.cos(ZETA0),
                    np.where(d < D2, D1 / math.cos(ZETA0) + R * (ZETA0 - zeta),
                             D1 / math.cos(ZETA0) + R * ZETA0 + (d - D2)))


def inclination(d):
    """Exact inclination (radians) at horizontal distance d."""
    d = np.asarray(d, float)
    return np.where(d < D1, ZETA0, np.where(d < D2, np.arcsin(np.clip((D2 - d) / R, 0.0, 1.0)), 0.0))


def runout_surface(east, north):
    return z_runout(along(east, north))


def write_dem(path, surface=runout_surface, cell=5.0, crs="EPSG:2056", margin=60.0, bounds=None,
              nodata_box=None):
    """Write `surface` sampled at the cell centres of a north-up GeoTIFF (float32).

    Parameters
    ----------
    bounds : (west, south, east, north), optional
        Default: the path's bounding box plus `margin`.
    nodata_box : (west, south, east, north), optional
        Cells whose centres fall inside are no-data.
    """
    import rasterio
    from rasterio.transform import Affine

    if bounds is None:
        e1, n1 = path_end()
        bounds = (min(E0, e1) - margin, min(N0, n1) - margin, max(E0, e1) + margin, max(N0, n1) + margin)
    west, south, east, north = bounds
    cols, rows = int(math.ceil((east - west) / cell)), int(math.ceil((north - south) / cell))
    top = south + rows * cell
    jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
    ce, cn = west + (jj + 0.5) * cell, top - (ii + 0.5) * cell
    z = np.asarray(surface(ce, cn), dtype="float32")
    if nodata_box is not None:
        w, s, e, n = nodata_box
        z[(ce >= w) & (ce <= e) & (cn >= s) & (cn <= n)] = -9999.0
    profile = dict(driver="GTiff", height=rows, width=cols, count=1, dtype="float32",
                   transform=Affine(cell, 0.0, west, 0.0, -cell, top), nodata=-9999.0)
    if crs:
        profile["crs"] = crs
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
    return path


def write_path(path, east, north, crs="EPSG:2056", driver=None):
    """Write one line feature (the path) with pyogrio."""
    import pyogrio

    from avaflow1d.wkb import wkb_linestring

    pyogrio.raw.write(str(path), np.array([wkb_linestring(east, north)], dtype=object),
                      [np.array(["path"], dtype=object)], ["name"], geometry_type="LineString",
                      crs=crs, driver=driver)
    return path


def dem_scene(dem="dem.tif", cells=172, x_max="860 m", times=("0 s", "5 s"), **topography):
    """A physical scene document on a DEM track (path_points along the surface's path by default)."""
    e1, n1 = path_end()
    topo = {"kind": "dem", "dem": str(dem)}
    if "path" not in topography:
        topo["path_points"] = {"easting": [E0, e1], "northing": [N0, n1]}
    topo.update(topography)
    return {
        "scene": {"title": "DEM track", "units": "physical"},
        "domain": {"x_min": "0 m", "x_max": x_max, "cells": cells},
        "topography": topo,
        "material": {"basal_friction": "25 deg", "internal_friction": "30 deg"},
        "release": {"kind": "cap", "centre": "100 m", "half_length": "30 m", "height": "3 m"},
        "output": {"times": list(times)},
    }
