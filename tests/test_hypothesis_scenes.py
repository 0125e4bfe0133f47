"""Properties every backend owes on random scenes with walls, inflow and free ends.

1. **Budget**: mass minus what entered through the two ends is its initial value
   to 1e-12 of the mass scale, at every recorded time (failed runs included).
2. **Walls**: nothing crosses a wall; no run stops on a crossing through one.
3. **Free and outflow ends**: nothing ever enters through them.
4. **Rest**: an admissible static state -- u = 0, zeta <= delta wherever there is
   material and |beta h_x| within the friction limit -- stays exactly at rest:
   every velocity the run reports is 0 at every output time and h keeps its
   initial values to round-off.

The examples are derandomised and bounded (no per-example deadline), so the
suite gives the same verdict on every machine.  A backend that refuses a scene
(`Backend.refuse`) has kept the rule; the example is discarded.  Known failures
of a backend are marked strict xfail with the reason, and go once the backend's
fix is in.
"""

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import avaflow1d
from avaflow1d.errors import SceneError
from avaflow1d.physics import Physics
from avaflow1d.release import initial_profile
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import solvers

BOUNDARIES = ("free", "outflow", "inflow", "wall")
WHERE = {"left": "upslope", "right": "downslope"}

#: Examples per backend and property: within the CI budget by default; set
#: AVAFLOW1D_HYPOTHESIS_EXAMPLES to search deeper.
EXAMPLES = int(os.environ.get("AVAFLOW1D_HYPOTHESIS_EXAMPLES", "100"))
SETTINGS = dict(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None, print_blob=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

#: (backend, property) -> why it fails today (strict xfail: an unexpected pass fails
#: the suite, so the mark is removed when the fix is merged).  Each has an explicit
#: example below (the minimal one the search found), so the verdict does not depend
#: on the number of examples.
KNOWN = {
    ("noc", "rest"): "a resting pile's h creeps with m = 0 where the reconstruction has kinks "
                     "(STATIC_CREEP), and a thin margin cell is set moving (STATIC_PILE)",
    ("noc-ft", "rest"): "a resting pile's h creeps with m = 0 (STATIC_CREEP)",
}


def _plane(delta, phi, inclination=0.0, length=10.0, cells=16):
    return {"scene": {"units": "dimensionless", "title": "example"},
            "domain": {"x_min": 0.0, "x_max": length, "cells": cells},
            "topography": {"kind": "plane", "inclination": inclination},
            "material": {"basal_friction": delta, "internal_friction": phi}}


#: The minimal examples of the known failures (names as in KNOWN).
FREE_ENTERS = {**_plane(5.0, 5.0), "boundaries": {"left": "free", "right": "free"},
               "release": {"kind": "riemann", "position": 5.0, "left_h": 1.0, "left_u": 1.0,
                           "right_h": 0.0, "right_u": 0.0},
               "output": {"times": [0.0, 0.5, 1.0]}}
LAGRANGIAN_REENTERS = {**FREE_ENTERS, **_plane(5.0, 5.0, 15.0), "output": {"times": [0.0, 1.5, 3.0]}}
WALL_LEAK_CENTRAL = {**_plane(5.0, 16.0, 4.0), "boundaries": {"left": "wall", "right": "free"},
                     "release": {"kind": "cap", "half_length": 1.0, "centre": 1.0, "height": 1.5},
                     "output": {"times": [0.0, 0.5, 1.0]}}
LAGRANGIAN_WALL = {**_plane(5.0, 5.0), "boundaries": {"left": "free", "right": "wall"},
                   "release": {"kind": "cap", "half_length": 1.0, "centre": 1.0, "height": 1.0,
                               "velocity": 1.0},
                   "output": {"times": [0.0, 2.0, 4.0]}}
#: Two bodies released less than a cell apart (noc-ft lost 0.3 of a unit of mass of
#: 5.6 before they were made one body at release).
TWO_CLOSE = {"scene": {"units": "dimensionless", "title": "example"},
             "domain": {"x_min": 0.0, "x_max": 10.0, "cells": 16},
             "topography": {"kind": "runout", "inclination": 25.0, "transition_start": 5.0, "transition_end": 6.0},
             "material": {"basal_friction": 5.0, "internal_friction": 5.0},
             "boundaries": {"left": "free", "right": "free"},
             "release": {"kind": "table", "points": {"x": [2.5, 5.0, 5.00000001, 5.62499999, 5.625, 8.125],
                                                     "h": [1.0, 1.0, 0.0, 0.0, 1.0, 1.0]}},
             "output": {"times": [0.0, 0.5, 1.0]}}
STATIC_PILE = {**_plane(28.0, 28.0, 0.0, 15.0), "boundaries": {"left": "free", "right": "free"},
               "release": {"kind": "table", "points": {"x": [1.0, 4.925527104892385, 8.496347895107615,
                                                             12.421875], "h": [0.0, 1.0, 1.0, 0.0]}},
               "output": {"times": [0.0, 1.0, 2.0]}}
STATIC_CREEP = {**_plane(32.0, 32.0, 0.0, 17.0, 18), "boundaries": {"left": "free", "right": "free"},
                "release": {"kind": "table", "points": {"x": [1.0, 4.257226551839663, 12.742773448160337,
                                                              16.0], "h": [0.0, 1.0, 1.0, 0.0]}},
                "output": {"times": [0.0, 1.0, 2.0]}}


def _cases(prop):
    out = []
    for name in solvers:
        reason = KNOWN.get((name, prop))
        marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
        out.append(pytest.param(name, marks=marks, id=name))
    return out


# -- random dynamic scenes --------------------------------------------------------

@st.composite
def scenes(draw):
    """A dimensionless scene: plane or run-out, a cap, a dam break or two separate bodies, any ends."""
    length = draw(st.floats(10.0, 40.0))
    cells = draw(st.integers(16, 48))
    delta = draw(st.floats(5.0, 35.0))
    phi = draw(st.floats(delta, 40.0))
    if draw(st.booleans()):
        topo = {"kind": "plane", "inclination": draw(st.floats(-15.0, 45.0))}
    else:
        start = draw(st.floats(0.4, 0.6)) * length
        topo = {"kind": "runout", "inclination": draw(st.floats(25.0, 45.0)),
                "transition_start": start, "transition_end": start + draw(st.floats(1.0, 0.2 * length))}
    kind = draw(st.sampled_from(["cap", "riemann", "two blocks"]))
    if kind == "two blocks":
        # Two separate bodies (a gap of dry bed between them), each a block or a
        # tapered table: they may meet, leave through an end, or stay apart.
        a = draw(st.floats(0.05, 0.3)) * length
        b = a + draw(st.floats(0.1, 0.25)) * length
        c = b + draw(st.floats(0.05, 0.2)) * length
        d = min(c + draw(st.floats(0.1, 0.25)) * length, 0.95 * length)
        taper = draw(st.sampled_from([0.0, 0.01, 0.5]))
        h1, h2 = draw(st.floats(0.2, 1.5)), draw(st.floats(0.2, 1.5))
        if taper:
            x = [a - taper, a, b, b + taper, c - taper, c, d, d + taper]
            h = [0.0, h1, h1, 0.0, 0.0, h2, h2, 0.0]
        else:     # a jump at each end, 0 between the bodies
            x = [a, b, b + 1e-9 * length, c - 1e-9 * length, c, d]
            h = [h1, h1, 0.0, 0.0, h2, h2]
        release = {"kind": "table", "points": {"x": x, "h": h}}
    elif kind == "cap":
        half = draw(st.floats(1.0, 0.25 * length))
        release = {"kind": "cap", "half_length": half,
                   "centre": draw(st.floats(half, length - half)),
                   "height": draw(st.floats(0.2, 1.5)), "velocity": draw(st.floats(-1.0, 2.0))}
    else:
        release = {"kind": "riemann", "position": draw(st.floats(0.2, 0.8)) * length,
                   "left_h": draw(st.floats(0.1, 1.0)), "left_u": draw(st.floats(-1.0, 1.0)),
                   "right_h": draw(st.sampled_from([0.0, 0.05, 0.5])), "right_u": draw(st.floats(-1.0, 1.0))}
    t_end = draw(st.floats(0.5, 4.0))
    return {
        "scene": {"units": "dimensionless", "title": "hypothesis"},
        "domain": {"x_min": 0.0, "x_max": length, "cells": cells},
        "topography": topo,
        "material": {"basal_friction": delta, "internal_friction": phi},
        "release": release,
        "boundaries": {"left": draw(st.sampled_from(BOUNDARIES)), "right": draw(st.sampled_from(BOUNDARIES))},
        "solver": {"name": "noc"},
        "output": {"times": [0.0, 0.5 * t_end, t_end]},
    }


def _choice_keys():
    """Every choice or bool option of the registered backends: name -> values."""
    out = {}
    for backend in solvers.values():
        for key in backend.OPTIONS:
            if key.kind == "choice":
                out.setdefault(key.name, tuple(key.choices))
            elif key.kind == "bool":
                out.setdefault(key.name, (True, False))
    return out


#: Options drawn for every backend (each takes the ones it has); defaults otherwise.
options = st.fixed_dictionaries({name: st.sampled_from(values) for name, values in _choice_keys().items()})


def _run(doc, solver, options=None):
    own = set(solvers[solver].option_names())
    doc = {**doc, "solver": {"name": solver, **{k: v for k, v in (options or {}).items() if k in own}}}
    try:
        return avaflow1d.run(load_scene_dict(doc), raise_on_failure=False)
    except SceneError as exc:   # refused up front: the rule is kept
        assume(False)
        raise AssertionError from exc  # pragma: no cover


def _scale(ds):
    entered = ds.attrs["mass_entered_left"] + ds.attrs["mass_entered_right"]
    return max(float(ds.mass.max()), float(ds.mass[0]) + entered, 1e-300)


@pytest.mark.parametrize("solver", _cases("budget"))
@settings(**SETTINGS)
@given(doc=scenes(), options=options)
@example(doc=LAGRANGIAN_WALL, options={})
@example(doc=FREE_ENTERS, options={})
@example(doc=TWO_CLOSE, options={})
def test_budget_closes_with_the_crossings(solver, doc, options):
    ds = _run(doc, solver, options)
    residual = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    worst = float(abs(residual).max()) / _scale(ds)
    assert worst <= 1e-12, f"budget residual {worst:.3g} ({ds.attrs['run_message']})"


@pytest.mark.parametrize("solver", _cases("wall"))
@settings(**SETTINGS)
@given(doc=scenes(), options=options)
@example(doc=LAGRANGIAN_WALL, options={})
@example(doc=WALL_LEAK_CENTRAL, options={"reconstruction": "central"})
def test_nothing_crosses_a_wall(solver, doc, options):
    assume("wall" in doc["boundaries"].values())
    ds = _run(doc, solver, options)
    for side in ("left", "right"):
        if doc["boundaries"][side] != "wall":
            continue
        assert f"through the {WHERE[side]} wall boundary" not in ds.attrs["run_message"], ds.attrs["run_message"]
        crossed = ds.attrs[f"mass_entered_{side}"] + ds.attrs[f"mass_exited_{side}"]
        assert crossed <= ds.attrs["mass_crossing_tolerance"], f"{crossed:.3g} crossed the {side} wall"


@pytest.mark.parametrize("solver", _cases("free"))
@settings(**SETTINGS)
@given(doc=scenes(), options=options)
@example(doc=FREE_ENTERS, options={})
@example(doc=LAGRANGIAN_REENTERS, options={})
def test_nothing_enters_through_a_free_or_outflow_end(solver, doc, options):
    ends = {s for s, kind in doc["boundaries"].items() if kind in ("free", "outflow")}
    assume(ends)
    ds = _run(doc, solver, options)
    for side in ends:
        kind = doc["boundaries"][side]
        assert f"entered through the {WHERE[side]} {kind} boundary" not in ds.attrs["run_message"], \
            ds.attrs["run_message"]
        assert ds.attrs[f"mass_entered_{side}"] <= ds.attrs["mass_crossing_tolerance"]


# -- admissible static states ----------------------------------------------------

@st.composite
def static_scenes(draw):
    """A pile at rest that friction holds: plane with |zeta| < delta, ramps within the limit.

    A ramp of slope s needs beta |s| + |sin zeta| <= cos zeta tan delta (g = eps = 1);
    beta takes the larger K, so the bound holds whichever earth pressure the
    backend applies at rest.  The bound is checked on the differences of the
    cell averages (to 0.9 of it), which is the slope a backend sees.  A pile may
    lean on a wall, flat against it.
    """
    length = draw(st.floats(15.0, 40.0))
    cells = draw(st.integers(16, 48))
    delta = draw(st.floats(10.0, 35.0))
    phi = draw(st.floats(delta, 40.0))
    zeta = draw(st.floats(-0.8, 0.8)) * delta
    left = draw(st.sampled_from(BOUNDARIES))
    right = draw(st.sampled_from(BOUNDARIES))
    doc = {
        "scene": {"units": "dimensionless", "title": "static"},
        "domain": {"x_min": 0.0, "x_max": length, "cells": cells},
        "topography": {"kind": "plane", "inclination": zeta},
        "material": {"basal_friction": delta, "internal_friction": phi},
        "release": {"kind": "table", "points": {"x": [0.0, length], "h": [1.0, 1.0]}},
        "boundaries": {"left": left, "right": right},
        "solver": {"name": "noc"},
        "output": {"times": [0.0, 1.0, draw(st.floats(2.0, 6.0))]},
    }
    physics = Physics(load_scene_dict(doc))
    z, d = math.radians(zeta), math.radians(delta)
    slack = math.cos(z) * math.tan(d) - abs(math.sin(z))
    beta = math.cos(z) * max(physics.k_act, physics.k_pass)
    height = draw(st.floats(0.2, 1.5))
    dx = length / cells
    ramp = max(height / (draw(st.floats(0.2, 0.9)) * slack / beta), draw(st.floats(2.0, 4.0)) * dx)
    # Flat against a wall, or a ramp down to a dry margin inside the domain.
    lean_left = left == "wall" and draw(st.booleans())
    lean_right = right == "wall" and draw(st.booleans())
    a = 0.0 if lean_left else draw(st.floats(0.0, 0.3)) * length
    b = length if lean_right else length - draw(st.floats(0.0, 0.3)) * length
    xs, hs = ([a], [height]) if lean_left else ([a, a + ramp], [0.0, height])
    xs, hs = (xs + [b], hs + [height]) if lean_right else (xs + [b - ramp, b], hs + [height, 0.0])
    assume(all(q > p for p, q in zip(xs, xs[1:])))
    doc["release"]["points"] = {"x": xs, "h": hs}
    # Admissible as the backends see it: the differences of the cell averages
    # (a dry neighbour included) within the limit, not only the continuous slope.
    scene = load_scene_dict(doc)
    h, _ = initial_profile(scene.release).cell_averages(scene.domain.edges)
    wet = (h[1:] > 0) | (h[:-1] > 0)
    assume(np.all(beta * np.abs(np.diff(h))[wet] / dx <= 0.9 * slack))
    return doc


def _velocities(ds):
    """Every velocity the run reports (u, and per-time or native velocities), NaN dropped."""
    out = [ds.u.values.ravel()]
    for name, var in ds.data_vars.items():
        if name != "u" and var.attrs.get("units") in ("1", "m s-1") and "velocity" in var.attrs.get("long_name", ""):
            out.append(var.values.ravel())
    values = np.concatenate(out)
    return values[np.isfinite(values)]


@pytest.mark.parametrize("solver", _cases("rest"))
@settings(**SETTINGS)
@given(doc=static_scenes(), options=options)
@example(doc=STATIC_PILE, options={})
@example(doc=STATIC_CREEP, options={})
def test_an_admissible_static_state_stays_at_rest(solver, doc, options):
    ds = _run(doc, solver, options)
    assert ds.attrs["run_status"] == "success", ds.attrs["run_message"]
    moving = np.abs(_velocities(ds)).max()
    assert moving == 0.0, f"max |u| = {moving:.3g}"
    h = ds.h.values
    drift = np.abs(h - h[0]).max() / h[0].max()
    assert drift <= 1e-13, f"h changed by {drift:.3g} of its peak"
