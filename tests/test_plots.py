"""Figures: files exist and are real, non-blank images; the plot command."""

import os
import shutil

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d import plot
from avaflow1d.cli import main
from avaflow1d.output.io import write_netcdf
from avaflow1d.scene import load_scene_dict
from scenes import CAP, SHOCK, scene_doc, to_toml

PIL = pytest.importorskip("PIL.Image")


def assert_image(path, min_size=(400, 300), frames=None):
    """A decodable image of at least `min_size` pixels that is not one flat colour."""
    assert os.path.getsize(path) > 1000, path
    with PIL.open(path) as im:
        im.load()
        assert im.size[0] >= min_size[0] and im.size[1] >= min_size[1], im.size
        if frames is not None:
            assert im.n_frames == frames
        rgb = np.asarray(im.convert("RGB"))
    assert (rgb / 255.0).std() > 0.05, f"{path} looks blank"
    # More than a handful of colours: lines, text and fills were drawn.
    packed = (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
    assert np.unique(packed).size > 20


@pytest.fixture(scope="module")
def cap():
    # An outflow end upslope, where the smeared tail reaches the first cell (the
    # boundary rule has tests/test_boundaries.py).
    return avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.5, 1.0, 1.5, 2.0],
                                                   boundaries__left="outflow")))


@pytest.fixture(scope="module")
def shock():
    return avaflow1d.run(load_scene_dict(scene_doc(SHOCK, output__times=[0.0, 1.0, 2.0, 3.0])))


def _no_temporaries(folder):
    assert not [f for f in os.listdir(folder) if f.startswith(".")], os.listdir(folder)


def test_profiles_over_the_bed(cap, tmp_path):
    path = plot.plot_profiles(cap, tmp_path / "p.png")
    assert_image(path, (800, 600))
    _no_temporaries(tmp_path)


def test_xt_diagram_with_tracks(shock, tmp_path):
    assert_image(plot.plot_xt(shock, tmp_path / "xt.png"))


def test_margins_against_exact(cap, shock, tmp_path):
    assert_image(plot.plot_margins(cap, tmp_path / "cap.png"))
    assert_image(plot.plot_margins(shock, tmp_path / "shock.png"))


def test_animation_gif(cap, tmp_path):
    written = plot.animate(cap, tmp_path / "cap.gif", mp4=False)
    assert written == [os.fspath(tmp_path / "cap.gif")]
    assert_image(written[0], frames=cap.sizes["time"])
    _no_temporaries(tmp_path)


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_animation_mp4(cap, tmp_path):
    written = plot.animate(cap, tmp_path / "cap.gif")
    mp4 = tmp_path / "cap.mp4"
    assert os.fspath(mp4) in written and mp4.stat().st_size > 1000


def test_work_precision_plot(tmp_path):
    rows = []
    for problem in ("cap", "shock"):
        for recon, scale in (("minmod", 2.0), ("central", 1.0)):
            for cells in (50, 100, 200):
                rows.append((problem, "noc", recon, cells, scale * cells ** -2.0, 1e-4 * cells ** 1.5))
    problem, solver, recon, cells, error, wall = (np.array(c) for c in zip(*rows))
    table = xr.Dataset({"problem": ("run", problem), "solver": ("run", solver),
                        "reconstruction": ("run", recon), "cells": ("run", cells),
                        "error": ("run", error), "wall_time": ("run", wall)})
    path = plot.plot_work_precision(table, tmp_path / "wp.png")
    assert_image(path, (800, 400))
    from avaflow1d.output.table import annotate_table

    nc = write_netcdf(annotate_table(table), tmp_path / "table.nc")
    assert main(["plot", "--table", str(nc), "-o", str(tmp_path / "wp2")]) == 0
    assert_image(tmp_path / "wp2.png", (800, 400))


def test_plot_command(cap, tmp_path, capsys):
    nc = write_netcdf(cap, tmp_path / "cap.nc")
    assert main(["plot", str(nc), "--no-animation"]) == 0  # the animation: test_animation_gif
    printed = capsys.readouterr().out
    for name in ("cap_profiles.png", "cap_xt.png", "cap_margins.png"):
        assert_image(tmp_path / name)
        assert name in printed
    assert main(["plot"]) == 2
    assert main(["plot", str(tmp_path / "missing.nc")]) == 2


def test_paper_figures_pick_up_every_config(tmp_path):
    configs = tmp_path / "configs"
    configs.mkdir()
    (configs / "a_cap.toml").write_text(to_toml(scene_doc(CAP, domain__cells=60, output__times=[0.0, 1.0],
                                                                   boundaries__left="outflow")))
    (configs / "b_shock.toml").write_text(to_toml(scene_doc(SHOCK, domain__cells=45, output__times=[0.0, 1.0])))
    out = tmp_path / "figures"
    runs = tmp_path / "runs"
    assert main(["plot", "--paper", str(out), "--configs", str(configs), "--runs", str(runs),
                 "--no-animation"]) == 0
    for stem in ("a_cap", "b_shock"):
        for suffix in ("_profiles.png", "_xt.png", "_margins.png"):
            assert_image(out / f"{stem}{suffix}")
        with xr.open_dataset(runs / f"{stem}.nc") as ds:
            assert ds.sizes["time"] == 25  # dense output times for the x-t diagram


def test_no_exact_curve_where_the_exact_solution_does_not_describe_the_run():
    from avaflow1d.plot import _exact

    doc = scene_doc(CAP, output__times=[0.0, 1.0], boundaries__left="outflow")
    assert _exact(avaflow1d.run(load_scene_dict(doc))) is not None
    # Released at rest on 40 degrees with delta = 38: the tail moves upslope.
    at_rest = scene_doc(doc, release__velocity=0.0, material__basal_friction=38.0,
                        material__internal_friction=38.0)
    assert _exact(avaflow1d.run(load_scene_dict(at_rest))) is None


def test_paper_figures_say_which_run_failed(tmp_path, fail_noc_after, capsys):
    fail_noc_after(0.5)
    configs = tmp_path / "configs"
    configs.mkdir()
    (configs / "a_cap.toml").write_text(to_toml(scene_doc(CAP, domain__cells=60, output__times=[0.0, 1.0],
                                                          boundaries__left="outflow")))
    assert main(["plot", "--paper", str(tmp_path / "figures"), "--configs", str(configs),
                 "--no-animation"]) == 3
    out = capsys.readouterr().out
    assert "a_cap: run failed, the figures show what was computed: a negative thickness" in out
    assert_image(tmp_path / "figures" / "a_cap_profiles.png")
