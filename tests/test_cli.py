"""The command line: run, solvers, help, progress, failures."""

import subprocess
import sys

import pytest
import xarray as xr

from avaflow1d.cli import main
from avaflow1d.solvers.noc import Noc
from conftest import CAP, CONFIGS, scene_doc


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


def test_failed_run_writes_what_it_had(tmp_path, monkeypatch, write_scene, capsys):
    original = Noc.check

    def failing(self, state, t):
        if t > 0.6:
            state.h[3] = -1.0
        return original(self, state, t)

    monkeypatch.setattr(Noc, "check", failing)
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
