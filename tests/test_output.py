"""The Dataset: variables, CF attributes, provenance, round trip, atomic writing."""

import json
import os

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.output.io import write_netcdf
from avaflow1d.scene import load_scene, load_scene_dict
from scenes import CAP, CONFIGS, scene_doc


@pytest.fixture(scope="module")
def cap_ds():
    return avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0, 2.0])))


def test_variables_and_dimensions(cap_ds):
    ds = cap_ds
    for name in ("h", "m", "u"):
        assert ds[name].dims == ("time", "x")
    for name in ("x_front", "x_tail", "mass", "mass_inflow_left", "mass_inflow_right"):
        assert ds[name].dims == ("time",)
    for name in ("zeta", "kappa", "z_b"):
        assert ds[name].dims == ("x",)
    assert ds["x_bounds"].dims == ("x", "nv") and ds["x"].attrs["bounds"] == "x_bounds"
    np.testing.assert_allclose(ds.x_bounds.values[:, 1] - ds.x_bounds.values[:, 0], 0.32 / 0.9, rtol=1e-12)
    np.testing.assert_allclose(ds.zeta.values, 40.0)
    h, m, u = ds.h.values, ds.m.values, ds.u.values
    wet = h > 1e-9
    np.testing.assert_allclose(u[wet], m[wet] / h[wet])


def test_cf_attributes(cap_ds):
    ds = cap_ds
    assert ds.attrs["Conventions"] == "CF-1.11"
    for key in ("title", "history", "source", "references", "institution"):
        assert ds.attrs[key]
    assert "Tai" in ds.attrs["references"] and "Noelle" in ds.attrs["references"]
    for name, var in ds.variables.items():
        if name == "x_bounds":
            continue
        assert var.attrs.get("long_name"), name
        assert "units" in var.attrs, name
    assert ds.zeta.attrs["standard_name"] == "ground_slope_angle" and ds.zeta.attrs["units"] == "degree"
    assert ds.h.attrs["units"] == "1"  # a dimensionless scene


def test_physical_units_are_udunits_strings():
    doc = {
        "scene": {"units": "physical"},
        "domain": {"x_min": "0 m", "x_max": "200 m", "cells": 50},
        "topography": {"kind": "plane", "inclination": "35 deg"},
        "material": {"basal_friction": "30 deg", "internal_friction": "32 deg"},
        "release": {"kind": "cap", "centre": "40 m", "half_length": "20 m", "height": "2 m"},
        "output": {"times": ["0 s", "2 s"]},
    }
    ds = avaflow1d.run(load_scene_dict(doc))
    units = {n: ds[n].attrs["units"] for n in ("x", "h", "m", "u", "mass", "kappa", "zeta")}
    assert units == {"x": "m", "h": "m", "m": "m2 s-1", "u": "m s-1", "mass": "m2",
                     "kappa": "m-1", "zeta": "degree"}
    from avaflow1d.output.attrs import TIME_UNITS
    from avaflow1d.units import registry

    # Elapsed seconds since the release, not a calendar time (see output/attrs.py).
    assert ds["time"].attrs["units"] == TIME_UNITS == "s"
    ureg = registry()
    for u in units.values():
        ureg.Unit(u)  # every string parses with the package's registry


def test_provenance(cap_ds):
    ds = cap_ds
    doc = json.loads(ds.attrs["scene_json"])
    scene = load_scene_dict(doc)
    assert scene.sha256 == ds.attrs["scene_sha256"]
    assert ds.attrs["scene_json"].isascii()
    assert ds.attrs["solver_name"] == "noc"
    options = json.loads(ds.attrs["solver_options"])
    assert options["reconstruction"] == "central" and options["vacuum"] == "cut-off"
    assert ds.attrs["avaflow1d_version"] == avaflow1d.__version__
    assert "numpy" in ds.attrs["software_versions"] and "xarray" in ds.attrs["software_versions"]
    assert ds.attrs["run_status"] == "success"
    # The kernels are cached by the time this runs: nothing compiled, and the
    # loop's time is the run's own.
    assert ds.attrs["run_compile_time_s"] == 0.0 and ds.attrs["run_wall_time_s"] > 0.0


def test_netcdf_round_trip_is_identical(cap_ds, tmp_path):
    path = write_netcdf(cap_ds, tmp_path / "cap.nc")
    with xr.open_dataset(path, engine="netcdf4") as again:
        again.load()
    xr.testing.assert_identical(cap_ds, again)
    assert again.time.dtype == np.float64  # never decoded into timedeltas


def test_physical_round_trip(tmp_path):
    scene = load_scene(CONFIGS / "parabolic_cap.toml", ["domain.cells=50", "output.times=[0,1]"])
    ds = avaflow1d.run(scene)
    path = write_netcdf(ds, tmp_path / "a.nc")
    with xr.open_dataset(path) as again:
        xr.testing.assert_identical(ds, again.load())


def test_writing_is_atomic(cap_ds, tmp_path, monkeypatch):
    target = tmp_path / "out.nc"
    target.write_bytes(b"old")

    def broken(ds, path):
        with open(path, "wb") as fh:
            fh.write(b"half")
        raise OSError("disk full")

    # The writer write_netcdf hands the temporary path to.
    monkeypatch.setattr("avaflow1d.output.io.to_netcdf4", broken)
    with pytest.raises(OSError, match="disk full"):
        write_netcdf(cap_ds, target)
    assert target.read_bytes() == b"old"
    assert sorted(os.listdir(tmp_path)) == ["out.nc"]


def test_written_file_has_normal_permissions(cap_ds, tmp_path):
    path = write_netcdf(cap_ds, tmp_path / "p.nc")
    assert os.stat(path).st_mode & 0o044  # readable by others, as umask allows
