"""Frozen, validated scene objects.  All magnitudes are bare floats in the scene's
unit system: SI (m, s, radians) for physical scenes, plain numbers (angles in
radians) for dimensionless ones."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

__all__ = [
    "Scene",
    "Domain",
    "Topography",
    "Material",
    "CapRelease",
    "RiemannRelease",
    "TableRelease",
    "Boundaries",
    "SolverSpec",
    "OutputSpec",
]


@dataclass(frozen=True)
class Domain:
    """The fixed grid: `cells` equal cells on [x_min, x_max]."""

    x_min: float
    x_max: float
    cells: int

    @property
    def dx(self) -> float:
        return (self.x_max - self.x_min) / self.cells

    @property
    def edges(self) -> np.ndarray:
        return np.linspace(self.x_min, self.x_max, self.cells + 1)

    @property
    def centres(self) -> np.ndarray:
        return self.x_min + (np.arange(self.cells) + 0.5) * self.dx


@dataclass(frozen=True)
class Topography:
    """Track geometry as given; `avaflow1d.topography.Track` evaluates it.

    `points` holds the profile columns (``x, z`` or ``easting, northing, z``),
    `basal` the optional ``x, b`` table of basal topography.  A ``"dem"`` track
    keeps what it was made from (`dem`, `path` or `path_points`, `path_crs`,
    `spacing` and the files' sha256) and what the loader extracted: `points`
    ``x, z`` (horizontal distance along the path, fitted elevation) and
    `path_line`, the path's ``easting, northing`` in the DEM's CRS (`crs`).
    """

    kind: str
    inclination: float | None = None
    transition_start: float | None = None
    transition_end: float | None = None
    points: Mapping | None = None
    smoothing: float = 0.0
    crs: str | None = None
    basal: Mapping | None = None
    dem: str | None = None
    path: str | None = None
    path_layer: str | None = None
    path_points: Mapping | None = None
    path_crs: str | None = None
    spacing: float | None = None
    dem_sha256: str | None = None
    path_sha256: str | None = None
    path_line: Mapping | None = None


@dataclass(frozen=True)
class Material:
    """Coulomb material: friction angles in radians."""

    basal_friction: float
    internal_friction: float
    earth_pressure: str = "savage-hutter"


@dataclass(frozen=True)
class CapRelease:
    """h = height (1 - eta^2), u = velocity + spread_rate * eta on |eta| <= 1."""

    centre: float
    half_length: float
    height: float
    velocity: float = 0.0
    spread_rate: float = 0.0
    kind: str = field(default="cap", init=False)

    @property
    def support(self):
        return (self.centre - self.half_length, self.centre + self.half_length)


@dataclass(frozen=True)
class RiemannRelease:
    """A jump at `position` between constant left and right states."""

    position: float
    left_h: float
    left_u: float
    right_h: float
    right_u: float
    kind: str = field(default="riemann", init=False)


@dataclass(frozen=True)
class TableRelease:
    """Piecewise-linear h(x), u(x) through the points; h = 0 outside them."""

    x: tuple
    h: tuple
    u: tuple
    kind: str = field(default="table", init=False)

    @property
    def support(self):
        return (self.x[0], self.x[-1])


@dataclass(frozen=True)
class Boundaries:
    left: str = "free"
    right: str = "free"


@dataclass(frozen=True)
class SolverSpec:
    """Backend name, Courant number and the backend's own options."""

    name: str = "noc"
    cfl: float = 0.4
    options: Mapping = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class OutputSpec:
    """Output times and file.

    Attributes
    ----------
    times : tuple of float
        Increasing output times; with `rest_span` the last is the safety end time.
    path : str or None
    rest_span : float or None
        With ``until = "rest"``: how long every velocity must stay 0 before the
        run stops and writes the deposit; None otherwise.
    """

    times: tuple
    path: str | None = None
    rest_span: float | None = None

    @property
    def until_rest(self) -> bool:
        return self.rest_span is not None


@dataclass(frozen=True)
class Scene:
    """A validated scene.

    Attributes
    ----------
    document : Mapping
        The resolved scene as a TOML-like document (defaults filled, tables
        inline); `avaflow1d.load_scene_dict` rebuilds the same Scene from it.
    source : str or None
        The file it was read from.
    """

    title: str
    units: str
    gravity: float
    eps: float
    lam: float
    domain: Domain
    topography: Topography
    material: Material
    release: CapRelease | RiemannRelease | TableRelease
    boundaries: Boundaries
    solver: SolverSpec
    output: OutputSpec
    document: Mapping = field(repr=False, compare=False)
    source: str | None = field(default=None, compare=False)

    @property
    def physical(self) -> bool:
        return self.units == "physical"

    def to_json(self) -> str:
        """The resolved document as canonical, ASCII-only JSON."""
        return json.dumps(_plain(self.document), sort_keys=True, ensure_ascii=True, separators=(",", ":"))

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.to_json().encode("ascii")).hexdigest()


def _plain(obj):
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj
