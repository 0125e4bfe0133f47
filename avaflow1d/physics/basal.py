"""Basal topography b(x) on the track: driving term -eps g cos(zeta) db/dx."""

import numpy as np

from .effect import Effect


class BasalTopography(Effect):
    name = "basal_topography"
    description = "gradient of a basal topography b(x) on the track, -eps g cos(zeta) db/dx"

    @classmethod
    def applies(cls, setting):
        return bool(setting.track.has_basal)

    def terms(self, x):
        s = self.setting
        track = s.track
        return {"drive": -s.eps * s.gravity * np.cos(track.zeta(x)) * track.dbdx(x)}
