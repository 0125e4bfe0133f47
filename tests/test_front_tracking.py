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
    assert budget(ft) <= 1e-12 and float(ft.h.min()) >= 0.0
    # The front leaves at its Riemann speed, not by accelerating from rest.
    assert float(ft.u_front.sel(time=0.25)) == pytest.approx(2 * C0, rel=1e-12)
    assert_two_ritter_margins(ft, noc, sc.domain.edges, times[2:])


def assert_two_ritter_margins(ft, noc, edges, times):
    """Margins of the block [-200, 200] m within 0.5 dx of +-(200 m + 2 c0 t) and h's
    L1 error no larger than noc's: until the inner heads meet (t = 20.2 s) the profile
    is two Ritter solutions."""
    dx = edges[1] - edges[0]
    for t in times:
        x = 200.0 + 2 * C0 * t
        assert abs(float(ft.x_front.sel(time=t)) - x) <= 0.5 * dx
        assert abs(float(ft.x_tail.sel(time=t)) + x) <= 0.5 * dx
        exact = np.minimum(ritter_averages(edges, t, 200.0), ritter_averages(edges, t, -200.0, side=-1))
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


def taper_block(width, cells, solver="noc-ft", times=(0.0, 5.0, 10.0, 15.0), reconstruction="minmod"):
    """The block [-200, 200] m with linear tapers of `width` to 0 at both ends."""
    release = {"kind": "table",
               "points": {"x": [-200.0 - width, -200.0, 200.0, 200.0 + width], "h": [0.0, H0, H0, 0.0],
                          "units": "m"}}
    return dam_scene(release, -1000, 1000, cells, solver, times, reconstruction)


@pytest.mark.parametrize("cells", [500, 1000, 2000])
def test_block_with_a_taper_the_grid_cannot_see_is_a_jump(cells):
    """A 1 cm taper (h falls to 0 within a cell) is a finite-depth margin: both margins
    at +-(200 m + 2 c0 t), h's L1 error no larger than plain noc's.  (Classified from
    the table's points, these margins started from rest as edges and trailed by 17 dx
    at t = 5 s and 23 dx at t = 10 s on 1000 cells.)"""
    times = (0.0, 5.0, 10.0, 15.0)
    ft = avaflow1d.run(taper_block(0.01, cells))
    noc = avaflow1d.run(taper_block(0.01, cells, "noc"))
    assert budget(ft) <= 1e-12 and float(ft.h.min()) >= 0.0
    assert ft.attrs["front_tracking"].count("a jump in the cells") == 2
    assert_two_ritter_margins(ft, noc, taper_block(0.01, cells).domain.edges, times[1:])


#: Fronts at t = 5, 10, 15 s of the tapered block (width in cells of the tested grid):
#: the Lagrangian backend at 16 times the cells, its front at h = 1e-6 h0
#: (`benchmarks/taper_reference.py`).  Plain noc at 16 times the cells lags these by
#: its own captured front's lag (3.2 / 4.1 / 4.7 m on the 1 cm taper at 16000
#: cells), more than half a cell of the tested grids, so it is no reference here.
TAPER_FRONTS = {
    (500, 0.5): (296.620, 395.590, 494.537),
    (500, 1.0): (294.615, 393.608, 492.597),
    (1000, 0.5): (297.795, 396.732, 495.647),
    (1000, 1.0): (296.804, 395.789, 494.761),
    (2000, 0.5): (298.366, 397.271, 496.150),
    (2000, 1.0): (297.895, 396.858, 495.790),
}


@pytest.mark.parametrize("cells, cells_wide", list(TAPER_FRONTS))
def test_block_with_a_taper_of_a_cell_or_less(cells, cells_wide):
    dx = 2000.0 / cells
    ft = avaflow1d.run(taper_block(cells_wide * dx, cells))
    assert budget(ft) <= 1e-12 and float(ft.h.min()) >= 0.0
    assert ft.attrs["front_tracking"].count("a jump in the cells") == 2
    for t, x in zip((5.0, 10.0, 15.0), TAPER_FRONTS[cells, cells_wide]):
        assert abs(float(ft.x_front.sel(time=t)) - x) <= 0.5 * dx
        assert abs(float(ft.x_tail.sel(time=t)) + x) <= 0.5 * dx


@pytest.mark.xfail(strict=True, reason="measured 0.8 / 4.7 / 7.7 dx behind at t = 5 / 10 / 15 s: an edge's "
                   "fitted velocity does not reach 2 c0 once its tip becomes a rarefaction tip "
                   "(docs/front_tracking.md, section 11)")
def test_block_with_a_taper_of_eight_cells():
    """An 8-cell taper is an edge with its slope; its front should follow the Lagrangian
    reference at 16000 cells (282.550, 381.255, 480.252 m)."""
    ft = avaflow1d.run(taper_block(16.0, 1000))
    assert "taper 16 = 8 dx in the cells" in ft.attrs["front_tracking"]
    for t, x in zip((5.0, 10.0, 15.0), (282.550, 381.255, 480.252)):
        assert abs(float(ft.x_front.sel(time=t)) - x) <= 1.0


@pytest.mark.parametrize("release", ["cap", "block"])
@pytest.mark.parametrize("end", ["outflow", "free"])
@pytest.mark.parametrize("cells", [100, 400])
def test_a_body_leaves_entirely_through_an_open_end(release, end, cells):
    """Down 40 degrees with delta 25 out through x_max: the front is retired at the
    boundary, the tail when it comes within 3 cells of it; the run reaches its end and
    the mass in the domain plus what left is the release's."""
    body = ({"kind": "cap", "centre": "100 m", "half_length": "40 m", "height": "5 m"} if release == "cap"
            else {"kind": "table", "points": {"x": [60.0, 140.0], "h": [5.0, 5.0], "units": "m"}})
    doc = {
        "scene": {"units": "physical", "title": "leaving"},
        "domain": {"x_min": "0 m", "x_max": "400 m", "cells": cells},
        "topography": {"kind": "plane", "inclination": "40 deg"},
        "material": {"basal_friction": "25 deg", "internal_friction": "30 deg"},
        "release": body,
        "boundaries": {"left": "wall", "right": end},
        "solver": {"name": "noc-ft", "cfl": 0.4, "reconstruction": "mc"},
        "output": {"every": "5 s", "until": "40 s"},
    }
    ds = avaflow1d.run(load_scene_dict(doc))
    assert ds.attrs["run_status"] == "success" and float(ds.time[-1]) == 40.0
    left = -float(ds.mass_inflow_right[-1])
    assert abs(float(ds.mass[-1]) + left - float(ds.mass[0])) <= 1e-12 * float(ds.mass[0])
    assert float(ds.mass[-1]) <= 1e-12 * float(ds.mass[0])                     # all of it left
    text = ds.attrs["front_tracking"]
    assert f"front reached the downslope boundary ({end}) at t = " in text
    assert f"tail came within 3 cells of the downslope boundary ({end}) at t = " in text
    assert np.all(np.isnan(ds.u_front.values[-1:])) and np.all(np.isnan(ds.u_tail.values[-1:]))


def _ridge_doc(cells):
    """A cap released on a ridge of the basal topography (flanks of 14 degrees, delta 12):
    it slides off both sides and the layer on the crest thins to nothing."""
    x = np.linspace(-100.0, 100.0, 41)
    return {
        "scene": {"units": "physical", "title": "cap split by a ridge"},
        "domain": {"x_min": "-300 m", "x_max": "300 m", "cells": cells},
        "topography": {"kind": "plane", "inclination": "0 deg",
                       "basal": {"x": x.tolist(), "b": (20.0 * np.maximum(0.0, 1.0 - np.abs(x) / 80.0)).tolist(),
                                 "units": "m"}},
        "material": {"basal_friction": "12 deg", "internal_friction": "20 deg"},
        "release": {"kind": "cap", "centre": "0 m", "half_length": "50 m", "height": "4 m"},
        "boundaries": {"left": "wall", "right": "wall"},
        "solver": {"name": "noc-ft", "cfl": 0.4, "reconstruction": "mc"},
        "output": {"every": "10 s", "until": "60 s"},
    }


def test_a_body_split_by_a_ridge_gets_two_new_margins():
    """The crest's layer falls below 1e-3 of the body's largest thickness over 8 cells: a front
    and a tail are born there and tracked (before: an interior film of 1e-8 m on the
    crest moving at 5 m/s, never said)."""
    ds = avaflow1d.run(load_scene_dict(_ridge_doc(300)))
    text = ds.attrs["front_tracking"]
    assert "a body split at t = " in text and "a front and a tail are born at its ends" in text
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    h = ds.h.values[-1]
    x = ds.x.values
    assert np.all(h[np.abs(x) < 30.0] == 0.0)                          # the crest is dry
    np.testing.assert_allclose(h, h[::-1], rtol=0, atol=1e-12)         # and the two bodies mirror images


def test_a_surge_that_overtakes_a_fan_front_is_said_and_captured():
    """A block whose rear half moves at 30 m/s into its front half at rest: the shock
    reaches the front's rarefaction tip at t ~ 8.7-8.9 s (800-3200 cells).  Before, the
    front kept its carried 2 c0 and reported 760 m at t = 40 s while the material ran
    to the far wall; now the front is captured from then on, as noc does it."""
    doc = {
        "scene": {"units": "physical", "title": "surge"},
        "domain": {"x_min": "-100 m", "x_max": "1500 m", "cells": 800},
        "topography": {"kind": "plane", "inclination": "0 deg"},
        "material": {"basal_friction": "0 deg", "internal_friction": "0 deg", "earth_pressure": "isotropic"},
        "release": {"kind": "table", "points": {"x": [0.0, 100.0, 100.001, 200.0], "h": [5.0, 5.0, 5.0, 5.0],
                                                "u": [30.0, 30.0, 0.0, 0.0],
                                                "units": {"x": "m", "h": "m", "u": "m/s"}}},
        "boundaries": {"left": "wall", "right": "wall"},
        "solver": {"name": "noc-ft", "cfl": 0.4, "reconstruction": "mc"},
        "output": {"times": ["0 s", "5 s", "10 s", "20 s", "35 s"]},
    }
    ds = avaflow1d.run(load_scene_dict(doc))
    text = ds.attrs["front_tracking"]
    caught = [e for e in text.split("; ") if e.startswith("front at x = ") and "overtaken" in e]
    assert len(caught) == 1 and "captured from then on" in caught[0]
    t_caught = float(caught[0].split("at t = ")[1].split(":")[0])
    assert 8.0 < t_caught < 9.5
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    assert float(ds.x_front.sel(time=5.0)) == pytest.approx(200.0 + 2 * math.sqrt(G * 5.0) * 5.0, rel=1e-9)
    # plain noc at 12800 cells: 1410.1 m (h = 1e-6 h0); the captured front at 800 cells: about 1375.
    assert 1360.0 < float(ds.x_front.sel(time=35.0)) < 1420.0
