"""Track geometry: plane, run-out and measured profiles (along-path and map points)."""

import math

import numpy as np
import pytest

from avaflow1d.scene import Topography
from avaflow1d.topography import build_track, track_extent


def test_runout_geometry():
    track = build_track(Topography("runout", inclination=math.radians(40), transition_start=21.5,
                                   transition_end=25.5))
    x = np.array([0.0, 21.5, 23.5, 25.5, 30.0])
    np.testing.assert_allclose(np.degrees(track.zeta(x)), [40, 40, 20, 0, 0])
    np.testing.assert_allclose(track.kappa(np.array([20.0, 23.0, 26.0])), [0, math.radians(40) / 4, 0])
    # dz/dx = -sin(zeta) everywhere, elevation continuous.
    xs = np.linspace(-5, 35, 40001)
    z = track.elevation(xs)
    np.testing.assert_allclose(np.gradient(z, xs), -np.sin(track.zeta(xs)), atol=2e-3)
    assert track.curved and not track.has_basal


def parabola(l, c=0.002, a=80.0):
    return a - c * l * l


def test_profile_along_path_matches_the_analytic_curve():
    l = np.linspace(0.0, 200.0, 201)
    topo = Topography("profile", points={"x": tuple(l), "z": tuple(parabola(l))})
    track = build_track(topo)
    c = 0.002
    arc = lambda L: 0.5 * L * math.sqrt(1 + 4 * c * c * L * L) + math.asinh(2 * c * L) / (4 * c)
    start, end = track_extent(topo)
    assert start == 0.0 and end == pytest.approx(arc(200.0), rel=1e-9)
    # Interior points: compare with the exact geometry at the same arc length.
    L = np.array([30.0, 100.0, 170.0])
    s = np.array([arc(v) for v in L])
    np.testing.assert_allclose(track.zeta(s), np.arctan(2 * c * L), atol=1e-6)
    np.testing.assert_allclose(track.kappa(s), -2 * c / (1 + 4 * c * c * L * L) ** 1.5, rtol=1e-3)
    np.testing.assert_allclose(track.elevation(s), parabola(L), atol=1e-6)
    assert track.curved


def test_profile_in_map_coordinates():
    d = np.linspace(0.0, 300.0, 31)
    angle = math.radians(30)
    topo = Topography("profile", points={"easting": tuple(2600000 + d * math.cos(angle)),
                                         "northing": tuple(1200000 + d * math.sin(angle)),
                                         "z": tuple(1500.0 - 0.5 * d)})
    track = build_track(topo)
    s = np.array([0.0, 100.0 * math.sqrt(1.25), 300.0 * math.sqrt(1.25)])
    e, n = track.easting_northing(s)
    np.testing.assert_allclose(e, 2600000 + np.array([0, 100, 300]) * math.cos(angle), atol=1e-6)
    np.testing.assert_allclose(n, 1200000 + np.array([0, 100, 300]) * math.sin(angle), atol=1e-6)
    np.testing.assert_allclose(track.zeta(s), math.atan(0.5), atol=1e-12)
    assert not track.curved


def test_smoothing_removes_noise():
    rng = np.random.default_rng(3)
    l = np.linspace(0.0, 200.0, 101)
    z = parabola(l) + rng.normal(0.0, 0.05, l.size)
    rough = build_track(Topography("profile", points={"x": tuple(l), "z": tuple(z)}))
    smooth = build_track(Topography("profile", points={"x": tuple(l), "z": tuple(z)}, smoothing=50.0))
    s = np.linspace(20, 180, 400)
    exact = -2 * 0.002
    assert np.abs(smooth.kappa(s) - exact).max() < 0.2 * np.abs(rough.kappa(s) - exact).max()


def test_basal_topography():
    topo = Topography("plane", inclination=math.radians(30),
                      basal={"x": (0.0, 5.0, 10.0, 15.0), "b": (0.0, 1.0, 0.0, 0.0)})
    track = build_track(topo)
    assert track.has_basal
    assert track.b(np.array([5.0]))[0] == pytest.approx(1.0)
    assert track.b(np.array([20.0]))[0] == pytest.approx(0.0, abs=1e-12)
    assert track.dbdx(np.array([20.0]))[0] == 0.0
    x = np.linspace(1, 14, 200)
    np.testing.assert_allclose(track.dbdx(x), np.gradient(track.b(x), x), atol=2e-3)


# -- tracks from a DEM (topography.kind = "dem") -------------------------------------

rasterio = pytest.importorskip("rasterio")

import dem_surfaces as S  # noqa: E402
from avaflow1d.scene import load_scene_dict  # noqa: E402


def dem_track(tmp_path, **topography):
    scene = load_scene_dict(S.dem_scene(**topography), base_dir=str(tmp_path))
    return scene, build_track(scene.topography)


@pytest.fixture(scope="module")
def runout_dem(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dem")
    S.write_dem(folder / "dem.tif")
    return folder


def test_dem_track_matches_the_analytic_surface(runout_dem):
    """Plane at 30 deg into a flat through an arc of radius 200 m, DEM cells 5 m, path at 30 deg."""
    scene, track = dem_track(runout_dem)
    assert track.kind == "dem" and track.curved and track.has_map
    assert scene.topography.crs == "EPSG:2056"
    start, end = track_extent(scene.topography)
    assert start == 0.0 and end == pytest.approx(S.S_TOTAL, rel=1e-4)
    x = np.linspace(0.0, 860.0, 4001)
    d = track.horizontal_distance(x)
    # away from the transition: 40 m (four profile intervals) from either end of the arc
    away = (d < S.D1 - 40.0) | (d > S.D2 + 40.0)
    plane = d < S.D1 - 40.0
    zeta_error = np.degrees(np.abs(track.zeta(x) - S.inclination(d)))[away]
    assert zeta_error.max() < 0.1                     # measured 0.012 deg
    arc_error = np.abs(x - S.arc_length(d))[away] / np.maximum(S.arc_length(d)[away], 1.0)
    assert arc_error.max() < 1e-4                     # measured 1e-5
    assert np.abs(track.kappa(x[plane])).max() < 1e-3  # measured 1e-4 per metre
    np.testing.assert_allclose(track.elevation(x[away]), S.z_runout(d[away]), atol=0.01)  # 1.2 mm
    # on the arc (40 m inside its ends) kappa is its curvature 1/R
    arc = (d > S.D1 + 40.0) & (d < S.D2 - 40.0)
    np.testing.assert_allclose(track.kappa(x[arc]), 1.0 / S.R, rtol=0.05)
    # the map position is on the path, at the horizontal distance
    e, n = track.easting_northing(x)
    np.testing.assert_allclose(S.along(e, n), d, atol=1e-6)
    np.testing.assert_allclose(-(e - S.E0) * math.sin(S.ALPHA) + (n - S.N0) * math.cos(S.ALPHA), 0.0,
                               atol=1e-6)


def _cylinder(slope=0.8, radius=600.0, cross=0.0005):
    """A surface whose along-path profile is a parabola (curvature 1/radius), curved across too."""
    def surface(east, north):
        d = S.along(east, north)
        p = -(np.asarray(east) - S.E0) * math.sin(S.ALPHA) + (np.asarray(north) - S.N0) * math.cos(S.ALPHA)
        return 2000.0 - slope * d + d * d / (2 * radius) + cross * p * p

    def kappa(d):
        return (1.0 / radius) / (1.0 + (-slope + d / radius) ** 2) ** 1.5

    return surface, kappa


def test_dem_cell_edges_put_no_curvature_into_kappa(tmp_path):
    """Bilinear sampling's slope jumps at cell edges: the fit keeps kappa smooth."""
    from scipy.interpolate import CubicSpline

    from avaflow1d.gis import read_dem

    surface, exact = _cylinder()
    S.write_dem(tmp_path / "dem.tif", surface=surface)
    scene, track = dem_track(tmp_path, x_max="800 m")
    x = np.linspace(20.0, 780.0, 4000)
    d = track.horizontal_distance(x)
    error = np.abs(track.kappa(x) - exact(d)) / exact(d)
    assert error.max() < 0.01                            # measured 0.7 %
    # What the fit removes: a spline through the raw bilinear samples (every 0.5 m)
    # has curvature spikes of many times the true curvature at the cell edges.
    dem = read_dem(str(tmp_path / "dem.tif"))
    l = np.linspace(0.0, S.LENGTH, 1601)
    raw = CubicSpline(l, dem.sample(S.E0 + l * math.cos(S.ALPHA), S.N0 + l * math.sin(S.ALPHA)))
    naive = raw(d, 2) / (1 + raw(d, 1) ** 2) ** 1.5
    assert (np.abs(naive - exact(d)) / exact(d)).max() > 5.0   # measured 15


def test_dem_track_from_a_wgs84_path_is_the_same(runout_dem):
    import pyproj

    e1, n1 = S.path_end()
    mid = S.path_end(0.5 * S.LENGTH)
    east, north = [S.E0, mid[0], e1], [S.N0, mid[1], n1]
    lon, lat = pyproj.Transformer.from_crs("EPSG:2056", "EPSG:4326", always_xy=True).transform(east, north)
    scene_a, a = dem_track(runout_dem, path_points={"easting": east, "northing": north})
    scene_b, b = dem_track(runout_dem, path_points={"easting": list(lon), "northing": list(lat)},
                           path_crs="EPSG:4326")
    assert scene_b.topography.crs == "EPSG:2056"   # the track is in the DEM's CRS
    assert abs(track_extent(scene_a.topography)[1] - track_extent(scene_b.topography)[1]) < 0.5  # 1e-4 m
    x = np.linspace(0.0, 860.0, 2001)
    assert np.degrees(np.abs(a.zeta(x) - b.zeta(x))).max() < 0.1       # measured 4e-4 deg
    ea, na = a.easting_northing(x)
    eb, nb = b.easting_northing(x)
    assert np.hypot(ea - eb, na - nb).max() < 0.05                     # measured 0.003 m


@pytest.mark.parametrize("kind", ["geojson-wgs84", "gpkg-lv95", "shapefile-lv95"])
def test_dem_track_from_a_path_file(runout_dem, tmp_path, kind):
    import pyproj

    pytest.importorskip("pyogrio")
    e1, n1 = S.path_end()
    east, north = np.array([S.E0, e1]), np.array([S.N0, n1])
    if kind == "geojson-wgs84":
        lon, lat = pyproj.Transformer.from_crs("EPSG:2056", "EPSG:4326", always_xy=True).transform(east, north)
        path = S.write_path(tmp_path / "path.geojson", lon, lat, crs="EPSG:4326")
    elif kind == "gpkg-lv95":
        path = S.write_path(tmp_path / "path.gpkg", east, north)
    else:
        path = S.write_path(tmp_path / "path.shp", east, north, driver="ESRI Shapefile")
    scene, track = dem_track(runout_dem, dem=str(runout_dem / "dem.tif"), path=str(path))
    _, inline = dem_track(runout_dem)
    x = np.linspace(0.0, 860.0, 1001)
    assert np.degrees(np.abs(track.zeta(x) - inline.zeta(x))).max() < 0.1
    assert abs(track_extent(scene.topography)[1] - track_extent(inline_scene(runout_dem))[1]) < 0.5


def inline_scene(folder):
    return load_scene_dict(S.dem_scene(), base_dir=str(folder)).topography


def test_dem_track_follows_a_bent_path(runout_dem):
    """A path with a vertex: the track is the path unrolled, the map line keeps the vertex."""
    e_mid, n_mid = S.path_end(300.0)
    bend = math.radians(10.0)
    e_end, n_end = e_mid + 400.0 * math.cos(S.ALPHA + bend), n_mid + 400.0 * math.sin(S.ALPHA + bend)
    scene, track = dem_track(runout_dem, x_max="700 m",
                             path_points={"easting": [S.E0, e_mid, e_end], "northing": [S.N0, n_mid, n_end]})
    e, n = track.map_line(0.0, 700.0)
    assert len(e) == 3 and (e[1], n[1]) == pytest.approx((e_mid, n_mid), abs=1e-9)
    length = float(np.hypot(np.diff(e), np.diff(n)).sum())
    assert length == pytest.approx(float(track.horizontal_distance(700.0)), rel=1e-12)
    # on the plane part the slope along the bent leg is tan(zeta0) cos(bend)
    x = np.linspace(420.0, 440.0, 5)
    assert np.degrees(track.zeta(x)) == pytest.approx(
        math.degrees(math.atan(math.tan(S.ZETA0) * math.cos(bend))), abs=0.1)


def test_dem_is_read_around_the_path_only(runout_dem):
    """The loader reads the window the path needs; the profile is that of the whole raster."""
    from avaflow1d.gis import dem_profile, read_dem

    scene, _ = dem_track(runout_dem, x_max="400 m",
                         path_points={"easting": [S.E0, S.path_end(350.0)[0]],
                                      "northing": [S.N0, S.path_end(350.0)[1]]})
    whole = read_dem(str(runout_dem / "dem.tif"))
    east, north = S.E0 + np.array([0.0, 350.0]) * math.cos(S.ALPHA), S.N0 + np.array([0.0, 350.0]) * math.sin(S.ALPHA)
    window = read_dem(str(runout_dem / "dem.tif"), around=(east, north))
    assert window.z.size < 0.5 * whole.z.size
    reference = dem_profile(whole, east, north, 10.0, "topography.path_points")
    np.testing.assert_array_equal(scene.topography.points["x"], reference["x"])
    np.testing.assert_array_equal(scene.topography.points["z"], reference["z"])
