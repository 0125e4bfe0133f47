"""Track geometry: plane, run-out and measured profiles (along-path and map points)."""

import math

import numpy as np
import pytest

from avaflow1d.scene import Topography
from avaflow1d.topography import build_track, track_extent


def test_runout_geometry():
    track = build_track(Topography("runout", inclination=math.radians(40), transition_start=21.5,
                                   transition_end=25.5))
    x = np.array([0.0, 21.5, 23.5, 25.5, 30.0])
    np.testing.assert_allclose(np.degrees(track.zeta(x)), [40, 40, 20, 0, 0])
    np.testing.assert_allclose(track.kappa(np.array([20.0, 23.0, 26.0])), [0, math.radians(40) / 4, 0])
    # dz/dx = -sin(zeta) everywhere, elevation continuous.
    xs = np.linspace(-5, 35, 40001)
    z = track.elevation(xs)
    np.testing.assert_allclose(np.gradient(z, xs), -np.sin(track.zeta(xs)), atol=2e-3)
    assert track.curved and not track.has_basal


def parabola(l, c=0.002, a=80.0):
    return a - c * l * l


def test_profile_along_path_matches_the_analytic_curve():
    l = np.linspace(0.0, 200.0, 201)
    topo = Topography("profile", points={"x": tuple(l), "z": tuple(parabola(l))})
    track = build_track(topo)
    c = 0.002
    arc = lambda L: 0.5 * L * math.sqrt(1 + 4 * c * c * L * L) + math.asinh(2 * c * L) / (4 * c)
    start, end = track_extent(topo)
    assert start == 0.0 and end == pytest.approx(arc(200.0), rel=1e-9)
    # Interior points: compare with the exact geometry at the same arc length.
    L = np.array([30.0, 100.0, 170.0])
    s = np.array([arc(v) for v in L])
    np.testing.assert_allclose(track.zeta(s), np.arctan(2 * c * L), atol=1e-6)
    np.testing.assert_allclose(track.kappa(s), -2 * c / (1 + 4 * c * c * L * L) ** 1.5, rtol=1e-3)
    np.testing.assert_allclose(track.elevation(s), parabola(L), atol=1e-6)
    assert track.curved


def test_profile_in_map_coordinates():
    d = np.linspace(0.0, 300.0, 31)
    angle = math.radians(30)
    topo = Topography("profile", points={"easting": tuple(2600000 + d * math.cos(angle)),
                                         "northing": tuple(1200000 + d * math.sin(angle)),
                                         "z": tuple(1500.0 - 0.5 * d)})
    track = build_track(topo)
    s = np.array([0.0, 100.0 * math.sqrt(1.25), 300.0 * math.sqrt(1.25)])
    e, n = track.easting_northing(s)
    np.testing.assert_allclose(e, 2600000 + np.array([0, 100, 300]) * math.cos(angle), atol=1e-6)
    np.testing.assert_allclose(n, 1200000 + np.array([0, 100, 300]) * math.sin(angle), atol=1e-6)
    np.testing.assert_allclose(track.zeta(s), math.atan(0.5), atol=1e-12)
    assert not track.curved


def test_smoothing_removes_noise():
    rng = np.random.default_rng(3)
    l = np.linspace(0.0, 200.0, 101)
    z = parabola(l) + rng.normal(0.0, 0.05, l.size)
    rough = build_track(Topography("profile", points={"x": tuple(l), "z": tuple(z)}))
    smooth = build_track(Topography("profile", points={"x": tuple(l), "z": tuple(z)}, smoothing=50.0))
    s = np.linspace(20, 180, 400)
    exact = -2 * 0.002
    assert np.abs(smooth.kappa(s) - exact).max() < 0.2 * np.abs(rough.kappa(s) - exact).max()


def test_basal_topography():
    topo = Topography("plane", inclination=math.radians(30),
                      basal={"x": (0.0, 5.0, 10.0, 15.0), "b": (0.0, 1.0, 0.0, 0.0)})
    track = build_track(topo)
    assert track.has_basal
    assert track.b(np.array([5.0]))[0] == pytest.approx(1.0)
    assert track.b(np.array([20.0]))[0] == pytest.approx(0.0, abs=1e-12)
    assert track.dbdx(np.array([20.0]))[0] == 0.0
    x = np.linspace(1, 14, 200)
    np.testing.assert_allclose(track.dbdx(x), np.gradient(track.b(x), x), atol=2e-3)
