"""The CF attribute table: the only place variable metadata is written down.

Units are given per kind; `units_for` turns a kind into the CF string of a physical
run or ``"1"`` for a dimensionless one (angles stay in degrees either way).
"""

from __future__ import annotations

__all__ = ["VARIABLES", "UNITS", "units_for", "REFERENCES", "CONVENTIONS"]

CONVENTIONS = "CF-1.11"

REFERENCES = (
    "Tai, Y.-C., Noelle, S., Gray, J. M. N. T. and Hutter, K. (2002): Shock-capturing and "
    "front-tracking methods for granular avalanches. J. Comput. Phys. 175, 269-301, "
    "doi:10.1006/jcph.2001.6946"
)

#: CF unit strings of the physical unit kinds.
UNITS = {
    "length": "m",
    "time": "s",
    "velocity": "m s-1",
    "discharge": "m2 s-1",
    "area": "m2",
    "angle": "degree",
    "curvature": "m-1",
    "none": "1",
}

#: name -> attributes; "kind" selects the units, the rest are written as they are.
VARIABLES = {
    "x": dict(kind="length", long_name="distance along the track (arc length)", axis="X"),
    "time": dict(kind="time", long_name="time since release", axis="T"),
    "h": dict(kind="length", long_name="avalanche thickness normal to the bed (cell average)"),
    "m": dict(kind="discharge", long_name="depth-integrated momentum per unit width and density (h u)"),
    "u": dict(kind="velocity", long_name="depth-averaged velocity along the track"),
    "x_front": dict(kind="length", long_name="position of the front (downslope margin)"),
    "x_tail": dict(kind="length", long_name="position of the tail (upslope margin)"),
    "mass": dict(kind="area", long_name="avalanche volume per unit width (integral of h)"),
    "mass_inflow_left": dict(kind="area", long_name="volume per unit width entered through the upslope boundary since release"),
    "mass_inflow_right": dict(kind="area", long_name="volume per unit width entered through the downslope boundary since release"),
    "zeta": dict(kind="angle", long_name="inclination of the track", standard_name="ground_slope_angle"),
    "kappa": dict(kind="curvature", long_name="curvature of the track (-d zeta/dx)"),
    "z_b": dict(kind="length", long_name="bed elevation along the track"),
    "b": dict(kind="length", long_name="basal topography height above the track"),
}


def units_for(kind, physical):
    """CF units of a unit kind in a physical or dimensionless run."""
    if kind == "angle":
        return "degree"
    return UNITS[kind] if physical else "1"


def attributes(name, physical, table=None):
    """The attributes of variable `name` (from `table`, default `VARIABLES`)."""
    entry = dict((table or VARIABLES)[name])
    kind = entry.pop("kind")
    return {"long_name": entry.pop("long_name"), "units": units_for(kind, physical), **entry}
