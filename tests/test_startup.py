"""Start-up work of a run: what is imported, and that the shortcuts change nothing.

No wall-clock asserts here (benchmarks/speed.py measures times); these tests
check which modules a process loads and that the faster paths give the same
files and answers as the ones they replace.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.output.io import to_netcdf4, write_netcdf
from avaflow1d.scene import load_scene_dict
from conftest import CAP, CONFIGS, PHYSICAL, SHOCK, map_profile, scene_doc

#: Modules a plain `avaflow1d run` must not load.  (scipy itself is imported by
#: pint, so only its heavy subpackages are listed; numba belongs to the solvers.)
HEAVY = ("scipy.optimize", "scipy.interpolate", "dask.array", "distributed", "matplotlib",
         "cf_xarray", "pint_xarray")


def _loaded(code, heavy=HEAVY):
    """Which of `heavy` a fresh interpreter has loaded after running `code`."""
    probe = code + f"\nimport sys, json\nprint(json.dumps([m for m in {list(heavy)!r} if m in sys.modules]))\n"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_run_command_loads_nothing_heavy(tmp_path):
    out = tmp_path / "cap.nc"
    code = ("from avaflow1d.cli import main\n"
            f"assert main(['run', {str(CONFIGS / 'parabolic_cap.toml')!r}, '-q', '-o', {str(out)!r}]) == 0")
    assert _loaded(code) == []
    assert out.exists()


def test_reading_and_comparing_load_nothing_heavy(tmp_path):
    path = write_netcdf(avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0]))),
                        tmp_path / "a.nc")
    code = ("from avaflow1d.commands.common import read_dataset\n"
            "from avaflow1d.comparison import compare\n"
            f"ds = read_dataset({path!r})\n"
            "compare(ds, ds)\n")
    assert _loaded(code) == []


def test_help_loads_no_numerics():
    assert _loaded("from avaflow1d.cli import main\nimport contextlib, io\n"
                   "with contextlib.redirect_stdout(io.StringIO()):\n"
                   "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n",
                   ("numpy", "xarray", "pint", "netCDF4")) == []


# -- the netCDF writer ----------------------------------------------------------------

def _cap(**changes):
    return avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0], **changes)))


DATASETS = {
    "dimensionless run": _cap,
    "physical run": lambda: avaflow1d.run(load_scene_dict(PHYSICAL)),
    "shock run": lambda: avaflow1d.run(load_scene_dict(scene_doc(SHOCK, output__times=[0.0, 1.0]))),
    "map profile with crs": lambda: avaflow1d.run(load_scene_dict(map_profile())),
    "diff": lambda: avaflow1d.compare(_cap(), _cap(domain__cells=60, solver__reconstruction="minmod")),
    "sweep": lambda: avaflow1d.sweep(load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.5], domain__cells=40)),
                                     ["material.basal_friction=26deg,28deg"], workers=0, progress=False),
    "plain": lambda: xr.Dataset({"a": ("n", np.arange(3.0)), "s": ("n", np.array(["x", "yy", "z"]))},
                                attrs={"title": "plain"}),
}


def _same_file(a, b):
    """Assert two netCDF files hold the same dimensions, variables, values and attributes."""
    import netCDF4

    with netCDF4.Dataset(a) as fa, netCDF4.Dataset(b) as fb:
        assert fa.data_model == fb.data_model
        dims = {k: (len(d), d.isunlimited()) for k, d in fa.dimensions.items()}
        assert dims == {k: (len(d), d.isunlimited()) for k, d in fb.dimensions.items()}
        assert fa.ncattrs() == fb.ncattrs()
        for k in fa.ncattrs():
            assert np.array_equal(np.asarray(fa.getncattr(k)), np.asarray(fb.getncattr(k))), k
        assert list(fa.variables) == list(fb.variables)
        for k, va in fa.variables.items():
            vb = fb[k]
            assert (va.dimensions, va.dtype, va.ncattrs()) == (vb.dimensions, vb.dtype, vb.ncattrs()), k
            for att in va.ncattrs():
                x, y = np.asarray(va.getncattr(att)), np.asarray(vb.getncattr(att))
                assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (k, att)
            assert (va.chunking(), va.filters(), va.endian()) == (vb.chunking(), vb.filters(), vb.endian()), k
            x, y = va[...], vb[...]
            equal_nan = np.asarray(x).dtype.kind == "f"
            assert np.array_equal(np.ma.getdata(x), np.ma.getdata(y), equal_nan=equal_nan), k
            assert np.array_equal(np.ma.getmaskarray(x), np.ma.getmaskarray(y)), k
    with xr.open_dataset(a) as xa, xr.open_dataset(b) as xb:
        xr.testing.assert_identical(xa, xb)
        for k in xa.variables:
            ea = {q: v for q, v in xa[k].encoding.items() if q != "source"}
            eb = {q: v for q, v in xb[k].encoding.items() if q != "source"}
            assert repr(ea) == repr(eb), k


@pytest.mark.parametrize("kind", list(DATASETS), ids=str)
def test_writer_matches_to_netcdf(kind, tmp_path):
    ds = DATASETS[kind]()
    ds.to_netcdf(tmp_path / "xarray.nc", engine="netcdf4", format="NETCDF4")
    write_netcdf(ds, tmp_path / "ours.nc")
    _same_file(tmp_path / "xarray.nc", tmp_path / "ours.nc")
    assert sorted(os.listdir(tmp_path)) == ["ours.nc", "xarray.nc"]  # no temporary left


def test_writer_keeps_fill_values_and_record_dimension(tmp_path):
    import netCDF4

    path = write_netcdf(_cap(), tmp_path / "cap.nc")
    with netCDF4.Dataset(path) as nc:
        assert nc.dimensions["time"].isunlimited()
        assert "_FillValue" not in nc["x"].ncattrs() and "_FillValue" not in nc["time"].ncattrs()
        assert np.isnan(nc["h"].getncattr("_FillValue"))


def test_writer_rejects_what_to_netcdf_rejects(tmp_path):
    bad = xr.Dataset({"a": ("n", [1.0])}, attrs={"nested": {"no": "dicts"}})
    with pytest.raises(TypeError, match="Invalid value for attr"):
        write_netcdf(bad, tmp_path / "bad.nc")
    assert os.listdir(tmp_path) == []
    unnamed = xr.Dataset({"": ("n", [1.0])})
    with pytest.raises(ValueError, match="Invalid name"):
        to_netcdf4(unnamed, tmp_path / "unnamed.nc")


def test_writer_writes_dask_data(tmp_path):
    pytest.importorskip("dask.array")
    ds = xr.Dataset({"a": ("n", np.arange(6.0))}).chunk({"n": 2})
    write_netcdf(ds, tmp_path / "lazy.nc")
    with xr.open_dataset(tmp_path / "lazy.nc") as back:
        np.testing.assert_array_equal(back["a"].values, np.arange(6.0))


def test_overwrites_atomically(tmp_path):
    path = tmp_path / "out.nc"
    write_netcdf(xr.Dataset({"a": ("n", [1.0])}), path)
    write_netcdf(xr.Dataset({"a": ("n", [2.0, 3.0])}), path)
    with xr.open_dataset(path) as ds:
        assert ds["a"].values.tolist() == [2.0, 3.0]
    assert os.listdir(tmp_path) == ["out.nc"]


# -- xarray without the dask.array import --------------------------------------------

def test_deferred_dask_still_recognises_dask_arrays():
    pytest.importorskip("dask.array")
    code = """
import sys
from avaflow1d.output.lazydask import import_xarray
xr = import_xarray()
import numpy as np
from xarray.namedarray.pycompat import array_type
v = xr.Variable("x", np.arange(3.0))
assert "dask.array" not in sys.modules
assert array_type("dask") == ()
masked = xr.Variable("x", np.ma.masked_array([1.0, 2.0], mask=[False, True]))
assert np.isnan(masked.values[1])
import dask.array as da
assert array_type("dask") == (da.Array,)
lazy = xr.DataArray(da.ones(4, chunks=2), dims="x")
assert lazy.chunks == ((2, 2),) and isinstance(lazy.data, da.Array)
assert float((lazy * 2).sum()) == 8.0
assert "dask.array" in repr(lazy) or "chunksize" in repr(lazy)
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "ok"


def test_deferred_dask_steps_aside_when_dask_array_is_loaded():
    pytest.importorskip("dask.array")
    code = """
import dask.array
from avaflow1d.output.lazydask import defer_dask_array
print(defer_dask_array())
"""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "False"


# -- the rest -------------------------------------------------------------------------

def test_software_versions_are_the_metadata_versions():
    import importlib.metadata as md

    from avaflow1d.output.dataset import software_versions

    listed = dict(item.split(" ", 1) for item in software_versions().split(", "))
    for name, version in listed.items():
        if name != "avaflow1d":
            assert version == md.version(name), name
    assert listed["avaflow1d"] == avaflow1d.__version__


def test_cap_release_needs_no_root_finder():
    from avaflow1d.release import initial_profile

    scene = load_scene_dict(scene_doc(CAP))
    edges = scene.domain.edges
    h, m = initial_profile(scene.release).cell_averages(edges)
    # The closed form at t = 0 (what brentq's bracket start gives exactly).
    rel = scene.release
    e = np.clip((edges - rel.centre) / rel.half_length, -1.0, 1.0)
    peak = 0.75 * (4.0 * rel.height * rel.half_length / 3.0) / rel.half_length
    hint = peak * rel.half_length * np.diff(e - e**3 / 3.0)
    np.testing.assert_allclose(h, hint / np.diff(edges), rtol=0, atol=1e-14)
    assert np.all(np.isfinite(m))


def test_command_parser_is_the_full_one_for_its_command():
    from avaflow1d.cli import _parser
    from avaflow1d.commands import COMMANDS

    full = _parser()
    for name in COMMANDS:
        alone = _parser([name, "x"])
        assert _sub(alone, name).format_help() == _sub(full, name).format_help()
        assert list(_sub(alone, None).choices) == [name]
    assert list(_sub(_parser(["--version"]), None).choices) == list(COMMANDS)
    assert list(_sub(_parser(["rnu"]), None).choices) == list(COMMANDS)


def _sub(parser, name):
    import argparse

    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action if name is None else action.choices[name]
