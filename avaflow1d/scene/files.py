"""The data files of a scene: a profile's CSV points, a DEM track's raster and path.

The loader calls `resolve_files` and `resolve_dem` on the raw document before
validation, so the resolved document names (or inlines) what it was made of;
`dem_track` extracts a DEM track's profile while the objects are built.
"""

from __future__ import annotations

import csv
import io
import os
from types import MappingProxyType

from ..errors import SceneError
from ..keys import fmt

__all__ = ["resolve_files", "resolve_dem", "dem_track"]


def resolve_files(doc, base_dir):
    """Replace ``topography.file`` by inline ``points`` read from the CSV."""
    topo = doc.get("topography")
    if not isinstance(topo, dict) or "file" not in topo:
        return
    name = topo["file"]
    if not isinstance(name, str):
        raise SceneError("topography.file", f"{fmt(name)} is not a file name")
    if "points" in topo:
        raise SceneError("topography.file", "give either file or points, not both")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            text = fh.read()
    except OSError as exc:
        raise SceneError("topography.file", f"{fmt(name)}: cannot read: {exc.strerror}") from None
    topo["points"] = _read_csv(text, name)
    units = topo.pop("units", None)
    if units is not None:
        topo["points"]["units"] = units
    topo["source_file"] = name
    del topo["file"]


def resolve_dem(doc, base_dir, setting):
    """Make a DEM track's file names absolute and record (or check) their sha256.

    The resolved document then names the files wherever it is read again (a
    rerun), and a file whose sha256 differs from a recorded one is refused.
    """
    topo = doc.get("topography")
    if not isinstance(topo, dict) or topo.get("kind") != "dem":
        return
    if not setting.physical:
        raise SceneError("topography.kind", '"dem" needs units = "physical" (a DEM is in metres)')
    from .. import gis

    gis.require("topography.kind", 'topography.kind = "dem"')
    if "path" in topo and "path_points" in topo:
        raise SceneError("topography.path", "give either path or path_points, not both")
    if "path" not in topo and "path_points" not in topo:
        raise SceneError("topography.path", 'is missing: a DEM track needs path = "FILE" or '
                                            "path_points = {easting = [...], northing = [...]}")
    for key in ("dem", "path"):
        if key not in topo:
            continue
        name = topo[key]
        if not isinstance(name, str):
            raise SceneError(f"topography.{key}", f"{fmt(name)} is not a file name")
        path = gis.resolve(name, base_dir)
        try:
            digest = gis.file_sha256(path)
        except OSError as exc:
            raise SceneError(f"topography.{key}", f"{fmt(name)}: cannot read: {exc.strerror}") from None
        recorded = topo.get(f"{key}_sha256")
        if recorded is not None and recorded != digest:
            raise SceneError(f"topography.{key}", f"{fmt(path)} has changed: its sha256 is {digest}, the "
                                                  f"scene records {recorded} (topography.{key}_sha256)")
        topo[key] = path
        topo[f"{key}_sha256"] = digest


def dem_track(t):
    """Read a DEM track's files and extract its profile (avaflow1d.gis)."""
    from .. import gis

    dem_crs, cell = gis.dem_crs(t["dem"])
    if t.get("crs") is not None and not gis.parse_crs(t["crs"], "topography.crs").equals(
            dem_crs, ignore_axis_order=True):
        raise SceneError("topography.crs", f"{fmt(t['crs'])} is not the DEM's CRS ({dem_crs.name})")
    given = None if t.get("path_crs") is None else gis.parse_crs(t["path_crs"], "topography.path_crs")
    if t.get("path") is not None:
        key = "topography.path"
        east, north, source = gis.read_path(t["path"], layer=t.get("path_layer"))
        if source is None and given is None:
            raise SceneError(key, f"{fmt(t['path'])} has no CRS: give topography.path_crs")
        if source is not None and given is not None and not source.equals(given, ignore_axis_order=True):
            raise SceneError("topography.path_crs", f"{fmt(t['path_crs'])} is not the CRS of the path "
                                                    f"file ({source.name})")
        source = source or given
    else:
        key = "topography.path_points"
        east, north = t["path_points"]["easting"], t["path_points"]["northing"]
        source = given or dem_crs
    try:
        east, north = gis.path_in_crs(east, north, source, dem_crs, 0.5 * cell)
    except ValueError as exc:
        raise SceneError(key, str(exc)) from None
    dem = gis.read_dem(t["dem"], around=(east, north))
    spacing = t.get("spacing") or 2.0 * cell
    profile = gis.dem_profile(dem, east, north, spacing, key)
    return dict(
        points=MappingProxyType({"x": tuple(map(float, profile["x"])), "z": tuple(map(float, profile["z"]))}),
        path_line=MappingProxyType({"easting": tuple(map(float, profile["easting"])),
                                    "northing": tuple(map(float, profile["northing"]))}),
        crs=gis.crs_name(dem_crs),
    )


def _read_csv(text, name):
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise SceneError("topography.file", f"{fmt(name)} is empty")
    header = [h.strip().lower() for h in rows[0]]
    columns = {h: [] for h in header}
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise SceneError("topography.file", f"{fmt(name)} row {lineno}: {len(row)} fields, expected {len(header)}")
        for h, v in zip(header, row):
            try:
                columns[h].append(float(v))
            except ValueError:
                raise SceneError("topography.file", f"{fmt(name)} row {lineno}: {v!r} is not a number") from None
    return columns
