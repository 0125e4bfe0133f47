"""Scenes: TOML files with unit-checked values, validated into frozen objects."""

from . import model
from .load import apply_overrides, load_scene, load_scene_dict
from .model import *  # noqa: F401,F403  (the frozen scene objects: model.__all__)
from .schema import SCHEMA

__all__ = ["load_scene", "load_scene_dict", "apply_overrides", *model.__all__, "SCHEMA"]
