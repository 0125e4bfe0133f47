"""The scene schema: every section and key, its kind, default and meaning.

This table is the single source of truth for validation, for the resolved scene
stored as provenance, and for the generated scene reference in ``docs/``.  Its
keys are `avaflow1d.keys.Key` objects, the same type as the backends' options.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..keys import REQUIRED, Key, Setting, quantity, suggest

__all__ = ["Key", "Section", "SCHEMA", "SECTIONS", "REQUIRED", "Setting", "quantity", "suggest"]


@dataclass(frozen=True)
class Section:
    """A scene section; `discriminator` names the key selecting its variant."""

    name: str
    keys: tuple
    doc: str = ""
    discriminator: str | None = None
    open: bool = False  # keys checked elsewhere (the solver's options)

    def key(self, name):
        for k in self.keys:
            if k.name == name:
                return k
        return None

    names = property(lambda self: [k.name for k in self.keys])


_ANGLE_RANGE = dict(minimum=0.0, maximum=90.0, exclusive_maximum=True)

SCHEMA = (
    Section(
        "scene",
        (
            Key("title", "str", "", "Title written to the output."),
            Key("units", "choice", REQUIRED, "Unit system of the scene's values.",
                choices=("dimensionless", "physical")),
            Key("gravity", "acceleration", "9.81 m/s^2", "Gravitational acceleration.",
                physical_only=True, minimum=0.0, exclusive_minimum=True),
            Key("eps", "number", 1.0, "Aspect ratio H/L of the scaling.",
                dimensionless_only=True, minimum=0.0, exclusive_minimum=True),
            Key("lambda", "number", 1.0, "Curvature scaling L/R (multiplies kappa u^2).",
                dimensionless_only=True, minimum=0.0),
        ),
        "What the scene is and its unit system.",
    ),
    Section(
        "domain",
        (
            Key("x_min", "length", REQUIRED, "Upslope end of the computed track (arc length)."),
            Key("x_max", "length", REQUIRED, "Downslope end of the computed track (arc length)."),
            Key("cells", "int", REQUIRED, "Number of grid cells.", minimum=2),
        ),
        "The fixed grid along the track.",
    ),
    Section(
        "topography",
        (
            Key("kind", "choice", REQUIRED, "Track geometry.", choices=("plane", "runout", "profile", "dem")),
            Key("inclination", "angle", REQUIRED, "Inclination zeta of the plane or upper incline.",
                variants=("plane", "runout"), minimum=-90.0, maximum=90.0,
                exclusive_minimum=True, exclusive_maximum=True),
            Key("transition_start", "length", REQUIRED, "Where zeta starts falling linearly.",
                variants=("runout",)),
            Key("transition_end", "length", REQUIRED, "Where zeta reaches 0; flat beyond.",
                variants=("runout",)),
            Key("file", "path", None, "CSV file of profile points (columns x,z or easting,northing,z), "
                "relative to the scene file.", variants=("profile",)),
            Key("points", "table", None, "Inline profile points {x, z} or {easting, northing, z}.",
                variants=("profile",),
                columns=(("x:length", "z:length"), ("easting:length", "northing:length", "z:length"))),
            Key("smoothing", "number", 0.0, "Smoothing of the profile spline (0 interpolates; larger "
                "is smoother, in units of the squared elevation misfit).", variants=("profile", "dem"),
                minimum=0.0),
            Key("source_file", "str", None, "The CSV file the points were read from (set by the loader).",
                variants=("profile",)),
            Key("crs", "str", None, "Coordinate reference system of easting/northing (e.g. \"EPSG:2056\"); "
                "for a DEM set from its file (given, it must be the DEM's).", variants=("profile", "dem")),
            Key("dem", "path", REQUIRED, "Elevation raster (GeoTIFF or any raster GDAL reads; band 1, "
                "metres) in a projected CRS, relative to the scene file; needs avaflow1d[gis] "
                "(docs/gis.md).", variants=("dem",), physical_only=True),
            Key("path", "path", None, "Line file of the track, drawn downslope (GeoJSON, GeoPackage, "
                "shapefile; one line feature), relative to the scene file.", variants=("dem",),
                physical_only=True),
            Key("path_layer", "str", None, "Layer of the path file [default: its only layer].",
                variants=("dem",), physical_only=True),
            Key("path_points", "map_points", None, "Inline path vertices {easting, northing}, plain "
                "numbers in path_crs (longitude, latitude in a geographic one).", variants=("dem",),
                physical_only=True),
            Key("path_crs", "str", None, "CRS of path_points, or of a path file that has none "
                "[default: the DEM's]; a path in another CRS than the DEM's is reprojected.",
                variants=("dem",), physical_only=True),
            Key("spacing", "length", None, "Spacing of the profile points along the path: knot spacing "
                "of the least-squares spline fitted to the DEM [default: twice the DEM cell size].",
                variants=("dem",), physical_only=True, minimum=0.0, exclusive_minimum=True),
            Key("dem_sha256", "str", None, "sha256 of the DEM file (set by the loader; given, the file "
                "must match it, so a rerun refuses a changed DEM).", variants=("dem",), physical_only=True),
            Key("path_sha256", "str", None, "sha256 of the path file (set by the loader; given, the file "
                "must match it).", variants=("dem",), physical_only=True),
            Key("basal", "table", None, "Basal topography b(x) above the track: {x, b}.",
                columns=(("x:length", "b:length"),)),
        ),
        "Track inclination zeta(x), curvature kappa(x) and optional basal topography b(x).",
        discriminator="kind",
    ),
    Section(
        "material",
        (
            Key("basal_friction", "angle", REQUIRED, "Bed friction angle delta.", **_ANGLE_RANGE),
            Key("internal_friction", "angle", REQUIRED, "Internal friction angle phi (>= delta).",
                **_ANGLE_RANGE),
            Key("earth_pressure", "choice", "savage-hutter", "Earth pressure coefficient K.",
                choices=("savage-hutter", "isotropic")),
        ),
        "Coulomb material.",
    ),
    Section(
        "release",
        (
            Key("kind", "choice", REQUIRED, "Initial mass.", choices=("cap", "riemann", "table")),
            Key("centre", "length", REQUIRED, "Centre of the parabolic cap.", variants=("cap",)),
            Key("half_length", "length", REQUIRED, "Half length of the cap.", variants=("cap",),
                minimum=0.0, exclusive_minimum=True),
            Key("height", "length", REQUIRED, "Peak thickness of the cap (0 would release no material).",
                variants=("cap",), minimum=0.0, exclusive_minimum=True),
            Key("velocity", "velocity", "0 m/s", "Velocity of the cap's centre.", variants=("cap",),
                default_dimensionless=0.0),
            Key("spread_rate", "velocity", "0 m/s", "g'(0): u = velocity + spread_rate * eta.",
                variants=("cap",), default_dimensionless=0.0),
            Key("position", "length", REQUIRED, "Position of the jump.", variants=("riemann",)),
            Key("left_h", "length", REQUIRED, "Thickness left of the jump.", variants=("riemann",), minimum=0.0),
            Key("left_u", "velocity", REQUIRED, "Velocity left of the jump.", variants=("riemann",)),
            Key("right_h", "length", REQUIRED, "Thickness right of the jump.", variants=("riemann",),
                minimum=0.0),
            Key("right_u", "velocity", REQUIRED, "Velocity right of the jump.", variants=("riemann",)),
            Key("points", "table", REQUIRED, "Piecewise-linear {x, h, u?} (u defaults to 0; h = 0 outside).",
                variants=("table",), columns=(("x:length", "h:length", "u?:velocity"),)),
        ),
        "Initial thickness h and velocity u.",
        discriminator="kind",
    ),
    Section(
        "boundaries",
        (
            Key("left", "choice", "free", "Upslope boundary.", choices=("free", "inflow", "outflow", "wall")),
            Key("right", "choice", "free", "Downslope boundary.", choices=("free", "inflow", "outflow", "wall")),
        ),
        "One rule for every backend (docs/boundaries.md): nothing crosses a wall; material may "
        "leave through an outflow or free end but never enters; through an inflow end the "
        "boundary cell's initial state enters (a dry one lets nothing in). A crossing the rule "
        "forbids stops the run with a message. free: zero-order extrapolation; outflow: "
        "second-order extrapolation (82); inflow: the initial boundary state held; wall: reflecting.",
    ),
    Section(
        "solver",
        (
            Key("name", "str", "noc", "Backend, see `avaflow1d solvers`."),
            Key("cfl", "number", 0.4, "Courant number of the time step.", minimum=0.0, maximum=0.5,
                exclusive_minimum=True, exclusive_maximum=True),
        ),
        "Numerical scheme; further keys are the chosen backend's options.",
        open=True,
    ),
    Section(
        "output",
        (
            Key("times", "times", None, "Output times (list)."),
            Key("every", "time", None, "Output interval (with until).", minimum=0.0, exclusive_minimum=True),
            Key("until", "time", None, "Final output time (with every), or \"rest\": run until every "
                "velocity has been exactly 0 for rest_span, then write the deposit and stop (at t_max "
                "at the latest; the output times, from times or every, run up to t_max).",
                minimum=0.0, exclusive_minimum=True, words=("rest",)),
            Key("rest_span", "time", None, "With until = \"rest\": how long every velocity must stay "
                "exactly 0 before the run stops (required with until = \"rest\").",
                minimum=0.0, exclusive_minimum=True),
            Key("t_max", "time", None, "With until = \"rest\": the safety end time, where a run that "
                "has not come to rest stops [default: the last of times].",
                minimum=0.0, exclusive_minimum=True),
            Key("path", "path", None, "netCDF file to write (relative to the working directory)."),
        ),
        "When to record the solution and where to write it.",
    ),
)

SECTIONS = {s.name: s for s in SCHEMA}
