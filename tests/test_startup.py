"""Start-up work of a run: what is imported, compiling, and the netCDF writer.

No wall-clock asserts here (benchmarks/startup.py measures times); these tests
check which modules a process loads, that compile time is told apart from run
time, that each kernel compiles once, and that the writer writes the file
``Dataset.to_netcdf`` writes.
"""

import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.output.io import direct_writable, to_netcdf4, write_netcdf
from avaflow1d.scene import load_scene, load_scene_dict
from scenes import CAP, CONFIGS, PHYSICAL, ROOT, SHOCK, map_profile, scene_doc

#: Modules `avaflow1d run` of a dimensionless scene must not load.  (numba
#: imports scipy.linalg; with dask installed xarray imports dask.array for any
#: Dataset of in-memory arrays, so that one is not listed.)
HEAVY_RUN = ("pint", "scipy.optimize", "scipy.interpolate", "distributed", "matplotlib",
             "cf_xarray", "pint_xarray")
#: Modules reading and comparing files must not load.
HEAVY_READ = ("scipy.optimize", "scipy.interpolate", "distributed", "matplotlib", "cf_xarray",
              "pint_xarray", "numba")


def _loaded(code, heavy):
    """Which of `heavy` a fresh interpreter has loaded after running `code`."""
    probe = code + f"\nimport sys, json\nprint(json.dumps([m for m in {list(heavy)!r} if m in sys.modules]))\n"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True,
                         cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_run_command_loads_nothing_heavy(tmp_path):
    out = tmp_path / "cap.nc"
    code = ("from avaflow1d.cli import main\n"
            f"assert main(['run', {str(CONFIGS / 'parabolic_cap.toml')!r}, '-q', '-o', {str(out)!r}]) == 0")
    assert _loaded(code, HEAVY_RUN) == []
    assert out.exists()


def test_reading_and_comparing_load_nothing_heavy(tmp_path):
    path = write_netcdf(avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0]))),
                        tmp_path / "a.nc")
    code = ("from avaflow1d.commands.common import read_dataset\n"
            "from avaflow1d.comparison import compare\n"
            f"ds = read_dataset({path!r})\n"
            "compare(ds, ds)\n")
    assert _loaded(code, HEAVY_READ) == []


def test_help_loads_no_numerics():
    assert _loaded("from avaflow1d.cli import main\nimport contextlib, io\n"
                   "with contextlib.redirect_stdout(io.StringIO()):\n"
                   "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n",
                   ("numpy", "xarray", "pint", "netCDF4")) == []


def test_the_program_sets_the_collector_up_and_main_does_not(capsys):
    """`program` (the console script) raises gc's thresholds and freezes it before exit;
    `main` (in-process use) leaves the collector alone."""
    import gc

    from avaflow1d.cli import main

    frozen, thresholds = gc.get_freeze_count(), gc.get_threshold()
    assert main(["solvers"]) == 0
    assert (gc.get_freeze_count(), gc.get_threshold()) == (frozen, thresholds)
    code = ("import gc, sys\nsys.argv = ['avaflow1d', 'solvers']\nfrom avaflow1d.cli import program\n"
            "before = gc.get_freeze_count()\nstatus = program()\n"
            "print(status, before, gc.get_freeze_count() > 0, gc.get_threshold())\n")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.splitlines()[-1] == "0 0 True (50000, 20, 10)"


def test_no_private_xarray_or_numba_internals():
    hits = []
    for folder, _, files in os.walk(ROOT / "avaflow1d"):
        for name in files:
            if name.endswith(".py"):
                text = open(os.path.join(folder, name), encoding="utf-8").read()
                for bad in ("xarray.backends", "_cached_duck_array_modules", "DuckArrayModule",
                            "fastpath"):
                    if bad in text:
                        hits.append((name, bad))
    assert hits == []


# -- compiling -------------------------------------------------------------------------

def _fresh_kernel():
    """A numba function no process has compiled yet (not cached), and its argument."""
    from numba import njit

    @njit
    def twice(a):
        return 2.0 * a

    return twice, np.ones(3)


def test_compile_clock_times_compiles_and_announces_once():
    from avaflow1d.compiling import ESTIMATE_S, CompileClock

    f, a = _fresh_kernel()
    g, b = _fresh_kernel()
    heard = []
    with CompileClock(heard.append) as clock:
        f(a)
        f(a)          # compiled already
        g(b)
    assert heard == [ESTIMATE_S]
    assert clock.compiles == 2 and clock.seconds > 0.0
    with CompileClock(heard.append) as again:
        f(a)
    assert again.compiles == 0 and again.seconds == 0.0 and heard == [ESTIMATE_S]


def test_compile_clock_ignores_other_threads():
    import threading

    from avaflow1d.compiling import CompileClock

    f, a = _fresh_kernel()
    with CompileClock() as clock:
        t = threading.Thread(target=f, args=(a,))
        t.start()
        t.join()
    assert clock.compiles == 0


class _Toy:
    """A backend whose first step compiles (on a fake clock: 5 s) and whose steps take 1 s."""

    name = "toy"

    def __init__(self, now):
        self.now = now
        self.compiled = False

    def initial_state(self):
        return 0.0

    def max_step(self, state):
        return 0.25

    def steps_per_call(self):
        return 1

    def step(self, state, dt):
        from numba.core import event

        if not self.compiled:
            self.compiled = True
            with event.trigger_event("numba:compile", data={"dispatcher": None, "args": (),
                                                            "return_type": None}):
                self.now[0] += 5.0
        self.now[0] += 1.0
        return state + dt

    def check(self, state, t):
        pass

    def observe(self, state):
        return state


def test_compile_time_is_not_run_time(monkeypatch):
    import numba  # noqa: F401 - the clock listens once numba is loaded

    from avaflow1d import compiling, driver

    now = [100.0]
    monkeypatch.setattr(driver._time, "perf_counter", lambda: now[0])
    monkeypatch.setattr(compiling.time, "perf_counter", lambda: now[0])
    heard = []
    record = driver.integrate(_Toy(now), [0.0, 1.0], on_compile=heard.append, budget=False)
    assert record.steps == 4
    assert record.compile_time == 5.0
    assert record.wall_time == 4.0
    assert heard == [compiling.ESTIMATE_S]


def test_run_reports_compile_time(monkeypatch, tmp_path, capsys):
    """The CLI says when a run compiles, and keeps the compile out of the run's time."""
    from avaflow1d.cli import main
    from avaflow1d.solvers.noc import Noc

    original = Noc.initial_state
    f, a = _fresh_kernel()

    def compiling_start(self):
        f(a)      # a kernel the cache does not hold: the run compiles
        return original(self)

    monkeypatch.setattr(Noc, "initial_state", compiling_start)
    scene = CONFIGS / "parabolic_cap.toml"
    assert main(["run", str(scene), "--set", "domain.cells=40", "-o", str(tmp_path / "a.nc")]) == 0
    captured = capsys.readouterr()
    assert "avaflow1d: compiling the numerical kernels (once per environment), about 8 s\n" in captured.err
    assert "s compiling)" in captured.out   # the summary line
    with xr.open_dataset(tmp_path / "a.nc") as ds:
        assert ds.attrs["run_compile_time_s"] > 0.0
        assert ds.attrs["run_wall_time_s"] >= 0.0
    f, a = _fresh_kernel()
    assert main(["run", str(scene), "--set", "domain.cells=40", "-q", "-o", str(tmp_path / "b.nc")]) == 0
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(Noc, "initial_state", original)
    assert main(["run", str(scene), "--set", "domain.cells=40", "-o", str(tmp_path / "c.nc")]) == 0
    captured = capsys.readouterr()
    assert "compiling" not in captured.err and "compiling" not in captured.out
    with xr.open_dataset(tmp_path / "c.nc") as ds:
        assert ds.attrs["run_compile_time_s"] == 0.0


_COMPILES = r"""
import json, sys
from numba.core import event
import avaflow1d
from avaflow1d.scene import load_scene

seen = []

class Listen(event.Listener):
    def on_start(self, ev):
        d = ev.data["dispatcher"]
        seen.append([d.py_func.__module__, d.py_func.__qualname__, [str(t) for t in ev.data["args"]]])
    def on_end(self, ev):
        pass

with event.install_listener("numba:compile", Listen()):
    for solver, extra in json.loads(sys.argv[2]):
        avaflow1d.run(load_scene(sys.argv[1], ["domain.cells=40", "output.times=[0, 0.5]", *extra]), solver)
print(json.dumps([s for s in seen if s[0].startswith("avaflow1d")]))
"""

_ORDER3 = ["solver.order=3", "boundaries.right=wall"]


def _cold_compiles(runs, cache, worker):
    """The kernels the runs compile in their own process from an empty cache: (module, name, args)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), AVAFLOW1D_COMPILE_WORKER="1" if worker else "0")
    out = subprocess.run([sys.executable, "-c", _COMPILES, str(CONFIGS / "parabolic_cap.toml"), json.dumps(runs)],
                         check=True, capture_output=True, text=True, env=env, cwd=ROOT)
    return [tuple(c[:2]) + (tuple(c[2]),) for c in json.loads(out.stdout.strip().splitlines()[-1])]


@pytest.mark.slow
@pytest.mark.parametrize("runs, expected", [
    ([["noc", []], ["noc-ft", []]], {"advance", "ft_advance"}),
    ([[None, _ORDER3 + ["solver.reconstruction=weno3"]], [None, _ORDER3 + ["solver.reconstruction=central3"]],
      ["noc-ft", ["solver.order=3", "solver.reconstruction=weno3"]]],
     {"advance", "cweno3", "ft_advance3", "_one_sided"}),
], ids=["noc then noc-ft", "order 3: weno3 then central3 (and a wall), then noc-ft"])
def test_each_kernel_compiles_once(runs, expected, tmp_path):
    """From an empty cache, the runs compile every kernel once, with no literal arguments."""
    compiled = _cold_compiles(runs, tmp_path, worker=False)
    names = [(module, name) for module, name, _ in compiled]
    assert expected <= {name for _, name in names}
    assert sorted(names) == sorted(set(names)), names   # none twice
    literal = [(name, args) for _, name, args in compiled if any("Literal" in a for a in args)]
    assert literal == []
    # The compile plans name exactly the kernels and argument types the runs compile.
    from avaflow1d.compiling import _argtypes
    from avaflow1d.solvers import plans

    done = set(compiled)
    for plan in (plans.NOC, plans.NOC_FT) if runs[0][0] == "noc" else (plans.NOC3, plans.NOC_FT3):
        for module, name, codes in (plan.probe, *plan.here, *plan.worker):
            assert (module, name, tuple(str(t) for t in _argtypes(codes))) in done, (name, codes)


class _Clock:
    def __init__(self):
        self.compiles = 0
        self.seconds = 0.0


@pytest.mark.parametrize("cold, setting, cores, started", [
    (False, None, 2, False), (True, None, 2, True), (True, "0", 2, False), (True, None, 1, False)],
    ids=["warm", "cold", "cold, worker off", "cold, one core"])
def test_prebuild_starts_a_worker_only_for_a_cold_cache(monkeypatch, cold, setting, cores, started):
    from avaflow1d import compiling

    clock, compiled, workers = _Clock(), [], []

    def fake_compile(entries):
        compiled.append([name for _, name, _ in entries])
        if cold and len(compiled) == 1:
            clock.compiles += 1          # the probe had to be compiled

    def fake_worker(entries):
        workers.append([name for _, name, _ in entries])
        return subprocess.Popen([sys.executable, "-c", "pass"])

    monkeypatch.setattr(compiling, "_compile", fake_compile)
    monkeypatch.setattr(compiling, "_start_worker", fake_worker)
    monkeypatch.setattr(compiling, "_cores", lambda: cores)
    if setting is None:
        monkeypatch.delenv(compiling.WORKER_VARIABLE, raising=False)
    else:
        monkeypatch.setenv(compiling.WORKER_VARIABLE, setting)
    plan = compiling.Plan(("m", "probe", "f"), (("m", "here", "f1"),), (("m", "there", "f1 i"),))
    compiling.prebuild(plan, clock)
    assert compiled == ([["probe"], ["here"]] if started else [["probe"]])
    assert workers == ([["there"]] if started else [])


def test_a_hung_worker_is_killed_and_its_wait_counts_as_compiling(monkeypatch):
    from avaflow1d import compiling

    clock, hung = _Clock(), []

    def fake_compile(entries):
        clock.compiles += 1

    def fake_worker(entries):
        hung.append(subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]))
        return hung[-1]

    monkeypatch.setattr(compiling, "_compile", fake_compile)
    monkeypatch.setattr(compiling, "_start_worker", fake_worker)
    monkeypatch.setattr(compiling, "_cores", lambda: 2)
    monkeypatch.setattr(compiling, "_WORKER_TIMEOUT", 0.5)
    monkeypatch.delenv(compiling.WORKER_VARIABLE, raising=False)
    compiling.prebuild(compiling.Plan(("m", "p", "f"), (), (("m", "w", "f"),)), clock)
    assert hung[0].poll() is not None                 # not left running
    assert 0.5 <= clock.seconds < 30


def test_the_compile_argument_codes():
    from numba import types

    from avaflow1d.compiling import _argtypes

    assert _argtypes("f1 i2 b1 f i b") == (types.Array(types.float64, 1, "C"), types.Array(types.int64, 2, "C"),
                                           types.Array(types.boolean, 1, "C"), types.float64, types.int64,
                                           types.boolean)


@pytest.mark.slow
def test_a_cold_run_compiles_on_two_cores(tmp_path):
    """With an empty cache, the worker's kernels come from the cache, and the results are the serial run's."""
    from avaflow1d.solvers.plans import NOC, NOC_FT

    plan_worker = {(module, name) for module, name, _ in NOC.worker + NOC_FT.worker}
    compiled = _cold_compiles([["noc", []], ["noc-ft", []]], tmp_path / "cache", worker=True)
    here = {(module, name) for module, name, _ in compiled}
    assert ("avaflow1d.solvers.kernels.stepping", "advance") in here       # linked here
    assert ("avaflow1d.solvers.ft_kernels.step", "ft_advance") in here
    assert not plan_worker & here                                          # compiled by the worker
    scene = load_scene(CONFIGS / "parabolic_cap.toml", ["domain.cells=40", "output.times=[0, 0.5]"])
    for solver in ("noc", "noc-ft"):
        subprocess.run(
            [sys.executable, "-c", "import sys, avaflow1d, numpy as np; ds = avaflow1d.run(sys.argv[1], sys.argv[2], "
             "overrides=['domain.cells=40', 'output.times=[0, 0.5]']); np.save(sys.argv[3], ds['h'].values)",
             str(CONFIGS / "parabolic_cap.toml"), solver, str(tmp_path / "h.npy")],
            check=True, env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache")), cwd=ROOT)
        np.testing.assert_array_equal(np.load(tmp_path / "h.npy"), avaflow1d.run(scene, solver)["h"].values)


# -- the netCDF writer ----------------------------------------------------------------

def _cap(**changes):
    return avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0], **changes)))


def _geometry():
    """The cap with a CF point-geometry container (CF 7.5) on its track, time in minutes."""
    ds = _cap()
    n = ds.sizes["x"]
    ds["track_geometry"] = ((), np.int32(0), {"geometry_type": "point", "node_coordinates": "x_node y_node"})
    ds["x_node"] = ("node", np.asarray(ds["x"].values), {"axis": "X", "units": "1"})
    ds["y_node"] = ("node", np.zeros(n), {"axis": "Y", "units": "1"})
    ds["h"].attrs["geometry"] = "track_geometry"
    ds["time"].attrs["units"] = "min Since 1970-01-01 00:00:00"
    return ds


def _mixed():
    """Every kind the direct writer takes: bools, ints, strings, scalars, dtypes, compression."""
    t = np.arange(4.0)
    ds = xr.Dataset(
        {"flag": (("t",), np.array([True, False, True, True])),
         "count": (("t",), np.array([1.0, 2.0, np.nan, 4.0]), {"long_name": "count"}),
         "f32": (("t", "x"), np.ones((4, 3))),
         "packed": (("t", "x"), np.arange(12.0).reshape(4, 3)),
         "label": (("x",), np.array(["a", "bb", "ccc"], dtype=object)),
         "scalar": ((), 3.5, {"units": "m"}),
         "ints": (("x",), np.array([1, 2, 3], dtype=np.int16))},
        coords={"t": ("t", t, {"units": "s"}), "x": ("x", [0.5, 1.5, 2.5]),
                "x_b": (("x", "nv"), np.zeros((3, 2)), {"units": "m", "long_name": "b"}),
                "aux": ("t", t * 2), "lonely": ("nv", [0.0, 1.0])},
        attrs={"names": ["a", "b"], "values": np.array([1.0, 2.0]), "one": ["only"], "n": np.int32(3),
               "title": "Lawine über dem Hang"})
    ds["x"].attrs = {"units": "m", "long_name": "b", "bounds": "x_b"}
    ds["count"].encoding = {"dtype": "int16", "_FillValue": -1}
    ds["f32"].encoding = {"dtype": "float32", "zlib": True, "complevel": 3, "chunksizes": (2, 3)}
    ds["packed"].encoding = {"compression": "zlib", "shuffle": False, "contiguous": True}
    ds["ints"].encoding = {"_FillValue": 7}
    ds["aux"].encoding = {"coordinates": None}
    ds.encoding["unlimited_dims"] = "t"
    return ds


def _read_back(make):
    def read(tmp_path):
        path = tmp_path / "source.nc"
        make().to_netcdf(path, engine="netcdf4")
        with xr.open_dataset(path) as ds:
            return ds.load()
    return read


#: Datasets the writer writes with netCDF4 itself (to_netcdf writes the same file).
DIRECT = {
    "dimensionless run": _cap,
    "physical run": lambda: avaflow1d.run(load_scene_dict(PHYSICAL)),
    "shock run": lambda: avaflow1d.run(load_scene_dict(scene_doc(SHOCK, output__times=[0.0, 1.0]))),
    "map profile with crs": lambda: avaflow1d.run(load_scene_dict(map_profile())),
    "geometry container": _geometry,
    "diff": lambda: avaflow1d.compare(_cap(), _cap(domain__cells=60, solver__reconstruction="minmod")),
    "sweep": lambda: avaflow1d.sweep(load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.5], domain__cells=40)),
                                     ["material.basal_friction=26deg,28deg"], workers=0, progress=False),
    "plain": lambda: xr.Dataset({"a": ("n", np.arange(3.0)), "s": ("n", np.array(["x", "yy", "z"]))},
                                attrs={"title": "plain"}),
    "mixed kinds and encodings": _mixed,
    "mixed, read back": _read_back(_mixed),
    "run, read back": _read_back(_cap),
}


def _packed():
    ds = xr.Dataset({"a": ("n", [1.0, 2.0, np.nan])})
    ds["a"].encoding = {"scale_factor": 0.5, "dtype": "int16", "_FillValue": -9}
    return ds


def _float_as_int():
    ds = xr.Dataset({"a": ("n", [1.0, 2.0])})
    ds["a"].encoding = {"dtype": "int16"}
    return ds


def _chunked():
    pytest.importorskip("dask.array")
    return xr.Dataset({"a": ("n", np.arange(6.0))}).chunk({"n": 2})


#: Datasets the writer hands to to_netcdf (coders it does not repeat).
THROUGH_XARRAY = {
    "dates": lambda: xr.Dataset({"a": ("t", [1.0, 2.0])}, coords={"t": pd.date_range("2000-01-01", periods=2)}),
    "durations": lambda: xr.Dataset({"a": ("t", np.array([1, 2], dtype="timedelta64[s]"))}),
    "strings with a gap": lambda: xr.Dataset({"s": ("n", np.array(["a", None], dtype=object))}),
    "bytes": lambda: xr.Dataset({"s": ("n", np.array([b"a", b"bc"]))}),
    "packed": _packed,
    "float as int without a fill value": _float_as_int,
    "dask": _chunked,
}


def _same_file(a, b):
    """Assert two netCDF files hold the same dimensions, variables, values and attributes."""
    import netCDF4

    with netCDF4.Dataset(a) as fa, netCDF4.Dataset(b) as fb:
        assert fa.data_model == fb.data_model
        assert list(fa.dimensions) == list(fb.dimensions)
        dims = {k: (len(d), d.isunlimited()) for k, d in fa.dimensions.items()}
        assert dims == {k: (len(d), d.isunlimited()) for k, d in fb.dimensions.items()}
        assert fa.ncattrs() == fb.ncattrs()
        for k in fa.ncattrs():
            x, y = fa.getncattr(k), fb.getncattr(k)
            assert type(x) is type(y) and np.array_equal(np.asarray(x), np.asarray(y)), k
        assert list(fa.variables) == list(fb.variables)
        for k, va in fa.variables.items():
            vb = fb[k]
            assert (va.dimensions, va.dtype, va.ncattrs()) == (vb.dimensions, vb.dtype, vb.ncattrs()), k
            for att in va.ncattrs():
                x, y = np.asarray(va.getncattr(att)), np.asarray(vb.getncattr(att))
                assert x.dtype == y.dtype, (k, att)
                assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (k, att)
            assert (va.chunking(), va.filters(), va.endian()) == (vb.chunking(), vb.filters(), vb.endian()), k
            va.set_auto_maskandscale(False)
            vb.set_auto_maskandscale(False)
            x, y = va[...], vb[...]
            equal_nan = np.asarray(x).dtype.kind == "f"
            assert np.asarray(x).dtype == np.asarray(y).dtype, k
            assert np.array_equal(np.asarray(x), np.asarray(y), equal_nan=equal_nan), k
    with xr.open_dataset(a) as xa, xr.open_dataset(b) as xb:
        xr.testing.assert_identical(xa, xb)
        for k in xa.variables:
            ea = {q: v for q, v in xa[k].encoding.items() if q != "source"}
            eb = {q: v for q, v in xb[k].encoding.items() if q != "source"}
            assert repr(ea) == repr(eb), k


def _both(ds, tmp_path):
    """Write `ds` with to_netcdf and with write_netcdf; the warnings each gave."""
    heard = []
    for writer, name in ((lambda p: ds.to_netcdf(p, engine="netcdf4", format="NETCDF4"), "xarray.nc"),
                         (lambda p: write_netcdf(ds, p), "ours.nc")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            writer(tmp_path / name)
        heard.append(sorted(str(w.message) for w in caught))
    return heard


@pytest.mark.parametrize("kind", list(DIRECT), ids=str)
def test_writer_writes_what_to_netcdf_writes(kind, tmp_path):
    make = DIRECT[kind]
    ds = make(tmp_path) if kind.endswith("read back") else make()
    assert direct_writable(ds)
    ours, theirs = _both(ds, tmp_path)
    assert ours == theirs
    _same_file(tmp_path / "xarray.nc", tmp_path / "ours.nc")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "source.nc") == ["ours.nc", "xarray.nc"]


@pytest.mark.parametrize("kind", list(THROUGH_XARRAY), ids=str)
def test_writer_leaves_other_coders_to_to_netcdf(kind, tmp_path):
    ds = THROUGH_XARRAY[kind]()
    assert not direct_writable(ds)
    ours, theirs = _both(ds, tmp_path)
    assert ours == theirs
    _same_file(tmp_path / "xarray.nc", tmp_path / "ours.nc")


def test_writer_keeps_fill_values_and_record_dimension(tmp_path):
    import netCDF4

    path = write_netcdf(_cap(), tmp_path / "cap.nc")
    with netCDF4.Dataset(path) as nc:
        assert nc.dimensions["time"].isunlimited()
        assert "_FillValue" not in nc["x"].ncattrs() and "_FillValue" not in nc["time"].ncattrs()
        assert np.isnan(nc["h"].getncattr("_FillValue"))
        assert nc["x"].chunking() == "contiguous" and nc["h"].chunking() != "contiguous"


def test_writer_rejects_what_to_netcdf_rejects(tmp_path):
    bad = xr.Dataset({"a": ("n", [1.0])}, attrs={"nested": {"no": "dicts"}})
    with pytest.raises(TypeError, match="Invalid value for attr"):
        bad.to_netcdf(tmp_path / "theirs.nc")
    with pytest.raises(TypeError, match="Invalid value for attr"):
        write_netcdf(bad, tmp_path / "bad.nc")
    unnamed = xr.Dataset({"": ("n", [1.0])})
    with pytest.raises(ValueError, match="Invalid name"):
        to_netcdf4(unnamed, tmp_path / "unnamed.nc")
    slash = xr.Dataset({"a/b": ("n", [1.0])})
    with pytest.raises(ValueError, match="slash"):
        write_netcdf(slash, tmp_path / "slash.nc")
    assert os.listdir(tmp_path) == []


def test_overwrites_atomically(tmp_path):
    path = tmp_path / "out.nc"
    write_netcdf(xr.Dataset({"a": ("n", [1.0])}), path)
    write_netcdf(xr.Dataset({"a": ("n", [2.0, 3.0])}), path)
    with xr.open_dataset(path) as ds:
        assert ds["a"].values.tolist() == [2.0, 3.0]
    assert os.listdir(tmp_path) == ["out.nc"]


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
