"""The effect protocol: a physical effect contributes terms to coefficient groups.

An effect is a small class with a `name`, a one-line `description`, a class method
`applies(setting)` deciding from the scene whether it is active, and `terms(x, ctx)`
returning ``{group: array}`` at the points x.  The groups are summed
(`avaflow1d.physics.model.Physics`):

- ``drive``: driving acceleration independent of u (slope, basal topography);
- ``resist``: the Coulomb friction limit per unit thickness, independent of u;
- ``resist_u2``: its factor of u^2 (the curvature contribution to the normal load);
- ``beta_pass``: the passive hydrostatic coefficient where it differs from the active one.

Effects are evaluated once per set of points (the backends keep the arrays), so an
inactive effect is never called in the time loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Effect", "PhysicsSetting", "GROUPS"]

GROUPS = ("drive", "resist", "resist_u2", "beta_pass")


@dataclass(frozen=True)
class PhysicsSetting:
    """What effects may look at: the scene's physics as bare numbers.

    Attributes
    ----------
    gravity : float
        g in physical scenes, 1 in dimensionless ones.
    eps, lam : float
        Aspect ratio and curvature scaling (1 in physical scenes).
    tan_delta : float
    k_act, k_pass : float
        Earth pressure coefficients (equal when no switching).
    earth_pressure : str
    track : avaflow1d.topography.Track
    domain_x : numpy.ndarray
        Sample points over the domain, for effects that test whether they matter.
    """

    gravity: float
    eps: float
    lam: float
    tan_delta: float
    k_act: float
    k_pass: float
    earth_pressure: str
    track: object
    domain_x: np.ndarray


class Effect:
    """Base of the source-term effects (see module docstring)."""

    name = "effect"
    description = ""

    @classmethod
    def applies(cls, setting: PhysicsSetting) -> bool:
        raise NotImplementedError

    def __init__(self, setting: PhysicsSetting):
        self.setting = setting

    def terms(self, x: np.ndarray) -> dict:
        raise NotImplementedError
