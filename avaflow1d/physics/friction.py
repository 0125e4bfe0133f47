"""Coulomb basal friction: limit tan(delta) g cos(zeta) per unit thickness.

The backends apply it as a threshold (docs/rest.md §1): it can stop material and hold
it at rest, but never reverses the velocity within a step.
"""

import numpy as np

from .effect import Effect


class CoulombFriction(Effect):
    name = "basal_friction"
    description = "Coulomb bed friction tan(delta) g cos(zeta), applied as a threshold"

    @classmethod
    def applies(cls, setting):
        return setting.tan_delta > 0.0

    def terms(self, x):
        s = self.setting
        return {"resist": s.tan_delta * s.gravity * np.cos(s.track.zeta(x))}
