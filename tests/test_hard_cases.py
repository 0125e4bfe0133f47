"""Hard cases every backend must survive, parametrised over the registry.

Each case asserts numbers: positivity, mass to round-off (with what crossed the
boundaries counted), no NaN, ordered margins, and rest where rest is the answer.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import avaflow1d
from avaflow1d.errors import SceneError, SimulationFailed
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import solvers
from scenes import CAP, scene_doc

BACKENDS = sorted(solvers)


def run(doc, solver, **options):
    doc = scene_doc(doc, solver__name=solver)
    doc["solver"] = {k: v for k, v in doc["solver"].items()
                     if k in ("name", "cfl") or k in solvers.get(solver).option_names()}
    return avaflow1d.run(load_scene_dict(doc), **options)


def run_with_shocks(doc, solver):
    """Run a case that forms shocks: a backend that cannot handle them must stop
    cleanly (a message naming the time, the output so far intact)."""
    if solvers.get(solver).handles_shocks:
        return run(doc, solver)
    with pytest.raises(SimulationFailed, match=r"at t = [0-9.e+-]+") as info:
        run(doc, solver)
    return info.value.dataset


def assert_sane(ds, rel=1e-12):
    assert np.all(np.isfinite(ds.h.values)) and np.all(np.isfinite(ds.m.values))
    assert float(ds.h.min()) >= 0.0
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= rel * float(ds.mass[0])), budget.values
    wet = np.isfinite(ds.x_front.values)
    assert np.all(ds.x_tail.values[wet] <= ds.x_front.values[wet])


def table_release(x, h, u=None):
    pts = {"x": list(map(float, x)), "h": list(map(float, h))}
    if u is not None:
        pts["u"] = list(map(float, u))
    return {"kind": "table", "points": pts}


def stable_height(zeta, delta, phi, half_length, margin=0.8):
    """Largest cap height that friction holds at rest: |sin zeta| + beta |h_x| <= tan delta cos zeta."""
    from avaflow1d.physics import earth_pressure_coefficients

    z, d, p = map(math.radians, (zeta, delta, phi))
    k_pass = max(earth_pressure_coefficients(p, d))
    spare = math.tan(d) * math.cos(z) - abs(math.sin(z))
    return margin * spare * half_length / (2.0 * math.cos(z) * k_pass)


# A smooth pile on a 20 degree slope with delta = 30, low enough that friction holds
# it everywhere (the steepest h_x at its margins included): it must not move.
PILE = scene_doc(
    CAP, topography__inclination=20.0, domain__x_min=0.0, domain__x_max=20.0, domain__cells=80,
    release__velocity=0.0, release__centre=10.0, release__half_length=4.0,
    release__height=stable_height(20.0, 30.0, 30.0, 4.0),
    solver__reconstruction="central", output__times=[0.0, 2.0, 10.0])


@pytest.mark.parametrize("solver", BACKENDS)
def test_pile_on_a_shallow_slope_stays_exactly_at_rest(solver):
    ds = run(PILE, solver)
    assert_sane(ds)
    assert np.all(ds.m.values == 0.0)
    np.testing.assert_allclose(ds.h.values[-1], ds.h.values[0], rtol=0, atol=1e-12 * float(ds.h.max()))


@pytest.mark.parametrize("solver", BACKENDS)
def test_neutral_slope_keeps_the_velocity(solver):
    """delta = zeta: gravity and friction cancel for a moving flow (a uniform layer)."""
    doc = scene_doc(CAP, topography__inclination=30.0, release__velocity=0.5,
                    boundaries__left="inflow", boundaries__right="outflow",
                    output__times=[0.0, 2.0])
    doc["release"] = {"kind": "riemann", "position": 17.0, "left_h": 0.4, "left_u": 0.5,
                      "right_h": 0.4, "right_u": 0.5}
    ds = run(doc, solver)
    assert_sane(ds)
    # Where there is material (the Lagrangian mesh lets none in through an inflow end).
    wet = ds.h.values[-1] > 0.0
    assert wet.sum() >= 90
    np.testing.assert_allclose(ds.u.values[-1][wet], 0.5, atol=1e-10)
    np.testing.assert_allclose(ds.h.values[-1][wet][1:-1], 0.4, atol=1e-10)


@pytest.mark.parametrize("solver", BACKENDS)
def test_dam_break_onto_a_dry_bed(solver):
    doc = scene_doc(CAP, topography__inclination=0.0, material__basal_friction=0.0,
                    material__internal_friction=0.0, domain__x_min=0.0, domain__x_max=20.0,
                    domain__cells=100, boundaries__left="wall", boundaries__right="wall",
                    output__times=[0.0, 1.0, 2.5])
    doc["release"] = {"kind": "riemann", "position": 10.0, "left_h": 1.0, "left_u": 0.0,
                      "right_h": 0.0, "right_u": 0.0}
    ds = run(doc, solver)
    assert_sane(ds)
    # Ritter: the front runs at 2 sqrt(beta h0) = 2 (K = 1, eps = 1, zeta = 0).
    front = float(ds.x_front.sel(time=1.0))
    assert 10.0 + 1.4 < front <= 10.0 + 2.0 + 0.5, front


@pytest.mark.parametrize("solver", BACKENDS)
def test_outflow_boundary_accounts_for_the_mass(solver):
    doc = scene_doc(CAP, domain__x_max=16.0, domain__cells=90, boundaries__right="outflow",
                    output__times=[0.0, 3.0, 6.0])
    ds = run(doc, solver)
    assert_sane(ds)
    # What left through x_max is what the exact cap has beyond it.
    cap = avaflow1d.exact_solution(load_scene_dict(doc))
    far = np.linspace(16.0, 60.0, 4001)
    beyond = float(cap.cell_averages(far, 6.0)[0] @ np.diff(far))
    assert beyond > 0.3 * float(ds.mass[0])
    assert -float(ds.mass_inflow_right[-1]) == pytest.approx(beyond, abs=0.03 * float(ds.mass[0]))


@pytest.mark.parametrize("solver", BACKENDS)
def test_two_caps_collide(solver):
    x = np.linspace(2.0, 14.0, 49)
    h = np.maximum(0.0, 1 - ((x - 5.0) / 2.0) ** 2) + np.maximum(0.0, 0.6 - 0.6 * ((x - 11.0) / 2.0) ** 2)
    u = np.where(x < 8.0, 1.5, -1.0)
    doc = scene_doc(CAP, domain__x_min=-16.0, domain__x_max=32.0, domain__cells=288,
                    topography__inclination=0.0, material__basal_friction=10.0,
                    material__internal_friction=20.0, output__times=[0.0, 1.0, 3.0])
    doc["release"] = table_release(x, h, u)
    if solver == "lagrangian":
        # It moves one body: separate ones are refused before the run with one line
        # (issue 24; before, the empty cells between them closed mid-run).
        with pytest.raises(SceneError, match=r"^release: holds separate bodies"):
            run(doc, solver)
        return
    ds = run_with_shocks(doc, solver)
    assert_sane(ds)


@pytest.mark.parametrize("solver", BACKENDS)
def test_very_thin_release(solver):
    ds = run(scene_doc(CAP, release__height=1e-6, output__times=[0.0, 1.0, 2.0]), solver)
    assert_sane(ds)
    # Thin: pressure is negligible, the cap slides as a rigid body at the exact centre speed.
    cap = avaflow1d.exact_solution(load_scene_dict(scene_doc(CAP, release__height=1e-6)))
    centre = float((ds.h.isel(time=-1) * ds.x).sum() / ds.h.isel(time=-1).sum())
    assert centre == pytest.approx(float(cap.centre(2.0)), abs=0.5 * 32 / 90)


@pytest.mark.parametrize("solver", BACKENDS)
def test_front_and_tail_in_one_cell(solver):
    doc = scene_doc(CAP, release__centre=10.0, release__half_length=0.1, release__height=0.5,
                    domain__x_max=20.0, domain__cells=40, output__times=[0.0, 0.5, 1.0])
    ds = run(doc, solver)
    assert_sane(ds)


@pytest.mark.parametrize("solver", BACKENDS)
def test_cfl_just_below_one_half(solver):
    ds = run(scene_doc(CAP, solver__cfl=0.49, output__times=[0.0, 2.0, 4.0]), solver)
    assert_sane(ds)


@pytest.mark.slow
@pytest.mark.parametrize("solver", BACKENDS)
def test_hundred_thousand_steps_without_drift(solver):
    """A resting pile, 10^5 elementary steps: exactly unchanged, mass to round-off."""
    doc = scene_doc(PILE, domain__cells=24, release__half_length=3.0, solver__cfl=0.45,
                    release__height=stable_height(20.0, 30.0, 30.0, 3.0), output__times=[0.0, 1.0])
    from avaflow1d.solvers import Problem

    scene = load_scene_dict(scene_doc(doc, solver__name=solver, solver__reconstruction=None))
    backend = solvers.get(solver)(Problem.from_scene(scene))
    dt = backend.max_step(backend.initial_state()) / backend.steps_per_call()
    t_end = math.ceil(1.05e5 * dt)          # at rest the stable step is constant
    ds = run(scene_doc(doc, output__times=[0.0, float(t_end)]), solver)
    assert ds.attrs["run_steps"] >= 1e5
    assert_sane(ds, rel=1e-13)
    np.testing.assert_allclose(ds.h.values[-1], ds.h.values[0], rtol=0, atol=1e-12 * float(ds.h.max()))
    assert np.all(ds.m.values == 0.0)


# -- property-based: random smooth releases and valid parameters -----------------------

@st.composite
def scenes(draw):
    zeta = draw(st.floats(0.0, 45.0))
    delta = draw(st.floats(5.0, 40.0))
    phi = draw(st.floats(delta, 45.0))
    n = draw(st.integers(3, 6))
    heights = [draw(st.floats(0.05, 1.0)) for _ in range(n)]
    u = [draw(st.floats(-1.0, 1.5)) for _ in range(n)]
    x = np.linspace(4.0, 4.0 + 1.5 * (n + 1), n + 2)
    h = [0.0] + heights + [0.0]
    uu = [u[0]] + u + [u[-1]]
    doc = scene_doc(CAP, topography__inclination=zeta, material__basal_friction=delta,
                    material__internal_friction=phi, domain__x_min=-6.0, domain__x_max=30.0,
                    domain__cells=72, boundaries__left="outflow", boundaries__right="outflow",
                    output__times=[0.0, 0.5, 1.0])
    doc["release"] = table_release(x, h, uu)
    return doc


@pytest.mark.parametrize("solver", BACKENDS)
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(doc=scenes())
def test_random_releases(solver, doc):
    # Random velocities converge somewhere and form shocks.
    ds = run(doc, solver) if solvers.get(solver).handles_shocks else _run_or_stop(doc, solver)
    assert_sane(ds)


def _run_or_stop(doc, solver):
    try:
        return run(doc, solver)
    except SimulationFailed as exc:
        assert " at t = " in str(exc)
        return exc.dataset


@pytest.mark.parametrize("solver", BACKENDS)
@settings(max_examples=8, deadline=None, derandomize=True)
@given(zeta=st.floats(0.0, 25.0), excess=st.floats(0.5, 15.0), fraction=st.floats(0.05, 0.9))
def test_material_at_rest_stays_at_rest(solver, zeta, excess, fraction):
    delta = zeta + excess
    phi = min(delta + 5.0, 60.0)
    height = stable_height(zeta, delta, phi, 4.0, margin=fraction)
    doc = scene_doc(PILE, topography__inclination=zeta, material__basal_friction=delta,
                    material__internal_friction=phi, release__height=height,
                    output__times=[0.0, 1.0])
    ds = run(doc, solver)
    assert_sane(ds)
    assert np.all(ds.m.values == 0.0)
    np.testing.assert_allclose(ds.h.values[-1], ds.h.values[0], rtol=0, atol=1e-12 * float(ds.h.max()))
