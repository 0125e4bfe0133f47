"""Scenes shared by the tests: scene documents, a tiny TOML writer and the repository's paths.

Test modules import what they need from here (``from scenes import CAP, scene_doc``);
``conftest.py`` holds the pytest hooks and fixtures only.
"""

from __future__ import annotations

import copy
import math
import pathlib
import tomllib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def to_toml(doc):
    lines = []
    for section, body in doc.items():
        lines.append(f"[{section}]")
        for k, v in body.items():
            lines.append(f"{k} = {toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


CAP = {
    "scene": {"title": "cap", "units": "dimensionless"},
    "domain": {"x_min": 0.0, "x_max": 320.0 / 9.0, "cells": 100},
    "topography": {"kind": "plane", "inclination": 40.0},
    "material": {"basal_friction": 30.0, "internal_friction": 30.0},
    "release": {"kind": "cap", "centre": 4.0, "half_length": 3.2, "height": 1.0, "velocity": 1.2},
    "boundaries": {"left": "free", "right": "free"},
    "solver": {"name": "noc", "cfl": 0.3, "reconstruction": "central"},
    "output": {"times": [0.0, 4.0, 8.0]},
}

SHOCK = {
    "scene": {"title": "shock", "units": "dimensionless"},
    "domain": {"x_min": 0.0, "x_max": 36.0, "cells": 90},
    "topography": {"kind": "plane", "inclination": 40.0},
    "material": {"basal_friction": 40.0, "internal_friction": 40.0},
    "release": {"kind": "riemann", "position": 24.0, "left_h": 0.3, "left_u": 1.3148317,
                "right_h": 0.9, "right_u": 0.1},
    "boundaries": {"left": "inflow", "right": "outflow"},
    "solver": {"name": "noc", "cfl": 0.45, "reconstruction": "minmod"},
    "output": {"times": [0.0, 3.0, 6.0]},
}


#: Ritter's dam break (configs/dam_break.toml) as a document.
DAM_BREAK = tomllib.loads((CONFIGS / "dam_break.toml").read_text(encoding="utf-8"))

#: A physical cap on a plane (units on every value).
PHYSICAL = {
    "scene": {"units": "physical", "title": "physical cap"},
    "domain": {"x_min": "0 m", "x_max": "200 m", "cells": 50},
    "topography": {"kind": "plane", "inclination": "35 deg"},
    "material": {"basal_friction": "30 deg", "internal_friction": "32 deg"},
    "release": {"kind": "cap", "centre": "40 m", "half_length": "20 m", "height": "2 m"},
    "output": {"times": ["0 s", "2 s"]},
}


def map_profile(crs="EPSG:2056"):
    """A straight measured profile in Swiss map coordinates, 30 degrees from east."""
    d = np.linspace(0.0, 300.0, 13)
    angle = math.radians(30.0)
    topo = {"kind": "profile",
            "points": {"easting": [float(2600000.0 + v * math.cos(angle)) for v in d],
                       "northing": [float(1200000.0 + v * math.sin(angle)) for v in d],
                       "z": [float(1500.0 - 0.7 * v) for v in d], "units": "m"}}
    if crs:
        topo["crs"] = crs
    return {
        "scene": {"title": "profile", "units": "physical"},
        "domain": {"x_min": "10 m", "x_max": "300 m", "cells": 40},
        "topography": topo,
        "material": {"basal_friction": "25 deg", "internal_friction": "30 deg"},
        "release": {"kind": "cap", "centre": "60 m", "half_length": "20 m", "height": "3 m"},
        "output": {"times": ["0 s", "2 s"]},
    }


def scene_doc(base, **changes):
    """A copy of `base` with ``section__key=value`` changes (value None deletes)."""
    doc = copy.deepcopy(base)
    for name, value in changes.items():
        section, key = name.split("__")
        if value is None:
            doc[section].pop(key, None)
        else:
            doc.setdefault(section, {})[key] = value
    return doc
