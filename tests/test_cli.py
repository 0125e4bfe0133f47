"""The command line: run, solvers, help, progress, failures."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from avaflow1d.cli import main
from scenes import CAP, CONFIGS, scene_doc


def test_run_writes_netcdf_and_plot(tmp_path, capsys):
    out = tmp_path / "cap.nc"
    status = main(["run", str(CONFIGS / "parabolic_cap.toml"), "-o", str(out), "--plot",
                   "--set", "output.times=[0,2,4]"])
    assert status == 0
    summary = capsys.readouterr().out
    assert "noc: 400 cells, t = 4" in summary
    # What crossed each end, and the residual of the budget.
    assert "mass 4.267 -> 4.267; upslope (free): nothing crossed; downslope (free): nothing crossed; balance" \
        in summary
    with xr.open_dataset(out) as ds:
        assert list(ds.time.values) == [0.0, 2.0, 4.0]
    import matplotlib.image

    png = tmp_path / "cap.png"
    image = matplotlib.image.imread(png)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert image[..., :3].std() > 0.05  # a real, non-blank figure


def test_run_default_output_path(tmp_path, monkeypatch, write_scene):
    monkeypatch.chdir(tmp_path)
    path = write_scene(scene_doc(CAP, output__times=[0.0, 0.5], boundaries__left="outflow"), "my_scene.toml")
    assert main(["run", str(path), "-q"]) == 0
    assert (tmp_path / "my_scene.nc").exists()


def test_solver_override(tmp_path, capsys):
    assert main(["run", str(CONFIGS / "shock.toml"), "--solver", "nco", "-q"]) == 2
    assert "'nco' is not a solver (valid: noc" in capsys.readouterr().err


def test_solvers_lists_backends(capsys):
    assert main(["solvers", "-v"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("noc") and "reconstruction" in out


def test_failed_run_writes_what_it_had(tmp_path, fail_noc_after, write_scene, capsys):
    fail_noc_after(0.6)
    out = tmp_path / "failed.nc"
    scene = scene_doc(CAP, output__times=[0.0, 0.5, 2.0], boundaries__left="outflow")
    status = main(["run", str(write_scene(scene)), "-o", str(out)])
    err = capsys.readouterr().err
    assert status == 3
    assert "run failed: a negative thickness" in err and "cell 3" in err
    with xr.open_dataset(out) as ds:
        assert ds.attrs["run_status"] == "failed"
        assert list(ds.time.values[:2]) == [0.0, 0.5]


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["solvers", "--help"]])
def test_help(args):
    proc = subprocess.run([sys.executable, "-m", "avaflow1d", *args], capture_output=True, text=True)
    assert proc.returncode == 0 and "usage: avaflow1d" in proc.stdout


def test_solver_flag_validates_the_options_for_that_solver(tmp_path, capsys):
    other = "lagrangian"
    out = tmp_path / "s.nc"
    assert main(["run", str(CONFIGS / "shock.toml"), "--solver", other, "-q", "-o", str(out),
                 "--set", "output.times=[0,0.1]", "--set", "domain.cells=36"]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.attrs["solver_name"] == other
    assert "solver.reconstruction is not used by solver 'lagrangian'; ignored" in capsys.readouterr().err


@pytest.mark.parametrize("command", [["plot"], ["rerun"], ["plot", "--table"]])
def test_unreadable_file_is_bad_input(command, tmp_path, capsys):
    path = tmp_path / "broken.nc"
    path.write_bytes(b"not netCDF")
    assert main(command + [str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"avaflow1d: error: cannot read {path}: ") and err.count("\n") == 1


# -- every command on every file kind: its job, or one line and exit 2 ------------

@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """One file of each kind the package writes, and a netCDF file it did not write."""
    import netCDF4
    import numpy as np
    import xarray as xr

    import avaflow1d
    from avaflow1d.output.io import write_netcdf
    from avaflow1d.output.table import annotate_table
    from avaflow1d.scene import load_scene_dict
    from avaflow1d.sweeps import sweep

    folder = tmp_path_factory.mktemp("kinds")
    doc = scene_doc(CAP, domain__cells=40, output__times=[0.0, 0.5, 1.0], boundaries__left="outflow")
    run = avaflow1d.run(load_scene_dict(doc))
    out = {"run": write_netcdf(run, folder / "run.nc")}
    out["diff"] = write_netcdf(avaflow1d.compare(run, run), folder / "diff.nc")
    out["exact-diff"] = write_netcdf(avaflow1d.compare(run, exact=True), folder / "exact.nc")
    out["sweep"] = str(folder / "sweep.nc")
    sweep(load_scene_dict(doc), ["material.basal_friction=25:30:2"], workers=0, output=out["sweep"],
          progress=False)
    rows = {"problem": ["cap"], "solver": ["noc"], "reconstruction": ["minmod"], "cells": [40],
            "error": [1e-2], "wall_time": [0.1], "status": ["success"]}
    table = xr.Dataset({k: ("run", np.asarray(v)) for k, v in rows.items()})
    out["table"] = write_netcdf(annotate_table(table), folder / "table.nc")
    other = folder / "other.nc"
    with netCDF4.Dataset(other, "w") as nc:
        nc.createDimension("t", 3)
        nc.createVariable("foo", "f8", ("t",))[:] = [1.0, 2.0, 3.0]
    out["other"] = str(other)
    return {k: str(v) for k, v in out.items()}


REFUSED = [
    (["plot"], "sweep", "is a sweep file (written by avaflow1d sweep); avaflow1d plot takes a run file"),
    (["plot"], "diff", "is a diff file (written by avaflow1d diff); avaflow1d plot takes a run file"),
    (["plot"], "exact-diff", "is a diff file against an exact solution"),
    (["plot"], "table", "is a benchmark table (written by avaflow1d bench); avaflow1d plot takes a run file "
                        "(draw it with --table)"),
    (["plot"], "other", "is not a file written by avaflow1d; avaflow1d plot takes a run file"),
    (["plot", "--table"], "run", "is a run file (written by avaflow1d run); avaflow1d plot --table takes a "
                                 "benchmark table (plot it without --table)"),
    (["plot", "--table"], "sweep", "is a sweep file (written by avaflow1d sweep); avaflow1d plot --table"),
    (["plot", "--table"], "other", "is not a file written by avaflow1d"),
    (["diff"], "sweep", "is a sweep file (written by avaflow1d sweep); avaflow1d diff takes a run file"),
    (["diff"], "diff", "is a diff file (written by avaflow1d diff); avaflow1d diff takes a run file"),
    (["diff"], "table", "is a benchmark table"),
    (["diff"], "other", "is not a file written by avaflow1d"),
    (["diff", "--exact"], "sweep", "is a sweep file"),
    (["rerun"], "sweep", "is a sweep file (written by avaflow1d sweep); avaflow1d rerun takes a run file"),
    (["rerun"], "exact-diff", "is a diff file against an exact solution"),
    (["rerun"], "other", "is not a file written by avaflow1d"),
]


@pytest.mark.parametrize("command, kind, message", REFUSED, ids=[" ".join(c) + " " + k for c, k, _ in REFUSED])
def test_a_command_refuses_a_file_kind_it_does_not_take(command, kind, message, files, tmp_path, capsys):
    args = list(command)
    if command == ["diff"]:
        args += [files[kind], files["run"]]
    elif command == ["plot"]:
        args += [files[kind], "-o", str(tmp_path / "fig"), "--no-animation"]
    elif command == ["plot", "--table"]:
        args += [files[kind], "-o", str(tmp_path / "fig")]
    else:
        args += [files[kind]]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"avaflow1d: error: {files[kind]} "), err
    assert message in err
    assert not list(tmp_path.iterdir())  # nothing drawn


def test_each_command_does_its_job_on_the_kinds_it_takes(files, tmp_path, capsys):
    assert main(["plot", files["run"], "-o", str(tmp_path / "run"), "--no-animation"]) == 0
    assert (tmp_path / "run_profiles.png").exists()
    assert main(["plot", "--table", files["table"], "-o", str(tmp_path / "table")]) == 0
    assert (tmp_path / "table.png").exists()
    assert main(["diff", files["run"], files["run"], "-q"]) == 0
    assert main(["diff", files["run"], "--exact", "-q"]) == 0
    assert main(["rerun", files["run"], "-q"]) == 0


# -- output folders: one rule for every command -----------------------------------

def _no_run(monkeypatch):
    """Make any simulation an error, to show that a refusal comes before the work."""
    import avaflow1d.driver

    def refuse(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(avaflow1d.driver, "integrate", refuse)


def _outputs(files, scene, where):
    return [
        ["run", scene, "-q", "-o", f"{where}/out.nc"],
        ["run", scene, "-q", "-o", "ok.nc", "--plot", f"{where}/out.png"],
        ["plot", files["run"], "--no-animation", "-o", f"{where}/fig"],
        ["plot", "--table", files["table"], "-o", f"{where}/fig"],
        ["diff", files["run"], files["run"], "-q", "-o", f"{where}/diff.nc"],
        ["rerun", files["run"], "-q", "-o", f"{where}/rerun.nc"],
        ["sweep", scene, "--vary", "material.basal_friction=25:30:2", "--workers", "0", "-q",
         "-o", f"{where}/sweep.nc"],
    ]


def test_output_folders_are_created_before_the_work(files, tmp_path, write_scene, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = str(write_scene(scene_doc(CAP, domain__cells=40, output__times=[0.0, 0.5],
                                      boundaries__left="outflow")))
    for i, args in enumerate(_outputs(files, scene, "PLACE")):
        where = tmp_path / f"new{i}" / "deeper"
        args = [a.replace("PLACE", str(where)) for a in args]
        assert main(args) == 0, args
        assert where.is_dir() and list(where.iterdir()), args


def test_an_output_folder_that_cannot_be_made_is_refused_first(files, tmp_path, write_scene, monkeypatch,
                                                                 capsys):
    monkeypatch.chdir(tmp_path)
    scene = str(write_scene(scene_doc(CAP, domain__cells=40, output__times=[0.0, 0.5],
                                      boundaries__left="outflow")))
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    _no_run(monkeypatch)
    for args in _outputs(files, scene, str(blocker / "sub")) + [
            ["bench", "--quick", "-o", str(blocker / "sub")],
            ["plot", "--paper", str(blocker / "sub"), "--no-animation"]]:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("avaflow1d: error: cannot create the "), (args, err)
        assert "a_file/sub" in err
    assert not (tmp_path / "ok.nc").exists()


def test_an_output_file_that_is_a_folder_is_refused(tmp_path, write_scene, capsys):
    scene = str(write_scene(scene_doc(CAP, output__times=[0.0, 0.5])))
    assert main(["run", scene, "-o", str(tmp_path)]) == 2
    assert f"netCDF file {tmp_path} is a folder, expected a file name" in capsys.readouterr().err


# -- run until rest -----------------------------------------------------------------

DAM = {
    "scene": {"units": "physical", "title": "dam break on flat ground"},
    "domain": {"x_min": "0 m", "x_max": "150 m", "cells": 150},
    "topography": {"kind": "plane", "inclination": "0 deg"},
    "material": {"basal_friction": "20 deg", "internal_friction": "30 deg"},
    "release": {"kind": "table", "points": {"x": [0.0, 20.0, 20.001], "h": [4.0, 4.0, 0.0], "units": "m"}},
    "boundaries": {"left": "wall", "right": "free"},
    "output": {"every": "5 s", "until": "rest", "rest_span": "2 s", "t_max": "300 s"},
}


def test_run_until_rest_writes_the_deposit(tmp_path, write_scene, capsys):
    out = tmp_path / "dam.nc"
    assert main(["run", str(write_scene(DAM)), "-o", str(out), "--solver", "noc"]) == 0
    printed = capsys.readouterr().out
    with xr.open_dataset(out) as ds:
        a = ds.attrs
        assert a["run_stop_reason"] == "rest" and a["run_rest_span"] == 2.0
        rest = a["run_rest_time"]
        assert 0.0 < rest < 100.0
        times = ds.time.values
        assert times[-1] == rest + 2.0 and set(times[:-1]) <= {5.0 * i for i in range(61)}
        assert float(abs(ds.u[-1]).max()) == 0.0 and float(abs(ds.m[-1]).max()) == 0.0
        assert float(ds.x_front[-1]) < 150.0
    assert f"avaflow1d: at rest (every velocity exactly 0) since t = {rest:.6g}; stopped after a rest span of 2" \
        in printed
    # Without rest by the safety end time: said on stderr and in the file.
    short = write_scene(scene_doc(DAM, output__t_max="2 s"), "short.toml")
    assert main(["run", str(short), "-q", "-o", str(tmp_path / "short.nc")]) == 0
    assert capsys.readouterr().err.startswith("avaflow1d: warning: not at rest by the safety end time t = 2")
    with xr.open_dataset(tmp_path / "short.nc") as ds:
        assert ds.attrs["run_stop_reason"] == "t_max" and np.isnan(ds.attrs["run_rest_time"])


def test_a_sweep_refuses_to_run_until_rest(tmp_path, write_scene, capsys):
    scene = write_scene(scene_doc(CAP, output__until="rest", output__rest_span=1.0))
    out = tmp_path / "sweep.nc"
    assert main(["sweep", str(scene), "--vary", "material.basal_friction=25:30:2", "--workers", "0",
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'output.until: "rest" cannot be swept: members share one set of output times' in err
    assert not out.exists()


@pytest.mark.parametrize("command", ["run", "rerun", "plot --paper", "sweep"])
def test_every_command_that_runs_says_when_it_compiles(command, tmp_path, write_scene, monkeypatch):
    """run, rerun, plot --paper and sweep hand `announce` to their runs (and -q silences it)."""
    import avaflow1d.driver
    from avaflow1d.compiling import announce

    heard, real_run = [], avaflow1d.driver.run

    def run(scene, *args, on_compile=None, **kwargs):
        heard.append(on_compile)
        return real_run(scene, *args, on_compile=on_compile, **kwargs)

    configs = tmp_path / "configs"
    configs.mkdir()
    scene = write_scene(scene_doc(CAP, domain__cells=40, output__times=[0.0, 0.2]), "configs/cap.toml")
    out = tmp_path / "cap.nc"
    assert main(["run", str(scene), "-q", "-o", str(out)]) == 0
    monkeypatch.setattr(avaflow1d.driver, "run", run)
    argv = {"run": ["run", str(scene), "-o", str(out)],
            "rerun": ["rerun", str(out)],
            "plot --paper": ["plot", "--paper", str(tmp_path / "figures"), "--configs", str(configs),
                             "--no-animation"],
            "sweep": ["sweep", str(scene), "--vary", "solver.cfl=0.2,0.3", "--workers", "0",
                      "-o", str(tmp_path / "sweep.nc")]}[command]
    assert main(argv) == 0
    assert heard and all(h is announce for h in heard)
    if command != "plot --paper":   # plot has no -q
        heard.clear()
        assert main(argv + ["-q"] + (["--restart"] if command == "sweep" else [])) == 0
        assert heard and all(h is None for h in heard)
