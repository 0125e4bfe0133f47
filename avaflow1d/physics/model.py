"""Assembling the scene's physics from its active effects."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..topography import build_track
from .basal import BasalTopography
from .curvature import Curvature
from .earth_pressure import earth_pressure_coefficients
from .effect import GROUPS, PhysicsSetting
from .friction import CoulombFriction
from .slope import SlopeDriving
from .switching import EarthPressureSwitching

__all__ = ["Physics", "Coefficients", "EFFECTS"]

#: Every effect the model knows, in the order they are assembled.
EFFECTS = (SlopeDriving, CoulombFriction, Curvature, BasalTopography, EarthPressureSwitching)


@dataclass(frozen=True)
class Coefficients:
    """The x-dependent coefficients at a set of points.

    Attributes
    ----------
    x : ndarray
    beta_act, beta_pass : ndarray
        eps g cos(zeta) K; the same object when K does not switch.
    dbeta_act, dbeta_pass : ndarray or None
        d beta/dx from the track's curvature (None on a straight track).
    drive : ndarray
        Driving acceleration (0 array if none).
    resist : ndarray or None
        Friction limit per unit thickness, without the u^2 part (None: no friction).
    resist_u2 : ndarray or None
        Factor of u^2 in the friction limit (None: no curvature term).
    """

    x: np.ndarray
    beta_act: np.ndarray
    beta_pass: np.ndarray
    dbeta_act: np.ndarray | None
    dbeta_pass: np.ndarray | None
    drive: np.ndarray
    resist: np.ndarray | None
    resist_u2: np.ndarray | None

    @property
    def switching(self) -> bool:
        return self.beta_pass is not self.beta_act

    def take(self, index):
        """Coefficients at a subset of the points (fancy or slice index)."""
        pick = lambda a: None if a is None else a[index]
        beta_act = self.beta_act[index]
        beta_pass = beta_act if not self.switching else self.beta_pass[index]
        dact = pick(self.dbeta_act)
        dpass = dact if self.dbeta_pass is self.dbeta_act else pick(self.dbeta_pass)
        return Coefficients(self.x[index], beta_act, beta_pass, dact, dpass,
                            self.drive[index], pick(self.resist), pick(self.resist_u2))


class Physics:
    """The Savage-Hutter model of a scene, assembled from its active effects.

    Parameters
    ----------
    scene : avaflow1d.scene.Scene

    Attributes
    ----------
    effects : tuple of Effect
        The active effects, in assembly order.
    active_effects : tuple of str
        Their names.
    k_act, k_pass : float
    track : avaflow1d.topography.Track
    """

    def __init__(self, scene):
        mat = scene.material
        k_act, k_pass = earth_pressure_coefficients(
            mat.internal_friction, mat.basal_friction, mat.earth_pressure
        )
        if mat.earth_pressure == "savage-hutter" and mat.internal_friction == mat.basal_friction:
            k_pass = k_act
        self.track = build_track(scene.topography)
        d = scene.domain
        sample = np.linspace(d.x_min, d.x_max, 8 * d.cells + 1)
        self.setting = PhysicsSetting(
            gravity=scene.gravity,
            eps=scene.eps,
            lam=scene.lam,
            tan_delta=math.tan(mat.basal_friction),
            k_act=k_act,
            k_pass=k_pass,
            earth_pressure=mat.earth_pressure,
            track=self.track,
            domain_x=sample,
        )
        self.k_act, self.k_pass = k_act, k_pass
        self.effects = tuple(E(self.setting) for E in EFFECTS if E.applies(self.setting))
        self.active_effects = tuple(e.name for e in self.effects)

    @property
    def switching(self) -> bool:
        return any(e.name == "earth_pressure_switching" for e in self.effects)

    def coefficients(self, x) -> Coefficients:
        """Evaluate every active effect at the points `x`."""
        x = np.asarray(x, dtype=float)
        s = self.setting
        groups = {g: None for g in GROUPS}
        for effect in self.effects:
            for group, value in effect.terms(x).items():
                groups[group] = value if groups[group] is None else groups[group] + value
        zeta = self.track.zeta(x)
        base = s.eps * s.gravity * np.cos(zeta)
        beta_act = base * s.k_act
        beta_pass = beta_act if groups["beta_pass"] is None else groups["beta_pass"]
        dbeta_act = dbeta_pass = None
        if self.track.curved:
            # d(cos zeta)/dx = sin(zeta) kappa.
            dbase = s.eps * s.gravity * np.sin(zeta) * self.track.kappa(x)
            dbeta_act = dbase * s.k_act
            dbeta_pass = dbeta_act if beta_pass is beta_act else dbase * s.k_pass
        drive = groups["drive"] if groups["drive"] is not None else np.zeros_like(x)
        return Coefficients(x, beta_act, beta_pass, dbeta_act, dbeta_pass, drive,
                            groups["resist"], groups["resist_u2"])
