"""Every variable the package writes, declared once: name, dimensions, unit kind, CF names.

The tables below are read by the backends (which report the variables of their
`OUTPUTS` by these names), by the Dataset builders (`avaflow1d.output.dataset`,
the sweep, the diff, the benchmark table) and by the attribute table
(`avaflow1d.output.attrs`, which turns a `kind` into the units of a physical or a
dimensionless run).  A new output is a new entry here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

__all__ = ["Variable", "RUN", "SWEEP", "DIFF", "TABLE"]


@dataclass(frozen=True)
class Variable:
    """One output variable.

    Attributes
    ----------
    name : str
    dims : tuple of str
        Its dimensions in the Dataset (``("time", "x")``; ``()`` for a scalar).
    kind : str or None
        Unit kind (`avaflow1d.output.attrs.units_for`: ``"length"``,
        ``"velocity"``, ``"elapsed"``, ...); None for variables without units
        (strings, counts, the grid mapping).
    long_name : str
    standard_name : str
        CF standard name, or empty.
    attrs : Mapping
        Further attributes written as they are (``axis``, ``comment``, ...).
    """

    name: str
    dims: tuple
    kind: str | None
    long_name: str
    standard_name: str = ""
    attrs: Mapping = field(default_factory=lambda: MappingProxyType({}))


def _table(*variables):
    return MappingProxyType({v.name: v for v in variables})


_MAP_COMMENT = ("map position in the grid mapping crs; the track as a line is the CF geometry "
                "track_geometry")

#: The variables of a run's Dataset, including those only some backends report
#: (their `OUTPUTS`).
RUN = _table(
    # No axis="X": CF checkers take an X axis without a projection standard name for
    # longitude, and arc length along a track is neither.
    Variable("x", ("x",), "length", "distance along the track (arc length)"),
    Variable("time", ("time",), "elapsed", "time since release"),
    Variable("h", ("time", "x"), "length", "avalanche thickness normal to the bed (cell average)"),
    Variable("m", ("time", "x"), "discharge", "depth-integrated momentum per unit width and density (h u)"),
    Variable("u", ("time", "x"), "velocity", "depth-averaged velocity along the track"),
    Variable("x_front", ("time",), "length", "position of the front (downslope margin)"),
    Variable("x_tail", ("time",), "length", "position of the tail (upslope margin)"),
    Variable("mass", ("time",), "area", "avalanche volume per unit width (integral of h)"),
    Variable("mass_inflow_left", ("time",), "area",
             "volume per unit width entered through the upslope boundary since release"),
    Variable("mass_inflow_right", ("time",), "area",
             "volume per unit width entered through the downslope boundary since release"),
    Variable("zeta", ("x",), "angle", "inclination of the track", "ground_slope_angle"),
    Variable("kappa", ("x",), "curvature", "curvature of the track (-d zeta/dx)"),
    Variable("z_b", ("x",), "length", "bed elevation along the track"),
    Variable("b", ("x",), "length", "basal topography height above the track"),
    # The projection standard names belong to the track line's node coordinates:
    # CF checkers want exactly one variable of each per grid mapping.
    Variable("easting", ("x",), "length", "easting of the cell centre on the track",
             attrs=MappingProxyType({"comment": _MAP_COMMENT})),
    Variable("northing", ("x",), "length", "northing of the cell centre on the track",
             attrs=MappingProxyType({"comment": _MAP_COMMENT})),
    Variable("crs", (), None, "coordinate reference system of easting and northing"),
    # No cell_methods "time: maximum": CF allows a standard name there, but
    # checkers want a dimension or coordinate, and these have no time axis.
    Variable("h_max", ("x",), "length", "peak thickness over the run (every time step)"),
    Variable("u_max", ("x",), "velocity", "peak speed |u| over the run (every time step)"),
    Variable("t_arrival", ("x",), "elapsed", "first time the thickness exceeded the margin threshold "
             "(every time step; missing: never reached)"),
    Variable("track_geometry", (), None, "the track as a line in map coordinates (CF geometry)",
             attrs=MappingProxyType({"geometry_type": "line", "node_count": "track_node_count",
                                     "node_coordinates": "track_node_easting track_node_northing"})),
    Variable("track_node_easting", ("track_node",), "length", "easting of the track line's nodes",
             "projection_x_coordinate", MappingProxyType({"axis": "X"})),
    Variable("track_node_northing", ("track_node",), "length", "northing of the track line's nodes",
             "projection_y_coordinate", MappingProxyType({"axis": "Y"})),
    Variable("track_node_count", ("track",), None, "number of nodes of the track line"),
    # -- outputs of some backends (their OUTPUTS) -----------------------------------------
    Variable("u_front", ("time",), "velocity", "velocity of the tracked front"),
    Variable("u_tail", ("time",), "velocity", "velocity of the tracked tail"),
    Variable("compression", ("time",), "none",
             "largest compression of a material cell since the previous output: max (u_j - u_{j+1}) / "
             "sqrt(beta h_j); above 0.5 a shock, which this scheme only approximates"),
    Variable("node_x", ("time", "node"), "length", "position of the material cell boundaries"),
    Variable("node_u", ("time", "node"), "velocity", "velocity of the material cell boundaries"),
    Variable("cell_h", ("time", "cell"), "length", "thickness of the material cells"),
)

#: What a sweep adds to its members' variables (`avaflow1d.sweeps`): one value per member.
SWEEP = _table(
    Variable("member", ("member",), "none", "sweep member", "realization"),
    Variable("status", ("member",), None, "member status: success, failed, invalid or error"),
    Variable("message", ("member",), None, "why the member failed (empty on success)"),
    Variable("solver_name", ("member",), None, "solver of the member"),
    Variable("run_steps", ("member",), None, "elementary steps taken (-1: did not run)"),
    Variable("run_rejected_steps", ("member",), None, "steps retried with a smaller dt (-1: did not run)"),
    Variable("run_wall_time_s", ("member",), "wall_time", "seconds spent in the time loop"),
    Variable("run_compile_time_s", ("member",), "wall_time",
             "seconds spent compiling kernels (0 when they were cached)"),
    Variable("failure_time", ("member",), None, "time of the last good state of a failed member"),
    Variable("scene_json", ("member",), None, "the member's resolved scene"),
    Variable("scene_sha256", ("member",), None, "hash of scene_json"),
    Variable("overrides", ("member",), None, "the member's overrides of the base scene (JSON list)"),
)

#: Variables of a diff Dataset (`avaflow1d.compare`): "a" minus "b" on the common grid.
DIFF = _table(
    RUN["x"],
    RUN["time"],
    Variable("h_a", ("time", "x"), "length", "thickness of run a (on the common grid)"),
    Variable("h_b", ("time", "x"), "length", "thickness of run b (on the common grid)"),
    Variable("h_diff", ("time", "x"), "length", "thickness difference a - b"),
    Variable("m_diff", ("time", "x"), "discharge", "momentum difference a - b"),
    Variable("h_l1", ("time",), "area", "L1 norm of the thickness difference (dx sum |h_a - h_b|)"),
    Variable("h_max", ("time",), "length", "largest absolute thickness difference"),
    Variable("m_l1", ("time",), "volume_flux", "L1 norm of the momentum difference (dx sum |m_a - m_b|)"),
    Variable("m_max", ("time",), "discharge", "largest absolute momentum difference"),
    Variable("h_rel_l1", ("time",), "none", "relative L1 thickness difference sum |h_a - h_b| / sum |h_b| "
             "(E(84) against an exact b)"),
    Variable("mass_a", ("time",), "area", "volume per unit width of run a"),
    Variable("mass_b", ("time",), "area", "volume per unit width of run b"),
    Variable("mass_diff", ("time",), "area", "volume per unit width difference a - b"),
    Variable("x_front_a", ("time",), "length", "front position of run a"),
    Variable("x_front_b", ("time",), "length", "front position of run b"),
    Variable("x_front_diff", ("time",), "length", "front position difference a - b"),
    Variable("x_tail_a", ("time",), "length", "tail position of run a"),
    Variable("x_tail_b", ("time",), "length", "tail position of run b"),
    Variable("x_tail_diff", ("time",), "length", "tail position difference a - b"),
    Variable("x_shock_a", ("time",), "length", "shock position of run a (steepest thickness jump)"),
    Variable("x_shock_b", ("time",), "length", "shock position of run b (steepest thickness jump)"),
    Variable("x_shock_diff", ("time",), "length", "shock position difference a - b"),
)

#: Variables of a benchmark table (dimension "run"); see `avaflow1d.output.table`.
TABLE = _table(
    Variable("run", ("run",), "none", "run number"),
    Variable("solver", ("run",), None, "solver backend"),
    Variable("reconstruction", ("run",), None, "reconstruction of the cell slopes"),
    Variable("problem", ("run",), None, "benchmark problem"),
    Variable("cells", ("run",), "none", "number of cells the backend updates (N; see resolution)"),
    Variable("resolution", ("run",), None, "what cells counts: grid cells of the domain, or material "
             "cells (on the same N-cell grid)"),
    Variable("error", ("run",), "none", "relative L1 thickness error against the exact cell averages, E (84)"),
    Variable("error_m", ("run",), "none", "relative L1 momentum error against the exact cell averages"),
    Variable("margin_error", ("run",), "length", "largest front or tail position error"),
    Variable("shock_error", ("run",), "length", "shock position error"),
    Variable("wall_time", ("run",), "wall_time", "wall-clock time of the run"),
    Variable("steps", ("run",), "none", "elementary time steps taken"),
    Variable("cell_updates_per_second", ("run",), "rate", "cell updates per wall-clock second"),
    Variable("status", ("run",), None, "run status"),
)
