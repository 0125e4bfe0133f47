"""Geographic input: a track from a DEM and a path line.

Reading needs the optional packages of ``avaflow1d[gis]``: rasterio (the DEM),
pyogrio (path files) and pyproj (coordinate reference systems).  They are
imported only when a scene asks for them, so the core package runs without
them.  Writing a run as GIS layers is `avaflow1d.layers`.

The track of ``topography.kind = "dem"`` (docs/gis.md):

1. the path is taken in the DEM's CRS (reprojected with pyproj if it is in another
   one, after densifying it in its own CRS so that its straight segments stay what
   they were drawn as);
2. the DEM is sampled bilinearly between cell centres along the path, 16 samples
   per profile interval;
3. the samples are fitted, in the least-squares sense, by a cubic spline in the
   horizontal distance l along the path with knots every ``spacing`` (default two
   DEM cells);
4. that spline's values at its knots are the profile points (l, z), which then make
   the track exactly as ``kind = "profile"`` does (interpolating cubic spline, or a
   smoothing spline with ``smoothing``).

Bilinear interpolation is continuous but its slope jumps at every cell edge the
path crosses (and the path's own vertices make the slope along it jump as well);
an interpolating spline through the raw samples would turn each jump into a
curvature spike of size jump / sample spacing.  The least-squares fit spreads every
jump over the knot intervals around it, so kappa carries the DEM's resolved
curvature and not its cell edges.  A plane is reproduced exactly (bilinear
interpolation and cubic splines are both exact for it).
"""

from __future__ import annotations

import hashlib
import math
import os

import numpy as np

from .errors import SceneError
from .wkb import wkb_lines

__all__ = [
    "INSTALL",
    "require",
    "file_sha256",
    "Dem",
    "dem_crs",
    "read_dem",
    "read_path",
    "parse_crs",
    "crs_name",
    "path_in_crs",
    "dem_profile",
    "resolve",
]

#: What to run when the optional packages are missing.
INSTALL = 'pip install "avaflow1d[gis]"'

#: Bilinear samples per profile interval (least-squares data of the fit).
SAMPLES_PER_INTERVAL = 16


def require(key, what, modules=("rasterio", "pyogrio", "pyproj")):
    """Import the optional GIS packages or raise a `SceneError` saying what to install.

    Parameters
    ----------
    key : str or None
        Scene key (or None) the error is attributed to.
    what : str
        What needs them, for the message (``'topography.kind = "dem"'``).
    modules : tuple of str
    """
    import importlib

    missing = []
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise SceneError(key, f"{what} needs the optional GIS packages ({', '.join(missing)} "
                              f"not installed): {INSTALL}")


def file_sha256(path):
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# -- coordinate reference systems ------------------------------------------------

def parse_crs(text, key):
    """A pyproj CRS from user input (``"EPSG:2056"``, WKT, PROJ string)."""
    import pyproj

    try:
        return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as exc:
        raise SceneError(key, f"{text!r} is not a coordinate reference system pyproj knows ({exc})") from None


def crs_name(crs):
    """``"EPSG:<code>"`` when the CRS is exactly an EPSG one, else its WKT."""
    code = crs.to_epsg(min_confidence=100)
    return f"EPSG:{code}" if code is not None else crs.to_wkt()


def _check_projected(crs, key, name):
    """Refuse a CRS that is missing, geographic or not in metres."""
    if crs is None:
        raise SceneError(key, f"{name} has no coordinate reference system: assign the DEM's CRS "
                              "first (e.g. gdal_edit.py -a_srs EPSG:2056 FILE)")
    if crs.is_geographic:
        raise SceneError(key, f"{name} is in geographic coordinates ({crs.name}, degrees): reproject "
                              "it to a projected CRS in metres first (e.g. gdalwarp -t_srs EPSG:2056)")
    if not crs.is_projected:
        raise SceneError(key, f"{name} is not in a projected CRS ({crs.name}): reproject it to one "
                              "in metres first")
    for axis in crs.axis_info[:2]:
        if not math.isclose(axis.unit_conversion_factor, 1.0, rel_tol=1e-12):
            raise SceneError(key, f"{name} has coordinates in {axis.unit_name}, not metres: reproject "
                                  "it to a CRS in metres first")


# -- the DEM -----------------------------------------------------------------------

class Dem:
    """A single-band elevation raster in a projected CRS, sampled bilinearly.

    Parameters
    ----------
    z : ndarray, shape (rows, cols)
        Elevations (m), NaN where the raster has no data.
    transform : tuple of 6 float
        GDAL-order affine coefficients (a, b, c, d, e, f): the corner of pixel
        (col, row) is at ``(a col + b row + c, d col + e row + f)``.
    crs : pyproj.CRS
    name : str
        File name, for messages.
    """

    def __init__(self, z, transform, crs, name, full_extent=None):
        self.z = np.asarray(z, dtype=float)
        self.full_extent = full_extent
        a, b, c, d, e, f = (float(v) for v in transform)
        det = a * e - b * d
        if det == 0.0:
            raise ValueError("singular raster transform")
        self.transform = (a, b, c, d, e, f)
        self._inverse = (e / det, -b / det, d / det, a / det)
        self.cell = math.sqrt(abs(det))
        self.crs = crs
        self.name = name

    def _pixel(self, east, north):
        """Fractional (row, col) indices of map points; cell centres are integers."""
        a, b, c, d, e, f = self.transform
        ia, ib, id_, ie = self._inverse
        dx, dy = np.asarray(east, float) - c, np.asarray(north, float) - f
        col = ia * dx + ib * dy
        row = -id_ * dx + ie * dy
        return row - 0.5, col - 0.5

    def inside(self, east, north):
        """True where a point lies within the cell centres (where bilinear sampling is defined)."""
        r, c = self._pixel(east, north)
        rows, cols = self.z.shape
        return (r >= 0.0) & (r <= rows - 1) & (c >= 0.0) & (c <= cols - 1)

    def sample(self, east, north):
        """Bilinear elevation at map points; NaN outside the cell centres or next to no-data."""
        r, c = self._pixel(east, north)
        rows, cols = self.z.shape
        ok = (r >= 0.0) & (r <= rows - 1) & (c >= 0.0) & (c <= cols - 1)
        r, c = np.where(ok, r, 0.0), np.where(ok, c, 0.0)
        i = np.minimum(np.floor(r).astype(int), rows - 2)
        j = np.minimum(np.floor(c).astype(int), cols - 2)
        fr, fc = r - i, c - j
        z = self.z
        out = ((1 - fr) * ((1 - fc) * z[i, j] + fc * z[i, j + 1])
               + fr * ((1 - fc) * z[i + 1, j] + fc * z[i + 1, j + 1]))
        return np.where(ok, out, np.nan)

    def extent(self):
        """(e_min, e_max, n_min, n_max) of the cell centres."""
        return _extent(self.transform, *self.z.shape)


def _extent(transform, rows, cols):
    a, b, c, d, e, f = transform
    cc = np.array([0.5, cols - 0.5, 0.5, cols - 0.5])
    rr = np.array([0.5, 0.5, rows - 0.5, rows - 0.5])
    east, north = a * cc + b * rr + c, d * cc + e * rr + f
    return float(east.min()), float(east.max()), float(north.min()), float(north.max())


def dem_crs(path, name=None, key="topography.dem"):
    """The CRS and cell size of a raster, refused (`SceneError` on `key`) unless projected in metres."""
    import rasterio

    name = name or path
    try:
        with rasterio.open(path) as src:
            crs, transform = src.crs, src.transform
    except rasterio.errors.RasterioIOError as exc:
        raise SceneError(key, f"{name!r}: cannot read as a raster: {exc}") from None
    crs = _pyproj_crs(crs)
    _check_projected(crs, key, repr(name))
    return crs, math.sqrt(abs(transform.a * transform.e - transform.b * transform.d))


def _pyproj_crs(crs):
    import pyproj

    return None if crs is None else pyproj.CRS.from_user_input(crs.to_wkt())


def read_dem(path, name=None, key="topography.dem", around=None):
    """Read band 1 of a raster GDAL reads (GeoTIFF, ...) as a `Dem`.

    Parameters
    ----------
    around : (east, north) arrays, optional
        Read only the window covering these map points (plus two cells), not the
        whole raster.

    Refuses (`SceneError` on `key`) a raster without a CRS, in geographic
    coordinates or in a unit other than metres, and one smaller than 2 x 2 cells.
    """
    import rasterio
    from rasterio.windows import Window

    name = name or path
    try:
        with rasterio.open(path) as src:
            crs = _pyproj_crs(src.crs)
            _check_projected(crs, key, repr(name))
            window = None
            if around is not None:
                full = Dem(np.zeros((2, 2)), _coefficients(src.transform), crs, name)
                r, c = full._pixel(*around)
                r0 = int(max(0, math.floor(np.min(r)) - 2))
                c0 = int(max(0, math.floor(np.min(c)) - 2))
                r1 = int(min(src.height, math.ceil(np.max(r)) + 4))
                c1 = int(min(src.width, math.ceil(np.max(c)) + 4))
                # Entirely off the raster: a corner, so that sampling says where.
                window = (Window(c0, r0, c1 - c0, r1 - r0) if r1 - r0 >= 2 and c1 - c0 >= 2
                          else Window(0, 0, 2, 2))
            band = src.read(1, window=window, masked=True)
            coefficients = _coefficients(src.transform)
            extent = _extent(coefficients, src.height, src.width)
    except rasterio.errors.RasterioIOError as exc:
        raise SceneError(key, f"{name!r}: cannot read as a raster: {exc}") from None
    if window is not None:
        # The window's corner (what rasterio's window_transform gives, without
        # its Affine operator deprecation).
        a, b, c, d, e, f = coefficients
        c0, r0 = window.col_off, window.row_off
        coefficients = (a, b, a * c0 + b * r0 + c, d, e, d * c0 + e * r0 + f)
    if band.shape[0] < 2 or band.shape[1] < 2:
        raise SceneError(key, f"{name!r} has {band.shape[0]} x {band.shape[1]} cells, expected at least 2 x 2")
    # Band 1 is the elevation; further bands are ignored (docs/gis.md).
    z = np.ma.filled(band.astype(float), np.nan)
    return Dem(z, coefficients, crs, name, full_extent=extent)


def _coefficients(transform):
    return (transform.a, transform.b, transform.c, transform.d, transform.e, transform.f)


# -- the path ------------------------------------------------------------------------

def read_path(path, name=None, layer=None, key="topography.path"):
    """The vertices and CRS of the one line in a vector file (GeoJSON, GeoPackage, shapefile).

    Returns
    -------
    east, north : ndarray
    crs : pyproj.CRS or None
        None when the file has none.
    """
    import pyogrio
    import pyproj

    name = name or path
    try:
        layers = [str(row[0]) for row in pyogrio.list_layers(path)]
    except pyogrio.errors.DataSourceError as exc:
        raise SceneError(key, f"{name!r}: cannot read as a vector file: {exc}") from None
    if layer is None:
        if len(layers) != 1:
            raise SceneError(key, f"{name!r} has {len(layers)} layers ({', '.join(layers)}): name the "
                                  "path's with topography.path_layer")
        layer = layers[0]
    elif layer not in layers:
        raise SceneError("topography.path_layer", f"{layer!r} is not a layer of {name!r} "
                                                  f"(layers: {', '.join(layers)})")
    meta, _, geometry, _ = pyogrio.raw.read(path, layer=layer, force_2d=True, columns=[])
    if len(geometry) != 1:
        raise SceneError(key, f"{name!r} layer {layer!r} has {len(geometry)} features, expected one "
                              "line (the path)")
    if geometry[0] is None:
        raise SceneError(key, f"{name!r} layer {layer!r}: the feature has no geometry")
    lines = wkb_lines(bytes(geometry[0]))
    if lines is None:
        raise SceneError(key, f"{name!r} layer {layer!r}: the feature is a {meta.get('geometry_type')}, "
                              "expected a line")
    if len(lines) != 1:
        raise SceneError(key, f"{name!r} layer {layer!r}: the feature is a multi-line of {len(lines)} "
                              "parts, expected one connected line")
    crs = meta.get("crs")
    crs = None if not crs else pyproj.CRS.from_user_input(crs)
    east, north = lines[0]
    return east, north, crs


def path_in_crs(east, north, source, target, step):
    """Reproject path vertices from `source` to `target`, densified in `source`.

    Each segment is split into pieces no longer than `step` (in `target`) before
    it is transformed, so that a line that is straight in its own CRS keeps its
    shape; without a CRS change the vertices are returned as they are.

    Returns
    -------
    east, north : ndarray
        Finite coordinates in `target`.
    """
    import pyproj

    east, north = np.asarray(east, float), np.asarray(north, float)
    if source is None or source.equals(target, ignore_axis_order=True):
        return east, north
    forward = pyproj.Transformer.from_crs(source, target, always_xy=True)
    ve, vn = forward.transform(east, north)
    ve, vn = np.asarray(ve, float), np.asarray(vn, float)
    if not (np.all(np.isfinite(ve)) and np.all(np.isfinite(vn))):
        bad = int(np.flatnonzero(~(np.isfinite(ve) & np.isfinite(vn)))[0])
        raise ValueError(f"vertex {bad} ({east[bad]:.10g}, {north[bad]:.10g}) cannot be transformed "
                         f"from {source.name} to {target.name}")
    pieces = np.maximum(1, np.ceil(np.hypot(np.diff(ve), np.diff(vn)) / step)).astype(int)
    fe, fn = [east[:1]], [north[:1]]
    for k, count in enumerate(pieces):
        w = np.arange(1, count + 1) / count
        fe.append(east[k] + w * (east[k + 1] - east[k]))
        fn.append(north[k] + w * (north[k + 1] - north[k]))
    out_e, out_n = forward.transform(np.concatenate(fe), np.concatenate(fn))
    return np.asarray(out_e, float), np.asarray(out_n, float)


def dem_profile(dem, east, north, spacing, key):
    """Profile points of a path over a DEM (module docstring, steps 2 and 3).

    Parameters
    ----------
    dem : Dem
    east, north : array_like
        Path vertices in the DEM's CRS, in the direction of the track.
    spacing : float
        Knot spacing of the least-squares fit (m, along the horizontal path).
    key : str
        The scene key the path came from, for messages.

    Returns
    -------
    dict
        ``x`` (horizontal distance along the path of each profile point), ``z``
        (its fitted elevation), ``easting`` and ``northing`` (the path vertices,
        consecutive duplicates removed).
    """
    from scipy.interpolate import make_lsq_spline

    east, north = np.asarray(east, float), np.asarray(north, float)
    step = np.hypot(np.diff(east), np.diff(north))
    keep = np.concatenate([[True], step > 0.0])
    east, north = east[keep], north[keep]
    if len(east) < 2:
        raise SceneError(key, "has fewer than two distinct vertices")
    lv = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(east), np.diff(north)))])
    length = float(lv[-1])
    # The nearest whole number of intervals: a path whose length is a multiple of
    # the spacing (give or take a reprojection's rounding) keeps its knots.
    intervals = max(3, int(round(length / spacing)))
    knots = np.linspace(0.0, length, intervals + 1)
    fine = np.linspace(0.0, length, intervals * SAMPLES_PER_INTERVAL + 1)
    fe, fn = np.interp(fine, lv, east), np.interp(fine, lv, north)
    z = dem.sample(fe, fn)
    if not np.all(np.isfinite(z)):
        k = int(np.flatnonzero(~np.isfinite(z))[0])
        where = f"at easting {fe[k]:.3f}, northing {fn[k]:.3f} ({fine[k]:.2f} m along the path)"
        if not dem.inside(fe[k:k + 1], fn[k:k + 1])[0]:
            e0, e1, n0, n1 = dem.full_extent or dem.extent()
            raise SceneError(key, f"leaves the DEM {dem.name!r} {where}; its cell centres span "
                                  f"easting [{e0:.3f}, {e1:.3f}], northing [{n0:.3f}, {n1:.3f}] "
                                  f"({dem.crs.name})")
        raise SceneError(key, f"crosses no-data cells of the DEM {dem.name!r} {where}")
    t = np.concatenate([[0.0] * 4, knots[1:-1], [length] * 4])
    fit = make_lsq_spline(fine, z, t, k=3)
    return {"x": knots, "z": fit(knots), "easting": east, "northing": north}


def resolve(name, base_dir):
    """`name` relative to `base_dir` (absolute names as they are), as an absolute path."""
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    return os.path.abspath(path)


#: Names that moved to `avaflow1d.layers` (writing a run as GIS layers); kept here for
#: one release, with a DeprecationWarning.
_MOVED = ("run_layers", "layer_paths", "write_layers", "DRIVERS", "PEAK_VARIABLES")


def __getattr__(name):
    if name in _MOVED:
        import importlib
        import warnings

        warnings.warn(f"avaflow1d.gis.{name} is deprecated and will be removed in the next release; "
                      f"use avaflow1d.layers.{name}", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module("avaflow1d.layers"), name)
    raise AttributeError(f"module 'avaflow1d.gis' has no attribute {name!r}")
