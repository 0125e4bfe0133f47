"""The CF attribute table: the only place variable metadata is written down.

Units are given per kind; `units_for` turns a kind into the CF string of a physical
run or ``"1"`` for a dimensionless one (angles stay in degrees either way).
"""

from __future__ import annotations

__all__ = [
    "VARIABLES",
    "DIFF_VARIABLES",
    "TABLE_VARIABLES",
    "UNITS",
    "TIME_UNITS",
    "LEGACY_TIME_UNITS",
    "units_for",
    "attributes",
    "crs_attributes",
    "REFERENCES",
    "CONVENTIONS",
]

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
    "volume_flux": "m3 s-1",
    "none": "1",
}

#: Units of the time coordinate of a physical run: elapsed seconds since the
#: release, a duration and not a calendar time (CF 4.4 makes a time coordinate a
#: calendar axis only with "since" and a reference date, which a simulation does
#: not have).  xarray, UDUNITS tools and CF checkers all read a plain "s" the same
#: way, and `xr.open_dataset` gives float seconds.
TIME_UNITS = "s"

#: The time units files written before had: a fake calendar reference whose
#: capital "S" kept xarray from decoding it.  Such files still open as float
#: seconds (tests/test_cf.py).
LEGACY_TIME_UNITS = "s Since 1970-01-01 00:00:00"

#: Kinds measured in SI whether or not the run is dimensionless.
_ALWAYS_SI = {"wall_time": "s", "rate": "s-1"}

#: name -> attributes; "kind" selects the units, the rest are written as they are.
VARIABLES = {
    # No axis="X": CF checkers take an X axis without a projection standard name for
    # longitude, and arc length along a track is neither.
    "x": dict(kind="length", long_name="distance along the track (arc length)"),
    "time": dict(kind="elapsed", long_name="time since release"),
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
    # The projection standard names belong to the track line's node coordinates:
    # CF checkers want exactly one variable of each per grid mapping.
    "easting": dict(kind="length", long_name="easting of the cell centre on the track",
                    comment="map position in the grid mapping crs; the track as a line is the "
                            "CF geometry track_geometry"),
    "northing": dict(kind="length", long_name="northing of the cell centre on the track",
                     comment="map position in the grid mapping crs; the track as a line is the "
                             "CF geometry track_geometry"),
    "crs": dict(kind=None, long_name="coordinate reference system of easting and northing"),
    # No cell_methods "time: maximum": CF allows a standard name there, but
    # checkers want a dimension or coordinate, and these have no time axis.
    "h_max": dict(kind="length", long_name="peak thickness over the run (every time step)"),
    "u_max": dict(kind="velocity", long_name="peak speed |u| over the run (every time step)"),
    "t_arrival": dict(kind="elapsed", long_name="first time the thickness exceeded the margin "
                      "threshold (every time step; missing: never reached)"),
    "track_geometry": dict(kind=None, long_name="the track as a line in map coordinates (CF geometry)",
                           geometry_type="line", node_count="track_node_count",
                           node_coordinates="track_node_easting track_node_northing"),
    "track_node_easting": dict(kind="length", long_name="easting of the track line's nodes",
                               standard_name="projection_x_coordinate", axis="X"),
    "track_node_northing": dict(kind="length", long_name="northing of the track line's nodes",
                                standard_name="projection_y_coordinate", axis="Y"),
    "track_node_count": dict(kind=None, long_name="number of nodes of the track line"),
}

#: Variables of a diff Dataset (`avaflow1d.compare`): "a" minus "b" on the common grid.
DIFF_VARIABLES = {
    "x": VARIABLES["x"],
    "time": VARIABLES["time"],
    "h_a": dict(kind="length", long_name="thickness of run a (on the common grid)"),
    "h_b": dict(kind="length", long_name="thickness of run b (on the common grid)"),
    "h_diff": dict(kind="length", long_name="thickness difference a - b"),
    "m_diff": dict(kind="discharge", long_name="momentum difference a - b"),
    "h_l1": dict(kind="area", long_name="L1 norm of the thickness difference (dx sum |h_a - h_b|)"),
    "h_max": dict(kind="length", long_name="largest absolute thickness difference"),
    "m_l1": dict(kind="volume_flux", long_name="L1 norm of the momentum difference (dx sum |m_a - m_b|)"),
    "m_max": dict(kind="discharge", long_name="largest absolute momentum difference"),
    "h_rel_l1": dict(kind="none", long_name="relative L1 thickness difference sum |h_a - h_b| / sum |h_b| (E(84) against an exact b)"),
    "mass_a": dict(kind="area", long_name="volume per unit width of run a"),
    "mass_b": dict(kind="area", long_name="volume per unit width of run b"),
    "mass_diff": dict(kind="area", long_name="volume per unit width difference a - b"),
    "x_front_a": dict(kind="length", long_name="front position of run a"),
    "x_front_b": dict(kind="length", long_name="front position of run b"),
    "x_front_diff": dict(kind="length", long_name="front position difference a - b"),
    "x_tail_a": dict(kind="length", long_name="tail position of run a"),
    "x_tail_b": dict(kind="length", long_name="tail position of run b"),
    "x_tail_diff": dict(kind="length", long_name="tail position difference a - b"),
    "x_shock_a": dict(kind="length", long_name="shock position of run a (steepest thickness jump)"),
    "x_shock_b": dict(kind="length", long_name="shock position of run b (steepest thickness jump)"),
    "x_shock_diff": dict(kind="length", long_name="shock position difference a - b"),
}

#: Variables of a benchmark table (dimension "run"); see `avaflow1d.output.table`.
TABLE_VARIABLES = {
    "run": dict(kind="none", long_name="run number"),
    "solver": dict(kind=None, long_name="solver backend"),
    "reconstruction": dict(kind=None, long_name="reconstruction of the cell slopes"),
    "problem": dict(kind=None, long_name="benchmark problem"),
    "cells": dict(kind="none", long_name="number of grid cells"),
    "error": dict(kind="none", long_name="relative L1 thickness error against the exact cell averages, E (84)"),
    "error_m": dict(kind="none", long_name="relative L1 momentum error against the exact cell averages"),
    "margin_error": dict(kind="length", long_name="largest front or tail position error"),
    "shock_error": dict(kind="length", long_name="shock position error"),
    "wall_time": dict(kind="wall_time", long_name="wall-clock time of the run"),
    "steps": dict(kind="none", long_name="elementary time steps taken"),
    "cell_updates_per_second": dict(kind="rate", long_name="cell updates per wall-clock second"),
    "status": dict(kind=None, long_name="run status"),
}


def units_for(kind, physical):
    """CF units of a unit kind in a physical or dimensionless run.

    ``"elapsed"`` is time since the release: seconds in a physical run, the time
    scale sqrt(L/g) ("1") in a dimensionless one.
    """
    if kind == "angle":
        return "degree"
    if kind == "elapsed":
        return TIME_UNITS if physical else "1"
    if kind in _ALWAYS_SI:
        return _ALWAYS_SI[kind]
    return UNITS[kind] if physical else "1"


def attributes(name, physical, table=None):
    """The attributes of variable `name` (from `table`, default `VARIABLES`).

    An entry whose kind is None (strings, the grid mapping) gets no units.
    """
    entry = dict((table or VARIABLES)[name])
    kind = entry.pop("kind")
    out = {"long_name": entry.pop("long_name")}
    if kind is not None:
        out["units"] = units_for(kind, physical)
    if kind == "elapsed" and not physical:
        out["comment"] = "dimensionless time t' = t / sqrt(L/g)"
    return {**out, **entry}


#: CF grid mappings (Appendix F) and WKT of the EPSG codes the project's scenes
#: use, so that writing them needs no pyproj (any other code does).
_EPSG_CF = {
    2056: dict(
        grid_mapping_name="oblique_mercator",
        # CF names it azimuth_of_central_line; the IOOS checker asks for "azimuth".
        azimuth_of_central_line=90.0,
        azimuth=90.0,
        latitude_of_projection_origin=46.9524055555556,
        longitude_of_projection_origin=7.43958333333333,
        scale_factor_at_projection_origin=1.0,
        false_easting=2600000.0,
        false_northing=1200000.0,
        semi_major_axis=6377397.155,
        inverse_flattening=299.1528128,
        reference_ellipsoid_name="Bessel 1841",
        longitude_of_prime_meridian=0.0,
        prime_meridian_name="Greenwich",
        geographic_crs_name="CH1903+",
        horizontal_datum_name="CH1903+",
        projected_crs_name="CH1903+ / LV95",
    ),
}
_EPSG_WKT = {
    2056: (
        'PROJCRS["CH1903+ / LV95",BASEGEOGCRS["CH1903+",DATUM["CH1903+",ELLIPSOID["Bessel 1841",6'
        '377397.155,299.1528128,LENGTHUNIT["metre",1]]],PRIMEM["Greenwich",0,ANGLEUNIT["degree",0'
        '.0174532925199433]],ID["EPSG",4150]],CONVERSION["Swiss Oblique Mercator 1995",METHOD["Ho'
        'tine Oblique Mercator (variant B)",ID["EPSG",9815]],PARAMETER["Latitude of projection ce'
        'ntre",46.9524055555556,ANGLEUNIT["degree",0.0174532925199433],ID["EPSG",8811]],PARAMETER'
        '["Longitude of projection centre",7.43958333333333,ANGLEUNIT["degree",0.0174532925199433'
        '],ID["EPSG",8812]],PARAMETER["Azimuth at projection centre",90,ANGLEUNIT["degree",0.0174'
        '532925199433],ID["EPSG",8813]],PARAMETER["Angle from Rectified to Skew Grid",90,ANGLEUNI'
        'T["degree",0.0174532925199433],ID["EPSG",8814]],PARAMETER["Scale factor at projection ce'
        'ntre",1,SCALEUNIT["unity",1],ID["EPSG",8815]],PARAMETER["Easting at projection centre",2'
        '600000,LENGTHUNIT["metre",1],ID["EPSG",8816]],PARAMETER["Northing at projection centre",'
        '1200000,LENGTHUNIT["metre",1],ID["EPSG",8817]]],CS[Cartesian,2],AXIS["(E)",east,ORDER[1]'
        ',LENGTHUNIT["metre",1]],AXIS["(N)",north,ORDER[2],LENGTHUNIT["metre",1]],USAGE[SCOPE["Ca'
        'dastre, engineering survey, topographic mapping (large and medium scale)."],AREA["Liecht'
        'enstein; Switzerland."],BBOX[45.82,5.96,47.81,10.49]],ID["EPSG",2056]]'
    ),
}


def crs_attributes(crs):
    """CF grid-mapping attributes of a CRS given as ``"EPSG:<code>"`` (or anything pyproj reads).

    ``grid_mapping_name`` and its parameters (CF Appendix F), and ``crs_wkt``,
    which GIS tools read.

    Returns
    -------
    dict
    """
    text = str(crs).strip()
    code = int(text[5:]) if text.upper().startswith("EPSG:") and text[5:].isdigit() else None
    if code in _EPSG_CF:
        out = dict(_EPSG_CF[code], crs_wkt=_EPSG_WKT[code])
    else:
        try:
            import pyproj
        except ImportError:
            known = ", ".join(f"EPSG:{c}" for c in _EPSG_CF)
            raise ValueError(f"writing the CRS {text!r} needs pyproj (known without it: {known})") from None
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pyproj notes CF-inexpressible parameters
            out = pyproj.CRS.from_user_input(text).to_cf()
    return {"long_name": VARIABLES["crs"]["long_name"], **out, "crs_input": text}
