"""Central WENO reconstructions (docs/numerics.md, "Reconstructions"): kernels and the cap's crest (paper Figs. 12-13)."""

import numpy as np
import pytest

import avaflow1d
from avaflow1d.exact import exact_solution
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers.reconstruct import (RECONSTRUCTIONS, WENO_EPS, half_contents, one_sided_quadratic,
                                           point_value, weno2, weno3_coefficients)
from scenes import CAP, scene_doc


def test_linear_data_are_reproduced():
    w = 0.3 + 0.01 * np.arange(8.0)
    np.testing.assert_allclose(weno2(w), 0.01, rtol=1e-12)
    slope, curvature = weno3_coefficients(w)
    np.testing.assert_allclose(slope, 0.01, rtol=1e-12)
    np.testing.assert_allclose(curvature, 0.0, atol=1e-15)


def test_weno3_is_the_optimal_quadratic_where_smooth():
    """Below eps_w the weights are the linear ones: slope (c - a)/2, curvature (c - 2b + a)/2."""
    x = np.arange(7.0)
    w = 1.0 + 1e-4 * x + 1e-5 * x * x
    slope, curvature = weno3_coefficients(w)
    a, b, c = w[:-2], w[1:-1], w[2:]
    np.testing.assert_allclose(slope, 0.5 * (c - a), rtol=1e-3)
    np.testing.assert_allclose(curvature, 0.5 * (c - 2 * b + a), rtol=1e-2)
    assert WENO_EPS > 1e-6


def test_weno_picks_the_smooth_side_of_a_jump():
    w = np.array([0.3, 0.3, 0.3, 0.9, 0.9, 0.9])
    s2 = weno2(w)
    s3, _ = weno3_coefficients(w)
    assert abs(s2[1]) < 1e-3 and abs(s3[1]) < 0.05      # cell left of the jump: nearly flat
    assert abs(s2[2]) < 1e-3 and abs(s3[2]) < 0.05      # cell right of it


def test_quadratic_keeps_the_average_and_the_half_contents():
    """The centred quadratic part integrates to zero over each half cell."""
    rng = np.random.default_rng(3)
    w, d, c = rng.random(5), rng.normal(size=5), rng.normal(size=5)
    y = np.linspace(-0.5, 0.5, 20001)
    for j in range(5):
        r = point_value(w[j], d[j], c[j], y)
        left = np.trapezoid(r[y <= 0], y[y <= 0])
        right = np.trapezoid(r[y >= 0], y[y >= 0])
        lo, hi = half_contents(w[j], d[j])
        assert left == pytest.approx(lo, abs=1e-8) and right == pytest.approx(hi, abs=1e-8)


def test_one_sided_quadratic_slope_is_exact_for_quadratic_averages():
    x = np.arange(5.0)
    avg = lambda j: ((j + 0.5) ** 3 - (j - 0.5) ** 3) / 3.0 + 2.0 * j      # averages of x^2 + 2x
    w = np.array([avg(j) for j in x])
    assert one_sided_quadratic(w[4], w[3], w[2]) == pytest.approx(2 * 4.0 + 2.0)


def test_registry_of_reconstructions():
    assert RECONSTRUCTIONS["weno3"].quadratic and not RECONSTRUCTIONS["weno2"].quadratic
    assert not RECONSTRUCTIONS["central"].quadratic


@pytest.fixture(scope="module")
def crest_runs():
    runs = {}
    for recon in ("minmod", "weno3"):
        scene = load_scene_dict(scene_doc(CAP, domain__cells=400, solver__name="noc-ft",
                                          solver__reconstruction=recon, output__times=[0.0, 8.0]))
        runs[recon] = (scene, avaflow1d.run(scene))
    return runs


def crest(scene, ds, t=8.0):
    """Local maxima of h and its total-variation excess over the exact averages on |eta| < 1/2."""
    cap = exact_solution(scene)
    x = scene.domain.centres
    inside = np.abs((x - cap.centre(t)) / cap.half_length(t)) < 0.5
    h = ds.h.sel(time=t).values[inside]
    hbar = cap.cell_averages(scene.domain.edges, t)[0][inside]
    d = np.diff(h)
    maxima = int(np.count_nonzero((d[:-1] > 0) & (d[1:] < 0)))
    return maxima, np.abs(d).sum() - np.abs(np.diff(hbar)).sum()


def test_weno3_removes_the_oscillation_at_the_crest(crest_runs):
    """Paper Figs. 12-13: limited slopes clip the maximum every step and leave ripples on it."""
    limited = crest(*crest_runs["minmod"])
    weno = crest(*crest_runs["weno3"])
    assert limited[0] >= 3 and limited[1] > 1e-2        # measured: 4 maxima, excess 1.6e-2
    assert weno[0] == 1 and abs(weno[1]) < 1e-4        # measured: 1 maximum, excess 1.1e-5


def test_weno3_cap_is_accurate_with_front_tracking(crest_runs):
    scene, ds = crest_runs["weno3"]
    cap = exact_solution(scene)
    hbar, _ = cap.cell_averages(scene.domain.edges, 8.0)
    err = np.abs(ds.h.sel(time=8.0).values - hbar).sum() / hbar.sum()
    assert err < 3e-4, err                              # measured 1.9e-4 (minmod: 6.0e-3)
