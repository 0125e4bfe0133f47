"""Every kind of file the project writes passes the CF 1.11 checker; units and GIS metadata."""


import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.comparison import compare
from avaflow1d.output.attrs import LEGACY_TIME_UNITS, TIME_UNITS
from avaflow1d.output.io import write_netcdf
from avaflow1d.output.table import annotate_table
from avaflow1d.scene import load_scene_dict
from scenes import CAP, PHYSICAL, SHOCK, map_profile, scene_doc

pytest.importorskip("compliance_checker")

def check(path):
    """Failed CF 1.11 checks of a file: {"high": [...], "medium": [...], "low": [...]}."""
    from compliance_checker.suite import CheckSuite

    CheckSuite.load_all_available_checkers()
    suite = CheckSuite()
    ds = suite.load_dataset(str(path))
    groups = suite.run_all(ds, ["cf:1.11"], skip_checks=[])
    out = {}
    for name, (results, errors) in groups.items():
        assert not errors, errors
        s = suite.build_structure(name, results, str(path))
        for level in ("high", "medium", "low"):
            out[level] = [f"{r.name}: {m}" for r in s[f"{level}_priorities"] for m in r.msgs]
    return out


def _cap():
    return avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0])))


def _table():
    rows = [("noc", "minmod", 50, 2e-2, 0.01), ("noc", "minmod", 100, 6e-3, 0.03),
            ("noc", "central", 50, 1e-2, 0.01), ("noc", "central", 100, 3e-3, 0.03)]
    solver, recon, cells, error, wall = (np.array(c) for c in zip(*rows))
    table = xr.Dataset({"solver": ("run", solver), "reconstruction": ("run", recon),
                        "cells": ("run", cells), "error": ("run", error), "wall_time": ("run", wall),
                        "problem": ("run", np.array(["cap"] * 4)),
                        "margin_error": ("run", np.full(4, 0.1)), "steps": ("run", cells * 3)})
    return annotate_table(table, title="work-precision test table")


KINDS = {
    "dimensionless run": _cap,
    "physical run": lambda: avaflow1d.run(load_scene_dict(PHYSICAL)),
    "shock run": lambda: avaflow1d.run(load_scene_dict(scene_doc(SHOCK, output__times=[0.0, 1.0]))),
    "map profile run": lambda: avaflow1d.run(load_scene_dict(map_profile())),
    "map profile run without CRS": lambda: avaflow1d.run(load_scene_dict(map_profile(crs=None))),
    "diff": lambda: compare(_cap(), avaflow1d.run(load_scene_dict(
        scene_doc(CAP, output__times=[0.0, 1.0], solver__reconstruction="minmod", domain__cells=60)))),
    "exact diff": lambda: compare(_cap(), exact=True),
    "benchmark table": _table,
    "bench command table": lambda: __import__("avaflow1d.bench", fromlist=["x"]).work_precision(
        ("shock",), ["noc"], quick=True),
    "sweep": lambda: avaflow1d.sweep(load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.5], domain__cells=40)),
                                     ["material.basal_friction=26deg,28deg", "solver.reconstruction=minmod,mc"],
                                     workers=0, progress=False),
}


#: The one finding the checker makes on every file with a time axis.  The time
#: coordinate is elapsed time since the release in plain seconds (output/attrs.py):
#: CF 4.4 makes a variable a (calendar) time coordinate only with units "<unit>
#: since <date>", and a simulation has no date.  The IOOS checker (6.1) asks any
#: coordinate *named* "time" for standard_name "time", which in turn it allows only
#: with "since" units; and xarray decodes every "since" into datetimes.  No honest
#: unit string satisfies all three, so this test pins the checker's finding to this
#: one name rule: anything else it reports fails.
TIME_NAME_RULE = ("§5.1 Independent Latitude, Longitude, Vertical, and Time Axes: Coordinate variable "
                  "'time' should have standard_name='time', found: 'None'")


@pytest.mark.parametrize("kind", list(KINDS), ids=str)
def test_checker_clean(kind, tmp_path):
    ds = KINDS[kind]()
    path = write_netcdf(ds, tmp_path / "out.nc")
    failed = check(path)
    if "time" in ds.dims:
        assert failed["high"] and set(failed["high"]) == {TIME_NAME_RULE}
        failed["high"] = []
    assert failed == {"high": [], "medium": [], "low": []}


def test_benchmark_table_attributes():
    table = _table()
    assert table.error.attrs["units"] == "1" and "E (84)" in table.error.attrs["long_name"]
    assert table.wall_time.attrs["units"] == "s"
    assert "units" not in table.solver.attrs and table.attrs["Conventions"] == "CF-1.11"


def test_time_coordinate_is_elapsed_seconds(tmp_path):
    from cf_units import Unit  # what CF tools (UDUNITS) make of it

    ds = avaflow1d.run(load_scene_dict(scene_doc(PHYSICAL, output__times=["0 s", "3 s", "6 s"])))
    assert ds.time.attrs == {"long_name": "time since release", "units": "s"} and TIME_UNITS == "s"
    unit = Unit(TIME_UNITS)
    assert unit.is_convertible(Unit("minute")) and not unit.is_time_reference()
    path = write_netcdf(ds, tmp_path / "t.nc")
    with xr.open_dataset(path) as again:   # default arguments
        assert again.time.dtype == np.float64
        np.testing.assert_array_equal(again.time.values, [0.0, 3.0, 6.0])
        np.testing.assert_array_equal(again.h.sel(time=6.0).values, ds.h.isel(time=2).values)
    dimensionless = _cap()
    assert dimensionless.time.attrs["units"] == "1" and "sqrt(L/g)" in dimensionless.time.attrs["comment"]


@pytest.mark.parametrize("kind", [k for k in KINDS if "table" not in k], ids=str)
def test_every_kind_opens_with_float_time(kind, tmp_path):
    ds = KINDS[kind]()
    path = write_netcdf(ds, tmp_path / "k.nc")
    with xr.open_dataset(path) as again:   # default arguments
        assert again.time.dtype == np.float64 and "since" not in again.time.attrs["units"].lower()
        last = float(ds.time[-1])
        timed = [v for v in ds.data_vars if "time" in ds[v].dims]
        xr.testing.assert_equal(again[timed].sel(time=last).load(), ds[timed].sel(time=last))


def test_files_with_the_old_time_units_still_open(tmp_path):
    import netCDF4

    from avaflow1d.commands.common import read_dataset

    ds = _cap()
    path = write_netcdf(ds, tmp_path / "old.nc")
    with netCDF4.Dataset(path, "a") as nc:   # as files before the change were written
        nc["time"].units = LEGACY_TIME_UNITS
        nc["time"].standard_name = "time"
        nc["time"].calendar = "proleptic_gregorian"
    for opened in (xr.open_dataset(path), read_dataset(path)):
        with opened as old:
            assert old.time.dtype == np.float64
            np.testing.assert_array_equal(old.time.values, [0.0, 1.0])
            np.testing.assert_array_equal(old.h.sel(time=1.0).values, ds.h.sel(time=1.0).values)
    diff = compare(path, ds)       # the readers compare it with a new run
    assert float(np.abs(diff.h_diff).max()) == 0.0


@pytest.mark.parametrize("kind", ["dimensionless run", "physical run", "map profile run", "diff",
                                  "benchmark table"], ids=str)
def test_pint_quantify_and_back(kind, tmp_path):
    pytest.importorskip("pint_xarray")
    from avaflow1d.units import registry

    ureg = registry()
    path = write_netcdf(KINDS[kind](), tmp_path / "q.nc")
    with xr.open_dataset(path) as ds:
        ds.load()
    skip = {}
    quantified = ds.pint.quantify(unit_registry=ureg, **skip)
    for name, var in ds.variables.items():
        if "units" in var.attrs and name not in skip and name not in ds.dims:
            assert str(quantified[name].data.units) == str(ureg.Unit(var.attrs["units"])), name
    back = quantified.pint.dequantify(format="cf")
    for name, var in ds.variables.items():
        assert back[name].dtype == var.dtype, name
        np.testing.assert_array_equal(back[name].values, var.values)
        if "units" in var.attrs and name not in skip:
            assert ureg.Unit(back[name].attrs["units"]) == ureg.Unit(var.attrs["units"]), name
    if kind == "physical run":
        assert str(quantified.m.data.units) == str(ureg.Unit("m2 s-1"))


def test_map_coordinates_and_grid_mapping(tmp_path):
    import netCDF4

    ds = avaflow1d.run(load_scene_dict(map_profile()))
    from avaflow1d.scene import load_scene_dict as again_scene
    from avaflow1d.topography import build_track

    track = build_track(again_scene(map_profile()).topography)
    east, north = track.easting_northing(ds.x.values)
    np.testing.assert_allclose(ds.easting.values, east)
    np.testing.assert_allclose(ds.northing.values, north)
    # The projection standard names are the track line's (one variable each).
    assert ds.track_node_easting.attrs["standard_name"] == "projection_x_coordinate"
    assert ds.track_node_northing.attrs["standard_name"] == "projection_y_coordinate"
    assert "standard_name" not in ds.easting.attrs and "standard_name" not in ds.northing.attrs
    assert ds.easting.attrs["units"] == "m" and ds.easting.dims == ("x",)
    assert ds.h.attrs["grid_mapping"] == "crs" and ds.crs.attrs["grid_mapping_name"] == "oblique_mercator"
    assert "CH1903+ / LV95" in ds.crs.attrs["crs_wkt"]
    path = write_netcdf(ds, tmp_path / "map.nc")
    with netCDF4.Dataset(path) as nc:
        assert set(nc["h"].coordinates.split()) >= {"easting", "northing"}
        assert nc["h"].grid_mapping == "crs"
    with xr.open_dataset(path) as back:
        xr.testing.assert_identical(back.load(), ds)


@pytest.mark.parametrize("crs", ["EPSG:2056", None], ids=["crs", "no-crs"])
def test_track_geometry_round_trips_through_cf_xarray(crs, tmp_path):
    """The map-profile file's CF geometry container decodes to the track's line."""
    pytest.importorskip("shapely")
    from cf_xarray.geometry import cf_to_shapely

    from avaflow1d.topography import build_track

    scene = load_scene_dict(map_profile(crs=crs))
    ds = avaflow1d.run(scene)
    east, north = build_track(scene.topography).map_line(scene.domain.x_min, scene.domain.x_max)
    path = write_netcdf(ds, tmp_path / "geometry.nc")
    with xr.open_dataset(path) as back:
        lines = cf_to_shapely(back.load(), container="track_geometry")
    assert lines.shape == (1,) and lines[0].item().geom_type == "LineString"
    np.testing.assert_array_equal(np.asarray(lines[0].item().coords), np.column_stack([east, north]))
    # the domain's ends on the line, and its horizontal length (to the rounding of
    # coordinates of size 2.6e6 over a 238 m line)
    np.testing.assert_allclose(lines[0].item().length, (scene.domain.x_max - scene.domain.x_min)
                               * np.cos(np.arctan(0.7)), rtol=1e-10)
    assert lines.attrs.get("grid_mapping") == ("crs" if crs else None)
    assert ds.track_geometry.attrs["geometry_type"] == "line"
    assert ds.track_node_count.values.tolist() == [len(east)]


def test_map_profile_without_crs():
    ds = avaflow1d.run(load_scene_dict(map_profile(crs=None)))
    assert "easting" in ds.coords and "crs" not in ds.variables
    assert "grid_mapping" not in ds.h.attrs and "grid_mapping" not in ds.track_geometry.attrs


def test_plane_runs_have_no_map_coordinates():
    ds = _cap()
    assert "easting" not in ds.coords and "crs" not in ds.variables


def test_dem_run_is_checker_clean_and_carries_its_line(tmp_path):
    """A DEM track's file: CF clean (but for the time name rule) and its line decodes."""
    pytest.importorskip("rasterio")
    pytest.importorskip("shapely")
    from cf_xarray.geometry import cf_to_shapely

    import dem_surfaces as S
    from avaflow1d.topography import build_track

    S.write_dem(tmp_path / "dem.tif", margin=150.0)
    mid = S.path_end(300.0)
    end = (mid[0] + 500.0 * np.cos(S.ALPHA - 0.2), mid[1] + 500.0 * np.sin(S.ALPHA - 0.2))
    doc = S.dem_scene(x_max="860 m", cells=86, path_points={"easting": [S.E0, mid[0], end[0]],
                                                           "northing": [S.N0, mid[1], end[1]]})
    scene = load_scene_dict(doc, base_dir=str(tmp_path))
    path = write_netcdf(avaflow1d.run(scene), tmp_path / "dem.nc")
    failed = check(path)
    assert set(failed["high"]) == {TIME_NAME_RULE} and failed["medium"] == failed["low"] == []
    with xr.open_dataset(path) as ds:
        line = cf_to_shapely(ds.load(), container="track_geometry")[0].item()
        assert ds.crs.attrs["crs_input"] == "EPSG:2056"
    e, n = build_track(scene.topography).map_line(0.0, 860.0)
    assert len(e) == 3   # the path's bend is a node
    np.testing.assert_array_equal(np.asarray(line.coords), np.column_stack([e, n]))
