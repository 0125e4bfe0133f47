"""noc at its boundaries and at rest against a wall (docs/numerics.md, "Boundaries").

The boundary rule: a `wall` is impermeable (a crossing is an error), `free` and
`outflow` let material leave and never enter, `inflow` lets the prescribed state in.
The figures named "before" were measured at commit d6d3630.
"""

import numpy as np
import pytest

import avaflow1d
from avaflow1d.errors import SimulationFailed
from avaflow1d.scene import load_scene, load_scene_dict
from avaflow1d.solvers import Problem, get_solver
from scenes import CONFIGS, PHYSICAL, scene_doc

RECONSTRUCTIONS = ("minmod", "mc", "vanleer", "superbee", "central", "weno2", "weno3", "central3")


def budget_error(ds):
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    return float(np.abs(budget.values).max()) / float(ds.mass[0])


@pytest.mark.parametrize("kind", ["free", "outflow"])
@pytest.mark.parametrize("cells, reconstruction", [(40, "minmod"), (40, "central"), (100, "minmod"),
                                                   (100, "weno3")])
def test_an_open_end_never_lets_mass_in(kind, cells, reconstruction):
    """The Table I cap on a coarse grid to t = 20: its back edge touches x = 0 at once.

    Before, with `free`: 3.66 (86 % of the release) entered through x = 0 by t = 20 at
    40 cells with minmod, 0.087 (2 %) at 100 cells, from a film copied into the ghosts.
    """
    scene = load_scene(CONFIGS / "parabolic_cap.toml", [
        f"domain.cells={cells}", f"solver.reconstruction={reconstruction}", f"boundaries.left={kind}",
        f"boundaries.right={kind}", "output.times=[0, 1, 2, 4, 8, 12, 16, 20]"])
    ds = avaflow1d.run(scene)
    assert budget_error(ds) <= 1e-12
    assert np.all(ds.mass_inflow_left.values <= 0.0) and np.all(ds.mass_inflow_right.values <= 0.0)
    assert np.all(np.diff(ds.mass.values) <= 1e-15 * float(ds.mass[0]))
    assert float(ds.h.min()) >= 0.0


@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_nothing_crosses_a_wall(reconstruction):
    """A physical cap slides into a downslope wall (walls at both ends).

    Before: with central slopes 0.197 (0.37 % of the release) entered through the
    downslope wall by t = 20 s (the resting slopes broke the mirror symmetry).
    """
    doc = scene_doc(PHYSICAL, boundaries__left="wall", boundaries__right="wall", domain__x_max="120 m",
                    solver__reconstruction=reconstruction,
                    output__times=["0 s", "10 s", "20 s", "30 s"])
    ds = avaflow1d.run(load_scene_dict(doc))
    m0 = float(ds.mass[0])
    assert np.all(np.abs(ds.mass_inflow_left.values) <= 1e-13 * m0)
    assert np.all(np.abs(ds.mass_inflow_right.values) <= 1e-13 * m0)
    np.testing.assert_allclose(ds.mass.values, m0, rtol=1e-13)


def backend(doc):
    scene = load_scene_dict(doc)
    cls = get_solver(scene.solver.name)
    return cls(Problem.from_scene(scene), **dict(scene.solver.options))


@pytest.mark.parametrize("kind, amount, message", [
    ("wall", 1e-6, "crossed the wall"), ("wall", -1e-6, "crossed the wall"),
    ("free", 1e-6, "entered through the free end"), ("outflow", 1e-6, "entered through the outflow end"),
])
def test_a_forbidden_crossing_is_an_error(kind, amount, message):
    b = backend(scene_doc(PHYSICAL, boundaries__right=kind))
    state = b.initial_state()
    b.check(state, 0.0)
    bad = type(state)(state.h, state.m, 0, 0.0, amount * float(state.h.sum()) * b.dx)
    with pytest.raises(SimulationFailed, match=message):
        b.check(bad, 1.0)


def test_leaving_through_an_open_end_is_not_an_error():
    b = backend(scene_doc(PHYSICAL, boundaries__right="outflow"))
    state = b.initial_state()
    b.check(type(state)(state.h, state.m, 0, -1.0, -2.0), 1.0)


#: Outputs of the wall runs [s].
WALL_TIMES = [0.0, 100.0, 150.0, 200.0]


@pytest.fixture(scope="module")
def wall_piles():
    """The physical cap (35 deg, delta 30, phi 32) slides into a wall at 120 m."""
    runs = {}
    for reconstruction in RECONSTRUCTIONS:
        doc = scene_doc(PHYSICAL, boundaries__right="wall", domain__x_max="120 m",
                        solver__reconstruction=reconstruction,
                        output__times=[f"{t} s" for t in WALL_TIMES])
        runs[reconstruction] = avaflow1d.run(load_scene_dict(doc), raise_on_failure=False)
    return runs


@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_a_deposit_against_a_downslope_wall_comes_to_rest(wall_piles, reconstruction):
    """From t = 100 s the pile at the wall has u = 0 exactly and h frozen to rounding.

    Before: the cells next to the wall kept 0.02-0.09 m/s into it at every step (mc to
    weno3), up to 0.5 m/s with minmod, and h there changed by up to 0.5 m from t = 100
    to 200 s; central3 blew up.  What still moves is a thin back edge on the
    35 deg incline, where nothing can rest by itself (zeta > delta; docs/rest.md).
    """
    ds = wall_piles[reconstruction]
    assert ds.attrs["run_status"] == "success"
    assert budget_error(ds) <= 1e-12 and float(ds.mass_inflow_right[-1]) == 0.0
    h = ds.h.sel(time=WALL_TIMES[1:]).values
    u = ds.u.sel(time=WALL_TIMES[1:]).values
    top = h[-1].max()
    # The pile: the cells from the wall up to where h falls below a tenth of its top.
    thin = np.flatnonzero(h[-1] < 0.1 * top)
    pile = np.arange(thin[-1] + 1, len(h[-1]))
    assert len(pile) >= 6 and h[-1][-1] > 0.5 * top
    assert np.all(u[:, pile] == 0.0), np.abs(u[:, pile]).max()
    # Frozen wherever no moving material is within two cells (the stencil of a pair
    # of substeps: the top of the pile trades mass with the back edge).
    still = np.all(u == 0.0, axis=0)
    frozen = [j for j in pile if still[max(j - 2, 0):j + 3].all()]
    assert len(frozen) >= len(pile) - 2
    assert np.abs(h[:, frozen] - h[-1, frozen]).max() <= 1e-12 * top
    # The rest moves only in the thin back edge, holding a small part of the mass.
    moving = np.abs(u[-1]) > 0.0
    assert np.all(h[-1][moving] < 0.1 * top)
    assert h[-1][moving].sum() <= 0.025 * h[-1].sum()


@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_a_dam_break_against_a_wall_on_flat_ground_stops_everywhere(reconstruction):
    """zeta = 0 <= delta = 20 deg: the whole deposit stops, the wall cells included."""
    x = [9.999, 10.0, 14.0, 14.001]
    doc = scene_doc(PHYSICAL, topography__inclination="0 deg", material__basal_friction="20 deg",
                    material__internal_friction="25 deg", domain__x_min="0 m", domain__x_max="16 m",
                    domain__cells=64, boundaries__right="wall", solver__reconstruction=reconstruction,
                    output__times=["0 s", "20 s", "40 s"])
    doc["release"] = {"kind": "table", "points": {"x": x, "h": [0.0, 1.0, 1.0, 0.0], "units": "m"}}
    ds = avaflow1d.run(load_scene_dict(doc))
    assert budget_error(ds) <= 1e-12
    late = ds.sel(time=[20.0, 40.0])
    assert float(late.h.values[0][-1]) > 0.0          # the deposit reaches the wall
    assert np.all(late.u.values == 0.0), np.abs(late.u.values).max()
    assert np.abs(late.h.values[1] - late.h.values[0]).max() <= 1e-12


def reflected_shock(h0=1.0, u0=2.0, g=9.81):
    """State h_m (at rest) behind the shock a flow (h0, u0) sends back from a wall, and its speed."""
    from scipy.optimize import brentq

    def momentum(hm):
        s = -h0 * u0 / (hm - h0)
        return -s * h0 * u0 - (0.5 * g * hm * hm - h0 * u0 * u0 - 0.5 * g * h0 * h0)

    hm = brentq(momentum, h0 * (1.0 + 1e-9), 10.0 * h0, xtol=1e-14)
    return hm, -h0 * u0 / (hm - h0)


@pytest.mark.parametrize("reconstruction", ["minmod", "mc", "central", "weno3", "central3"])
def test_a_flow_into_a_wall_reflects_the_exact_shock(reconstruction):
    """The wall stops what arrives at it (docs/numerics.md), and the shock it sends back is exact:
    h 1 m, u 2 m/s on flat frictionless ground into a wall at 100 m, t = 10 s."""
    hm, s = reflected_shock()
    doc = {"scene": {"units": "physical"}, "domain": {"x_min": "0 m", "x_max": "100 m", "cells": 400},
           "topography": {"kind": "plane", "inclination": "0 deg"},
           "material": {"basal_friction": "0 deg", "internal_friction": "0 deg"},
           "release": {"kind": "riemann", "position": "50 m", "left_h": "1 m", "left_u": "2 m/s",
                       "right_h": "1 m", "right_u": "2 m/s"},
           "boundaries": {"left": "inflow", "right": "wall"},
           "solver": {"name": "noc", "cfl": 0.4, "reconstruction": reconstruction},
           "output": {"times": ["0 s", "10 s"]}}
    scene = load_scene_dict(doc)
    ds = avaflow1d.run(scene)
    assert budget_error(ds) <= 1e-12 and float(ds.mass_inflow_right[-1]) == 0.0
    x, dx = scene.domain.centres, scene.domain.dx
    h, u = ds.h.sel(time=10.0).values, ds.u.sel(time=10.0).values
    level = 0.5 * (hm + 1.0)
    j = int(np.flatnonzero(h < level)[-1])
    shock = x[j] + (level - h[j]) / (h[j + 1] - h[j]) * dx
    assert abs(shock - (100.0 + 10.0 * s)) <= 0.25 * dx
    behind = x > 100.0 + 10.0 * s + 5.0
    assert np.abs(h[behind] / hm - 1.0).max() <= 1e-3 and np.abs(u[behind]).max() <= 1e-3


@pytest.mark.parametrize("config", ["runout.toml", "parabolic_cap.toml"])
def test_central3_runs_the_paper_problems(config):
    """Before: "time step collapsed" at t < 0.4 on both."""
    times = [0.0, 30.0, 45.0, 60.0] if config == "runout.toml" else [0.0, 4.0, 8.0]
    ds = avaflow1d.run(CONFIGS / config, overrides=["solver.reconstruction=central3", f"output.times={times}"])
    assert ds.attrs["run_status"] == "success" and budget_error(ds) <= 1e-12
    assert float(ds.h.min()) >= 0.0
    if config == "runout.toml":
        # The deposit holds wherever friction can (zeta <= delta), as with minmod.
        rest = ds.zeta.values <= 30.0 + 1e-12
        late = ds.sel(time=times[1:])
        assert np.all(late.u.values[:, rest] == 0.0)
        assert np.abs(late.h.values[-1] - late.h.values[0])[rest].max() <= 1e-12 * float(ds.h.max())
