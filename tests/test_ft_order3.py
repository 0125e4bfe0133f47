"""noc-ft at third order (solver.order = 3): Table I, a second cap, rest, mass.

docs/front_tracking.md §9; the interior is docs/third_order.md's.
"""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.exact import exact_solution
from avaflow1d.scene import load_scene, load_scene_dict
from scenes import CONFIGS

TABLE_TIMES = [0.0, 1.0, 2.0, 4.0, 6.0, 8.0]


def budget(ds):
    b = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    return float(np.abs(b).max() / ds.mass[0])


def errors(scene, ds):
    """E (84) against exact cell averages at every output after t = 0."""
    cap = exact_solution(scene)
    out = {}
    for t in ds.time.values[1:]:
        hbar, _ = cap.cell_averages(scene.domain.edges, t)
        out[float(t)] = float(np.abs(ds.h.sel(time=t).values - hbar).sum() / hbar.sum())
    return out


def table1(cells, times, reconstruction="weno3"):
    scene = load_scene(CONFIGS / "parabolic_cap.toml",
                       [f"domain.cells={cells}", f"output.times={times}", "solver.name=noc-ft",
                        "solver.order=3", f"solver.reconstruction={reconstruction}"])
    ds = avaflow1d.run(scene)
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    return scene, ds


#: The paper's NFT columns of Table I (E (84) at its dx = 32/90, 32/180, 32/360: ours at
#: 100, 200, 400 cells on [0, 320/9]), as docs/front_tracking.md section 8 quotes them.
PAPER_NFT = {
    100: {1.0: 6.429e-4, 2.0: 1.6521e-3, 4.0: 2.3625e-3, 6.0: 2.3641e-3, 8.0: 2.2648e-3},
    200: {1.0: 1.023e-4, 2.0: 2.217e-4, 4.0: 2.776e-4, 6.0: 2.680e-4, 8.0: 2.620e-4},
    400: {1.0: 1.50e-5, 2.0: 3.03e-5, 4.0: 3.31e-5, 6.0: 3.18e-5, 8.0: 3.11e-5},
}


@pytest.fixture(scope="module")
def table():
    return {n: table1(n, TABLE_TIMES) for n in (100, 200, 400)}


@pytest.mark.parametrize("reconstruction", ["weno3", "central3"])
def test_table1_beats_the_paper_at_its_own_cell_sizes(table, reconstruction):
    """E (84) at every output of Table I no larger than the paper's NFT column at the
    paper's dx, and E(8) <= 1e-5 at 400 cells (docs/front_tracking.md section 9).
    Measured E(8), weno3: 1.87e-4, 2.57e-5, 3.63e-6 at 100, 200, 400 cells (the paper:
    2.26e-3, 2.62e-4, 3.11e-5); central3: 1.74e-4, 2.58e-5, 3.64e-6."""
    runs = table if reconstruction == "weno3" else \
        {n: table1(n, TABLE_TIMES, reconstruction) for n in (100, 200, 400)}
    for n, paper in PAPER_NFT.items():
        e = errors(*runs[n])
        for t, limit in paper.items():
            assert e[t] <= limit, (n, t, e[t], limit)
    assert errors(*runs[400])[8.0] <= 1e-5


def test_table1_at_third_order(table):
    """The paper's 360-cell figure at 400 cells (E(8) <= 3.1e-5), order >= 2.7 at t = 4, 8.
    Measured: E(8) = 2.57e-5, 3.63e-6 at 200, 400 cells (order 2.82; 2.87 at t = 4)."""
    e = {n: errors(*table[n]) for n in table}
    assert e[400][8.0] <= 3.1e-5, e[400]
    for t in (4.0, 8.0):
        assert math.log2(e[200][t] / e[400][t]) >= 2.7, (t, e)


def test_table1_margins_at_third_order(table):
    scene, ds = table[400]
    cap = exact_solution(scene)
    dx = scene.domain.dx
    assert abs(float(ds.x_front.sel(time=8.0)) - cap.front(8.0)) <= 0.05 * dx
    assert abs(float(ds.x_tail.sel(time=8.0)) - cap.tail(8.0)) <= 0.05 * dx


def test_order_holds_with_only_the_final_output():
    """The step sequence changes with the outputs; the order must not (measured 2.93:
    E(8) = 2.88e-5, 3.78e-6 at 200, 400 cells)."""
    e = {n: errors(*table1(n, [0.0, 8.0]))[8.0] for n in (200, 400)}
    assert math.log2(e[200] / e[400]) >= 2.5, e


def second_cap(cells):
    """A cap of other size, speed and spread on 35 deg with delta = phi = 25 deg; the
    similarity solution holds to t = 6 (the tail's velocity stays >= 0.58)."""
    doc = {"scene": {"title": "second cap", "units": "dimensionless"},
           "domain": {"x_min": 0.0, "x_max": 30.0, "cells": cells},
           "topography": {"kind": "plane", "inclination": 35.0},
           "material": {"basal_friction": 25.0, "internal_friction": 25.0},
           "release": {"kind": "cap", "centre": 4.0, "half_length": 2.5, "height": 0.8,
                       "velocity": 1.5, "spread_rate": 0.3},
           "solver": {"name": "noc-ft", "cfl": 0.3, "order": 3, "reconstruction": "weno3"},
           "output": {"times": [0.0, 2.0, 4.0, 6.0]}}
    scene = load_scene_dict(doc)
    ds = avaflow1d.run(scene)
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    return errors(scene, ds)


def test_a_second_cap_at_third_order():
    """Measured: E(6) = 1.20e-5, 1.58e-6 at 300, 600 cells (order 2.93; second order: 1.81)."""
    e = {n: second_cap(n) for n in (300, 600)}
    for t in (2.0, 4.0, 6.0):
        assert math.log2(e[300][t] / e[600][t]) >= 2.5, (t, e)


def test_runout_comes_to_rest_exactly_at_third_order():
    """Problem 3 at 180 cells: |u| = 0 everywhere and h unchanged bit for bit from the
    stopping time to 10 times it, the margins where they stopped.  The stopping time is
    the first output after the last one at which u was not 0 or h had changed (measured:
    27; the deposit settles between t = 24 and 30, as noc's at 1440 cells does)."""
    times = [3.0 * k for k in range(101)]
    ds = avaflow1d.run(CONFIGS / "runout.toml", solver="noc-ft",
                       overrides=["domain.cells=180", f"output.times={times}", "solver.order=3",
                                  "solver.reconstruction=weno3"])
    assert budget(ds) <= 1e-12 and float(ds.h.min()) >= 0.0
    h = ds.h.values
    moving = np.flatnonzero((np.abs(ds.u.values).max(axis=1) > 0.0)
                            | np.concatenate([[True], (h[1:] != h[:-1]).any(axis=1)]))
    t_stop = float(ds.time.values[moving[-1] + 1])
    assert 10.0 * t_stop <= times[-1], t_stop
    span = ds.sel(time=[t for t in times if t_stop <= t <= 10.0 * t_stop])
    assert np.all(span.u.values == 0.0)
    assert np.all(span.h.values == span.h.values[0])
    assert np.ptp(span.x_front.values) == 0.0 and np.ptp(span.x_tail.values) == 0.0
