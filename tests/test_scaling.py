"""A physical scene and its dimensionless counterpart give the same scaled answer."""

import math

import numpy as np

import avaflow1d
from avaflow1d.scene import load_scene_dict

L, H, G = 100.0, 50.0, 9.81       # length and thickness scales, gravity: eps = 0.5
T, U = math.sqrt(L / G), math.sqrt(G * L)
TIMES = [0.0, 2.0, 5.0]


def dimensionless():
    return {
        "scene": {"units": "dimensionless", "eps": H / L},
        "domain": {"x_min": -2.0, "x_max": 34.0, "cells": 144},
        "topography": {"kind": "runout", "inclination": 38.0, "transition_start": 14.0,
                       "transition_end": 20.0},
        "material": {"basal_friction": 28.0, "internal_friction": 34.0},
        "release": {"kind": "cap", "centre": 4.0, "half_length": 3.2, "height": 1.0,
                    "velocity": 0.5, "spread_rate": 0.2},
        "boundaries": {"left": "free", "right": "outflow"},
        "solver": {"name": "noc", "cfl": 0.4, "reconstruction": "mc"},
        "output": {"times": TIMES},
    }


def physical():
    return {
        "scene": {"units": "physical", "gravity": f"{G} m/s^2"},
        "domain": {"x_min": f"{-2.0 * L} m", "x_max": f"{34.0 * L} m", "cells": 144},
        "topography": {"kind": "runout", "inclination": "38 deg", "transition_start": f"{14.0 * L} m",
                       "transition_end": f"{20.0 * L} m"},
        "material": {"basal_friction": "28 deg", "internal_friction": "34 deg"},
        "release": {"kind": "cap", "centre": f"{4.0 * L} m", "half_length": f"{3.2 * L} m",
                    "height": f"{1.0 * H} m", "velocity": f"{0.5 * U!r} m/s",
                    "spread_rate": f"{0.2 * U!r} m/s"},
        "boundaries": {"left": "free", "right": "outflow"},
        "solver": {"name": "noc", "cfl": 0.4, "reconstruction": "mc"},
        "output": {"times": [f"{t * T!r} s" for t in TIMES]},
    }


def test_physical_equals_scaled_dimensionless():
    a = avaflow1d.run(load_scene_dict(dimensionless()))
    b = avaflow1d.run(load_scene_dict(physical()))
    assert a.attrs["active_effects"] == b.attrs["active_effects"]
    assert "curvature" in a.attrs["active_effects"]
    assert a.attrs["run_steps"] == b.attrs["run_steps"]
    np.testing.assert_allclose(b.time.values / T, a.time.values, rtol=1e-12)
    np.testing.assert_allclose(b.x.values / L, a.x.values, rtol=1e-12, atol=1e-12)
    scale = float(a.h.max())
    np.testing.assert_allclose(b.h.values / H, a.h.values, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose(b.m.values / (H * U), a.m.values, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose(b.x_front.values / L, a.x_front.values, rtol=1e-9)
    np.testing.assert_allclose(b.kappa.values * L, a.kappa.values, rtol=1e-12)
    assert b.h.attrs["units"] == "m" and a.h.attrs["units"] == "1"
