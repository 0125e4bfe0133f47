"""Exact solutions against the check values of docs/theory.md and independent integration."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from avaflow1d.exact import RitterDamBreak, SimilarityCap, TravellingShock, exact_solution, stoker_state
from avaflow1d.physics import earth_pressure_coefficients
from avaflow1d.scene import load_scene
from scenes import CONFIGS


def paper_cap():
    zeta, delta = math.radians(40), math.radians(30)
    k_act, _ = earth_pressure_coefficients(delta, delta)
    beta = math.cos(zeta) * k_act
    accel = math.sin(zeta) - math.tan(delta) * math.cos(zeta)
    return SimilarityCap.from_release(accel, beta, 4.0, 3.2, 1.0, 1.2)


def test_shock_speed_check_value():
    shock = TravellingShock.from_downslope(1.84477, 0.9, 0.1, 0.3, 24.0)
    assert shock.speed == pytest.approx(-0.50741585, abs=2e-8)
    assert shock.u_left == pytest.approx(1.3148317, abs=1e-7)
    assert abs(shock.jump_residual()) < 1e-12
    # Mass and momentum jump conditions in the frame of the shock.
    V = shock.speed
    assert shock.h_left * (shock.u_left - V) == pytest.approx(shock.h_right * (shock.u_right - V))


def test_shock_cell_averages_are_exact():
    shock = TravellingShock.from_downslope(1.84477, 0.9, 0.1, 0.3, 24.0)
    edges = np.linspace(0, 36, 91)
    h, m = shock.cell_averages(edges, 6.0)
    assert (h * 0.4).sum() == pytest.approx(0.3 * shock.position(6.0) + 0.9 * (36 - shock.position(6.0)))
    j = np.searchsorted(edges, shock.position(6.0)) - 1
    assert 0.3 < h[j] < 0.9 and np.all(h[:j] == 0.3) and np.all(h[j + 1:] == 0.9)


def test_cap_check_values():
    cap = paper_cap()
    assert cap.beta == pytest.approx(1.27674, abs=1e-5)
    assert cap.mass == pytest.approx(4.2667, abs=1e-4)
    assert cap.k == pytest.approx(8.17114, abs=1e-5)
    assert cap.tail(8.0) == pytest.approx(4.776, abs=5e-4)
    assert cap.front(8.0) == pytest.approx(35.257, abs=5e-4)
    assert cap.centre(8.0) == pytest.approx(20.016, abs=5e-4)
    assert cap.half_length(8.0) == pytest.approx(15.2407, abs=1e-4)
    assert cap.peak(8.0) == pytest.approx(0.2100, abs=1e-4)
    assert cap.valid(np.linspace(0, 8, 17))


@pytest.mark.parametrize("p0", [0.0, 0.8, -0.6], ids=["at-rest", "expanding", "contracting"])
def test_half_length_solves_the_ode(p0):
    cap = SimilarityCap(0.1, 1.2, 4.0, 5.0, 2.0, 1.0, p0)
    t = np.array([0.3, 1.0, 2.5, 6.0])
    ode = solve_ivp(lambda s, y: [y[1], cap.k / y[0] ** 2], (0, t[-1]), [2.0, p0], rtol=1e-12,
                    atol=1e-12, t_eval=t)
    np.testing.assert_allclose(cap.half_length(t), ode.y[0], rtol=1e-9)
    np.testing.assert_allclose(cap.spread_rate(t), ode.y[1], rtol=1e-8, atol=1e-9)


def test_cap_cell_averages_integrate_the_profile():
    cap = paper_cap()
    edges = np.linspace(0, 320 / 9, 101)
    h, m = cap.cell_averages(edges, 3.0)
    for j in (10, 30, 45):
        a, b = edges[j], edges[j + 1]
        hq = quad(lambda x: cap.h(x, 3.0), a, b, points=[cap.tail(3.0), cap.front(3.0)])[0]
        mq = quad(lambda x: cap.m(x, 3.0), a, b, points=[cap.tail(3.0), cap.front(3.0)])[0]
        assert h[j] == pytest.approx(hq / (b - a), rel=1e-10, abs=1e-14)
        assert m[j] == pytest.approx(mq / (b - a), rel=1e-10, abs=1e-14)
    assert (h * np.diff(edges)).sum() == pytest.approx(cap.mass, rel=1e-13)


def test_exact_solution_of_the_shipped_scenes():
    cap = exact_solution(load_scene(CONFIGS / "parabolic_cap.toml"))
    assert isinstance(cap, SimilarityCap) and cap.front(8.0) == pytest.approx(35.257, abs=5e-4)
    shock = exact_solution(load_scene(CONFIGS / "shock.toml"))
    assert isinstance(shock, TravellingShock)
    assert shock.speed == pytest.approx(-0.50741585, abs=1e-7)


@pytest.mark.parametrize("side", [1, -1])
def test_ritter_cell_averages_integrate_the_profile(side):
    """The closed-form averages of h and m equal adaptive quadrature of h(x, t) and m(x, t),
    and the mass behind the dam is kept."""
    dam = RitterDamBreak(10.0, 9.81, x0=100.0, side=side)
    t = 20.0
    edges = np.linspace(-600.0, 800.0, 57)
    h, m = dam.cell_averages(edges, t)
    for j in range(len(edges) - 1):
        a, b = edges[j], edges[j + 1]
        kinks = [x for x in (dam.x0 - side * dam.c0 * t, dam.front(t)) if a < x < b]
        assert h[j] == pytest.approx(quad(lambda x: float(dam.h(x, t)), a, b, points=kinks)[0] / (b - a),
                                     rel=1e-10, abs=1e-12)
        assert m[j] == pytest.approx(quad(lambda x: float(dam.m(x, t)), a, b, points=kinks)[0] / (b - a),
                                     rel=1e-10, abs=1e-12)
    behind = (dam.x0 - edges[0]) if side == 1 else (edges[-1] - dam.x0)
    assert np.sum(h * np.diff(edges)) == pytest.approx(10.0 * behind, rel=1e-13)
    assert np.sign(m[np.abs(m) > 0]).tolist() == [side] * int(np.count_nonzero(m))
    assert dam.front(t) == pytest.approx(100.0 + side * 2.0 * math.sqrt(98.1) * t)


def test_stoker_check_values():
    hm, um, s = stoker_state(10.0, 1.0, 9.81)
    assert (hm, um, s) == pytest.approx((3.9617, 7.3408, 9.8193), abs=5e-5)
