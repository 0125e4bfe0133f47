"""Physics: earth pressure, flux and Jacobian, effects assembled from the scene."""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.physics import EFFECTS, Physics, earth_pressure_coefficients, flux, jacobian_times
from avaflow1d.physics.curvature import Curvature
from avaflow1d.physics.basal import BasalTopography
from avaflow1d.physics.switching import EarthPressureSwitching
from avaflow1d.scene import load_scene_dict
from scenes import CAP, SHOCK, scene_doc


def test_earth_pressure_check_values():
    k_act, k_pass = earth_pressure_coefficients(math.radians(35), math.radians(30))
    assert k_act == pytest.approx(1.01329, abs=1e-5) and k_pass == pytest.approx(2.94787, abs=1e-5)
    k, k2 = earth_pressure_coefficients(math.radians(40), math.radians(40))
    assert k == k2 and math.cos(math.radians(40)) * k == pytest.approx(1.84477, abs=1e-5)
    assert earth_pressure_coefficients(0.5, 0.3, "isotropic") == (1.0, 1.0)


def test_jacobian_is_the_derivative_of_the_flux():
    rng = np.random.default_rng(1)
    h, m, beta = rng.uniform(0.1, 2, 20), rng.uniform(-2, 2, 20), 1.3
    dh, dm = rng.normal(size=20), rng.normal(size=20)
    e = 1e-6
    f1 = np.array(flux(h + e * dh, m + e * dm, (m + e * dm) / (h + e * dh), beta))
    f0 = np.array(flux(h - e * dh, m - e * dm, (m - e * dm) / (h - e * dh), beta))
    np.testing.assert_allclose((f1 - f0) / (2 * e), np.array(jacobian_times(h, m / h, beta, dh, dm)),
                               rtol=1e-6)


RUNOUT = scene_doc(CAP, topography__kind="runout", topography__transition_start=20.0,
                   topography__transition_end=24.0, material__internal_friction=35.0)


@pytest.mark.parametrize(
    "doc, active",
    [
        (CAP, ["slope_driving", "basal_friction"]),
        (SHOCK, ["slope_driving", "basal_friction"]),
        (scene_doc(CAP, topography__inclination=0.0, material__basal_friction=0.0,
                   material__internal_friction=0.0),
         []),
        (RUNOUT, ["slope_driving", "basal_friction", "curvature", "earth_pressure_switching"]),
        (scene_doc(RUNOUT, material__earth_pressure="isotropic"), ["slope_driving", "basal_friction", "curvature"]),
        (scene_doc(CAP, topography__basal={"x": [0.0, 10.0, 20.0, 35.0], "b": [0.0, 0.5, 0.0, 0.0]}),
         ["slope_driving", "basal_friction", "basal_topography"]),
    ],
    ids=["cap", "shock", "flat-frictionless", "runout", "runout-isotropic", "basal"],
)
def test_scene_decides_the_active_effects(doc, active):
    assert list(Physics(load_scene_dict(doc)).active_effects) == active


def test_inactive_effects_are_never_called(monkeypatch):
    """A plane cap with phi = delta: curvature, basal topography and switching cost nothing."""
    calls = []
    for effect in (Curvature, BasalTopography, EarthPressureSwitching):
        monkeypatch.setattr(effect, "terms", lambda self, x, _n=effect.name: calls.append(_n))
    ds = avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 1.0])))
    assert calls == []
    assert ds.attrs["active_effects"] == "slope_driving basal_friction"
    assert set(ds.attrs["inactive_effects"].split()) == {"curvature", "basal_topography",
                                                         "earth_pressure_switching"}


def test_active_effects_are_evaluated_only_at_setup(monkeypatch):
    """On a run-out the curvature effect runs, but only for the fixed point sets."""
    calls = []
    original = Curvature.terms
    monkeypatch.setattr(Curvature, "terms", lambda self, x: calls.append(len(x)) or original(self, x))
    scene = load_scene_dict(scene_doc(RUNOUT, output__times=[0.0, 0.5, 1.0]))
    ds = avaflow1d.run(scene)
    assert ds.attrs["run_steps"] > 10
    assert 0 < len(calls) <= 6 + 1  # 2 parities x 3 point sets (+ diagnostics)


def test_coefficients_of_the_runout():
    scene = load_scene_dict(RUNOUT)
    phys = Physics(scene)
    x = np.array([10.0, 22.0, 30.0])
    c = phys.coefficients(x)
    zeta = np.radians([40.0, 20.0, 0.0])
    np.testing.assert_allclose(c.drive, np.sin(zeta))
    np.testing.assert_allclose(c.resist, math.tan(math.radians(30)) * np.cos(zeta))
    np.testing.assert_allclose(c.resist_u2, math.tan(math.radians(30)) * np.array([0, math.radians(40) / 4, 0]))
    np.testing.assert_allclose(c.beta_pass / c.beta_act, phys.k_pass / phys.k_act)
    assert c.switching


def test_effects_table_names_are_unique():
    names = [e.name for e in EFFECTS]
    assert len(set(names)) == len(names)
