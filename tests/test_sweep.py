"""Sweeps: values, product and zip on a LocalCluster, failures, resume, serial fallback, CLI."""

import json
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.cli import main
from avaflow1d.errors import SceneError
from avaflow1d.sweeps import expand_values, plan_sweep
from scenes import CAP, scene_doc

# Small and quick: 60 cells to t = 1.
SMALL = scene_doc(CAP, domain__cells=60, output__times=[0.0, 0.5, 1.0])

#: Variables that differ between two runs of the same member: timing only.
TIMING = ("run_wall_time_s", "run_compile_time_s")


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("dask.distributed")
    import logging

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture
def small(write_scene):
    return write_scene(SMALL, "small.toml")


def member_overrides(ds, i):
    return json.loads(ds["overrides"].values[i])


def assert_member_is_run(ds, i, path):
    """Member i of `ds` equals a direct run of its overrides, bitwise."""
    direct = avaflow1d.run(path, overrides=member_overrides(ds, i))
    member = ds.isel(member=i)
    for name, var in direct.data_vars.items():
        a, b = member[name].values, var.values
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name
    assert member["status"].item() == "success"


def assert_same_sweep(a, b):
    a, b = a.drop_vars(TIMING), b.drop_vars(TIMING)
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
    skip = {"history"}
    assert {k: v for k, v in a.attrs.items() if k not in skip} == \
        {k: v for k, v in b.attrs.items() if k not in skip}


# -- definitions ------------------------------------------------------------------

def test_expand_values():
    assert expand_values("25deg:35deg:11")[:2] == ["25.0 deg", "26.0 deg"]
    assert expand_values("25deg:35deg:11")[-1] == "35.0 deg"
    assert expand_values("0.1:0.3:3") == ["0.1", "0.2", "0.3"]
    assert expand_values("1:9:3") == ["1", "5", "9"]
    assert expand_values("2 m:4m:2") == ["2.0 m", "4.0 m"]
    assert expand_values("noc,noc-ft, lagrangian") == ["noc", "noc-ft", "lagrangian"]
    assert expand_values("[1, 2],{a = 1},'x,y'") == ["[1, 2]", "{a = 1}", "'x,y'"]
    assert expand_values("1:2:2,7") == ["1", "2", "7"]
    with pytest.raises(SceneError, match="units differ"):
        expand_values("25deg:1rad:3")
    with pytest.raises(SceneError, match="empty value"):
        expand_values("a,,b")


@pytest.mark.parametrize("vary, zipped, message", [
    (["domain.cells=50,100"], False, "domain.cells: cannot be varied: members must share one grid"),
    (["output.until=1,2"], False, "output.until: cannot be varied"),
    (["material.basal_fricton=1,2"], False, "did you mean \"basal_friction\""),
    (["solver.reconstructon=minmod"], False, "is not a key of \\[solver\\]"),
    (["material.basal_friction=1,2", "solver.cfl=0.1,0.2,0.3"], True,
     "--zip needs equally long --vary lists; got material.basal_friction: 2 values, solver.cfl: 3 values"),
    (["solver.cfl=0.1", "solver.cfl=0.2"], False, "is varied twice"),
    ([], False, "at least one"),
])
def test_bad_definitions(small, vary, zipped, message):
    with pytest.raises(SceneError, match=message):
        plan_sweep(small, vary, zipped=zipped)


def test_plan_members_and_hash(small):
    plan = plan_sweep(small, {"material.basal_friction": "26deg:30deg:3", "solver.name": ["noc"]})
    assert plan.members[1] == ("material.basal_friction=28.0 deg", "solver.name=noc")
    other = plan_sweep(small, ["material.basal_friction=26deg:30deg:3", "solver.name=noc"])
    assert other.sha256 == plan.sha256
    assert plan_sweep(small, ["material.basal_friction=26deg:30deg:3"]).sha256 != plan.sha256


# -- on a LocalCluster --------------------------------------------------------------

def test_product_sweep_on_cluster(client, small, tmp_path):
    out = tmp_path / "product.nc"
    ds = avaflow1d.sweep(small, ["material.basal_friction=26deg:30deg:3", "solver.cfl=0.2,0.3"],
                         scheduler=client, output=out, progress=False)
    assert ds.sizes["member"] == 6 and ds["h"].dims == ("member", "time", "x")
    assert ds.time.values.tolist() == [0.0, 0.5, 1.0]
    np.testing.assert_allclose(ds["material__basal_friction"].values, [26, 26, 28, 28, 30, 30], rtol=1e-14)
    assert ds["material__basal_friction"].attrs["units"] == "degree"
    assert ds["solver__cfl"].values.tolist() == [0.2, 0.3] * 3
    assert member_overrides(ds, 3) == ["material.basal_friction=28.0 deg", "solver.cfl=0.3"]
    assert list(ds["status"].values) == ["success"] * 6
    assert not os.path.exists(str(out) + ".parts")  # complete: the parts are gone
    with xr.open_dataset(out) as stored:
        xr.testing.assert_identical(stored.load().drop_attrs(), ds.drop_attrs())
        for i in range(6):
            assert_member_is_run(stored, i, small)


def test_zipped_sweep_on_cluster(client, small):
    ds = avaflow1d.sweep(small, {"material.basal_friction": "25deg,27deg,29deg",
                                 "release.height": [0.8, 1.0, 1.2]},
                         zipped=True, scheduler=client.scheduler.address, progress=False)
    assert ds.sizes["member"] == 3
    np.testing.assert_allclose(ds["material__basal_friction"].values, [25, 27, 29], rtol=1e-14)
    assert ds["release__height"].values.tolist() == [0.8, 1.0, 1.2]
    assert ds["release__height"].attrs["units"] == "1"  # a dimensionless scene
    assert member_overrides(ds, 2) == ["material.basal_friction=29deg", "release.height=1.2"]
    for i in range(3):
        assert_member_is_run(ds, i, small)
    # Different peaks, so the members really differ.
    assert len({float(ds["h"].isel(member=i, time=0).max()) for i in range(3)}) == 3


def test_failing_members_on_cluster(client, small):
    # 35 deg > internal friction 30 deg: invalid; a height of 1e300 overflows: a blow-up.
    ds = avaflow1d.sweep(small, ["material.basal_friction=28deg,35deg", "release.height=1.0,1e300"],
                         scheduler=client, progress=False)
    status = ds["status"].values.tolist()
    assert status == ["success", "failed", "invalid", "invalid"]
    assert "exceeds internal_friction" in ds["message"].values[2]
    with warnings.catch_warnings(), pytest.raises(avaflow1d.SimulationFailed) as failed:
        warnings.simplefilter("ignore", RuntimeWarning)  # the overflow is the point
        avaflow1d.run(small, overrides=member_overrides(ds, 1))
    assert ds["message"].values[1] == str(failed.value) != ""
    assert ds["failure_time"].values[1] == 0.0
    # The failed member keeps what it reached (t = 0), NaN after; the invalid one is all NaN.
    h = ds["h"].values
    assert np.isfinite(h[1, 0]).all() and np.isnan(h[1, 1:]).all()
    assert np.isnan(h[2]).all() and ds["run_steps"].values[2] == -1
    assert_member_is_run(ds, 0, small)


# -- resume ----------------------------------------------------------------------------

VARY = ["material.basal_friction=24deg:30deg:4", "solver.cfl=0.25,0.35"]


class Interrupt:
    """A progress callback that stops the sweep after `k` members."""

    def __init__(self, k):
        self.k, self.calls = k, []

    def __call__(self, done, total, status):
        self.calls.append(done)
        if len(self.calls) == self.k:
            raise KeyboardInterrupt


def test_interrupted_sweep_resumes(small, tmp_path):
    full = avaflow1d.sweep(small, VARY, workers=0, output=tmp_path / "full.nc", progress=False)
    out = tmp_path / "sweep.nc"
    stop = Interrupt(3)
    with pytest.raises(KeyboardInterrupt):
        avaflow1d.sweep(small, VARY, workers=0, output=out, progress=stop)
    parts = sorted(os.listdir(str(out) + ".parts"))
    assert parts == ["definition.json", "member-00000.nc", "member-00001.nc", "member-00002.nc"]
    assert not out.exists()
    # What writes killed mid-way leave behind (see atomic_path): removed on resume.
    killed = [tmp_path / ".sweep.nc.0123456789ab.tmp", tmp_path / "sweep.nc.parts" / ".member-00003.nc.x.tmp"]
    for path in killed:
        path.write_bytes(b"CDF half")
    resumed = Interrupt(0)
    ds = avaflow1d.sweep(small, VARY, workers=0, output=out, progress=resumed)
    assert resumed.calls == [4, 5, 6, 7, 8]  # only the five missing members ran
    assert not any(path.exists() for path in killed)
    assert_same_sweep(ds, full)
    with xr.open_dataset(out) as a, xr.open_dataset(tmp_path / "full.nc") as b:
        assert_same_sweep(a.load(), b.load())
    # Complete: a rerun runs nothing and returns the file.
    again = Interrupt(0)
    assert_same_sweep(avaflow1d.sweep(small, VARY, workers=0, output=out, progress=again), full)
    assert again.calls == []


def test_different_definition_is_refused(small, tmp_path):
    out = tmp_path / "sweep.nc"
    with pytest.raises(KeyboardInterrupt):
        avaflow1d.sweep(small, VARY, workers=0, output=out, progress=Interrupt(1))
    other = ["material.basal_friction=24deg:30deg:3"]
    with pytest.raises(SceneError, match="holds the parts of a different sweep; use --restart"):
        avaflow1d.sweep(small, other, workers=0, output=out, progress=False)
    ds = avaflow1d.sweep(small, other, workers=0, output=out, progress=False, restart=True)
    assert ds.sizes["member"] == 3
    with pytest.raises(SceneError, match="exists and holds a different sweep"):
        avaflow1d.sweep(small, VARY, workers=0, output=out, progress=False)
    out.write_text("not netCDF")
    with pytest.raises(SceneError, match="not a sweep file"):
        avaflow1d.sweep(small, VARY, workers=0, output=out, progress=False)


def test_sigkill_leaves_a_resumable_store(write_scene, tmp_path):
    # Slower members (t = 4), so that the kill lands mid-sweep.
    path = write_scene(scene_doc(CAP, domain__cells=100, output__times=[0.0, 2.0, 4.0]), "slow.toml")
    vary = ["material.basal_friction=22deg:30deg:12"]
    out = tmp_path / "killed.nc"
    parts = str(out) + ".parts"
    proc = subprocess.Popen([sys.executable, "-m", "avaflow1d", "sweep", str(path), "--vary", vary[0],
                             "--workers", "0", "-q", "-o", str(out)], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if os.path.isdir(parts) and sum(n.startswith("member-") for n in os.listdir(parts)) >= 2:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if out.exists():
        pytest.skip("the sweep finished before the kill")
    done = [n for n in os.listdir(parts) if n.startswith("member-")]
    assert 2 <= len(done) < 12
    for name in done:  # every stored part is complete
        with xr.open_dataset(os.path.join(parts, name)) as part:
            assert part["status"].item() == "success"
    calls = Interrupt(0)
    ds = avaflow1d.sweep(path, vary, workers=0, output=out, progress=calls)
    assert calls.calls[0] == len(done) + 1 and calls.calls[-1] == 12
    assert not any(n.startswith(".") for n in os.listdir(tmp_path))
    assert_same_sweep(ds, avaflow1d.sweep(path, vary, workers=0, progress=False))


# -- serial fallback, CLI ----------------------------------------------------------------

def test_serial_fallback_without_dask(small, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    ds = avaflow1d.sweep(small, ["solver.cfl=0.2,0.3"], progress=False)
    err = capsys.readouterr().err
    assert "dask.distributed is not installed; running the sweep serially" in err
    assert err.count("\n") == 1
    assert list(ds["status"].values) == ["success", "success"]
    with pytest.raises(SceneError, match="--scheduler needs dask.distributed"):
        avaflow1d.sweep(small, ["solver.cfl=0.2,0.3"], scheduler="tcp://127.0.0.1:1", progress=False)


def test_cli_sweep(small, tmp_path, capsys):
    out = tmp_path / "cli.nc"
    status = main(["sweep", str(small), "--vary", "material.basal_friction=28deg,35deg",
                   "--vary", "solver.name=noc", "--workers", "0", "-o", str(out)])
    assert status == 0
    captured = capsys.readouterr()
    assert "sweep: 2 members (success 1, invalid 1)" in captured.out
    assert "member 1 invalid" in captured.err
    with xr.open_dataset(out) as ds:
        assert ds["solver__name"].values.tolist() == ["noc", "noc"]
        assert ds["status"].values.tolist() == ["success", "invalid"]
    assert main(["sweep", str(small), "--vary", "domain.cells=10,20", "-o", str(out)]) == 2
    assert "cannot be varied" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", str(small), "--vary", "solver.cfl=0.2", "--workers", "2", "--scheduler", "x"])


def test_error_members_are_retried(small, tmp_path, monkeypatch):
    import avaflow1d.driver

    real_run = avaflow1d.driver.run

    def flaky(scene, *args, **kwargs):
        if scene.solver.cfl == 0.3:
            raise RuntimeError("lost the worker")
        return real_run(scene, *args, **kwargs)

    out = tmp_path / "sweep.nc"
    monkeypatch.setattr(avaflow1d.driver, "run", flaky)
    ds = avaflow1d.sweep(small, ["solver.cfl=0.2,0.3,0.4"], workers=0, output=out, progress=False)
    assert ds["status"].values.tolist() == ["success", "error", "success"]
    assert ds["message"].values[1] == "RuntimeError: lost the worker"
    assert sorted(os.listdir(str(out) + ".parts"))[1:] == ["member-00000.nc", "member-00002.nc"]
    monkeypatch.setattr(avaflow1d.driver, "run", real_run)
    calls = Interrupt(0)
    ds = avaflow1d.sweep(small, ["solver.cfl=0.2,0.3,0.4"], workers=0, output=out, progress=calls)
    assert calls.calls == [3] and ds["status"].values.tolist() == ["success"] * 3
    assert not os.path.exists(str(out) + ".parts")


def test_progress_bar_only_on_a_terminal(small):
    import io

    from avaflow1d.sweeps.runners import MemberProgress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = MemberProgress(stream)
        for done, status in enumerate(["success", "failed", "success"], start=1):
            bar(done, 3, status)
        bar.close()
    assert pipe.getvalue() == ""
    last = tty.getvalue().split("\r")[-1]
    assert "[" + "#" * 30 + "] 3/3 members, 1 not successful" in last and last.endswith("\n")


def test_zip_keyword_is_a_deprecated_alias(small):
    """``zip=`` (which shadowed the builtin) still works for one release, with a DeprecationWarning."""
    vary = {"material.basal_friction": "25deg,27deg", "release.height": [0.8, 1.0]}
    with pytest.warns(DeprecationWarning, match=r"plan_sweep\(zip=...\) is deprecated.*zipped="):
        old = plan_sweep(small, vary, zip=True)
    assert old == plan_sweep(small, vary, zipped=True) and len(old.members) == 2
    with pytest.warns(DeprecationWarning, match=r"sweep\(zip=...\) is deprecated"):
        ds = avaflow1d.sweep(small, vary, zip=True, workers=0, progress=False)
    assert ds.sizes["member"] == 2
    with pytest.raises(TypeError, match="unexpected keyword argument 'zipp'"):
        plan_sweep(small, vary, zipp=True)


def test_members_carry_their_compile_time_and_say_when_they_compile(small, monkeypatch):
    """Each member keeps run_compile_time_s (not a global attribute), and on_compile reaches its run."""
    import avaflow1d.driver

    heard, real_run = [], avaflow1d.driver.run

    def run(scene, *args, on_compile=None, **kwargs):
        heard.append(on_compile)
        return real_run(scene, *args, on_compile=on_compile, **kwargs)

    monkeypatch.setattr(avaflow1d.driver, "run", run)
    ds = avaflow1d.sweep(small, ["solver.cfl=0.2,0.3"], workers=0, progress=False, on_compile=print)
    assert heard == [print, print]
    assert ds["run_compile_time_s"].dims == ("member",) and ds["run_compile_time_s"].attrs["units"] == "s"
    assert np.all(ds["run_compile_time_s"].values >= 0.0)
    assert "run_compile_time_s" not in ds.attrs


def test_an_attribute_only_some_backends_write_is_kept_per_member(small):
    """noc-ft says which margins it tracks (front_tracking); in a sweep with noc first,
    that attribute is a member variable, empty for the noc members."""
    ds = avaflow1d.sweep(small, ["solver.name=noc,noc-ft"], workers=0, progress=False)
    assert "front_tracking" not in ds.attrs
    said = [str(v) for v in ds["front_tracking"].values]
    assert said[0] == "" and "tracked" in said[1]
