"""Every kind of file the project writes passes the CF 1.11 checker; units and GIS metadata."""


import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.comparison import compare
from avaflow1d.output.attrs import TIME_UNITS
from avaflow1d.output.io import write_netcdf
from avaflow1d.output.table import annotate_table
from avaflow1d.scene import load_scene_dict
from conftest import CAP, PHYSICAL, SHOCK, map_profile, scene_doc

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


@pytest.mark.parametrize("kind", list(KINDS), ids=str)
def test_checker_clean(kind, tmp_path):
    path = write_netcdf(KINDS[kind](), tmp_path / "out.nc")
    failed = check(path)
    assert failed == {"high": [], "medium": [], "low": []}


def test_benchmark_table_attributes():
    table = _table()
    assert table.error.attrs["units"] == "1" and "E (84)" in table.error.attrs["long_name"]
    assert table.wall_time.attrs["units"] == "s"
    assert "units" not in table.solver.attrs and table.attrs["Conventions"] == "CF-1.11"


def test_time_coordinate_is_cf_and_stays_float(tmp_path):
    ds = _cap()
    assert ds.time.attrs["units"] == TIME_UNITS and ds.time.attrs["standard_name"] == "time"
    assert "sqrt(L/g)" in ds.time.attrs["comment"]  # a dimensionless run says what its time is
    path = write_netcdf(ds, tmp_path / "t.nc")
    with xr.open_dataset(path) as again:
        assert again.time.dtype == np.float64
        np.testing.assert_array_equal(again.time.values, [0.0, 1.0])
    from cf_units import Unit  # what CF tools (UDUNITS) make of it

    assert Unit(TIME_UNITS).is_time_reference()


@pytest.mark.parametrize("kind", ["dimensionless run", "physical run", "map profile run", "diff",
                                  "benchmark table"], ids=str)
def test_pint_quantify_and_back(kind, tmp_path):
    pytest.importorskip("pint_xarray")
    from avaflow1d.units import registry

    ureg = registry()
    path = write_netcdf(KINDS[kind](), tmp_path / "q.nc")
    with xr.open_dataset(path) as ds:
        ds.load()
    # The time coordinate's units hold a CF reference time, which pint does not parse.
    skip = {"time": None} if "time" in ds.variables else {}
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
    assert ds.easting.attrs["standard_name"] == "projection_x_coordinate"
    assert ds.northing.attrs["standard_name"] == "projection_y_coordinate"
    assert ds.easting.attrs["units"] == "m" and ds.easting.dims == ("x",)
    assert ds.h.attrs["grid_mapping"] == "crs" and ds.crs.attrs["grid_mapping_name"] == "oblique_mercator"
    assert "CH1903+ / LV95" in ds.crs.attrs["crs_wkt"]
    path = write_netcdf(ds, tmp_path / "map.nc")
    with netCDF4.Dataset(path) as nc:
        assert set(nc["h"].coordinates.split()) >= {"easting", "northing"}
        assert nc["h"].grid_mapping == "crs"
    with xr.open_dataset(path) as back:
        xr.testing.assert_identical(back.load(), ds)


def test_map_profile_without_crs():
    ds = avaflow1d.run(load_scene_dict(map_profile(crs=None)))
    assert "easting" in ds.coords and "crs" not in ds.variables
    assert "grid_mapping" not in ds.h.attrs


def test_plane_runs_have_no_map_coordinates():
    ds = _cap()
    assert "easting" not in ds.coords and "crs" not in ds.variables
