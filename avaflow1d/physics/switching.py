"""Earth pressure switching: K_act where the flow expands, K_pass where it contracts."""

import numpy as np

from .effect import Effect


class EarthPressureSwitching(Effect):
    name = "earth_pressure_switching"
    description = "K switches between K_act (du/dx > 0) and K_pass (du/dx < 0) when phi != delta"

    @classmethod
    def applies(cls, setting):
        return setting.earth_pressure == "savage-hutter" and setting.k_pass != setting.k_act

    def terms(self, x):
        s = self.setting
        return {"beta_pass": s.eps * s.gravity * np.cos(s.track.zeta(x)) * s.k_pass}
