"""The third-order staggered interior, ``solver.order = 3`` (docs/third_order.md).

What proves the interior is the exact-margin harness: on the Table I cap the cells
near both margins take the exact cell averages after every substep, so what is
left is the interior scheme's own error, measured against exact cell averages.
"""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.errors import OptionError
from avaflow1d.exact import RitterDamBreak
from avaflow1d.scene import load_scene, load_scene_dict
from avaflow1d.solvers import kernels3
from avaflow1d.solvers.exact_margins import ExactMarginHarness
from scenes import CAP, CONFIGS, scene_doc
from test_noc import V, shock_position
from test_runout import TIMES as RUNOUT_TIMES
from test_runout import (assert_budget_and_positivity, assert_front_stops_and_a_shock_travels_upslope,
                         assert_held_where_friction_can)
from test_scaling import H, L, T, U, dimensionless, physical

ORDER3 = ["solver.order=3", "solver.reconstruction=weno3"]
HARNESS_TIMES = [1.0, 2.0, 4.0, 6.0, 8.0]


def cap_scene(cells, reconstruction="weno3"):
    return load_scene(CONFIGS / "parabolic_cap.toml",
                      [f"domain.cells={cells}", "solver.order=3", f"solver.reconstruction={reconstruction}"])


@pytest.fixture(scope="module")
def harness():
    out = {}
    for cells in (100, 200, 400):
        h = ExactMarginHarness(cap_scene(cells))
        out[cells] = (h, h.run(HARNESS_TIMES))
    return out


# -- the interior, with exact margin cells -------------------------------------------

def test_interior_error_on_the_cap(harness):
    """E(8) at 400 cells ~1e-6 (measured 1.15e-6; the published recipe: 5.8e-5)."""
    e = harness[400][1].error
    assert e[-1] <= 2e-6, e
    assert np.all(e <= 2e-6)


@pytest.mark.parametrize("t", [4.0, 8.0])
def test_interior_converges_at_third_order(harness, t):
    i = HARNESS_TIMES.index(t)
    e = {n: harness[n][1].error[i] for n in (100, 200, 400)}
    assert math.log2(e[200] / e[400]) >= 2.7, e     # measured 2.80 (t = 4), 2.91 (t = 8)
    assert math.log2(e[100] / e[200]) >= 2.7, e     # measured 2.83, 3.14


def test_one_step_interior_error_falls_sixteen_fold(harness):
    """The local error of one substep from exact data is O(dx^4) (dt ~ dx)."""
    errs = [harness[n][0].one_step_error(1.0) for n in (100, 200, 400)]
    for (l1_c, max_c, dt_c), (l1_f, max_f, dt_f) in zip(errs, errs[1:]):
        assert dt_c / dt_f == pytest.approx(2.0, rel=0.05)
        assert math.log2(l1_c / l1_f) >= 3.6, errs   # measured 3.73, 3.83
        assert math.log2(max_c / max_f) >= 3.6, errs  # measured 4.13, 3.93


def test_switch_costs_no_accuracy_on_the_cap(harness):
    """With the smoothness switch, weno3 is as accurate as the linear weights (central3)."""
    linear = ExactMarginHarness(cap_scene(400, "central3")).run([8.0]).error[-1]
    assert harness[400][1].error[-1] == pytest.approx(linear, rel=0.02)


def test_harness_imposes_only_near_the_margins(harness):
    h, _ = harness[400]
    inside = h.interior(0, 8.0)
    x = h.centres(0)[inside]
    assert x.min() > float(h.cap.tail(8.0)) + 4 * h.dx and x.max() < float(h.cap.front(8.0)) - 4 * h.dx
    assert inside.sum() > 300      # the interior is most of the cap (343 cells wide at t = 8)


# -- the central WENO quadratics and the switch ----------------------------------------

def _quadratics(w, linear):
    out = np.empty((3, len(w) - 2))
    kernels3.cweno3(np.asarray(w, float), linear, kernels3.EPS_REL, kernels3.SWITCH, out)
    return out


def test_switch_keeps_the_optimal_weights_on_a_parabola_and_its_crest():
    x = np.linspace(-1.0, 1.0, 41)
    w = 0.2 * (1.0 - x**2) + 1e-3 * x          # a crest inside, smooth everywhere
    np.testing.assert_allclose(_quadratics(w, 0), _quadratics(w, 1), rtol=0, atol=1e-15)


def test_switch_goes_nonlinear_at_a_jump():
    w = np.where(np.arange(20) < 10, 0.3, 0.9)
    nonlinear, linear = _quadratics(w, 0), _quadratics(w, 1)
    j = 8        # cell 9, the last one before the jump: one-sided (flat) under the switch
    assert abs(nonlinear[1, j]) < 1e-6 * 0.6 and abs(linear[1, j]) > 0.1
    # No new extrema: every quadratic stays within the data's range at the cell ends.
    for y in (-0.5, 0.5):
        values = nonlinear[0] + y * nonlinear[1] + y * y * nonlinear[2]
        assert values.min() >= 0.3 - 1e-6 and values.max() <= 0.9 + 1e-6


def test_switch_is_invariant_under_affine_scaling():
    """The weights are dimensionless: a w + b gives a R + b (no absolute eps)."""
    rng = np.random.default_rng(7)
    w = np.cumsum(rng.normal(size=30)) + np.where(np.arange(30) > 15, 3.0, 0.0)
    q = _quadratics(w, 0)
    for a, b in ((1e-4, 0.0), (1e5, -3.0), (-2.0, 7.0)):
        s = _quadratics(a * w + b, 0)
        np.testing.assert_allclose(s[0], a * q[0] + b, rtol=1e-9, atol=1e-9 * abs(b))
        np.testing.assert_allclose(s[1:], a * q[1:], rtol=1e-9, atol=1e-12 * abs(a))


# -- the paper's problems ----------------------------------------------------------------

@pytest.mark.parametrize("solver", ["noc", "noc-ft"])
@pytest.mark.parametrize("cells", [90, 360])
def test_travelling_shock(cells, solver):
    scene = load_scene(CONFIGS / "shock.toml", [f"domain.cells={cells}", f"solver.name={solver}"] + ORDER3)
    ds = avaflow1d.run(scene)
    dx = 36.0 / cells
    h = ds.h.sel(time=6.0).values
    err = shock_position(ds, 6.0) - (24.0 + 6.0 * V)
    assert abs(err) <= 0.25 * dx, err / dx                         # measured -0.21, -0.20 dx
    assert h.max() <= 0.9 + 1e-3 and h.min() >= 0.3 - 1e-3, (h.max() - 0.9, 0.3 - h.min())
    assert np.count_nonzero((h > 0.33) & (h < 0.87)) <= 3
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))
    speed = (shock_position(ds, 6.0) - shock_position(ds, 3.0)) / 3.0
    assert speed == pytest.approx(V, abs=0.5 * dx / 3.0)


@pytest.fixture(scope="module")
def runout():
    return avaflow1d.run(CONFIGS / "runout.toml",
                         overrides=["domain.cells=180", f"output.times={RUNOUT_TIMES}"] + ORDER3)


def test_runout_comes_to_rest_where_friction_can_hold_it(runout):
    """Problem 3: wherever zeta <= delta, u = 0 exactly and h unchanged from t = 30 to 60."""
    assert_held_where_friction_can(runout)


def test_runout_mass_positivity_front_and_shock(runout):
    assert_budget_and_positivity(runout)
    assert_front_stops_and_a_shock_travels_upslope(runout)     # front measured 32.05, fixed


def test_captured_cap_conserves_mass_and_stays_positive():
    errors = []
    for cells in (100, 200, 400):
        scene = cap_scene(cells)
        ds = avaflow1d.run(scene, overrides=["output.times=[0, 4, 8]"])
        budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
        assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))
        assert float(ds.h.min()) >= 0.0
        hbar, _ = avaflow1d.exact_solution(scene).cell_averages(scene.domain.edges, 8.0)
        errors.append(np.abs(ds.h.sel(time=8.0).values - hbar).sum() / hbar.sum())
    # Captured margins (1-2 cells of smearing) hold the order back: noc-ft's work.
    assert errors[0] > errors[1] > errors[2] and math.log2(errors[1] / errors[2]) > 1.0, errors


def test_wall_holds_the_mass():
    doc = scene_doc(CAP, boundaries__right="wall", domain__x_max=16.0, domain__cells=120,
                    solver__order=3, solver__reconstruction="weno3",
                    output__times=[0.0, 2.0, 6.0, 10.0])
    ds = avaflow1d.run(load_scene_dict(doc))
    np.testing.assert_allclose(ds.mass.values, ds.mass.values[0], rtol=1e-13)
    assert np.all(ds.mass_inflow_right.values == 0.0)
    assert float(ds.h.sel(time=10.0).isel(x=-1)) > 0.1
    assert float(ds.h.min()) >= 0.0


def test_physical_equals_scaled_dimensionless():
    """The switch and every threshold are dimensionless: a physical scene gives the same
    scaled answer (runout track: curvature, K switching, friction)."""
    docs = []
    for make in (dimensionless, physical):
        doc = make()
        doc["solver"].update(order=3, reconstruction="weno3")
        docs.append(avaflow1d.run(load_scene_dict(doc)))
    a, b = docs
    assert a.attrs["run_steps"] == b.attrs["run_steps"]
    scale = float(a.h.max())
    np.testing.assert_allclose(b.h.values / H, a.h.values, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose(b.m.values / (H * U), a.m.values, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose(b.time.values / T, a.time.values, rtol=1e-12)
    np.testing.assert_allclose(b.x_front.values / L, a.x_front.values, rtol=1e-9)


def test_curved_track_converges_at_third_order():
    """Smooth flow over a smoothly curved track (x-dependent beta and gravity, the
    Cauchy-Kovalevskaya terms of the coefficients' x-derivatives): self-convergence."""
    xs = np.linspace(-10.0, 60.0, 141)
    zs = -math.tan(math.radians(32.0)) * xs + 4.0 * np.cos(xs / 6.0)
    xr = np.linspace(0.0, 50.0, 25601)
    doc = {"scene": {"title": "smooth flow on a curved track", "units": "dimensionless"},
           "domain": {"x_min": 0.0, "x_max": 50.0, "cells": 100},
           "topography": {"kind": "profile", "points": {"x": xs.tolist(), "z": zs.tolist()}},
           "material": {"basal_friction": 0.0, "internal_friction": 0.0},
           "release": {"kind": "table", "points": {
               "x": xr.tolist(), "h": (0.5 + 0.2 * np.sin(2 * np.pi * xr / 17.0)).tolist(),
               "u": (1.2 + 0.3 * np.cos(2 * np.pi * xr / 23.0)).tolist()}},
           "boundaries": {"left": "outflow", "right": "outflow"},
           "solver": {"name": "noc", "cfl": 0.4, "order": 3, "reconstruction": "weno3"},
           "output": {"times": [0.0, 1.5]}}
    h = {}
    for cells in (100, 200, 400, 800):
        doc["domain"]["cells"] = cells
        h[cells] = avaflow1d.run(load_scene_dict(doc)).h.isel(time=-1).values
    diffs = []
    for cells in (100, 200, 400):
        x = (np.arange(cells) + 0.5) * 50.0 / cells
        inner = (x > 12.0) & (x < 38.0)       # away from what the ends send in by t = 1.5
        diffs.append(np.abs(h[cells] - h[2 * cells].reshape(cells, 2).mean(axis=1))[inner].sum())
    orders = [math.log2(a / b) + 1.0 for a, b in zip(diffs, diffs[1:])]   # + 1: dx sum
    assert min(orders) >= 2.7, orders        # measured 3.10, 3.00


# -- options ----------------------------------------------------------------------------

def test_order3_defaults_to_weno3_and_says_so():
    ds = avaflow1d.run(load_scene_dict(scene_doc(CAP, solver__reconstruction=None, solver__order=3,
                                                 output__times=[0.0, 0.5])))
    assert '"reconstruction": "weno3"' in ds.attrs["solver_options"]
    assert '"order": 3' in ds.attrs["solver_options"]


@pytest.mark.parametrize("changes, where", [
    ({"solver__reconstruction": "minmod"}, "solver.reconstruction"),
    ({"solver__reconstruction": "weno2"}, "solver.reconstruction"),
    ({"solver__predictor": "jacobian-free", "solver__reconstruction": "weno3"}, "solver.predictor"),
    ({"solver__name": "noc-ft", "solver__reconstruction": "minmod"}, "solver.reconstruction"),
])
def test_order3_refuses_what_it_does_not_support(changes, where):
    doc = scene_doc(CAP, solver__order=3, output__times=[0.0, 0.5], **changes)
    with pytest.raises(OptionError, match=where.replace(".", r"\.")):
        avaflow1d.run(load_scene_dict(doc))


def test_order_is_validated():
    for bad in (1, 4):
        with pytest.raises(Exception, match="solver.order"):
            load_scene_dict(scene_doc(CAP, solver__order=bad))


# -- captured dry front --------------------------------------------------------------------

T_RITTER = 20.0
RITTER = RitterDamBreak(10.0, 9.81)


def ritter(cells, cfl=0.4, reconstruction="weno3"):
    """configs/dam_break.toml with noc at order 3, output at t = 0 and 20 s."""
    return load_scene(CONFIGS / "dam_break.toml", [f"domain.cells={cells}", "solver.name=noc", f"solver.cfl={cfl}",
                                                   "solver.order=3", f"solver.reconstruction={reconstruction}",
                                                   'output.times=["0 s", "20 s"]'])


@pytest.fixture(scope="module")
def ritter_6400():
    return avaflow1d.run(ritter(6400))


def _last_wet(ds, level=1e-3):
    h = ds.h.isel(time=-1).values
    j = int(np.flatnonzero(h > level)[-1])
    return j, float(ds.x.values[j])


@pytest.mark.slow
def test_ritter_dry_front_is_sound(ritter_6400):
    ds = ritter_6400
    assert float(ds.h.min()) >= 0.0
    np.testing.assert_allclose(ds.mass.values, ds.mass.values[0], rtol=1e-13)
    j, x = _last_wet(ds)
    exact_u = float(RITTER.u(x, T_RITTER))
    assert float(ds.u.isel(time=-1).values[j]) == pytest.approx(exact_u, rel=0.10)   # no thin cell outruns the flow


def _lag(ds):
    return RITTER.contour(1e-3, T_RITTER) - _last_wet(ds)[1]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured 6.33 m behind at CFL 0.4 (MC at order 2: 5.08 m), 4.15 m at "
                   "CFL 0.49 (MC: 3.21 m); docs/third_order.md")
def test_ritter_dry_front_within_2_5_m(ritter_6400):
    assert _lag(ritter_6400) <= 2.5


@pytest.mark.slow
def test_ritter_linear_weights_near_the_stability_limit_within_2_5_m():
    """central3 (no shock here) at CFL 0.49: 1.96 m (PyClaw's fifth-order SharpClaw: 3.05 m)."""
    ds = avaflow1d.run(ritter(6400, cfl=0.49, reconstruction="central3"))
    assert float(ds.h.min()) >= 0.0
    np.testing.assert_allclose(ds.mass.values, ds.mass.values[0], rtol=1e-13)
    assert _lag(ds) <= 2.5
