"""Make the figure of docs/gis.md from a real run.

    python docs/gis_figure.py [-o docs/figures/gis_example.png]

Builds a synthetic DEM of a valley (a 32 degree slope curving into a flat
run-out, with a lateral trough and gentle undulations; EPSG:2056, 5 m cells)
and a path drawn down it as a GeoPackage line, runs ``avaflow1d run`` on a DEM
scene and ``avaflow1d export``, then plots what the GeoPackage holds, read back
with pyogrio: the DEM (hillshade and contours), the track line, the cells
coloured by peak thickness and the run-out point; below, the track's profile
with the peak and final thicknesses.  Needs avaflow1d[gis] and matplotlib.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

E0, N0 = 2_650_000.0, 1_150_000.0
ALPHA = math.radians(-40.0)   # the valley runs south-east
ZETA0, R, D1 = math.radians(32.0), 250.0, 450.0


def valley(east, north):
    """Elevation of the example valley (m)."""
    d = (east - E0) * math.cos(ALPHA) + (north - N0) * math.sin(ALPHA)
    p = -(east - E0) * math.sin(ALPHA) + (north - N0) * math.cos(ALPHA)
    d2 = D1 + R * math.sin(ZETA0)
    flat = -D1 * math.tan(ZETA0) - R * (1.0 - math.cos(ZETA0))
    arc = flat + R - np.sqrt(np.maximum(R * R - (d - d2) ** 2, 0.0))
    along = np.where(d < D1, -d * math.tan(ZETA0), np.where(d < d2, arc, flat))
    trough = 0.0012 * (p - 25.0 * np.sin(d / 160.0)) ** 2
    return 2400.0 + along + trough + 2.5 * np.sin(d / 37.0) * np.cos(p / 53.0)


def write_dem(path, cell=5.0):
    import rasterio
    from rasterio.transform import Affine

    west, south, east, north = E0 - 150.0, N0 - 800.0, E0 + 1000.0, N0 + 150.0
    cols, rows = int((east - west) / cell), int((north - south) / cell)
    jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
    z = valley(west + (jj + 0.5) * cell, north - (ii + 0.5) * cell).astype("float32")
    with rasterio.open(path, "w", driver="GTiff", width=cols, height=rows, count=1, dtype="float32",
                       crs="EPSG:2056", transform=Affine(cell, 0, west, 0, -cell, north)) as dst:
        dst.write(z, 1)


def write_path(path):
    """A line 'drawn' down the valley: six vertices, roughly on its floor."""
    import pyogrio

    from avaflow1d.wkb import wkb_linestring

    d = np.array([40.0, 200.0, 380.0, 560.0, 720.0, 900.0])
    p = 25.0 * np.sin(d / 160.0) + np.array([3.0, -4.0, 2.0, -3.0, 4.0, 0.0])
    east = E0 + d * math.cos(ALPHA) - p * math.sin(ALPHA)
    north = N0 + d * math.sin(ALPHA) + p * math.cos(ALPHA)
    pyogrio.raw.write(path, np.array([wkb_linestring(east, north)], dtype=object),
                      [np.array(["avalanche path"], dtype=object)], ["name"],
                      geometry_type="LineString", crs="EPSG:2056", driver="GPKG")


SCENE = """\
[scene]
title = "valley example"
units = "physical"

[domain]
x_min = "0 m"
x_max = "920 m"
cells = 230

[topography]
kind = "dem"
dem = "dem.tif"
path = "path.gpkg"

[material]
basal_friction = "24 deg"
internal_friction = "32 deg"

[release]
kind = "cap"
centre = "90 m"
half_length = "40 m"
height = "4 m"

[output]
every = "5 s"
until = "90 s"
"""


def make(folder):
    """Run the example in `folder`; returns the paths of the netCDF and the GeoPackage."""
    from avaflow1d.cli import main

    write_dem(os.path.join(folder, "dem.tif"))
    write_path(os.path.join(folder, "path.gpkg"))
    with open(os.path.join(folder, "scene.toml"), "w", encoding="utf-8") as fh:
        fh.write(SCENE)
    run, gpkg = os.path.join(folder, "run.nc"), os.path.join(folder, "run.gpkg")
    assert main(["run", os.path.join(folder, "scene.toml"), "-q", "-o", run]) == 0
    assert main(["export", run, "-o", gpkg, "-q"]) == 0
    return run, gpkg


def read_layer(path, layer):
    """(geometries as coordinate arrays, fields) of a layer, with pyogrio and no geopandas."""
    import pyogrio

    from avaflow1d.wkb import wkb_lines

    meta, _, geometry, fields = pyogrio.raw.read(path, layer=layer)
    shapes = []
    for g in geometry:
        g = bytes(g)
        lines = wkb_lines(g)
        shapes.append(lines[0] if lines else tuple(np.frombuffer(g, "<f8", 2, offset=5)))
    return shapes, dict(zip(meta["fields"], fields))


def figure(folder, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import rasterio
    import xarray as xr
    from matplotlib.colors import LightSource

    run, gpkg = make(folder)
    with rasterio.open(os.path.join(folder, "dem.tif")) as src:
        z = src.read(1)
        west, south, east, north = src.bounds
    (line,), _ = read_layer(gpkg, "track")
    points, cells = read_layer(gpkg, "cells")
    (runout,), ro = read_layer(gpkg, "runout")
    with xr.open_dataset(run) as ds:
        ds.load()

    fig = plt.figure(figsize=(9.0, 9.4), constrained_layout=True)
    grid = fig.add_gridspec(2, 1, height_ratios=[2.2, 1.0])
    ax = fig.add_subplot(grid[0])
    shade = LightSource(azdeg=315, altdeg=40).hillshade(z, vert_exag=2.0, dx=5.0, dy=5.0)
    ax.imshow(shade, cmap="gray", extent=(west, east, south, north), vmin=-0.2, vmax=1.1)
    ax.contour(np.linspace(west, east, z.shape[1]), np.linspace(north, south, z.shape[0]), z,
               levels=np.arange(1900, 2600, 20), colors="0.35", linewidths=0.4)
    ax.plot(*line, color="tab:blue", lw=1.2, label="track (layer track)")
    reached = np.isfinite(cells["t_arrival"])
    xy = np.array(points)
    sc = ax.scatter(xy[reached, 0], xy[reached, 1], c=cells["h_max"][reached], s=14, cmap="magma_r",
                    vmin=0.0, zorder=3, label="cells reached (layer cells)")
    ax.plot(*runout, marker="*", ms=14, color="tab:red", ls="none", zorder=4,
            label=f"run-out, x = {ro['x_runout'][0]:.0f} m (layer runout)")
    fig.colorbar(sc, ax=ax, shrink=0.7, label="h_max [m]")
    ax.set_xlim(west, east)
    ax.set_ylim(south, north)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlabel("easting [m] (EPSG:2056)")
    ax.set_ylabel("northing [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("run.gpkg as read back with pyogrio: DEM, track, cells by peak thickness")

    bx = fig.add_subplot(grid[1])
    x = ds.x.values
    scale = 10.0
    bx.fill_between(x, ds.z_b.values, ds.z_b.values + scale * ds.h_max.values, color="tab:orange", alpha=0.35,
                    label=f"h_max (x{scale:g})")
    bx.fill_between(x, ds.z_b.values, ds.z_b.values + scale * ds.h.isel(time=-1).values, color="tab:brown",
                    label=f"h_final (x{scale:g})")
    bx.plot(x, ds.z_b.values, color="k", lw=1.0, label="bed z_b")
    bx.axvline(ro["x_runout"][0], color="tab:red", lw=0.8, ls="--", label="run-out")
    bx.set_xlabel("x (arc length along the track) [m]")
    bx.set_ylabel("elevation [m]")
    bx.legend(fontsize=8)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description="Make docs/figures/gis_example.png")
    parser.add_argument("-o", "--output", default=os.path.join(HERE, "figures", "gis_example.png"))
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        print(figure(folder, args.output))


if __name__ == "__main__":
    main()
