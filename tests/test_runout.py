"""The paper's problem 3 (configs/runout.toml): an avalanche comes to rest on the run-out
and a shock travels back upslope (docs/theory.md, "The paper's test problems", 3)."""


import numpy as np
import pytest

import avaflow1d
from scenes import CONFIGS

TIMES = [0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0, 21.0, 24.0, 27.0, 30.0, 45.0, 60.0]


def run(solver, cells=180):
    return avaflow1d.run(CONFIGS / "runout.toml", solver=solver,
                         overrides=[f"domain.cells={cells}", f"output.times={TIMES}"])


def steepest_rise(ds, t, x_from=15.0):
    """Position of the steepest upward step of h (downslope) beyond x_from."""
    h = ds.h.sel(time=t).values
    x = ds.x.values
    g = np.where(x[:-1] > x_from, np.diff(h), -np.inf)
    j = int(np.argmax(g))
    return 0.5 * (x[j] + x[j + 1]), g[j]


@pytest.fixture(scope="module", params=["noc", "noc-ft"])
def runout(request):
    return request.param, run(request.param)


def assert_budget_and_positivity(ds):
    assert np.all(np.isfinite(ds.h.values)) and float(ds.h.min()) >= 0.0
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))


def assert_front_stops_and_a_shock_travels_upslope(ds):
    front = ds.x_front.sel(time=[18.0, 24.0, 30.0, 60.0]).values
    assert 30.5 < front[0] < 33.0 and np.ptp(front) < 0.05
    positions = [steepest_rise(ds, t) for t in (15.0, 18.0, 21.0, 24.0)]
    xs = [p for p, _ in positions]
    assert all(jump > 0.1 for _, jump in positions)          # a shock has formed
    assert all(b <= a for a, b in zip(xs, xs[1:])) and xs[-1] < xs[0] - 2.0   # and moves upslope


def assert_held_where_friction_can(ds):
    """Wherever zeta <= delta: u = 0 exactly and h unchanged to 1e-12 from t = 30 to 60."""
    rest = ds.zeta.values <= 30.0 + 1e-12
    late = ds.sel(time=[30.0, 45.0, 60.0])
    assert np.all(late.u.values[:, rest] == 0.0)
    dh = np.abs(late.h.values[-1] - late.h.values[0])[rest]
    assert dh.max() <= 1e-12 * float(ds.h.max())


def test_mass_positivity(runout):
    assert_budget_and_positivity(runout[1])


def test_front_stops_and_a_shock_travels_upslope(runout):
    assert_front_stops_and_a_shock_travels_upslope(runout[1])


def test_noc_holds_the_deposit_where_friction_can(runout):
    """noc and noc-ft (noc-ft's resting margins are split like resting cells, docs/rest.md)."""
    assert_held_where_friction_can(runout[1])


def test_noc_ft_deposit_is_exactly_at_rest(runout):
    """With tracked margins the whole deposit stops: |u| = 0 everywhere from t = 24."""
    solver, ds = runout
    if solver != "noc-ft":
        pytest.skip("plain noc keeps a thin back edge sliding on the incline (docs/rest.md)")
    assert np.all(np.abs(ds.u.sel(time=[24.0, 30.0, 45.0, 60.0]).values) <= 1e-10)


#: Outputs every 3 time units to t = 240 for the long rest test.
LONG = [3.0 * k for k in range(81)]


def stopping_time(ds, tol=1e-10):
    """First output time from which max |u| <= tol at every later output.

    With outputs every 3 time units this is the stopping time rounded up to the
    output grid: the deposit stopped somewhere in the 3 units before it.
    """
    moving = np.flatnonzero(np.abs(ds.u.values).max(axis=1) > tol)
    assert moving.size and moving[-1] + 1 < ds.sizes["time"], "the deposit never stopped"
    return float(ds.time.values[moving[-1] + 1])


@pytest.mark.parametrize("cells", [180, 360])
def test_noc_ft_deposit_does_not_creep(cells):
    """Once stopped, |u| <= 1e-10 everywhere and h changes by less than 1e-6
    (relative L1) until 10 times the stopping time."""
    ds = avaflow1d.run(CONFIGS / "runout.toml", solver="noc-ft",
                       overrides=[f"domain.cells={cells}", f"output.times={LONG}"])
    t_stop = stopping_time(ds)
    assert 0.0 < t_stop and 10.0 * t_stop <= LONG[-1], t_stop      # the run covers 10 t_stop
    span = ds.sel(time=[t for t in LONG if t_stop <= t <= 10.0 * t_stop])
    assert np.all(np.abs(span.u.values) <= 1e-10)
    h_stop = ds.h.sel(time=t_stop).values
    creep = np.abs(span.h.values - h_stop).sum(axis=1) / np.abs(h_stop).sum()
    assert creep.max() < 1e-6, creep.max()                 # at every output, 10 t_stop included
    assert float(span.time[-1]) == 10.0 * t_stop
    budget = ds.mass - ds.mass[0]
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0]))
    assert float(ds.h.min()) >= 0.0
    # The margins of the deposit stay where they stopped.
    assert np.ptp(span.x_front.values) == 0.0 and np.ptp(span.x_tail.values) == 0.0
