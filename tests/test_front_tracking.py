"""Front tracking of real releases: dam breaks, blocks, boundaries, every reconstruction.

The exact solutions are docs/front_tracking.md, "Finite-depth margins": Ritter's dam
break onto a dry bed (flat, frictionless, K = 1), two of them for a block, and the
same in the frame that accelerates with g (sin zeta - cos zeta tan delta) on an
incline with Coulomb friction.  The front of a dry-bed rarefaction is a
characteristic that carries the Riemann invariant u + 2 sqrt(beta h) = u + 2 c0,
so it stays exactly at x0 + 2 c0 t (+ a t^2 / 2) at all times.
"""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.exact import RitterDamBreak, exact_solution
from avaflow1d.scene import load_scene_dict
from scenes import CAP, scene_doc

G = 9.81
H0 = 10.0
C0 = math.sqrt(G * H0)


def ritter_averages(edges, t, x0, side=1):
    """Exact cell averages of h for a dam at x0 (material on x < x0 for side 1, x > x0 for -1)."""
    return RitterDamBreak(H0, G, x0, side).cell_averages(edges, t)[0]


def dam_scene(release, x_min, x_max, cells, solver, times, reconstruction="minmod", **extra):
    doc = {
        "scene": {"units": "physical", "title": "dam break"},
        "domain": {"x_min": f"{x_min} m", "x_max": f"{x_max} m", "cells": cells},
        "topography": {"kind": "plane", "inclination": extra.pop("zeta", "0 deg")},
        "material": {"basal_friction": extra.pop("delta", "0 deg"),
                     "internal_friction": extra.pop("phi", "0 deg"), "earth_pressure": "isotropic"},
        "release": release,
        "boundaries": {"left": extra.pop("left", "free"), "right": extra.pop("right", "free")},
        "solver": {"name": solver, "cfl": 0.4, "reconstruction": reconstruction},
        "output": {"times": [f"{t} s" for t in times]},
    }
    return load_scene_dict(doc)


def budget(ds):
    b = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    return float(np.abs(b).max() / ds.mass[0])


def l1(ds, t, exact):
    h = ds.h.sel(time=t).values
    return float(np.abs(h - exact).sum() / exact.sum())


RITTER = {"kind": "riemann", "position": "0 m", "left_h": f"{H0} m", "left_u": "0 m/s",
          "right_h": "0 m", "right_u": "0 m/s"}
BLOCK = {"kind": "table", "points": {"x": [-200.0, 200.0], "h": [H0, H0], "units": "m"}}


@pytest.mark.parametrize("reconstruction", ["minmod", "mc"])
@pytest.mark.parametrize("cells", [400, 1600])
def test_ritter_front_is_tracked_at_the_riemann_speed(cells, reconstruction):
    times = (0.0, 10.0, 20.0)
    runs = {s: avaflow1d.run(dam_scene(RITTER, -500, 1500, cells, s, times, reconstruction))
            for s in ("noc-ft", "noc")}
    ft = runs["noc-ft"]
    sc = dam_scene(RITTER, -500, 1500, cells, "noc-ft", times, reconstruction)
    dx = sc.domain.dx
    assert budget(ft) <= 1e-12 and float(ft.h.min()) >= 0.0
    assert "tail" in ft.attrs["front_tracking"] and "not tracked" in ft.attrs["front_tracking"]
    assert np.all(np.isnan(ft.u_tail.values))     # the dam reaches the upslope boundary
    for t in times[1:]:
        assert abs(float(ft.x_front.sel(time=t)) - 2 * C0 * t) <= 0.5 * dx
        exact = ritter_averages(sc.domain.edges, t, 0.0)
        assert l1(ft, t, exact) <= l1(runs["noc"], t, exact)


@pytest.mark.parametrize("cells", [500, 2000])
def test_block_margins_leave_at_once_and_stay_exact(cells):
    """Two dry-bed rarefactions; margins at +-(200 m + 2 c0 t) at all times."""
    times = (0.0, 0.25, 5.0, 10.0, 15.0)
    ft = avaflow1d.run(dam_scene(BLOCK, -1000, 1000, cells, "noc-ft", times))
    noc = avaflow1d.run(dam_scene(BLOCK, -1000, 1000, cells, "noc", times))
    sc = dam_scene(BLOCK, -1000, 1000, cells, "noc-ft", times)
    dx = sc.domain.dx
    assert budget(ft) <= 1e-12 and float(ft.h.min()) >= 0.0
    # The front leaves at its Riemann speed, not by accelerating from rest.
    assert float(ft.u_front.sel(time=0.25)) == pytest.approx(2 * C0, rel=1e-12)
    for t in times[2:]:
        x = 200.0 + 2 * C0 * t
        assert abs(float(ft.x_front.sel(time=t)) - x) <= 0.5 * dx
        assert abs(float(ft.x_tail.sel(time=t)) + x) <= 0.5 * dx
        # Until the inner heads meet (t = 20.2 s) the profile is two Ritter solutions.
        exact = np.minimum(ritter_averages(sc.domain.edges, t, 200.0),
                           ritter_averages(sc.domain.edges, t, -200.0, side=-1))
        assert l1(ft, t, exact) <= l1(noc, t, exact)


@pytest.mark.parametrize("cells", [300, 1200])
def test_dam_break_on_an_incline_with_friction(cells):
    """zeta 30 deg > delta 20 deg, K = 1: in the frame accelerating with
    a = g (sin zeta - cos zeta tan delta) the solution is Ritter's, with c0 from
    beta = g cos zeta (all of the fan moves downslope, so friction is uniform)."""
    zeta, delta, h0 = math.radians(30.0), math.radians(20.0), 5.0
    times = (0.0, 5.0, 10.0, 20.0)
    release = dict(RITTER, left_h=f"{h0} m")
    sc = dam_scene(release, -500, 1000, cells, "noc-ft", times, zeta="30 deg", delta="20 deg",
                   phi="20 deg")
    ds = avaflow1d.run(sc)
    a = G * (math.sin(zeta) - math.cos(zeta) * math.tan(delta))
    c0 = math.sqrt(G * math.cos(zeta) * h0)
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    for t in times[1:]:
        assert abs(float(ds.x_front.sel(time=t)) - (2 * c0 * t + 0.5 * a * t * t)) <= 0.5 * sc.domain.dx
        assert float(ds.u_front.sel(time=t)) == pytest.approx(2 * c0 + a * t, rel=1e-9)


def test_cap_runs_out_through_an_outflow_boundary():
    """The front leaves through x_max = 20: the run goes on, the mass that left is
    counted exactly, and the tail is still tracked (and still exact)."""
    doc = scene_doc(CAP, solver__name="noc-ft", domain__x_max=20.0, domain__cells=112,
                    boundaries__right="outflow", output__times=[0.0, 2.0, 4.0, 6.0, 8.0])
    scene = load_scene_dict(doc)
    ds = avaflow1d.run(scene)
    assert ds.attrs["run_status"] == "success"
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    left = -float(ds.mass_inflow_right[-1])
    assert left > 0.3 * float(ds.mass[0])                       # much of it has gone
    assert float(ds.mass[-1]) + left == pytest.approx(float(ds.mass[0]), rel=1e-12)
    assert "front reached the downslope boundary (outflow)" in ds.attrs["front_tracking"]
    assert np.isnan(float(ds.u_front[-1])) and np.isfinite(float(ds.u_tail[-1]))
    cap = exact_solution(scene)
    assert abs(float(ds.x_tail[-1]) - cap.tail(8.0)) <= 0.5 * scene.domain.dx


def test_pile_against_an_upslope_wall_gets_a_tail_when_it_leaves_the_wall():
    doc = {"scene": {"units": "physical", "title": "pile at a wall"},
           "domain": {"x_min": "0 m", "x_max": "600 m", "cells": 300},
           "topography": {"kind": "plane", "inclination": "35 deg"},
           "material": {"basal_friction": "25 deg", "internal_friction": "30 deg"},
           "release": {"kind": "table", "points": {"x": [0.0, 40.0], "h": [4.0, 0.0], "units": "m"}},
           "boundaries": {"left": "wall", "right": "outflow"},
           "solver": {"name": "noc-ft", "cfl": 0.4},
           "output": {"times": [f"{t} s" for t in (0, 2, 6, 10, 12, 14)]}}
    ds = avaflow1d.run(load_scene_dict(doc))
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    assert np.all(np.isfinite(ds.u_front.values))                  # tracked from the start
    assert np.isnan(float(ds.u_tail[0]))                           # the pile touches the wall
    born = "tail born at the upslope wall" in ds.attrs["front_tracking"]
    assert born and np.isfinite(float(ds.u_tail[-1])) and float(ds.x_tail[-1]) > 0.0
    assert np.all(np.diff(ds.x_tail.values[-2:]) > 0.0)            # and it slides on
    assert float(ds.mass_inflow_left[-1]) == 0.0                   # nothing crossed the wall


RECONSTRUCTIONS = ["minmod", "mc", "vanleer", "superbee", "central", "weno2", "weno3", "central3"]
#: With the default margin_band = 0 these limiters put a margin of the 100-cell cap
#: more than a cell off at t = 8: minmod's tail +2.52 dx, superbee's front -2.36 dx
#: and tail -6.05 dx (docs/front_tracking.md §6).
COARSE_OFF = {"minmod", "superbee"}


@pytest.mark.parametrize("band", [6, 0])
@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_every_reconstruction_tracks_the_coarse_cap(reconstruction, band, request):
    """Table I's cap at 100 cells: both margins within 1 dx of exact at t = 8; at 50
    cells it runs to t = 8 (there the front reaches the domain's end and leaves)."""
    if band == 0 and reconstruction in COARSE_OFF:
        request.applymarker(pytest.mark.xfail(strict=True, reason="a margin more than 1 dx off "
                                              "without the MC band (margin_band = 0, the default)"))
    for cells, tol in ((100, 1.0), (50, None)):
        doc = scene_doc(CAP, solver__name="noc-ft", domain__cells=cells, solver__reconstruction=reconstruction,
                        solver__margin_band=band, output__times=[0.0, 4.0, 8.0])
        scene = load_scene_dict(doc)
        ds = avaflow1d.run(scene)
        assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
        if tol is not None:
            cap = exact_solution(scene)
            dx = scene.domain.dx
            assert abs(float(ds.x_front[-1]) - cap.front(8.0)) <= tol * dx
            assert abs(float(ds.x_tail[-1]) - cap.tail(8.0)) <= tol * dx
