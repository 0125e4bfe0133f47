"""Savage-Hutter physics: flux, earth pressure and the source-term effects."""

from .earth_pressure import earth_pressure_coefficients
from .flux import flux, jacobian_times, velocity, wave_speed
from .model import EFFECTS, Coefficients, Physics

__all__ = [
    "Physics",
    "Coefficients",
    "EFFECTS",
    "earth_pressure_coefficients",
    "flux",
    "jacobian_times",
    "velocity",
    "wave_speed",
]
