"""Scenes: TOML files with unit-checked values, validated into frozen objects."""

from .load import apply_overrides, load_scene, load_scene_dict
from .model import (
    Boundaries,
    CapRelease,
    Domain,
    Material,
    OutputSpec,
    RiemannRelease,
    Scene,
    SolverSpec,
    TableRelease,
    Topography,
)
from .schema import SCHEMA

__all__ = [
    "load_scene",
    "load_scene_dict",
    "apply_overrides",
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
    "SCHEMA",
]
