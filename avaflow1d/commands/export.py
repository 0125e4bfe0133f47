"""``avaflow1d export``: a map run as GIS layers (GeoPackage or GeoJSON)."""

from __future__ import annotations

NAME = "export"


def register(sub):
    e = sub.add_parser(
        "export", help="write a map run's track and per-cell results as GIS layers",
        description="Write the track of a run in map coordinates (a DEM track or a profile in "
                    "easting/northing with a CRS) as a line layer 'track', one point per cell "
                    "('cells': x, h_max, u_max, h_final, t_arrival, x_runout, ...) and the run-out point "
                    "('runout'), in the scene's CRS. FILE.gpkg holds all three layers; with "
                    "FILE.geojson the cells go to FILE.geojson and the others to FILE.track.geojson "
                    "and FILE.runout.geojson. Needs avaflow1d[gis].")
    e.add_argument("file", metavar="RUN.nc", help="a run's netCDF file")
    e.add_argument("-o", "--output", metavar="FILE", required=True,
                   help="the layer file: .gpkg (GeoPackage) or .geojson")
    e.add_argument("-q", "--quiet", action="store_true", help="do not list the files written")
    e.set_defaults(func=main)


def main(args):
    from .. import gis, layers as L
    from .common import read_dataset

    L.layer_paths(args.output)     # a bad suffix is refused before anything is read
    gis.require(None, "avaflow1d export", modules=("pyogrio",))
    ds = read_dataset(args.file)
    layers, crs = L.run_layers(ds, name=args.file)
    for path in L.write_layers(layers, crs, args.output):
        if not args.quiet:
            print(path)
    return 0
