"""Centripetal addition to the normal load on a curved track: tan(delta) lambda kappa u^2."""

from .effect import Effect


class Curvature(Effect):
    name = "curvature"
    description = "curvature of the track adds lambda kappa u^2 to the normal load of the friction"

    @classmethod
    def applies(cls, setting):
        return bool(setting.track.curved and setting.tan_delta > 0.0 and setting.lam != 0.0)

    def terms(self, x):
        s = self.setting
        return {"resist_u2": s.tan_delta * s.lam * s.track.kappa(x)}
