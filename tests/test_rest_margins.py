"""Tracked margins that come to rest (docs/rest.md, section 3; docs/front_tracking.md, "Rest").

A reservoir against a wall on flat ground with Coulomb friction: a Riemann release
at finite depth next to a dry bed, so the margin is born at finite depth (a fan),
runs out and stops.  Its deposit front (the outermost x with h >= 1e-3 h0, the same
definition for every backend: `avaflow1d.measures.extent`) is compared with plain
noc (MC) on fine grids, computed by `benchmarks/rest_reference.py`:

| scene | 2000 | 4000 | 8000 | 16000 | 32000 cells |
|---|---|---|---|---|---|
| 5 m, delta 18, phi 26, front | 17.744 | 17.570 | 18.597 | 18.632 | 18.677 |
| 8 m, delta 24, phi 32, tail | -22.770 | -23.506 | -24.180 | -24.285 | -24.420 |

The sequences are not monotone (or converge at order ~0.1-0.4), so Richardson
extrapolation is not meaningful; the 32000-cell value is the reference.  A model of
the stopping (parcels of the decelerating Ritter fan stop where their u reaches 0;
docs/front_tracking.md, section 11) puts the h = 1e-3 h0 edge at 1.811 c0^2 / (mu g):
18.604 and -24.349 m, within 0.08 m of these.  The tracked
margin itself stops at the exact 2 c0^2 / (mu g) of the frictional dam break's tip
(c0 = sqrt(beta h0), mu g = g tan(delta)), ahead of the 5 mm contour.
"""

import math

import numpy as np
import pytest

import avaflow1d
from avaflow1d.measures import extent
from avaflow1d.scene import load_scene_dict

G = 9.81

#: (h0, delta, phi, wall side, reference deposit margin at h = 1e-3 h0 [m]).
RESERVOIRS = {
    "5 m, front": (5.0, 18.0, 26.0, "left", 18.677),
    "8 m, tail": (8.0, 24.0, 32.0, "right", -24.420),
}


def reservoir(name, reconstruction, cells=500, order=2, **output):
    h0, delta, phi, wall, _ = RESERVOIRS[name]
    if wall == "left":       # reservoir [-100, 0] against the left wall, dry ahead
        domain = {"x_min": "-100 m", "x_max": "400 m"}
        release = {"left_h": f"{h0} m", "right_h": "0 m"}
    else:                    # reservoir [0, 100] against the right wall, dry behind
        domain = {"x_min": "-400 m", "x_max": "100 m"}
        release = {"left_h": "0 m", "right_h": f"{h0} m"}
    solver = {"name": "noc-ft", "cfl": 0.4, "reconstruction": reconstruction}
    if order == 3:
        solver["order"] = 3
    doc = {
        "scene": {"units": "physical", "title": f"reservoir {name}"},
        "domain": dict(domain, cells=cells),
        "topography": {"kind": "plane", "inclination": "0 deg"},
        "material": {"basal_friction": f"{delta} deg", "internal_friction": f"{phi} deg"},
        "release": dict(release, kind="riemann", position="0 m", left_u="0 m/s", right_u="0 m/s"),
        "boundaries": {"left": "wall", "right": "wall"},
        "solver": solver,
        "output": output or {"every": "20 s", "until": "600 s"},
    }
    return load_scene_dict(doc)


def stop_distance(h0, delta, phi):
    """2 c0^2 / (mu g): where the tip of a frictional dam break onto a dry bed stops."""
    d, p = math.radians(delta), math.radians(phi)
    k_act = 2.0 / math.cos(p) ** 2 * (1.0 - math.sqrt(1.0 - math.cos(p) ** 2 / math.cos(d) ** 2)) - 1.0
    return 2.0 * k_act * G * h0 / (G * math.tan(d))


@pytest.mark.parametrize("reconstruction, order", [("mc", 2), ("minmod", 2), ("weno3", 3)])
@pytest.mark.parametrize("name", list(RESERVOIRS))
def test_reservoir_margin_stops_and_stays(name, reconstruction, order):
    h0, delta, phi, wall, reference = RESERVOIRS[name]
    ds = avaflow1d.run(reservoir(name, reconstruction, order=order))
    side = "front" if wall == "left" else "tail"
    sign = 1.0 if side == "front" else -1.0
    x_m = sign * ds[f"x_{side}"].values
    u_m = ds[f"u_{side}"].values
    # Never moves back (outward positions non-decreasing), stops at the exact tip.
    assert np.all(np.diff(x_m) >= -1e-9)
    assert x_m[-1] == pytest.approx(stop_distance(h0, delta, phi), rel=1e-6)
    # The deposit front within 2 m of the converged captured reference.
    tail, front = extent(ds.x.values, ds.h.values, 1e-3 * h0)
    deposit = front[-1] if side == "front" else tail[-1]
    assert abs(deposit - reference) <= 2.0, deposit
    # Every u exactly 0, cells and margin, from the first output where all are 0
    # (before t = 300 s) to the end.
    still = (np.abs(ds.u.values).max(axis=1) == 0.0) & (u_m == 0.0)
    first = int(np.argmax(still))
    assert still[first] and float(ds.time[first]) < 300.0
    assert np.all(still[first:]) and float(ds.time[-1]) == 600.0
    assert np.ptp(x_m[first:]) == 0.0
    assert float(abs(ds.mass[-1] - ds.mass[0]) / ds.mass[0]) <= 1e-12
    assert float(ds.h.min()) >= 0.0


@pytest.mark.parametrize("name", list(RESERVOIRS))
def test_reservoir_run_until_rest_finishes(name):
    ds = avaflow1d.run(reservoir(name, "mc", every="1 s", until="rest", rest_span="20 s", t_max="600 s"))
    t_end = float(ds.time[-1])
    assert t_end < 60.0, t_end                 # at rest from about 4 s, then 20 s of it
    assert np.abs(ds.u.values[-1]).max() == 0.0
