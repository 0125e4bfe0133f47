"""Dataset diffs (API and CLI), remapping, shock positions, reproducible reruns."""

import json

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.cli import main
from avaflow1d.comparison import compare, exact_dataset, format_table, remap, shock_position
from avaflow1d.exact import exact_solution
from avaflow1d.output.io import write_netcdf
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import solvers
from scenes import CAP, SHOCK, scene_doc

TIMES = [0.0, 1.0, 2.0]


def _cap(**changes):
    # An outflow end upslope, where the cap's smeared tail reaches the first cell:
    # these tests are about diffs; the boundary rule has tests/test_boundaries.py.
    return load_scene_dict(scene_doc(CAP, **{"output__times": TIMES, "boundaries__left": "outflow", **changes}))


@pytest.fixture(scope="module")
def cap_central():
    return avaflow1d.run(_cap())


@pytest.fixture(scope="module")
def cap_minmod():
    return avaflow1d.run(_cap(solver__reconstruction="minmod"))


@pytest.fixture(scope="module")
def shock():
    return avaflow1d.run(load_scene_dict(SHOCK))


@pytest.fixture(scope="module")
def files(tmp_path_factory, cap_central, cap_minmod, shock):
    folder = tmp_path_factory.mktemp("runs")
    return {name: str(write_netcdf(ds, folder / f"{name}.nc"))
            for name, ds in [("central", cap_central), ("minmod", cap_minmod), ("shock", shock)]}


def _e84(ds):
    """E (84) computed here: sum |h - hbar| / sum hbar against exact cell averages."""
    scene = load_scene_dict(json.loads(ds.attrs["scene_json"]))
    exact = exact_solution(scene)
    edges = scene.domain.edges
    out = []
    for i, t in enumerate(ds.time.values):
        hbar, _ = exact.cell_averages(edges, t)
        out.append(np.abs(ds.h.values[i] - hbar).sum() / hbar.sum())
    return np.array(out)


# -- remap and shock detection --------------------------------------------------


def test_remap_conserves_mass():
    rng = np.random.default_rng(7)
    fine = np.linspace(0.0, 36.0, 401)
    h = rng.uniform(0.0, 1.0, (3, 400))
    coarse = np.linspace(-1.0, 37.0, 91)  # covers the fine cells, edges not aligned
    out = remap(h, fine, coarse)
    mass_fine = (h * np.diff(fine)).sum(axis=1)
    mass_coarse = (out * np.diff(coarse)).sum(axis=1)
    np.testing.assert_allclose(mass_coarse, mass_fine, rtol=1e-13, atol=0)
    np.testing.assert_allclose(remap(np.ones(400), fine, np.linspace(0, 36, 91)), 1.0, rtol=1e-13)
    np.testing.assert_allclose(remap(h, fine, fine), h, rtol=1e-12, atol=1e-13)


def test_shock_position_of_a_step_and_none_for_a_cap():
    x = (np.arange(200) + 0.5) * 0.1
    h = np.where(x < 12.34, 0.3, 0.9)
    assert abs(shock_position(x, h) - 12.34) < 0.1
    cap = np.clip(1.0 - ((x - 10.0) / 4.0) ** 2, 0.0, None)
    assert np.isnan(shock_position(x, cap))


# -- diffs ----------------------------------------------------------------------


def test_run_against_itself_is_zero(cap_central, files, capsys):
    diff = compare(cap_central, cap_central)
    for name in ("h_l1", "h_max", "m_l1", "m_max", "mass_diff", "x_front_diff", "x_tail_diff"):
        np.testing.assert_array_equal(diff[name].values, 0.0)
    assert diff.attrs["tolerance_exceeded"] == 0 and diff.attrs["remapped"] == "none"
    assert main(["diff", files["central"], files["central"]]) == 0
    assert "within tolerance 0" in capsys.readouterr().out


def test_reconstructions_differ_by_known_amounts(cap_central, cap_minmod, files, tmp_path, capsys):
    diff = avaflow1d.compare(cap_central, cap_minmod)
    dx = 0.32 / 0.9
    dh = cap_central.h.values - cap_minmod.h.values
    dm = cap_central.m.values - cap_minmod.m.values
    np.testing.assert_allclose(diff.h_l1.values, dx * np.abs(dh).sum(axis=1), rtol=1e-12)
    np.testing.assert_allclose(diff.m_max.values, np.abs(dm).max(axis=1), rtol=1e-12)
    np.testing.assert_allclose(diff.mass_diff.values, cap_central.mass.values - cap_minmod.mass.values)
    np.testing.assert_allclose(diff.x_front_diff.values,
                               cap_central.x_front.values - cap_minmod.x_front.values)
    assert diff.h_l1.values[0] == 0.0 and diff.h_l1.values[-1] > 1e-2  # same start, then apart
    assert diff.attrs["tolerance_exceeded"] == 1
    out = tmp_path / "diff.nc"
    assert main(["diff", files["central"], files["minmod"], "-o", str(out)]) == 1
    table = capsys.readouterr().out
    assert "exceeds tolerance 0" in table and len(table.splitlines()) == 2 + len(TIMES) + 1
    with xr.open_dataset(out) as again:
        np.testing.assert_allclose(again.h_max.values, diff.h_max.values, rtol=0)
    big = float(diff.attrs["max_difference"]) * 1.01
    assert main(["diff", files["central"], files["minmod"], "--tolerance", str(big), "-q"]) == 0


def test_run_against_its_exact_cap(cap_central, files, capsys):
    diff = compare(cap_central, exact=True)
    np.testing.assert_allclose(diff.h_rel_l1.values, _e84(cap_central), rtol=1e-12, atol=1e-16)
    assert 1e-3 < diff.h_rel_l1.values[-1] < 5e-2
    exact = exact_solution(load_scene_dict(json.loads(cap_central.attrs["scene_json"])))
    np.testing.assert_allclose(diff.x_front_b.values, exact.front(np.array(TIMES)), rtol=1e-12)
    assert np.isnan(diff.x_shock_a.values).all()
    assert diff.attrs["tolerance_exceeded"] == 0  # no tolerance: an exact diff reports only
    assert main(["diff", files["central"], "--exact"]) == 0
    assert "E (84)" in capsys.readouterr().out
    assert main(["diff", files["central"], "--exact", "--tolerance", "1e-4", "-q"]) == 1
    assert main(["diff", files["central"], "--exact", "--tolerance", "0.1", "-q"]) == 0


def test_run_against_its_exact_shock(shock, files):
    diff = compare(files["shock"], exact=True)
    exact = exact_solution(load_scene_dict(SHOCK))
    np.testing.assert_allclose(diff.x_shock_b.values, exact.position(shock.time.values), rtol=1e-12)
    dx = 36.0 / 90
    assert np.all(np.abs(diff.x_shock_diff.values) < dx)  # captured within a cell
    np.testing.assert_allclose(diff.h_rel_l1.values, _e84(shock), rtol=1e-12, atol=1e-16)


def test_different_grids_remap_to_the_coarser(cap_central):
    fine = avaflow1d.run(_cap(domain__cells=300))
    diff = compare(fine, cap_central)
    assert diff.attrs["grid"] == "b" and diff.attrs["remapped"] == "a" and diff.sizes["x"] == 100
    width = np.diff(diff.x_bounds.values, axis=1)[:, 0]
    np.testing.assert_allclose((diff.h_a.values * width).sum(axis=1), fine.mass.values, rtol=1e-13)
    assert diff.h_l1.values[0] < 1e-13  # the same cap, averaged onto coarse cells
    assert diff.h_l1.values[-1] > 0.0


def test_common_output_times_only(cap_central):
    other = avaflow1d.run(_cap(output__times=[0.0, 0.5, 2.0]))
    diff = compare(cap_central, other)
    np.testing.assert_array_equal(diff.time.values, [0.0, 2.0])
    late = avaflow1d.run(_cap(output__times=[0.5]))
    with pytest.raises(ValueError, match="share no output time"):
        compare(cap_central, late)


def test_exact_needs_an_exact_solution(cap_central, files, write_scene, capsys):
    runout = avaflow1d.run(_cap(output__times=[0.0, 0.5], topography__kind="runout",
                                topography__transition_start=10.0, topography__transition_end=14.0))
    with pytest.raises(ValueError, match="no exact solution"):
        exact_dataset(runout)
    assert main(["diff", files["central"], files["minmod"], "--exact"]) == 2
    assert main(["diff", files["central"]]) == 2
    capsys.readouterr()


@pytest.mark.parametrize("solver", list(solvers), ids=str)
def test_backends_agree_on_the_cap(cap_central, solver):
    """Every registered backend against noc on the cap: the same cap to within its error."""
    other = avaflow1d.run(_cap(), solver=solver)
    diff = compare(cap_central, other)
    assert diff.attrs["solver_b"] == solver and diff.sizes["time"] == len(TIMES)
    for name in ("h_l1", "m_l1", "h_max", "m_max", "mass_diff"):
        assert np.isfinite(diff[name].values).all(), name
    # Both approximate the same exact cap: they differ by at most their errors.
    bound = _e84(cap_central) + compare(other, exact=True).h_rel_l1.values
    assert np.all(diff.h_rel_l1.values <= bound * (1 + 1e-9) + 1e-12)
    if solver == "noc":
        assert diff.attrs["max_difference"] == 0.0
    assert format_table(diff).count("\n") == 2 + len(TIMES)


@pytest.mark.skipif(not {"noc-ft", "lagrangian"} <= set(solvers),
                    reason="needs the noc-ft and lagrangian backends")
def test_noc_ft_against_lagrangian_on_the_cap(tmp_path, capsys):
    runs = {}
    for solver in ("noc-ft", "lagrangian"):
        runs[solver] = write_netcdf(avaflow1d.run(_cap(), solver=solver), tmp_path / f"{solver}.nc")
    diff = compare(runs["noc-ft"], runs["lagrangian"])
    assert (diff.attrs["solver_a"], diff.attrs["solver_b"]) == ("noc-ft", "lagrangian")
    assert diff.h_l1.values[-1] > 0.0
    np.testing.assert_allclose(diff.mass_diff.values, 0.0, atol=1e-9)  # both conserve mass
    assert main(["diff", str(runs["noc-ft"]), str(runs["lagrangian"])]) == 1
    assert "noc-ft" in capsys.readouterr().out


# -- reproducibility --------------------------------------------------------------


def test_same_scene_rerun_is_bitwise_identical(cap_central):
    again = avaflow1d.run(_cap())
    assert again.h.values.tobytes() == cap_central.h.values.tobytes()
    assert again.m.values.tobytes() == cap_central.m.values.tobytes()


def test_rerun_command(files, tmp_path, capsys):
    assert main(["rerun", files["minmod"]]) == 0
    assert "within tolerance 0" in capsys.readouterr().out
    with xr.open_dataset(files["minmod"]) as ds:
        tampered = ds.load()
    tampered["h"].values[-1, 50] += 1e-12
    path = write_netcdf(tampered, tmp_path / "tampered.nc")
    assert main(["rerun", str(path), "-q"]) == 1
    no_provenance = tampered.copy()
    no_provenance.attrs = {k: v for k, v in tampered.attrs.items() if k != "scene_json"}
    bare = write_netcdf(no_provenance, tmp_path / "bare.nc")
    assert main(["rerun", str(bare)]) == 2
    assert "no provenance" in capsys.readouterr().err


# -- runs that stopped differently, bad tolerances, scenes the exact solution does not describe --


def test_a_failed_run_against_a_successful_one_fails(cap_central, files, tmp_path, monkeypatch, fail_noc_after,
                                                     capsys):
    fail_noc_after(1.5)
    failed = avaflow1d.run(_cap(), raise_on_failure=False)
    monkeypatch.undo()
    assert failed.attrs["run_status"] == "failed" and 1.0 < float(failed.time[-1]) < 2.0
    path = write_netcdf(failed, tmp_path / "failed.nc")
    # Before: compared at t = 0 and 1 only, "within tolerance", exit 0.
    diff = compare(path, files["central"])
    assert diff.attrs["stopped_differently"] == 1 and diff.attrs["tolerance_exceeded"] == 1
    assert diff.attrs["max_difference"] == 0.0  # the common times agree
    assert diff.attrs["stop_note"].startswith(f"the runs stopped at different times: a at t = "
                                              f"{float(failed.time[-1]):.6g}, b at t = 2 (a (failed.nc) failed (")
    assert main(["diff", str(path), files["central"]]) == 1
    table = capsys.readouterr().out
    assert "the runs stopped at different times" in table
    assert main(["diff", str(path), files["central"], "-q", "--tolerance", "1"]) == 1
    assert "the runs stopped at different times" in capsys.readouterr().err
    # Against its exact solution it fails as well; against itself it is a rerun of a failure.
    assert main(["diff", str(path), "--exact", "-q"]) == 1
    same = compare(path, path)
    assert same.attrs["stopped_differently"] == 0 and same.attrs["tolerance_exceeded"] == 0
    assert same.attrs["stop_note"].startswith("both runs failed at t = ")


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "-0.5", "abc"])
@pytest.mark.parametrize("command", ["diff", "rerun"])
def test_a_tolerance_must_be_a_finite_number_not_below_zero(value, command, files, capsys):
    args = [command, files["central"]] + ([files["central"]] if command == "diff" else [])
    with pytest.raises(SystemExit) as stop:   # argparse's exit, as for any bad argument
        main(args + ["--tolerance", value])
    assert stop.value.code == 2
    err = capsys.readouterr().err.splitlines()[-1]
    expected = f"{value!r} is not a number" if value == "abc" else f"{value!r}: expected a finite number >= 0"
    assert err == f"avaflow1d: error: argument --tolerance: {expected}"


def test_exact_only_where_the_similarity_solution_describes_the_scene(tmp_path, capsys):
    from avaflow1d.comparison import described_solution

    # A cap released at rest on 40 degrees with delta = 38: it spreads faster than it
    # slides, so its tail moves upslope, where friction turns round.
    at_rest = _cap(release__velocity=0.0, material__basal_friction=38.0, material__internal_friction=38.0)
    solution, reason = described_solution(at_rest, 2.0)
    assert solution is None and reason.startswith("the cap's tail moves upslope (u = -")
    exact = exact_solution(at_rest)
    assert exact is not None and np.min(exact.centre_velocity(1.0) - exact.spread_rate(1.0)) < 0
    ds = avaflow1d.run(at_rest)
    path = write_netcdf(ds, tmp_path / "at_rest.nc")
    with pytest.raises(ValueError, match="no exact solution describes the scene of this run: the cap's tail"):
        compare(ds, exact=True)
    assert main(["diff", str(path), "--exact"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the cap's tail moves upslope" in err
    # The paper's cap (released at 1.2 downslope) and a frictionless cap at rest are described.
    assert described_solution(_cap(), 8.0)[0] is not None
    frictionless = _cap(release__velocity=0.0, material__basal_friction=0.0, material__internal_friction=0.0)
    assert described_solution(frictionless, 2.0)[0] is not None
    upslope = load_scene_dict(scene_doc(SHOCK, release__left_u=-0.2))
    assert described_solution(upslope, 6.0)[0] is None or exact_solution(upslope) is None
