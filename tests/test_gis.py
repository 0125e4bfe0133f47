"""GIS in and out: DEM scenes refused with the key named, their provenance, the
per-step peak variables, and ``avaflow1d export`` layers read back with pyogrio."""

import json
import math
import sys

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.cli import main
from avaflow1d.driver import integrate
from avaflow1d.output.io import write_netcdf
from avaflow1d.output.peaks import Peaks, arrival_threshold
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import Problem, get_solver, solvers
from scenes import CAP, PHYSICAL, map_profile, scene_doc, to_toml

pytest.importorskip("rasterio")
pytest.importorskip("pyogrio")
pytest.importorskip("pyproj")

import dem_surfaces as S  # noqa: E402


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A scene folder with the plane-arc-flat DEM and a path file."""
    path = tmp_path_factory.mktemp("gis")
    S.write_dem(path / "dem.tif")
    e1, n1 = S.path_end()
    S.write_path(path / "path.gpkg", [S.E0, e1], [S.N0, n1])
    return path


def write_scene(folder, doc, name="scene.toml"):
    path = folder / name
    path.write_text(to_toml(doc), encoding="utf-8")
    return str(path)


def run_cli(argv, capsys):
    status = main(argv)
    return status, capsys.readouterr().err


# -- refusals -----------------------------------------------------------------------

def test_path_off_the_dem_is_refused(folder, capsys, tmp_path):
    far = S.path_end(S.LENGTH + 100.0)
    scene = write_scene(tmp_path, S.dem_scene(
        dem=str(folder / "dem.tif"), path_points={"easting": [S.E0, far[0]], "northing": [S.N0, far[1]]}))
    status, err = run_cli(["run", scene, "-q", "-o", str(tmp_path / "out.nc")], capsys)
    assert status == 2 and "topography.path_points" in err and "leaves the DEM" in err
    assert not (tmp_path / "out.nc").exists()


def test_path_file_off_the_dem_is_refused(folder, capsys, tmp_path):
    far = S.path_end(S.LENGTH + 100.0)
    S.write_path(tmp_path / "far.geojson", [S.E0, far[0]], [S.N0, far[1]])
    scene = write_scene(tmp_path, S.dem_scene(dem=str(folder / "dem.tif"), path="far.geojson"))
    status, err = run_cli(["run", scene, "-q", "-o", str(tmp_path / "out.nc")], capsys)
    assert status == 2 and "topography.path:" in err and "leaves the DEM" in err


def test_dem_without_crs_is_refused(capsys, tmp_path):
    S.write_dem(tmp_path / "nocrs.tif", crs=None)
    scene = write_scene(tmp_path, S.dem_scene(dem="nocrs.tif"))
    status, err = run_cli(["run", scene, "-q", "-o", str(tmp_path / "out.nc")], capsys)
    assert status == 2 and "topography.dem" in err and "no coordinate reference system" in err


def test_geographic_dem_is_refused(capsys, tmp_path):
    S.write_dem(tmp_path / "wgs84.tif", crs="EPSG:4326", cell=0.001, bounds=(7.0, 46.0, 7.1, 46.1),
                surface=lambda e, n: 1000.0 - 1000.0 * (np.asarray(e) - 7.0))
    scene = write_scene(tmp_path, S.dem_scene(dem="wgs84.tif", path_points={"easting": [7.01, 7.09],
                                                                            "northing": [46.05, 46.05]}))
    status, err = run_cli(["run", scene, "-q", "-o", str(tmp_path / "out.nc")], capsys)
    assert status == 2 and "topography.dem" in err and "geographic coordinates" in err


def test_dem_with_feet_is_refused(capsys, tmp_path):
    # NAD83 / Vermont (ftUS)
    S.write_dem(tmp_path / "feet.tif", crs="EPSG:5646", bounds=(1_600_000, 500_000, 1_601_000, 501_000))
    scene = write_scene(tmp_path, S.dem_scene(dem="feet.tif", path_points={
        "easting": [1_600_100.0, 1_600_900.0], "northing": [500_500.0, 500_500.0]}))
    status, err = run_cli(["run", scene, "-q"], capsys)
    assert status == 2 and "topography.dem" in err and "not metres" in err


def test_path_crossing_no_data_is_refused(capsys, tmp_path):
    e, n = S.path_end(300.0)
    S.write_dem(tmp_path / "holes.tif", nodata_box=(e - 10, n - 10, e + 10, n + 10))
    scene = write_scene(tmp_path, S.dem_scene(dem="holes.tif"))
    status, err = run_cli(["run", scene, "-q"], capsys)
    assert status == 2 and "topography.path_points" in err and "no-data" in err


@pytest.mark.parametrize("change, key, words", [
    (dict(path="path.gpkg"), "topography.path", "either path or path_points"),
    (dict(path_points=None), "topography.path", "is missing"),
    (dict(path_crs="EPSG:99999999"), "topography.path_crs", "not a coordinate reference system"),
    (dict(crs="EPSG:21781"), "topography.crs", "is not the DEM's CRS"),
    (dict(dem="missing.tif"), "topography.dem", "cannot read"),
    (dict(spacing="0 m"), "topography.spacing", "too small"),
    (dict(path_points={"easting": [1.0, 2.0], "northing": [1.0, 2.0], "units": "m"}),
     "topography.path_points.units", "units of their CRS"),
])
def test_bad_dem_keys_are_named(folder, change, key, words):
    doc = S.dem_scene(dem="dem.tif")
    for k, v in change.items():
        if v is None:
            doc["topography"].pop(k)
        else:
            doc["topography"][k] = v
    with pytest.raises(avaflow1d.SceneError) as err:
        load_scene_dict(doc, base_dir=str(folder))
    assert err.value.key == key and words in str(err.value)


def test_path_file_without_crs_needs_path_crs(folder, tmp_path):
    e1, n1 = S.path_end()
    with pytest.warns(UserWarning, match="crs"):   # pyogrio: what the test means to make
        S.write_path(tmp_path / "bare.shp", [S.E0, e1], [S.N0, n1], crs=None, driver="ESRI Shapefile")
    doc = S.dem_scene(dem=str(folder / "dem.tif"), path="bare.shp")
    with pytest.raises(avaflow1d.SceneError) as err:
        load_scene_dict(doc, base_dir=str(tmp_path))
    assert err.value.key == "topography.path" and "has no CRS" in str(err.value)
    doc["topography"]["path_crs"] = "EPSG:2056"
    assert load_scene_dict(doc, base_dir=str(tmp_path)).topography.crs == "EPSG:2056"


def test_dimensionless_dem_scene_is_refused(folder):
    doc = scene_doc(CAP)
    doc["topography"] = {"kind": "dem", "dem": "dem.tif"}
    with pytest.raises(avaflow1d.SceneError) as err:
        load_scene_dict(doc, base_dir=str(folder))
    assert err.value.key == "topography.kind" and 'units = "physical"' in str(err.value)


def test_without_the_gis_extra_dem_says_what_to_install(folder, monkeypatch):
    monkeypatch.setitem(sys.modules, "rasterio", None)   # import rasterio now fails
    with pytest.raises(avaflow1d.SceneError) as err:
        load_scene_dict(S.dem_scene(dem="dem.tif"), base_dir=str(folder))
    assert err.value.key == "topography.kind"
    assert 'pip install "avaflow1d[gis]"' in str(err.value) and "rasterio" in str(err.value)


# -- provenance -------------------------------------------------------------------------

def test_sha256_in_provenance_and_rerun_refuses_changed_files(capsys, tmp_path):
    import hashlib

    S.write_dem(tmp_path / "dem.tif")
    e1, n1 = S.path_end()
    S.write_path(tmp_path / "path.gpkg", [S.E0, e1], [S.N0, n1])
    scene = write_scene(tmp_path, S.dem_scene(dem="dem.tif", path="path.gpkg", cells=86))
    out = tmp_path / "run.nc"
    assert main(["run", scene, "-q", "-o", str(out)]) == 0
    with xr.open_dataset(out) as ds:
        topo = json.loads(ds.attrs["scene_json"])["topography"]
    for key, name in (("dem", "dem.tif"), ("path", "path.gpkg")):
        assert topo[f"{key}_sha256"] == hashlib.sha256((tmp_path / name).read_bytes()).hexdigest()
        assert topo[key] == str(tmp_path / name)    # absolute: a rerun finds it from anywhere
    assert main(["rerun", str(out), "-q"]) == 0
    # a changed path file
    S.write_path(tmp_path / "path.gpkg", [S.E0 + 1.0, e1], [S.N0, n1])
    status, err = run_cli(["rerun", str(out), "-q"], capsys)
    assert status == 2 and "topography.path" in err and "has changed" in err
    S.write_path(tmp_path / "path.gpkg", [S.E0, e1], [S.N0, n1])
    # a changed DEM (one centimetre everywhere)
    S.write_dem(tmp_path / "dem.tif", surface=lambda e, n: S.runout_surface(e, n) + 0.01)
    status, err = run_cli(["rerun", str(out), "-q"], capsys)
    assert status == 2 and "topography.dem" in err and "has changed" in err and "dem_sha256" in err


# -- per-step accumulators ----------------------------------------------------------------

def _backend(name, doc):
    scene = load_scene_dict(doc)
    cls = get_solver(name)
    options = {k: v for k, v in scene.solver.options.items() if k in cls.option_names()}
    return scene, cls(Problem.from_scene(scene), **options)


@pytest.mark.parametrize("name", list(solvers), ids=str)
def test_peaks_are_the_observed_states_of_every_step(name):
    """h_max, u_max and t_arrival equal those of the backend's observation after every step."""
    doc = scene_doc(CAP, output__times=[0.0, 2.0], domain__cells=60)
    scene, backend = _backend(name, doc)
    peaks = Peaks(backend)
    seen = []

    def both(state, t):
        peaks(state, t)
        obs = backend.observe(state)
        seen.append((t, obs.h.copy(), obs.m.copy()))

    record = integrate(backend, scene.output.times, on_step=both)
    assert record.status == "success" and peaks.updates == len(seen) > 10
    times = np.array([t for t, _, _ in seen])
    h = np.stack([h for _, h, _ in seen])
    m = np.stack([m for _, _, m in seen])
    wet = h > peaks.h_dry
    speed = np.where(wet, np.abs(m) / np.where(wet, h, 1.0), 0.0)
    np.testing.assert_array_equal(peaks.h_max, h.max(axis=0))
    np.testing.assert_array_equal(peaks.u_max, speed.max(axis=0))
    reached = h > arrival_threshold(backend)
    first = np.where(reached.any(axis=0), times[np.argmax(reached, axis=0)], np.nan)
    np.testing.assert_array_equal(peaks.t_arrival, first)


def test_peaks_are_per_step_not_per_output():
    ds = avaflow1d.run(load_scene_dict(scene_doc(PHYSICAL, output__times=["0 s", "8 s"])))
    at_outputs = ds.h.max("time")
    assert (ds.h_max >= at_outputs).all()
    # Between the two outputs the thick front passed cells that are thinner at both.
    assert float((ds.h_max - at_outputs).max()) > 0.4          # measured 0.52 m
    assert ds.h_max.attrs["units"] == "m" and ds.u_max.attrs["units"] == "m s-1"
    assert ds.t_arrival.attrs["units"] == "s"
    released = ds.h.isel(time=0).values > 2e-3
    np.testing.assert_array_equal(ds.t_arrival.values[released], 0.0)
    reached = np.isfinite(ds.t_arrival.values)
    assert reached.sum() > released.sum() and np.all(ds.t_arrival.values[reached] <= 8.0)
    assert np.all(ds.h_max.values[~reached] <= 2e-3 * 1.000001)


# -- export -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def dem_run(folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run.nc"
    scene = write_scene(folder, S.dem_scene(dem="dem.tif", path="path.gpkg",
                                            times=["0 s", "20 s", "40 s", "60 s"]), "run.toml")
    assert main(["run", scene, "-q", "-o", str(out)]) == 0
    with xr.open_dataset(out) as ds:
        ds.load()
    return out, ds, load_scene_dict(json.loads(ds.attrs["scene_json"]))


def _read(path, layer=None):
    import pyogrio

    from avaflow1d.wkb import wkb_lines

    meta, _, geometry, fields = pyogrio.raw.read(str(path), layer=layer)
    values = dict(zip(meta["fields"], fields))
    return meta, [bytes(g) for g in geometry], values, wkb_lines


def test_export_geopackage(dem_run, tmp_path, capsys):
    import pyogrio
    import pyproj

    from avaflow1d.topography import build_track

    out, ds, scene = dem_run
    gpkg = tmp_path / "run.gpkg"
    assert main(["export", str(out), "-o", str(gpkg)]) == 0
    assert capsys.readouterr().out.split() == [str(gpkg)]
    assert [str(r[0]) for r in pyogrio.list_layers(gpkg)] == ["track", "cells", "runout"]
    for layer in ("track", "cells", "runout"):
        crs = pyogrio.read_info(gpkg, layer=layer)["crs"]
        assert pyproj.CRS.from_user_input(crs) == pyproj.CRS.from_user_input(scene.topography.crs)
    meta, geometry, cells, _ = _read(gpkg, "cells")
    assert len(geometry) == ds.sizes["x"] == scene.domain.cells
    assert set(cells) >= {"x", "h_max", "u_max", "h_final", "t_arrival", "x_runout"}
    np.testing.assert_array_equal(cells["x_runout"], float(ds.x_front.max()))
    np.testing.assert_array_equal(cells["x"], ds.x.values)
    np.testing.assert_array_equal(cells["h_max"], ds.h_max.values)
    assert np.all(cells["h_max"] >= ds.h.max("time").values)      # the max over every step
    np.testing.assert_array_equal(cells["u_max"], ds.u_max.values)
    np.testing.assert_array_equal(cells["h_final"], ds.h.isel(time=-1).values)
    np.testing.assert_array_equal(np.isnan(cells["t_arrival"]), np.isnan(ds.t_arrival.values))
    np.testing.assert_array_equal(cells["t_arrival"][np.isfinite(cells["t_arrival"])],
                                  ds.t_arrival.values[np.isfinite(ds.t_arrival.values)])
    points = np.array([np.frombuffer(g, "<f8", 2, offset=5) for g in geometry])
    np.testing.assert_array_equal(points, np.column_stack([ds.easting, ds.northing]))
    # the line: the track's horizontal length
    _, lines, track, wkb_lines = _read(gpkg, "track")
    (e, n), = wkb_lines(lines[0])
    track_geom = build_track(scene.topography)
    horizontal = track_geom.horizontal_distance(scene.domain.x_max) - track_geom.horizontal_distance(
        scene.domain.x_min)
    assert float(np.hypot(np.diff(e), np.diff(n)).sum()) == pytest.approx(float(horizontal), rel=1e-12)
    assert track["length"][0] == pytest.approx(float(horizontal), rel=1e-12)
    assert track["x_runout"][0] == pytest.approx(float(ds.x_front.max()), abs=0)
    # the run-out point lies on the track at the furthest front
    _, runout, _, _ = _read(gpkg, "runout")
    re, rn = np.frombuffer(runout[0], "<f8", 2, offset=5)
    assert S.along(re, rn) == pytest.approx(float(track_geom.horizontal_distance(track["x_runout"][0])),
                                            abs=1e-3)


def test_export_geojson(dem_run, tmp_path, capsys):
    import pyogrio
    import pyproj

    out, ds, scene = dem_run
    target = tmp_path / "run.geojson"
    assert main(["export", str(out), "-o", str(target)]) == 0
    written = capsys.readouterr().out.split()
    assert sorted(written) == sorted(str(tmp_path / f) for f in
                                     ("run.geojson", "run.track.geojson", "run.runout.geojson"))
    info = pyogrio.read_info(target)
    assert info["features"] == ds.sizes["x"]
    assert pyproj.CRS.from_user_input(info["crs"]) == pyproj.CRS.from_user_input("EPSG:2056")
    _, _, cells, _ = _read(target)
    np.testing.assert_array_equal(cells["h_max"], ds.h_max.values)


def test_export_refuses_runs_without_map_coordinates(tmp_path, capsys):
    plane = write_netcdf(avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0]))),
                         tmp_path / "plane.nc")
    status, err = run_cli(["export", str(plane), "-o", str(tmp_path / "x.gpkg")], capsys)
    assert status == 2 and "has no map coordinates" in err and 'kind = "plane"' in err
    assert not (tmp_path / "x.gpkg").exists()
    nocrs = write_netcdf(avaflow1d.run(load_scene_dict(map_profile(crs=None))), tmp_path / "nocrs.nc")
    status, err = run_cli(["export", str(nocrs), "-o", str(tmp_path / "x.gpkg")], capsys)
    assert status == 2 and "no CRS" in err
    status, err = run_cli(["export", str(nocrs), "-o", str(tmp_path / "x.shp")], capsys)
    assert status == 2 and ".gpkg" in err


def test_export_of_a_map_profile_and_an_older_file(tmp_path, capsys):
    import netCDF4

    ds = avaflow1d.run(load_scene_dict(map_profile()))
    path = write_netcdf(ds, tmp_path / "map.nc")
    assert main(["export", str(path), "-o", str(tmp_path / "map.gpkg"), "-q"]) == 0
    _, lines, track, wkb_lines = _read(tmp_path / "map.gpkg", "track")
    (e, n), = wkb_lines(lines[0])
    assert float(np.hypot(np.diff(e), np.diff(n)).sum()) == pytest.approx(290.0 * math.cos(math.atan(0.7)))
    with netCDF4.Dataset(path, "a") as nc:   # a file from before the per-step variables
        nc.renameVariable("h_max", "h_max_old")
    status, err = run_cli(["export", str(path), "-o", str(tmp_path / "old.gpkg")], capsys)
    assert status == 2 and "has no h_max" in err and "rerun" in err


def test_dem_run_netcdf_carries_the_track_line(dem_run):
    pytest.importorskip("shapely")
    from cf_xarray.geometry import cf_to_shapely

    from avaflow1d.topography import build_track

    out, ds, scene = dem_run
    line = cf_to_shapely(ds, container="track_geometry")[0].item()
    e, n = build_track(scene.topography).map_line(scene.domain.x_min, scene.domain.x_max)
    np.testing.assert_array_equal(np.asarray(line.coords), np.column_stack([e, n]))
