"""Gravity along the track, g sin(zeta)."""

import numpy as np

from .effect import Effect


class SlopeDriving(Effect):
    name = "slope_driving"
    description = "gravity along the inclined track, g sin(zeta)"

    @classmethod
    def applies(cls, setting):
        return bool(np.any(np.sin(setting.track.zeta(setting.domain_x)) != 0.0))

    def terms(self, x):
        return {"drive": self.setting.gravity * np.sin(self.setting.track.zeta(x))}
