"""NOC with front tracking (docs/front_tracking.md): Table I, the quadrature lemma and the hard cases."""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.exact import exact_solution
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import Problem, get_solver
from avaflow1d.solvers.margins import locate
from avaflow1d.solvers.noc_ft import (NocFtState, centroid, classify, crossing, lemma_weight, margin_fit,
                                      margin_source_weights, wedge_fraction)
from scenes import CAP, SHOCK, scene_doc

TABLE_TIMES = [0.0, 1.0, 2.0, 4.0, 6.0, 8.0]


def budget_ok(ds):
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    return bool(np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0])))


def errors(scene, ds):
    """E (84) against exact cell averages and against exact centre values, per output time."""
    cap = exact_solution(scene)
    out = []
    for t in ds.time.values[1:]:
        h = ds.h.sel(time=t).values
        hbar, _ = cap.cell_averages(scene.domain.edges, t)
        hc = cap.h(scene.domain.centres, t)
        out.append((np.abs(h - hbar).sum() / hbar.sum(), np.abs(h - hc).sum() / hc.sum()))
    return np.array(out)


@pytest.fixture(scope="module")
def table1():
    """The cap of Table I at 100, 200, 400 cells (domain [0, 320/9], CFL 0.3, central slopes)."""
    runs = {}
    for cells in (100, 200, 400):
        scene = load_scene_dict(scene_doc(CAP, domain__cells=cells, solver__name="noc-ft",
                                          output__times=TABLE_TIMES))
        ds = avaflow1d.run(scene)
        runs[cells] = (scene, ds, errors(scene, ds))
    return runs


def test_table1_order_and_accuracy(table1):
    e = {n: table1[n][2][:, 0] for n in table1}
    i4, i8 = TABLE_TIMES.index(4.0) - 1, TABLE_TIMES.index(8.0) - 1
    order4 = math.log2(e[200][i4] / e[400][i4])
    order8 = math.log2(e[200][i8] / e[400][i8])
    assert e[400][i8] <= 2e-4, e[400]
    assert order4 >= 1.9 and order8 >= 1.9, (order4, order8, e)


def test_table1_centre_value_measure_is_reported(table1):
    """E against centre values adds the O(dx^2) gap between centre values and cell averages."""
    for cells, (_, _, e) in table1.items():
        assert np.all(np.isfinite(e)) and np.all(e[:, 1] > 0)
    e400 = table1[400][2]
    assert np.all(e400[:, 1] < 5e-4)


def test_margins_at_t8(table1):
    scene, ds, _ = table1[400]
    cap = exact_solution(scene)
    dx = scene.domain.dx
    assert abs(float(ds.x_front.sel(time=8.0)) - cap.front(8.0)) <= 0.15 * dx
    assert abs(float(ds.x_tail.sel(time=8.0)) - cap.tail(8.0)) <= 0.15 * dx


def test_margin_velocities_are_outputs(table1):
    scene, ds, _ = table1[400]
    cap = exact_solution(scene)
    for t in (2.0, 8.0):
        u0, gp = cap.centre_velocity(t), cap.spread_rate(t)
        assert float(ds.u_front.sel(time=t)) == pytest.approx(u0 + gp, abs=5e-3)
        assert float(ds.u_tail.sel(time=t)) == pytest.approx(u0 - gp, abs=5e-3)
    assert ds.u_front.attrs["units"] and ds.u_front.attrs["long_name"]


def test_every_table_run_conserves_mass_and_stays_positive(table1):
    for scene, ds, _ in table1.values():
        assert budget_ok(ds)
        assert float(ds.h.min()) >= 0.0
        h = ds.h.values
        x = scene.domain.centres
        # Vacuum beyond the tracked margins is exactly empty.
        for k, t in enumerate(ds.time.values):
            outside = (x < float(ds.x_tail[k]) - scene.domain.dx) | (x > float(ds.x_front[k]) + scene.domain.dx)
            assert np.all(h[k, outside] == 0.0)


# -- the quadrature of Lemma 4.1 and the case kernels -------------------------------

def test_lemma_is_exact_on_a_linear_source_vanishing_on_a_moving_front():
    """int_Q k (x_F(t) - x) over Q = {x0 < x < x_F(t)}, x_F linear in t, against (64)."""
    k, tau = 0.7, 0.3
    for a, b in ((0.4, 0.9), (0.9, 0.4), (0.0, 0.5), (0.5, 0.5)):
        exact = k * tau * (a * a + a * b + b * b) / 6.0      # int_0^tau k w(t)^2 / 2 dt
        node = k * 0.5 * (a + b)                             # s(x0, t0 + tau/2)
        assert float(lemma_weight(tau, a, b)) * node == pytest.approx(exact, rel=1e-14)


def test_weight_one_third_in_68_not_one_half():
    """Case III: the front crosses x_f at t*; the wet region beyond x_f is a triangle."""
    k, dt_t, b = 1.3, 0.02, 0.03
    exact = k * dt_t * b * b / 6.0
    node = k * 0.5 * b                                       # s at (x_f, t~)
    w3 = margin_source_weights(3, 0.05, dt_t, -0.01, b, -0.2, 0.0)[1]
    assert w3 * node == pytest.approx(exact, rel=1e-14)
    assert (dt_t / 2.0 * b) * node / exact == pytest.approx(1.5)   # the scan's 1/2: 50 % too large


def test_cases_on_the_centre_and_at_rest():
    # A margin on the centre belongs to the inner half; at rest it stays in case I.
    assert classify(0.0, 0.0, 0.0) == 1
    assert classify(0.0, 0.01, 0.0) == 3 and crossing(3, 0.1, 0.0, 0.1, 0.0) == (0.1, 0.05)
    assert classify(0.02, 0.02, 0.0) == 2 and classify(0.02, -0.01, 0.0) == 4
    assert crossing(1, 0.1, -0.01, 0.0, 0.0) == (0.0, 0.0)
    assert wedge_fraction(0.0, 0.0, 0.5) == 0.0 and wedge_fraction(0.25, 0.0, 0.5) == 0.25


def test_margin_fit_and_centroid_are_exact_for_the_cap_profile():
    a, b, d, dx = 0.3, -0.05, 0.37, 0.5
    avg = lambda s0, s1: (a * (s1**2 - s0**2) / 2 + b * (s1**3 - s0**3) / 3) / (s1 - s0)
    fa, fb = margin_fit(d, dx, avg(d, d + dx), avg(d + dx, d + 2 * dx))
    assert (fa, fb) == pytest.approx((a, b), rel=1e-12)
    s = np.linspace(d, d + dx, 200001)
    q = a * s + b * s * s
    assert centroid(d, dx, a, b) == pytest.approx(np.trapezoid(s * q, s) / np.trapezoid(q, s), rel=1e-9)


# -- hard cases ----------------------------------------------------------------------

def run_ft(**changes):
    changes.setdefault("solver__name", "noc-ft")
    changes.setdefault("output__times", [0.0, 0.5, 1.0, 2.0])
    release = changes.pop("release", None)
    doc = scene_doc(CAP, **changes)
    if release is not None:
        doc["release"] = release
    scene = load_scene_dict(doc)
    return scene, avaflow1d.run(scene, raise_on_failure=False)


def assert_sound(ds):
    assert ds.attrs["run_status"] == "success", ds.attrs.get("run_message")
    assert budget_ok(ds) and float(ds.h.min()) >= 0.0
    assert np.all(np.isfinite(ds.x_front)) and np.all(np.isfinite(ds.u_front))


REFERENCE = {}


@pytest.mark.parametrize("where, x_min", [("face", 0.0), ("centre", -0.08), ("nearly-empty", -1e-7),
                                          ("nearly-full", 1e-7)])
def test_margins_on_faces_centres_and_in_nearly_empty_or_full_cells(where, x_min):
    """dx = 0.16: the margins 0.8 and 7.2 on faces, on centres, 1e-7 dx^-1 inside or short of a face."""
    scene, ds = run_ft(domain__x_min=x_min, domain__x_max=x_min + 32.0, domain__cells=200)
    assert_sound(ds)
    if "face" not in REFERENCE:
        REFERENCE["face"] = run_ft(domain__x_min=0.0, domain__x_max=32.0, domain__cells=200)[1]
    ref = REFERENCE["face"]
    # Where the grid sits must not matter beyond the discretisation error.
    assert float(ds.x_front[-1]) == pytest.approx(float(ref.x_front[-1]), abs=0.05 * 0.16)
    assert float(ds.x_tail[-1]) == pytest.approx(float(ref.x_tail[-1]), abs=0.05 * 0.16)


def test_initial_margin_on_a_face_is_in_the_inner_cell():
    scene = load_scene_dict(scene_doc(CAP, solver__name="noc-ft", domain__x_max=32.0, domain__cells=200))
    dx = scene.domain.dx
    x0 = scene.domain.x_min - 0.5 * dx            # padded centre 0 of the domain cells
    P, d = locate(7.2, 1, x0, dx)                 # face between cells 44 and 45
    assert (P - 1, d) == (44, pytest.approx(0.16))
    P, d = locate(0.8, -1, x0, dx)
    assert (P - 1, d) == (5, pytest.approx(0.16))


def test_margin_at_rest():
    """A cap held by friction (zeta 20 < delta 30): u_F = u_T = 0 and nothing moves."""
    scene, ds = run_ft(topography__inclination=20.0, release__velocity=0.0, release__height=0.1,
                       output__times=[0.0, 1.0, 5.0])
    assert_sound(ds)
    assert np.all(ds.u_front.values == 0.0) and np.all(ds.u_tail.values == 0.0)
    np.testing.assert_allclose(ds.x_front.values, 7.2, rtol=1e-15)
    np.testing.assert_allclose(ds.x_tail.values, 0.8, rtol=1e-15)
    # A resting margin is split back into what it was made of (docs/rest.md).
    np.testing.assert_allclose(ds.h.values[-1], ds.h.values[0], rtol=0, atol=1e-12 * float(ds.h.max()))
    assert np.all(ds.m.values == 0.0)


def test_irregular_deposit_with_its_margins_inside_cells_does_not_creep():
    """A deposit held by friction whose profile is not smooth (kinks, a dip, margins
    inside cells): the wedge (51), the fitted profile and the one-sided slopes are
    not the split it was made of, so without the resting split at the margins it
    spread by 5 % (relative L1) in 50 time units with m = 0 everywhere."""
    x = [4.03, 5.0, 6.0, 8.0, 9.0, 10.11]
    h = [0.0, 0.05, 0.02, 0.08, 0.03, 0.0]
    for zeta in (0.0, 15.0):
        scene, ds = run_ft(release={"kind": "table", "points": {"x": x, "h": h}},
                           topography__inclination=zeta, domain__x_max=16.0, domain__cells=50,
                           solver__reconstruction="minmod", output__times=[0.0, 10.0, 50.0, 200.0])
        assert_sound(ds)
        assert np.all(ds.m.values == 0.0)
        assert np.all(ds.x_front.values == 10.11) and np.all(ds.x_tail.values == 4.03)
        change = np.abs(ds.h.values - ds.h.values[0]).sum(axis=1) / ds.h.values[0].sum()
        assert change.max() < 1e-14, change


@pytest.mark.parametrize("fraction, holds", [(0.95, True), (1.05, False)])
def test_friction_threshold_decides_whether_a_margin_rests(fraction, holds):
    """A resting margin stays only while friction holds its cells: a pile 5 % below the
    height friction can hold at its steep margins stays exactly; 5 % above, its
    front starts to move."""
    from test_hard_cases import PILE, stable_height

    height = stable_height(20.0, 30.0, 30.0, 4.0, margin=fraction)
    doc = scene_doc(PILE, solver__name="noc-ft", release__height=height, output__times=[0.0, 0.5, 2.0])
    ds = avaflow1d.run(load_scene_dict(doc))
    assert_sound(ds)
    if holds:
        assert np.all(ds.m.values == 0.0) and np.all(ds.x_front.values == 14.0)
        np.testing.assert_allclose(ds.h.values[-1], ds.h.values[0], rtol=0, atol=1e-12 * height)
    else:
        assert float(ds.u_front[1]) > 0.0 and float(ds.x_front[-1]) > float(ds.x_front[1]) > 14.0


def test_front_and_tail_in_adjacent_cells():
    """A cap 0.4 long on dx = 0.36: one or two cells, advanced as a similarity cap until it spreads."""
    scene, ds = run_ft(release__half_length=0.2, release__height=0.5, output__times=[0.0, 0.1, 0.5, 2.0])
    assert_sound(ds)
    dx = scene.domain.dx
    assert float(ds.x_front[1] - ds.x_tail[1]) < 2 * dx
    assert float(ds.x_front[-1] - ds.x_tail[-1]) > 5 * dx       # tracked normally again
    assert np.all(np.diff(ds.x_front.values) > 0)


def test_contracting_avalanche():
    """Tail faster than front (u from 3.5 to 0.5): the avalanche shortens, then spreads."""
    x = np.linspace(2.0, 8.0, 13)
    release = {"kind": "table", "points": {"x": list(x), "h": list(1 - ((x - 5) / 3) ** 2),
                                           "u": list(2.0 - 0.5 * (x - 5))}}
    scene, ds = run_ft(release=release, topography__inclination=30.0, output__times=[0.0, 0.5, 1.0, 2.0])
    assert_sound(ds)
    length = (ds.x_front - ds.x_tail).values
    assert length[1] < length[0] - 1.0 and np.all(ds.u_tail.values[:2] > ds.u_front.values[:2])


@pytest.mark.parametrize("side", ["front", "tail"])
def test_margin_reaching_an_open_boundary_leaves_and_the_run_goes_on(side):
    """The material leaves through the boundary with the exact budget; the margin that
    reached it is captured from then on, and the run says so."""
    if side == "front":
        scene, ds = run_ft(domain__x_max=14.0, output__times=[0.0, 1.0, 4.0])
    else:
        scene, ds = run_ft(domain__x_min=0.2, release__velocity=-1.0, topography__inclination=30.0,
                           output__times=[0.0, 1.0, 4.0])
    assert ds.attrs["run_status"] == "success", ds.attrs.get("run_message")
    assert budget_ok(ds) and float(ds.h.min()) >= 0.0
    crossed = ds.mass_inflow_right if side == "front" else ds.mass_inflow_left
    assert float(crossed[-1]) < 0.0                          # material left
    assert f"{side} reached the" in ds.attrs["front_tracking"]
    assert np.isnan(float(ds[f"u_{side}"][-1]))               # no longer tracked
    other = "tail" if side == "front" else "front"
    assert np.isfinite(float(ds[f"u_{other}"][-1]))           # the other one still is


def test_release_without_vacuum_runs_as_plain_noc():
    """Nothing to track (a Riemann jump): the NOC scheme itself, margins by threshold."""
    ft = avaflow1d.run(load_scene_dict(scene_doc(SHOCK, solver__name="noc-ft")))
    plain = avaflow1d.run(load_scene_dict(scene_doc(SHOCK)))
    np.testing.assert_array_equal(ft.h.values, plain.h.values)
    np.testing.assert_array_equal(ft.x_front.values, plain.x_front.values)
    np.testing.assert_array_equal(ft.x_tail.values, plain.x_tail.values)
    assert np.all(np.isnan(ft.u_front.values))


def test_state_beyond_the_margins_is_vacuum_after_one_step():
    scene = load_scene_dict(scene_doc(CAP, solver__name="noc-ft"))
    backend = get_solver("noc-ft")(Problem.from_scene(scene), **scene.solver.options)
    state = backend.initial_state()
    new = backend.step(state, 0.5 * backend.max_step(state))
    assert isinstance(new, NocFtState) and new.parity == 0
    x = scene.domain.centres
    assert np.all(new.h[(x < new.x_tail - scene.domain.dx) | (x > new.x_front + scene.domain.dx)] == 0.0)
    assert new.h.sum() == pytest.approx(state.h.sum(), rel=1e-14)
