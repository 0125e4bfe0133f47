"""Dam breaks on a flat, frictionless bed with K = 1: Ritter's onto a dry bed and
Stoker's onto a wet one.

With zero net source, (4) is the shallow-water system with wave speed
sqrt(beta h).  A dam holding h0 at rest breaks at t = 0 into a centred rarefaction;
onto a dry bed that fan reaches the vacuum, whose margin moves with the Riemann
invariant u + 2 sqrt(beta h) = 2 c0 of the material behind it (Ritter), onto a
wet bed h_r it ends in a middle state and a shock (Stoker).  docs/front_tracking.md,
section 3, uses Ritter's solution for the finite-depth margins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RitterDamBreak", "stoker_state"]


@dataclass(frozen=True)
class RitterDamBreak:
    """Ritter's dam break: h0 at rest on one side of a dam at x0, dry on the other.

    Parameters
    ----------
    h0 : float
        Depth behind the dam.
    beta : float
        eps g cos(zeta) K (g for a physical scene on flat ground).
    x0 : float
        Position of the dam.
    side : {1, -1}
        1: the material lies on x < x0 and runs towards +x; -1: the mirror image.
    """

    h0: float
    beta: float
    x0: float = 0.0
    side: int = 1

    @property
    def c0(self) -> float:
        """Wave speed behind the dam, sqrt(beta h0)."""
        return math.sqrt(self.beta * self.h0)

    def front(self, t):
        """The vacuum margin, x0 + side 2 c0 t."""
        return self.x0 + self.side * 2.0 * self.c0 * t

    def contour(self, level, t):
        """Where h = level on the fan: x0 + side (2 c0 - 3 sqrt(beta level)) t."""
        return self.x0 + self.side * (2.0 * self.c0 - 3.0 * math.sqrt(self.beta * level)) * t

    def _s(self, x):
        # The coordinate along the flow, from the dam.
        return self.side * (np.asarray(x, float) - self.x0)

    def h(self, x, t):
        s, c0 = self._s(x), self.c0
        if t <= 0.0:
            return np.where(s < 0.0, self.h0, 0.0)
        xi = s / t
        return np.where(xi < -c0, self.h0, np.where(xi > 2.0 * c0, 0.0, (2.0 * c0 - xi) ** 2 / (9.0 * self.beta)))

    def u(self, x, t):
        """Velocity, (2/3)(c0 + s/t) along the flow on the fan, 0 behind it and on the dry bed."""
        s, c0 = self._s(x), self.c0
        if t <= 0.0:
            return np.zeros_like(s)
        xi = s / t
        fan = (xi >= -c0) & (xi <= 2.0 * c0)
        return self.side * np.where(fan, (2.0 / 3.0) * (c0 + xi), 0.0)

    def m(self, x, t):
        return self.h(x, t) * self.u(x, t)

    def _primitives(self, s, t):
        """Integrals of h and of the momentum along the flow from behind the fan to s."""
        c0, beta = self.c0, self.beta
        if t <= 0.0:
            return self.h0 * np.minimum(s, 0.0), np.zeros_like(s)
        a = -c0 * t
        # On the fan, with w = 2 c0 - s/t: h = w^2/(9 beta) and h u = 2 w^2 (3 c0 - w)/(27 beta).
        w = 2.0 * c0 - np.clip(s, a, 2.0 * c0 * t) / t
        wa = 3.0 * c0
        fan_h = -t * (w ** 3 - wa ** 3) / (27.0 * beta)
        fan_m = -2.0 * t * ((c0 * w ** 3 - w ** 4 / 4.0) - (c0 * wa ** 3 - wa ** 4 / 4.0)) / (27.0 * beta)
        return self.h0 * np.minimum(s, a) + fan_h, fan_m

    def cell_averages(self, edges, t):
        """Exact averages of h and m over the cells between `edges` (closed form)."""
        e = np.asarray(edges, float)
        ph, pm = self._primitives(self._s(e), t)
        dx = np.diff(e)
        return self.side * np.diff(ph) / dx, np.diff(pm) / dx


def stoker_state(h0, h_right, beta):
    """Middle state and shock of the wet dam break h0 | h_right (both at rest, h_right > 0).

    Across the rarefaction u_m = 2 (c0 - sqrt(beta h_m)); across the shock into
    (h_right, 0) mass and momentum jump conditions hold.

    Returns
    -------
    h_m, u_m, shock_speed : float
    """
    from scipy.optimize import brentq

    c0 = math.sqrt(beta * h0)

    def momentum_jump(hm):
        um = 2.0 * (c0 - math.sqrt(beta * hm))
        s = hm * um / (hm - h_right)
        return hm * um * um + 0.5 * beta * (hm * hm - h_right * h_right) - s * hm * um

    hm = brentq(momentum_jump, h_right * (1.0 + 1e-12), h0 * (1.0 - 1e-12), xtol=1e-14)
    um = 2.0 * (c0 - math.sqrt(beta * hm))
    return hm, um, hm * um / (hm - h_right)
