"""The Lagrangian backend at the end of a flow (issue 24, item 6; docs/lagrangian.md):
bodies that leave through an open end, separate bodies, and the earth-pressure kick."""

import pathlib

import numpy as np
import pytest

import avaflow1d
from avaflow1d.errors import SceneError
from avaflow1d.scene import load_scene, load_scene_dict
from avaflow1d.solvers.chain import _tridiagonal, reactive_kick, switching_kick
from scenes import CONFIGS, scene_doc

SCENES = pathlib.Path(__file__).parent / "data" / "lagrangian_end"

#: noc (MC) on problem 3 at 3600 grid cells, deposit at t = 45 (front and tail: the
#: outermost x with h >= 1e-3 h0, interpolated); at 900 / 1800 cells 31.512 / 31.490
#: and 22.044 / 22.031.  Release centre 4: travel 27.48.
P3_FRONT, P3_TAIL, P3_TRAVEL = 31.4809, 22.0535, 27.4809


def deposit_edges(ds, h0):
    """Outermost x with h >= 1e-3 h0 at the last output, interpolated between centres."""
    x, h = ds.x.values, ds.h.isel(time=-1).values
    thr = 1e-3 * h0
    wet = np.flatnonzero(h >= thr)
    i, k = wet[0], wet[-1]
    tail = x[i - 1] + (thr - h[i - 1]) * (x[i] - x[i - 1]) / (h[i] - h[i - 1])
    front = x[k] + (thr - h[k]) * (x[k + 1] - x[k]) / (h[k + 1] - h[k])
    return front, tail

@pytest.mark.parametrize("name", ["cap_out_outflow", "cap_out_free"])
def test_a_cap_leaving_through_an_open_end_runs_to_its_end(name):
    """Before: IndexError in chain._extended once one material cell was left inside."""
    ds = avaflow1d.run(load_scene(SCENES / f"{name}.toml"))
    assert ds.attrs["run_status"] == "success", ds.attrs["run_message"]
    assert float(ds.time[-1]) == 30.0
    released = float(ds.mass[0])
    assert released == pytest.approx(4.0, rel=1e-12)
    # All of it left by t = 30, and the budget books it to rounding.
    assert float(ds.mass[-1]) == 0.0
    assert float(ds.mass_inflow_right[-1]) == pytest.approx(-released, rel=1e-12)
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * released)
    # No margin reported where no material is.
    assert np.isnan(ds.x_front.values[-1]) and np.isnan(ds.x_tail.values[-1])
    inside = ~np.isnan(ds.x_front.values)
    assert np.all(ds.x_front.values[inside] <= 30.0)


def test_a_fast_impact_on_a_wall_runs_to_its_end():
    """A cap at u = 6 into a downslope wall: before, 'material cell 42 inverted' at
    t = 1.125 (the step length came from the lagged velocities); now the step that
    would close a cell by more than half is taken again, shorter."""
    ds = avaflow1d.run(load_scene(SCENES / "wall_impact.toml"))
    assert ds.attrs["run_status"] == "success", ds.attrs["run_message"]
    assert float(ds.time[-1]) == 1.5
    nodes = ds.node_x.values
    assert np.all(np.diff(nodes, axis=1) > 0.0) and np.all(nodes <= 20.0)
    assert float(ds.x_front[-1]) == 20.0            # it piles against the wall
    np.testing.assert_array_equal(ds.mass_inflow_right.values, 0.0)
    np.testing.assert_allclose(ds.mass.values, 4.0, rtol=1e-13)


def test_separate_bodies_are_refused_up_front():
    """Before: 'the time step collapsed' at t = 0.53 (the empty cells between them closed)."""
    with pytest.raises(SceneError, match=r"^release: holds separate bodies .*use noc or noc-ft$"):
        avaflow1d.run(load_scene(SCENES / "two_blocks.toml"))


def test_empty_cells_at_the_ends_of_a_table_are_not_material_cells():
    doc = scene_doc(tomllib_load(SCENES / "cap_out_outflow.toml"), release__kind="table",
                    release__centre=None, release__half_length=None, release__height=None,
                    release__velocity=None)
    doc["release"] = {"kind": "table", "points": {"x": [2.0, 6.0, 8.0, 10.0, 14.0], "h": [0.0, 0.0, 1.0, 1.0, 0.0]}}
    doc["output"] = {"times": [0.0, 1.0]}
    ds = avaflow1d.run(load_scene_dict(doc))
    assert ds.attrs["run_status"] == "success"
    assert float(ds.node_x.isel(time=0)[0]) == pytest.approx(6.0)
    assert np.all(ds.cell_h.isel(time=0).values > 0.0)


def tomllib_load(path):
    import tomllib

    return tomllib.loads(path.read_text(encoding="utf-8"))


def test_reactive_kick_holds_a_cell_rigid_between_the_two_pressures():
    """Two cells, the middle node pushed right so that the left cell stretches with
    K_pass and shrinks with K_act: its K is the one that keeps it rigid."""
    u = np.ones(3)
    a0 = np.array([0.0, -1.0, 0.0])        # K_act alone: cell 0 shrinks
    left = np.array([0.0, 2.0, 0.0])       # K_pass in cell 0 pushes node 1 right
    right = np.array([0.0, 0.0, 0.0])
    new, theta = reactive_kick(u, a0, left, right, None, 0.1)
    assert theta[0] == pytest.approx(0.5)
    assert new[1] - new[0] == pytest.approx(0.0, abs=1e-15)
    # The two-valued rule takes K_act there, and the cell shrinks.
    new2, theta2 = switching_kick(u, a0, left, right, None, 0.1)
    assert theta2[0] == 0.0 and new2[1] < new2[0]


def test_tridiagonal_solve():
    rng = np.random.default_rng(3)
    n = 9
    a, c, d = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    b = 4.0 + rng.random(n)
    A = np.diag(b) + np.diag(a[1:], -1) + np.diag(c[:-1], 1)
    np.testing.assert_allclose(_tridiagonal(a, b, c, d), np.linalg.solve(A, d), rtol=1e-13, atol=1e-14)
    assert _tridiagonal(np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2)) is None


@pytest.mark.parametrize("cells, front, tail", [(40, 31.3184, 21.8391), (80, 31.3444, 22.1275)])
def test_problem3_deposit_is_noc_s(cells, front, tail):
    """K in between (issue 24).  Before, with K_act or K_pass only: front 30.08 / 29.59 /
    29.44 at 40 / 80 / 160 material cells, 6-7 % of the travel short of noc's; now
    31.32 / 31.34 / 31.44 (tail 21.84 / 22.13 / 22.34: 0.8 / 0.3 / 1.0 %)."""
    import tomllib

    doc = scene_doc(tomllib.loads((CONFIGS / "runout.toml").read_text(encoding="utf-8")), domain__cells=1800)
    doc["output"] = {"times": [0.0, 45.0]}
    doc["solver"] = {"name": "lagrangian", "cfl": 0.4, "cells": cells}
    ds = avaflow1d.run(load_scene_dict(doc))
    f, t = deposit_edges(ds, 1.0)
    assert (f, t) == (pytest.approx(front, abs=2e-3), pytest.approx(tail, abs=2e-3))
    assert abs(f - P3_FRONT) < 0.01 * P3_TRAVEL and abs(t - P3_TAIL) < 0.01 * P3_TRAVEL
    np.testing.assert_array_equal(ds.node_u.isel(time=-1).values, 0.0)     # at rest, exactly
    assert float(ds.mass[-1]) == pytest.approx(float(ds.mass[0]), rel=1e-13)


def test_a_block_stretching_on_a_slope_steeper_than_delta_reports_margins_at_material():
    """35 deg > delta = 20 deg, a block with 1 cm tapers (20 material cells, the front
    cell 11 m long at t = 15): it runs to its end, and the reported tail and front are
    within 3 grid cells of the 1e-3 h0 contour (measured: 0.25-0.5 m at the tail, up to
    1.3 m at the front, where h falls to 0 over the last cell)."""
    ds = avaflow1d.run(load_scene(SCENES / "stretching_block.toml"))
    assert ds.attrs["run_status"] == "success", ds.attrs["run_message"]
    np.testing.assert_allclose(ds.mass.values, 10.0, rtol=1e-13)
    x = ds.x.values
    dx = x[1] - x[0]
    for i in range(len(ds.time)):
        wet = x[ds.h.isel(time=i).values >= 1e-3]
        assert abs(float(ds.x_tail[i]) - wet[0]) <= 3 * dx
        assert abs(float(ds.x_front[i]) - wet[-1]) <= 3 * dx
