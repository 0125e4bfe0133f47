"""Track geometry: inclination zeta(x), curvature kappa(x) = -d zeta/dx, elevation,
and the optional basal topography b(x), all as functions of arc length x.

Measured profiles are given as points (horizontal distance along the path, z) or map
points (easting, northing, z).  z is fitted by a cubic spline of the horizontal
distance l (interpolating, or smoothing with ``smoothing > 0``) so that zeta and
kappa are continuous; arc length s(l) = int sqrt(1 + z'^2) dl is integrated on a
fine grid and inverted.  A ``"dem"`` track is such a profile, its points extracted
from the DEM along the path by the scene loader (`avaflow1d.gis`), its map line
the path itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Track", "build_track", "track_extent"]


@dataclass(frozen=True)
class Track:
    """Geometry along the track; every method takes an array of arc lengths.

    Attributes
    ----------
    kind : str
    curved : bool
        True where kappa is not identically 0.
    has_basal : bool
        True when a basal topography b(x) was given.
    """

    kind: str
    curved: bool
    has_basal: bool
    _zeta: object
    _kappa: object
    _z: object
    _basal: object = None
    _map: object = None
    _line: object = None
    _horizontal: object = None

    def zeta(self, x):
        """Inclination (radians, positive when the track descends with x)."""
        return self._zeta(np.asarray(x, dtype=float))

    def kappa(self, x):
        """Curvature -d zeta/dx (positive where the track turns concave)."""
        return self._kappa(np.asarray(x, dtype=float))

    def elevation(self, x):
        """Elevation of the track surface (b = 0)."""
        return self._z(np.asarray(x, dtype=float))

    def b(self, x):
        """Basal topography height above the track, normal to it (0 if none)."""
        x = np.asarray(x, dtype=float)
        return np.zeros_like(x) if self._basal is None else self._basal(x)

    def dbdx(self, x):
        """d b / dx (0 if no basal topography)."""
        x = np.asarray(x, dtype=float)
        return np.zeros_like(x) if self._basal is None else self._basal.derivative()(x)

    def bed_elevation(self, x):
        """Elevation of the bed, track plus basal topography (b cos zeta vertically)."""
        x = np.asarray(x, dtype=float)
        return self.elevation(x) + self.b(x) * np.cos(self.zeta(x))

    @property
    def has_map(self) -> bool:
        return self._map is not None

    def easting_northing(self, x):
        """Map coordinates of the track at arc lengths x (profiles in map points, DEM tracks)."""
        if self._map is None:
            raise ValueError("this track has no map coordinates")
        return self._map(np.asarray(x, dtype=float))

    def horizontal_distance(self, x):
        """Horizontal distance along the path (map plane) at arc lengths x, from the path's start."""
        if self._horizontal is None:
            raise ValueError("this track has no map coordinates")
        return self._horizontal(np.asarray(x, dtype=float))

    def map_line(self, lo, hi):
        """The track between arc lengths `lo` and `hi` as a map polyline.

        Returns
        -------
        east, north : ndarray
            Its ends and every path vertex between them, in order.
        """
        if self._line is None:
            raise ValueError("this track has no map coordinates")
        return self._line(float(lo), float(hi))


def build_track(topography) -> Track:
    """Make the `Track` of a scene's `Topography`."""
    basal = _basal_spline(topography.basal)
    if topography.kind == "plane":
        zeta0 = topography.inclination
        return Track(
            "plane",
            curved=False,
            has_basal=basal is not None,
            _zeta=lambda x: np.full_like(x, zeta0),
            _kappa=np.zeros_like,
            _z=lambda x: -x * math.sin(zeta0),
            _basal=basal,
        )
    if topography.kind == "runout":
        return _runout(topography.inclination, topography.transition_start, topography.transition_end, basal)
    if topography.kind in ("profile", "dem"):
        return _profile(topography, basal)
    raise ValueError(f"unknown topography kind {topography.kind!r}")


def _runout(zeta0, x1, x2, basal):
    width = x2 - x1
    rate = zeta0 / width

    def zeta(x):
        return zeta0 * np.clip((x2 - x) / width, 0.0, 1.0)

    def kappa(x):
        return np.where((x > x1) & (x < x2), rate, 0.0)

    def z(x):
        # z = -int sin(zeta) dx, exact piecewise: d(cos zeta)/dx = rate sin(zeta) on the transition.
        out = -np.minimum(x, x1) * math.sin(zeta0)
        if zeta0 != 0.0:
            out = out - (np.cos(zeta(np.clip(x, x1, x2))) - math.cos(zeta0)) / rate
        return out

    return Track("runout", curved=zeta0 != 0.0, has_basal=basal is not None,
                 _zeta=zeta, _kappa=kappa, _z=z, _basal=basal)


def _basal_spline(basal):
    if basal is None:
        return None
    from scipy.interpolate import CubicSpline

    x, b = np.asarray(basal["x"]), np.asarray(basal["b"])
    # b is held at its end values outside the table.
    return _Extended(CubicSpline(x, b, bc_type="natural"), x[0], x[-1])


class _Extended:
    """A spline held constant (value of the nearest end) outside [lo, hi]."""

    def __init__(self, spline, lo, hi, order=0):
        self.spline, self.lo, self.hi, self.order = spline, lo, hi, order

    def __call__(self, x):
        inside = (x >= self.lo) & (x <= self.hi)
        v = self.spline(np.clip(x, self.lo, self.hi), self.order)
        return np.where(inside, v, v if self.order == 0 else 0.0)

    def derivative(self):
        return _Extended(self.spline, self.lo, self.hi, self.order + 1)


def _horizontal(points):
    if "x" in points:
        return np.asarray(points["x"], float), None
    e, n = np.asarray(points["easting"], float), np.asarray(points["northing"], float)
    l = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(e), np.diff(n)))])
    return l, (e, n)


def _profile_spline(topography):
    from scipy.interpolate import CubicSpline, make_smoothing_spline

    l, en = _horizontal(topography.points)
    z = np.asarray(topography.points["z"], float)
    if topography.smoothing > 0:
        spline = make_smoothing_spline(l, z, lam=topography.smoothing)
    else:
        # not-a-knot: no artificial zero curvature at the ends; exact for cubics.
        spline = CubicSpline(l, z, bc_type="not-a-knot")
    return l, en, spline


def _arc_table(l, spline, per_segment=64):
    """Dense (l, s) table: s(l) integrated with Simpson's rule on each sub-interval."""
    fine = np.concatenate(
        [np.linspace(a, b, per_segment, endpoint=False) for a, b in zip(l[:-1], l[1:])] + [l[-1:]]
    )
    dzdl = spline.derivative()
    mid = 0.5 * (fine[:-1] + fine[1:])
    g = lambda t: np.sqrt(1.0 + dzdl(t) ** 2)
    ds = (fine[1:] - fine[:-1]) / 6.0 * (g(fine[:-1]) + 4.0 * g(mid) + g(fine[1:]))
    # Arc length starts at the first point's horizontal coordinate, so that a
    # flat profile has s == x.
    return fine, l[0] + np.concatenate([[0.0], np.cumsum(ds)])


def track_extent(topography):
    """Arc lengths (first, last) of a profile track's points."""
    l, _, spline = _profile_spline(topography)
    _, s = _arc_table(l, spline)
    return float(s[0]), float(s[-1])


def _profile(topography, basal):
    l, en, spline = _profile_spline(topography)
    fine, s = _arc_table(l, spline)
    d1, d2 = spline.derivative(1), spline.derivative(2)

    def l_of(x):
        return np.interp(x, s, fine)

    def zeta(x):
        return -np.arctan(d1(l_of(x)))

    def kappa(x):
        lx = l_of(x)
        slope = d1(lx)
        return d2(lx) / (1.0 + slope * slope) ** 1.5

    def z(x):
        return spline(l_of(x))

    mapping = line = None
    table = _map_table(topography, l, en)
    if table is not None:
        lv, e, n = table

        def mapping(x):
            lx = l_of(x)
            return np.interp(lx, lv, e), np.interp(lx, lv, n)

        def line(lo, hi):
            a, b = float(l_of(lo)), float(l_of(hi))
            nodes = np.concatenate([[a], lv[(lv > a) & (lv < b)], [b]])
            return np.interp(nodes, lv, e), np.interp(nodes, lv, n)

    # Straight unless the total turning exceeds a micro-radian (map coordinates of
    # size 1e6 leave rounding noise in the second derivative).
    turning = float(np.max(np.abs(d2(fine) / (1.0 + d1(fine) ** 2) ** 1.5))) * (s[-1] - s[0])
    curved = turning > 1e-6
    return Track(topography.kind, curved=curved, has_basal=basal is not None,
                 _zeta=zeta, _kappa=kappa, _z=z, _basal=basal, _map=mapping, _line=line,
                 _horizontal=None if table is None else l_of)


def _map_table(topography, l, en):
    """(horizontal distance, easting, northing) of the track's map line, or None.

    A map profile's line is its points; a DEM track's is the path (its profile
    points are on the path, at distances measured along it from its first vertex).
    """
    if en is not None:
        return l, en[0], en[1]
    path = getattr(topography, "path_line", None)
    if path is None:
        return None
    e, n = np.asarray(path["easting"], float), np.asarray(path["northing"], float)
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(e), np.diff(n)))]), e, n
