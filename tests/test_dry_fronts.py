"""noc at dry fronts (docs/numerics.md, "Vacuum, positivity and the wet/dry front").

Ritter's and Stoker's dam breaks against their exact solutions, the Table I cap with
every reconstruction, and the time step a captured front may take.  The figures named
"before" were measured at commit d6d3630, before the wet/dry treatment.
"""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.exact import RitterDamBreak, exact_solution
from avaflow1d.exact import stoker_state as exact_stoker_state
from avaflow1d.scene import load_scene
from scenes import CONFIGS

G = 9.81
H0 = 10.0
C0 = math.sqrt(G * H0)
T = 20.0
RECONSTRUCTIONS = ("minmod", "mc", "vanleer", "superbee", "central", "weno2", "weno3", "central3")


def dam_break(cells, reconstruction, right_h=0.0):
    """configs/dam_break.toml with noc: flat, frictionless, K = 1, h0 = 10 m at rest for
    x < 0 onto right_h, on [-500, 1500] m, walls, output at t = 0 and 20 s."""
    scene = load_scene(CONFIGS / "dam_break.toml", [f"domain.cells={cells}", "solver.name=noc",
                                                    f"solver.reconstruction={reconstruction}",
                                                    f"release.right_h={right_h} m", f'output.times=["0 s", "{T} s"]'])
    return scene, avaflow1d.run(scene)


RITTER = RitterDamBreak(H0, G)


def assert_budget(ds):
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))
    assert float(ds.h.min()) >= 0.0


#: The exact 1e-3 m contour at t = 20 s: 2 c0 t - 3 sqrt(g 1e-3) t from the dam.
CONTOUR = RITTER.contour(1e-3, T)

#: Ritter at t = 20 s, before: distance [m] of the centre of the last cell with
#: h > 1e-3 m behind CONTOUR, and the relative L1 error of h against exact cell
#: averages.  (Measured as h crossing 1e-3 m: 10.5 m and 5.5 m at 6400 cells; the centre of the last
#: cell gives 10.71 m and 5.71 m, h crossing 1e-3 m interpolated between centres 10.51 m
#: and 5.62 m.)  Now: MC 5.08 m at 6400 cells, the rest unchanged.
RITTER_BEFORE = {
    ("minmod", 400): (47.74, 4.46e-3), ("minmod", 1600): (25.87, 1.15e-3), ("minmod", 6400): (10.71, 2.9e-4),
    ("mc", 400): (42.74, 2.87e-3), ("mc", 1600): (20.87, 7.1e-4), ("mc", 6400): (5.5, 1.8e-4),
}


@pytest.mark.parametrize("reconstruction, cells", sorted(RITTER_BEFORE), ids=lambda v: str(v))
def test_ritter_front_moves_with_its_material(reconstruction, cells):
    scene, ds = dam_break(cells, reconstruction)
    assert_budget(ds)
    x = scene.domain.centres
    h = ds.h.sel(time=T).values
    u = ds.u.sel(time=T).values
    j = int(np.flatnonzero(h > 1e-3)[-1])
    lag_limit, l1_limit = RITTER_BEFORE[reconstruction, cells]
    lag = CONTOUR - x[j]
    assert 0.0 < lag <= lag_limit, lag
    # No thin cell faster than the flow: the last cell moves with the fan.
    exact_u = (2.0 / 3.0) * (C0 + x[j] / T)
    assert abs(u[j] / exact_u - 1.0) <= 0.1, (u[j], exact_u)
    # Nothing anywhere outruns the fan's tip (2 c0), beyond the same 10 %.
    assert float(np.abs(u).max()) <= 1.1 * 2.0 * C0
    hbar, _ = RITTER.cell_averages(scene.domain.edges, T)
    l1 = np.abs(h - hbar).sum() / hbar.sum()
    assert l1 <= l1_limit, l1


def stoker_state(h_right=1.0):
    return exact_stoker_state(H0, h_right, G)


@pytest.mark.parametrize("reconstruction", ["minmod", "mc"])
def test_stoker_shock_and_middle_state(reconstruction):
    """Before: shock -0.20 (minmod) and -0.11 cells (MC) off; middle state 1.1e-4 and 3.4e-5."""
    hm, um, s = stoker_state()
    scene, ds = dam_break(6400, reconstruction, right_h=1.0)
    assert_budget(ds)
    dx, x = scene.domain.dx, scene.domain.centres
    h = ds.h.sel(time=T).values
    u = ds.u.sel(time=T).values
    level = 0.5 * (hm + 1.0)
    j = int(np.flatnonzero(h > level)[-1])
    shock = x[j] + (h[j] - level) / (h[j] - h[j + 1]) * dx
    assert abs(shock - s * T) <= 0.3 * dx, (shock - s * T) / dx
    # The middle state between the rarefaction's tail and the shock (inner 80 %).
    a, b = (um - math.sqrt(G * hm)) * T, s * T
    inside = (x > a + 0.1 * (b - a)) & (x < b - 0.1 * (b - a))
    assert inside.sum() > 100
    assert np.max(np.abs(h[inside] / hm - 1.0)) <= 1e-3
    assert np.max(np.abs(u[inside] / um - 1.0)) <= 1e-3


@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_a_bore_onto_a_thin_wet_bed_runs_at_its_speed(reconstruction):
    """Stoker with h_r = 1 cm (h_m = 0.6683 m, bore speed 14.911 m/s): the bore within 2 cells.

    Before: with central slopes the bore ran 4.6 cells (400) and 24 cells (1600) ahead
    (thin cells ahead of it accelerated by m slopes unrelated to h); central3 stopped.
    Now -1.9 to +0.6 cells for every reconstruction.
    """
    hm, um, s = stoker_state(h_right=0.01)
    assert hm == pytest.approx(0.6683, abs=1e-4) and s == pytest.approx(14.911, abs=1e-3)
    for cells in (400, 1600):
        scene, ds = dam_break(cells, reconstruction, right_h=0.01)
        assert_budget(ds)
        dx, x = scene.domain.dx, scene.domain.centres
        h = ds.h.sel(time=T).values
        level = 0.5 * (hm + 0.01)
        j = int(np.flatnonzero(h > level)[-1])
        bore = x[j] + (h[j] - level) / (h[j] - h[j + 1]) * dx
        assert abs(bore - s * T) <= 2.0 * dx, (cells, (bore - s * T) / dx)
        assert float(np.abs(ds.u.sel(time=T)).max()) <= 1.1 * um


def cap_error(cells, reconstruction):
    scene = load_scene(CONFIGS / "parabolic_cap.toml", [f"domain.cells={cells}", "output.times=[0.0, 8.0]",
                                                         f"solver.reconstruction={reconstruction}"])
    ds = avaflow1d.run(scene)
    assert_budget(ds)
    hbar, _ = exact_solution(scene).cell_averages(scene.domain.edges, 8.0)
    return np.abs(ds.h.sel(time=8.0).values - hbar).sum() / hbar.sum()


#: E(84) at t = 8 with 200, 400, 800 cells, before: weno2 1.9e-2, 1.3e-2, 1.5e-2 and weno3
#: 2.0e-2, 1.4e-2, 1.9e-2 (no convergence), central3 stopped at t = 0.37, 0.05, 0.24
#: ("time step collapsed"), central 7.4e-3, 2.7e-3, 1.1e-3.  Now: orders 1.01 (minmod,
#: unchanged) to 1.78 (central3).
@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_cap_converges_with_every_reconstruction(reconstruction):
    errors = [cap_error(n, reconstruction) for n in (200, 400, 800)]
    assert errors[0] > errors[1] > errors[2], errors
    order = math.log2(errors[0] / errors[2]) / 2.0
    assert order >= 1.0, (errors, order)


@pytest.fixture(scope="module")
def fine_caps():
    """The Table I cap at 1000 and 2000 cells, outputs every time unit."""
    runs = {}
    for reconstruction in RECONSTRUCTIONS:
        for cells in (1000, 2000):
            scene = load_scene(CONFIGS / "parabolic_cap.toml", [
                f"domain.cells={cells}", f"solver.reconstruction={reconstruction}"])
            runs[reconstruction, cells] = (scene, avaflow1d.run(scene, raise_on_failure=False))
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_step_count_grows_as_the_cells(fine_caps, reconstruction):
    """Before: central 2906 -> 6600 steps (slope 1.18 here, 1.7 from 2000 to 4000),
    weno3 3372 -> 5996 (0.83), central3 stopped; now 2826 -> 5648 for every one."""
    runs = [fine_caps[reconstruction, n][1] for n in (1000, 2000)]
    assert all(ds.attrs["run_status"] == "success" for ds in runs)
    steps = [ds.attrs["run_steps"] for ds in runs]
    slope = math.log2(steps[1] / steps[0])
    assert abs(slope - 1.0) <= 0.1, steps


@pytest.mark.slow
@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_no_thin_cell_outruns_the_cap(fine_caps, reconstruction):
    """The fastest wet cell moves no faster than the cap's front (+10 %) at every output.

    Before: with central slopes at 4000 cells a cell of h ~ 2e-4 ran at 15.3 ahead of a
    front moving at 3.7 (t = 4), and it set the time step.
    """
    for cells in (1000, 2000):
        scene, ds = fine_caps[reconstruction, cells]
        assert ds.attrs["run_status"] == "success"
        cap = exact_solution(scene)
        for t in ds.time.values[1:]:
            h, u = ds.h.sel(time=t).values, ds.u.sel(time=t).values
            fastest = float(np.abs(u[h > 0.0]).max())
            front = float(cap.u(np.array([cap.front(t)]), t)[0])
            assert fastest <= 1.1 * front, (cells, t, fastest, front)


@pytest.mark.parametrize("reconstruction", RECONSTRUCTIONS)
def test_reservoir_at_a_free_end_stays(reconstruction):
    """Ritter's reservoir reaching a free upslope end, at rest there: nothing leaves.

    Dry ghosts wherever the boundary cell moved inwards made it drain as soon as
    rounding noise (m ~ 1e-60) reached the end: with central slopes 4.7 % of the
    mass had left through x = -500 m by t = 20 s, and h at the end was 7.7 m.
    """
    scene = load_scene(CONFIGS / "dam_break.toml", [
        "solver.name=noc", f"solver.reconstruction={reconstruction}", "material.earth_pressure=isotropic",
        "boundaries.left=free", "boundaries.right=free", f'output.times=["0 s", "10 s", "{T} s"]'])
    ds = avaflow1d.run(scene)
    assert_budget(ds)
    assert abs(float(ds.mass_inflow_left[-1])) <= 1e-12 * float(ds.mass[0])   # rounding only
    # The fan's back edge is at -c0 t = -198 m: the reservoir's end is untouched (but
    # for the scheme's numerical precursors, at rounding level).
    np.testing.assert_allclose(ds.h.values[-1][:10], H0, rtol=1e-9)
