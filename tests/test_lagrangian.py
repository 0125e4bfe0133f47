"""The Lagrangian moving-mesh backend (docs/lagrangian.md): Table I, dam-break fronts,
boundaries, rest, shocks, failures, friction."""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.comparison import material_cell_errors
from avaflow1d.errors import SceneError, SimulationFailed
from avaflow1d.scene import load_scene, load_scene_dict
from avaflow1d.solvers import Problem
from avaflow1d.solvers.lagrangian import (Ends, Lagrangian, LagrangianState, kick, margin_slope,
                                          node_gradients, reconstruct, remap, remap_hermite)
from scenes import CAP, CONFIGS, DAM_BREAK, PHYSICAL, scene_doc

TABLE_TIMES = [1.0, 2.0, 4.0, 6.0, 8.0]
#: The paper's Table I, Lagrangian columns (scale 1e-4; docs/lagrangian.md).
PAPER = {
    16: [17.130, 17.764, 18.888, 19.474, 19.526],
    32: [2.937, 3.664, 4.413, 4.658, 4.830],
}
V_SHOCK = -0.50741585


def cap_run(cells, dt=1e-3, times=TABLE_TIMES, **solver):
    doc = scene_doc(CAP, output__times=list(times), solver__name="lagrangian",
                    solver__reconstruction=None, solver__cells=cells, solver__dt=dt)
    if dt is None:
        doc["solver"].pop("dt", None)
    doc["solver"].update(solver)
    scene = load_scene_dict(doc)
    return scene, avaflow1d.run(scene)


def table1_errors(scene, ds):
    """E (84) on the material cells, against exact cell averages and centre values."""
    return material_cell_errors(ds, avaflow1d.exact_solution(scene))


@pytest.fixture(scope="module")
def table1():
    """The published scheme (paper_scheme = true), the one Table I is of."""
    out = {}
    for n in (16, 32, 64):
        scene, ds = cap_run(n, paper_scheme=True)
        out[n] = (scene, ds) + table1_errors(scene, ds)
    return out


@pytest.fixture(scope="module")
def table1_default():
    out = {}
    for n in (16, 32, 64):
        scene, ds = cap_run(n)
        out[n] = (scene, ds) + table1_errors(scene, ds)
    return out


# Measured, not reachable with initial data per (80) (see docs/lagrangian.md): the paper's
# early Lag columns grow in time, ours are flat at 1/(2 N^2).  The assertion is the paper's
# figure; these cases are expected to fail until the discrepancy is resolved.
_UNREACHED = {(16, 1.0): "19.19 vs 17.13 (+12 %)", (32, 1.0): "4.85 vs 2.937 (+65 %)",
              (32, 2.0): "4.87 vs 3.664 (+33 %)", (32, 4.0): "4.88 vs 4.413 (+10.5 %)"}


def _paper_cases():
    for n in (16, 32):
        for i, t in enumerate(TABLE_TIMES):
            marks = ()
            if (n, t) in _UNREACHED:
                marks = pytest.mark.xfail(strict=True, reason="measured " + _UNREACHED[n, t])
            yield pytest.param(n, i, id=f"Lag{n}-t{t:g}", marks=marks)


@pytest.mark.parametrize("n, i", list(_paper_cases()))
def test_table1_centre_measure_reproduces_paper(table1, n, i):
    centre = table1[n][3]
    assert centre[i] * 1e4 == pytest.approx(PAPER[n][i], rel=0.10)


@pytest.mark.parametrize("n", [16, 32])
def test_table1_average_measure_at_or_below_paper(table1, n):
    average = table1[n][2]
    assert np.all(average * 1e4 <= np.array(PAPER[n]))


@pytest.mark.parametrize("measure", [2, 3], ids=["average", "centre"])
def test_table1_orders(table1, measure):
    e16, e32, e64 = (table1[n][measure] for n in (16, 32, 64))
    assert np.all(np.log2(e16 / e32) >= 1.9), np.log2(e16 / e32)
    assert np.all(np.log2(e32 / e64) >= 1.9), np.log2(e32 / e64)


@pytest.mark.parametrize("n, tol", [(32, 2e-2), (64, 5e-3)])
def test_table1_margins_at_t8(table1, n, tol):
    scene, ds = table1[n][:2]
    cap = avaflow1d.exact_solution(scene)
    assert abs(float(ds.x_front.sel(time=8.0)) - cap.front(8.0)) < tol
    assert abs(float(ds.x_tail.sel(time=8.0)) - cap.tail(8.0)) < tol


def test_paper_scheme_grid_output_is_the_piecewise_constant_remap(table1):
    scene, ds = table1[16][:2]
    np.testing.assert_array_equal(ds.x_front.values, ds.node_x.values[:, -1])
    np.testing.assert_array_equal(ds.x_tail.values, ds.node_x.values[:, 0])
    mass = 4.0 * 3.2 / 3.0
    np.testing.assert_allclose(ds.mass.values, mass, rtol=1e-13)
    b, h = ds.node_x.values[-1], ds.cell_h.values[-1]
    inside, below, above = remap(b, h, scene.domain.edges)
    np.testing.assert_allclose(inside / scene.domain.dx, ds.h.values[-1], rtol=0, atol=1e-15)
    assert below == 0.0 and above == 0.0
    assert ds.node_x.dims == ("time", "node") and ds.cell_h.dims == ("time", "cell")
    assert ds.sizes["node"] == 17 and ds.node_u.attrs["long_name"]


def test_grid_output_is_the_conservative_reconstruction(table1_default):
    scene, ds = table1_default[16][:2]
    np.testing.assert_array_equal(ds.x_front.values, ds.node_x.values[:, -1])
    np.testing.assert_array_equal(ds.x_tail.values, ds.node_x.values[:, 0])
    np.testing.assert_allclose(ds.mass.values, 4.0 * 3.2 / 3.0, rtol=1e-13)
    b, h = ds.node_x.values[-1], ds.cell_h.values[-1]
    volume = h * np.diff(b)
    nodes = reconstruct(b, h, Ends("free", "free"))
    assert np.all(nodes >= 0.0) and nodes[0] == 0.0 and nodes[-1] == 0.0
    inside, below, above = remap_hermite(b, volume, nodes, scene.domain.edges)
    np.testing.assert_allclose(inside / scene.domain.dx, ds.h.values[-1], rtol=0, atol=1e-15)
    assert below == 0.0 and above == 0.0
    # The grid velocity is an h-weighted mean of the nodes' (u linear between them).
    u = ds.node_u.values[-1]
    wet = ds.h.values[-1] > 0.0
    assert np.all(ds.u.values[-1][wet] <= u.max() + 1e-12) and np.all(ds.u.values[-1][wet] >= u.min() - 1e-12)


def test_reconstruction_is_exact_for_a_parabola_on_any_cells():
    rng = np.random.default_rng(3)
    b = np.sort(np.concatenate([[0.0, 2.0], rng.uniform(0.0, 2.0, 9)]))
    F = lambda x: x * x - x ** 3 / 3.0          # h = x (2 - x): zero at both margins
    h = np.diff(F(b)) / np.diff(b)
    nodes = reconstruct(b, h, Ends("free", "free"))
    np.testing.assert_allclose(nodes, b * (2.0 - b), atol=1e-12)
    edges = np.linspace(-0.5, 2.5, 31)
    inside, below, above = remap_hermite(b, np.diff(F(b)), nodes, edges)
    exact = np.diff(F(np.clip(edges, 0.0, 2.0)))
    np.testing.assert_allclose(inside, exact, atol=1e-14)
    assert below == 0.0 and above == pytest.approx(0.0, abs=1e-15)
    # Gradients: exact for the quadratic at every node, the margins included.
    np.testing.assert_allclose(node_gradients(b, h, Ends("free", "free")), 2.0 - 2.0 * b, atol=1e-10)



@pytest.mark.parametrize("w1, w2", [(1.0, 1.0), (5.0, 0.5), (0.2, 3.0)])
def test_margin_slope_is_exact_for_linear_and_quadratic_tips(w1, w2):
    def averages(f):
        s = np.array([0.0, w1, w1 + w2])
        return np.diff(f(s)) / np.diff(s)

    h1, h2 = averages(lambda s: 0.5 * 0.7 * s * s)        # h = 0.7 s
    assert margin_slope(w1, w2, h1, h2) == pytest.approx(0.7, rel=1e-12)
    h1, h2 = averages(lambda s: 0.3 * s ** 3 / 3.0)       # h = 0.3 s^2 (Ritter's tip)
    assert margin_slope(w1, w2, h1, h2) == pytest.approx(0.0, abs=1e-12)


def test_default_scheme_is_exact_for_the_similarity_cap(table1_default):
    """Quadratic h and linear u: gradients and margins exact, only the leapfrog's O(dt^2) is left."""
    for n in (16, 32, 64):
        scene, ds, average, centre = table1_default[n]
        assert np.all(average < 1e-8), (n, average)
        # Against centre values only the parabola's own gap 1/(2 N^2) remains.
        np.testing.assert_allclose(centre, 1.0 / (2.0 * n * n), rtol=0.01)
        cap = avaflow1d.exact_solution(scene)
        for t in TABLE_TIMES:
            assert abs(float(ds.x_front.sel(time=t)) - cap.front(t)) < 1e-7
            assert abs(float(ds.x_tail.sel(time=t)) - cap.tail(t)) < 1e-7


def test_gridded_cap_is_second_order():
    """The h written on the grid (the work-precision measure) at order >= 1.8.

    Before: the piecewise-constant remap, E = 3.39e-2, 1.65e-2, 8.30e-3, 4.13e-3 (order 1.0).
    """
    errors = []
    for n in (100, 200, 400, 800):
        scene = load_scene(CONFIGS / "parabolic_cap.toml",
                           [f"domain.cells={n}", "solver.name=lagrangian", "output.times=[0,8]"])
        ds = avaflow1d.run(scene)
        hbar, _ = avaflow1d.exact_solution(scene).cell_averages(scene.domain.edges, 8.0)
        errors.append(float(np.abs(ds.h.values[-1] - hbar).sum() / hbar.sum()))
        np.testing.assert_allclose(float(ds.mass[-1]), 4.0 * 3.2 / 3.0, rtol=1e-13)
    e = np.array(errors)
    assert e[0] < 1e-3, e
    assert math.log2(e[0] / e[2]) / 2.0 >= 1.8, e
    assert math.log2(e[1] / e[3]) / 2.0 >= 1.8, e


def test_remap_is_exact_for_overlaps():
    b = np.array([0.1, 0.35, 1.2, 1.3])
    h = np.array([2.0, 1.0, 4.0])
    inside, below, above = remap(b, h, np.array([0.2, 0.5, 1.0, 1.25]))
    np.testing.assert_allclose(inside, [0.15 * 2 + 0.15, 0.5, 0.2 + 0.05 * 4])
    assert below == pytest.approx(0.2) and above == pytest.approx(0.05 * 4)


def test_variable_step_leapfrog_is_second_order():
    """Output times off the dt grid force shortened steps; the error stays O(dt^2)."""
    times = [0.37, 1.0, 2.05]
    ref = cap_run(32, 1e-3, times)[1]
    err = [float(abs(cap_run(32, dt, times)[1].node_x - ref.node_x).max()) for dt in (1e-2, 2e-2)]
    assert 3.6 < err[1] / err[0] < 4.4, err
    cfl = cap_run(32, None, times, cfl=0.1)[1]
    assert float(abs(cfl.node_x - ref.node_x).max()) < 1e-4
    assert cfl.attrs["run_steps"] < 150


def test_k_gradient_term_vanishes_on_a_plane_without_switching():
    on = cap_run(16, 1e-2, [1.0])[1]
    off = cap_run(16, 1e-2, [1.0], k_gradient=False)[1]
    np.testing.assert_array_equal(on.node_x.values, off.node_x.values)


# -- the travelling shock (configs/shock.toml): documented, approximate ------------------
def shock_run(viscosity, cells=90, dt=1e-2, paper=True):
    """The travelling shock; by default with the published scheme (the documented table)."""
    scene = load_scene(CONFIGS / "shock.toml",
                       ["solver.name=lagrangian", f"solver.dt={dt!r}", f"solver.viscosity={viscosity!r}",
                        f"solver.cells={cells}", f"solver.paper_scheme={'true' if paper else 'false'}"])
    return avaflow1d.run(scene, raise_on_failure=False)


def shock_measures(ds, t):
    """Position of the first h = 0.6 crossing and the total-variation excess of h."""
    b = ds.node_x.sel(time=t).values
    h = ds.cell_h.sel(time=t).values
    c = 0.5 * (b[1:] + b[:-1])
    j = int(np.flatnonzero(h > 0.6)[0])
    position = c[j - 1] + (0.6 - h[j - 1]) / (h[j] - h[j - 1]) * (c[j] - c[j - 1])
    # A monotone rise to one plateau and fall to 0.9 has TV 2 max(h) - 0.3 - 0.9.
    excess = np.abs(np.diff(h)).sum() - (2.0 * h.max() - 1.2)
    return position, excess


@pytest.fixture(scope="module")
def shocks():
    return {mu: shock_run(mu) for mu in (0.0, 0.02)}


def test_shock_oscillates_without_viscosity_and_less_with_it(shocks):
    pos0, tv0 = shock_measures(shocks[0.0], 6.0)
    pos2, tv2 = shock_measures(shocks[0.02], 6.0)
    assert tv0 > 3.0
    assert tv2 < 0.5 * tv0
    assert float(shocks[0.0].cell_h.sel(time=6.0).max()) > 1.2
    # Known and documented: the velocity form puts the shock at the wrong place.
    exact = 24.0 + 6.0 * V_SHOCK
    assert pos0 - exact > 1.0 and pos2 - exact > 1.0


def test_shock_run_is_deterministic(shocks):
    again = shock_run(0.0)
    for name in ("node_x", "node_u", "cell_h", "h", "m"):
        np.testing.assert_array_equal(again[name].values, shocks[0.0][name].values)


@pytest.mark.parametrize("paper", [True, False], ids=["paper", "default"])
def test_shock_inflow_enters_and_mass_budget_holds(paper, shocks):
    """`inflow` lets the scene's boundary state in (before: none entered, the
    grid upslope of x = 7.9 stayed empty)."""
    ds = shocks[0.0] if paper else shock_run(0.0, paper=False)
    h_in, u_in = 0.3, 1.3148317
    for t in (3.0, 6.0):
        assert float(ds.mass_inflow_left.sel(time=t)) == pytest.approx(h_in * u_in * t, rel=1e-12)
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))
    # The outflow end moves with the material: on the undisturbed plateau the ghost of
    # (82), (4 h_N - h_{N-1})/3, is the plateau; the interior's small waves reach it
    # only through that extrapolation (1e-6 by t = 6).
    assert float(ds.node_x.sel(time=6.0)[-1]) == pytest.approx(36.0 + 6.0 * 0.1, abs=1e-5)
    # What left is the plateau's flux 0.9 x 0.1 x 6, to the small waves that reach the end.
    assert float(ds.mass_inflow_right.sel(time=6.0)) == pytest.approx(-0.6 * 0.9, rel=1e-4)
    # The upslope state is the boundary's, from the boundary on; x_tail is the boundary.
    h = ds.h.sel(time=6.0).values
    np.testing.assert_allclose(h[: int(3.0 / 0.4)], h_in, rtol=1e-9)
    assert float(ds.x_tail.sel(time=6.0)) == 0.0 and float(ds.x_front.sel(time=6.0)) == 36.0


def test_inflow_that_cannot_enter_is_refused():
    doc = scene_doc(CAP, boundaries__left="inflow", solver__name="lagrangian", solver__reconstruction=None)
    doc["release"] = {"kind": "riemann", "position": 17.0, "left_h": 0.4, "left_u": -0.5,
                      "right_h": 0.0, "right_u": 0.0}
    with pytest.raises(SceneError, match=r"^boundaries\.left.*flows out of the domain"):
        avaflow1d.run(load_scene_dict(doc))


def test_default_scheme_damps_shocks_and_says_so(capsys):
    """The compression viscosity is an added pressure, so its shock profiles carry the
    momentum jump conditions: the shock is near the exact one (docs/lagrangian.md), though
    not exactly (the discrete velocity form does not conserve momentum)."""
    ds = shock_run(0.0, paper=False)
    assert ds.attrs["run_status"] == "success"
    pos, tv = shock_measures(ds, 6.0)
    assert tv < 0.2                                     # paper scheme: 5.7
    assert 0.0 < pos - (24.0 + 6.0 * V_SHOCK) < 0.1     # paper scheme: +1.6
    assert float(ds.compression.max()) > 0.5 and ds.compression.attrs["long_name"]
    err = capsys.readouterr().err
    assert err.count("a shock formed") == 1 and "approximate" in err


# -- failures --------------------------------------------------------------------------
def test_inversion_stops_the_run_and_keeps_the_output():
    """The paper's shock with 360 cells and dt = 1e-2, no viscosity: a cell inverts
    (the published scheme; the default one inverts too, at t = 0.37)."""
    ds = shock_run(0.0, cells=360)
    assert ds.attrs["run_status"] == "failed"
    msg = ds.attrs["run_message"]
    assert "inverted" in msg and "cell" in msg and "t = 0.9" in msg, msg
    assert ds.time.values[0] == 0.0 and 0.8 < ds.time.values[-1] < 0.9
    assert ds.attrs["run_last_good_time"] == ds.time.values[-1]
    assert np.all(np.diff(ds.node_x.values[-1]) > 0.0)
    with pytest.raises(SimulationFailed, match="inverted") as info:
        avaflow1d.run(load_scene(CONFIGS / "shock.toml", ["solver.name=lagrangian", "solver.dt=0.01",
                                                          "solver.paper_scheme=true"]))
    assert info.value.dataset is not None


def _backend(**options):
    doc = scene_doc(CAP, solver__name="lagrangian", solver__reconstruction=None)
    return Lagrangian(Problem.from_scene(load_scene_dict(doc)), **options)


def test_forced_inversion_and_nan_name_time_and_place():
    be = _backend()
    state = be.initial_state()
    b = state.b.copy()
    b[5], b[6] = b[6], b[5]
    with pytest.raises(SimulationFailed, match=r"cell 6 inverted.*t = 2\.5") as info:
        be.check(LagrangianState(b, state.u), 2.5)
    assert info.value.time == 2.5 and "cell 6" in info.value.where
    u = state.u.copy()
    u[3] = np.nan
    with pytest.raises(SimulationFailed, match=r"non-finite.*t = 1\.25 at cell boundary 3"):
        be.check(LagrangianState(state.b, u), 1.25)
    be.check(state, 0.0)


# -- friction --------------------------------------------------------------------------
def test_pile_on_a_shallow_slope_stays_exactly_at_rest():
    doc = scene_doc(CAP, topography__inclination=10.0, release__height=0.2, release__velocity=0.0,
                    solver__name="lagrangian", solver__reconstruction=None, solver__dt=1e-2,
                    output__times=[0.0, 1.0, 5.0])
    ds = avaflow1d.run(load_scene_dict(doc))
    assert np.all(ds.node_u.values == 0.0)
    assert np.all(ds.m.values == 0.0)
    np.testing.assert_array_equal(ds.cell_h.values[-1], ds.cell_h.values[0])
    np.testing.assert_array_equal(ds.h.values[-1], ds.h.values[0])


def test_friction_stops_but_never_reverses():
    u = np.array([0.5, 0.01, -0.01, 0.0, -0.5])
    out = kick(u, np.zeros(5), np.full(5, 1.0), 0.1)
    np.testing.assert_array_equal(out, [0.4, 0.0, 0.0, 0.0, -0.4])


# -- units -----------------------------------------------------------------------------
def test_physical_equals_scaled_dimensionless():
    import test_scaling as ts

    d, p = ts.dimensionless(), ts.physical()
    d["solver"] = {"name": "lagrangian", "cfl": 0.4, "cells": 24, "dt": 1e-2, "viscosity": 0.01}
    p["solver"] = {"name": "lagrangian", "cfl": 0.4, "cells": 24, "dt": f"{1e-2 * ts.T!r} s",
                   "viscosity": f"{0.01 * ts.L * ts.L / ts.T!r} m^2/s"}
    a = avaflow1d.run(load_scene_dict(d))
    b = avaflow1d.run(load_scene_dict(p))
    assert "earth_pressure_switching" in a.attrs["active_effects"]
    assert a.attrs["run_steps"] == b.attrs["run_steps"]
    np.testing.assert_allclose(b.node_x.values / ts.L, a.node_x.values, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.node_u.values / ts.U, a.node_u.values, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(b.cell_h.values / ts.H, a.cell_h.values, rtol=1e-10)
    assert b.node_u.attrs["units"] == "m s-1" and a.node_u.attrs["units"] == "1"


def test_dataset_writes_to_netcdf(tmp_path, table1):
    ds = table1[16][1]
    path = tmp_path / "lag.nc"
    avaflow1d.write_netcdf(ds, path)
    import xarray as xr

    with xr.open_dataset(path) as back:
        np.testing.assert_array_equal(back.node_x.values, ds.node_x.values)


def test_walls_hold_the_end_boundaries():
    from scenes import SHOCK

    doc = scene_doc(SHOCK, boundaries__left="wall", boundaries__right="wall", release__left_h=1.0,
                    release__left_u=0.0, release__right_h=0.5, release__right_u=0.0,
                    release__position=18.0, topography__inclination=0.0, material__basal_friction=20.0,
                    material__internal_friction=30.0, solver__name="lagrangian",
                    solver__reconstruction=None, output__times=[0.0, 0.5, 5.0])
    ds = avaflow1d.run(load_scene_dict(doc))
    np.testing.assert_array_equal(ds.node_x.values[:, [0, -1]], [[0.0, 36.0]] * 3)
    assert np.all(ds.node_u.values[:, [0, -1]] == 0.0)
    np.testing.assert_allclose(ds.mass.values, ds.mass.values[0], rtol=1e-13)
    # The step slumps, then friction holds it (noc: at rest before t = 2; the
    # published scheme still creeps there, max |u| 0.05).  At rest before t = 5: with
    # the K in between (issue 24) three nodes at the step relax for longer (max |u|
    # 0.007 at t = 2, 0.005 at t = 3); at rest before t = 2 with K_act or K_pass only.
    assert float(abs(ds.node_u.sel(time=0.5)).max()) > 0.01
    assert np.all(ds.node_u.sel(time=5.0).values == 0.0)


# -- a finite-depth edge: Ritter's dam break -------------------------------------------
G, H0 = 9.81, 10.0
C0 = math.sqrt(G * H0)


def ritter(cells, left="wall", t=20.0, **solver):
    """configs/dam_break.toml (flat, frictionless, K = 1: h0 = 10 m at rest on x < 0, dry
    beyond; [-500, 1500] m) with the Lagrangian backend and a free downslope end."""
    doc = scene_doc(DAM_BREAK, boundaries__left=left, boundaries__right="free", output__times=["0 s", f"{t} s"])
    doc["solver"] = {"name": "lagrangian", "cells": cells, **solver}
    return avaflow1d.run(load_scene_dict(doc))


def test_dam_break_front_moves_at_twice_the_wave_speed():
    """The front of a finite-depth edge at 2 c0 t within 1 % with 1600 material
    cells, the error falling with refinement.  Before (the published margin rule):
    +18.3, +40.3, +49.2 m at 100, 400, 1600 cells (about 22.3 m/s against 19.81)."""
    exact = 2.0 * C0 * 20.0
    errors = []
    for cells in (100, 400, 1600):
        ds = ritter(cells)
        errors.append(float(ds.x_front[-1]) - exact)
        assert float(ds.mass[-1]) == pytest.approx(H0 * 500.0, rel=1e-13)
    assert abs(errors[-1]) < 0.01 * exact, errors
    assert abs(errors[0]) > abs(errors[1]) > abs(errors[2]), errors
    # The published rule (2 h/w at the margin, (39)) runs away at every resolution.
    paper = float(ritter(1600, paper_scheme=True).x_front[-1]) - exact
    assert paper > 0.1 * exact


def test_dam_break_with_a_free_upslope_end_keeps_its_mass():
    """Before the boundary rule, `free` ends let 12 % of the mass run out; the rarefaction
    has not reached x = -500 by t = 20 s, so nothing may leave."""
    ds = ritter(400, left="free")
    np.testing.assert_allclose(ds.mass.values, H0 * 500.0, rtol=1e-13)
    np.testing.assert_array_equal(ds.mass_inflow_left.values, 0.0)
    assert float(ds.x_tail[-1]) == -500.0


# -- rest ---------------------------------------------------------------------------------
def block_on_flat_ground(times, cells=None):
    """A 4 m block against an upslope wall on flat ground, delta = 20 < phi = 30 (K switches)."""
    doc = {
        "scene": {"title": "block", "units": "physical"},
        "domain": {"x_min": "0 m", "x_max": "200 m", "cells": 200},
        "topography": {"kind": "plane", "inclination": "0 deg"},
        "material": {"basal_friction": "20 deg", "internal_friction": "30 deg"},
        "release": {"kind": "riemann", "position": "20 m", "left_h": "4 m", "left_u": "0 m/s",
                    "right_h": "0 m", "right_u": "0 m/s"},
        "boundaries": {"left": "wall", "right": "free"},
        "solver": {"name": "lagrangian", **({"cells": cells} if cells else {})},
        "output": {"times": [f"{t} s" for t in times]},
    }
    return avaflow1d.run(load_scene_dict(doc))


@pytest.mark.parametrize("cells", [None, 80])
def test_dam_break_deposit_on_flat_ground_comes_to_rest(cells):
    """Before: an odd-even mode in the node velocities, fed by K switching on the lagged
    strain rate, kept the deposit creeping (front 47.4 m at t = 60 s, 64.8 m at 600 s with
    20 cells; noc stops at 31-32 m).  Now u = 0 exactly and h unchanged once stopped."""
    ds = block_on_flat_ground([0, 10, 60, 600], cells)
    assert np.all(ds.node_u.sel(time=[10.0, 60.0, 600.0]).values == 0.0)
    np.testing.assert_array_equal(ds.cell_h.sel(time=600.0).values, ds.cell_h.sel(time=10.0).values)
    np.testing.assert_array_equal(ds.h.sel(time=600.0).values, ds.h.sel(time=10.0).values)
    assert 30.0 < float(ds.x_front.sel(time=600.0)) < 35.0
    np.testing.assert_allclose(ds.mass.values, 80.0, rtol=1e-13)


def test_pile_against_a_downslope_wall_comes_to_rest():
    """zeta = 35 > delta = 30: only the wall can hold it; once stopped it stays."""
    doc = scene_doc(PHYSICAL, domain__x_max="100 m", release__centre="80 m", release__half_length="10 m",
                    boundaries__left="free", boundaries__right="wall", solver__name="lagrangian",
                    output__times=["0 s", "80 s", "160 s"])
    ds = avaflow1d.run(load_scene_dict(doc))
    assert np.all(ds.node_u.sel(time=[80.0, 160.0]).values == 0.0)
    np.testing.assert_array_equal(ds.node_x.sel(time=160.0).values, ds.node_x.sel(time=80.0).values)
    assert float(ds.x_front[-1]) == 100.0
    np.testing.assert_allclose(ds.mass.values, 80.0 / 3.0, rtol=1e-13)


# -- walls and open ends -------------------------------------------------------------------
def test_a_wall_the_release_does_not_touch_stops_the_material():
    """Before: the cap passed through the downslope wall (all of it "left through the wall",
    x_front at 39 km in a 300 m domain)."""
    doc = scene_doc(PHYSICAL, domain__x_max="300 m", domain__cells=100, release__centre="60 m",
                    release__height="4.5 m", boundaries__left="free", boundaries__right="wall",
                    solver__name="lagrangian", output__times=["0 s", "10 s", "20 s", "30 s"])
    ds = avaflow1d.run(load_scene_dict(doc))
    assert ds.attrs["run_status"] == "success"
    assert np.all(ds.node_x.values <= 300.0)
    assert list(ds.x_front.values[2:]) == [300.0, 300.0]
    np.testing.assert_array_equal(ds.mass_inflow_right.values, 0.0)
    np.testing.assert_allclose(ds.mass.values, 120.0, rtol=1e-13)
    # It piles: noc (MC) reaches 5.92 / 5.64 m at 100 / 800 cells, 1.3 h0; this
    # backend 6.60 m since cells that neither shrink with K_pass nor stretch with
    # K_act take the K in between (issue 24; more than 1.5 h0 before, with K_act).
    assert float(ds.h.isel(time=-1).max()) > 1.3 * float(ds.h.isel(time=0).max())


def test_a_crossing_of_a_wall_stops_the_run():
    doc = scene_doc(CAP, boundaries__right="wall", domain__x_max=16.0, solver__name="lagrangian",
                    solver__reconstruction=None)
    be = Lagrangian(Problem.from_scene(load_scene_dict(doc)))
    state = be.initial_state()
    b = state.b.copy()
    b[-1] = 16.5
    with pytest.raises(SimulationFailed, match=r'crossed the wall at x = 16 \(boundaries.right = "wall"\)'):
        be.check(LagrangianState(b, state.u), 1.0)


def test_material_that_left_through_a_free_end_never_comes_back():
    """A cap thrown upslope through the `free` end decelerates beyond it: it must not re-enter."""
    doc = scene_doc(CAP, topography__inclination=30.0, material__basal_friction=10.0,
                    material__internal_friction=20.0, release__velocity=-3.0,
                    solver__name="lagrangian", solver__reconstruction=None,
                    output__times=[0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0])
    ds = avaflow1d.run(load_scene_dict(doc))
    left = ds.mass_inflow_left.values
    assert left[-1] < -0.1 * float(ds.mass[0])           # some left upslope
    assert np.all(np.diff(left) <= 1e-13 * float(ds.mass[0]))   # and none came back (to rounding)
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))
