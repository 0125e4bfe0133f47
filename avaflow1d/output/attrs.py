"""The CF attributes of the package's variables, from their declarations in `avaflow1d.variables`.

Units are given per kind; `units_for` turns a kind into the CF string of a physical
run or ``"1"`` for a dimensionless one (angles stay in degrees either way), and
`attributes` gives a declared variable its CF attributes.
"""

from __future__ import annotations

from ..variables import DIFF, RUN, TABLE

__all__ = [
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
    """The CF attributes of the declared variable `name`.

    Parameters
    ----------
    name : str
    physical : bool
        Units of a physical run, or "1" for a dimensionless one.
    table : Mapping of str to Variable, optional
        Where `name` is declared (`avaflow1d.variables`; default the run's `RUN`).

    Returns
    -------
    dict
        ``long_name``, ``units`` (none for a variable of kind None: strings, the
        grid mapping), ``standard_name`` where it has one, and its further
        attributes.
    """
    var = (RUN if table is None else table)[name]
    out = {"long_name": var.long_name}
    if var.kind is not None:
        out["units"] = units_for(var.kind, physical)
    if var.kind == "elapsed" and not physical:
        out["comment"] = "dimensionless time t' = t / sqrt(L/g)"
    if var.standard_name:
        out["standard_name"] = var.standard_name
    return {**out, **var.attrs}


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
    return {"long_name": RUN["crs"].long_name, **out, "crs_input": text}


#: The attribute tables of before `avaflow1d.variables` (name -> dict(kind, long_name,
#: ...)), derived from the declarations; kept for one release, with a DeprecationWarning.
_TABLES = {"VARIABLES": RUN, "DIFF_VARIABLES": DIFF, "TABLE_VARIABLES": TABLE}


def __getattr__(name):
    if name in _TABLES:
        import warnings

        warnings.warn(f"avaflow1d.output.attrs.{name} is deprecated and will be removed in the next "
                      "release; the declarations are in avaflow1d.variables", DeprecationWarning, stacklevel=2)
        return {v.name: dict(kind=v.kind, long_name=v.long_name,
                             **({"standard_name": v.standard_name} if v.standard_name else {}), **v.attrs)
                for v in _TABLES[name].values()}
    raise AttributeError(f"module 'avaflow1d.output.attrs' has no attribute {name!r}")
