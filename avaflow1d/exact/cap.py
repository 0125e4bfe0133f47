"""The parabolic similarity solution on a plane (paper (15)-(32); docs/theory.md, "Exact solutions")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SimilarityCap"]


def _F(G, k):
    """Antiderivative of sqrt(G/(G - 2k)) (29)."""
    r = math.sqrt(max(G - 2.0 * k, 0.0))
    return math.sqrt(G) * r + 2.0 * k * math.log(math.sqrt(G) + r)


@dataclass(frozen=True)
class SimilarityCap:
    """h = (3M/(4g)) (1 - eta^2), u = u0(t) + eta g'(t), eta = (x - c(t))/g(t).

    Parameters
    ----------
    acceleration : float
        Centre acceleration g (sin zeta - tan delta cos zeta) (15).
    beta : float
        eps g cos(zeta) K (constant: plane track, phi = delta).
    mass : float
        Total mass M = 4 height g0 / 3.
    centre0, half_length0 : float
        Centre and half length g0 at t = 0.
    velocity0 : float
        Centre velocity at t = 0.
    spread_rate0 : float
        g'(0) = p0.

    Notes
    -----
    g'' = k/g^2 with k = 3 beta M / 2 (24)-(26), so g'^2 = a - 2k/g with
    a = 2k/g0 + p0^2 (27); with G = a g, (29) relates G(t) to t and is solved by a
    bracketed root finder.  A contracting start (p0 < 0) passes through the
    minimum g = 2k/a and expands symmetrically afterwards.
    """

    acceleration: float
    beta: float
    mass: float
    centre0: float
    half_length0: float
    velocity0: float = 0.0
    spread_rate0: float = 0.0

    @classmethod
    def from_release(cls, acceleration, beta, centre, half_length, height, velocity=0.0, spread_rate=0.0):
        """The cap of a ``[release] kind = "cap"`` scene."""
        mass = 4.0 * height * half_length / 3.0
        return cls(acceleration, beta, mass, centre, half_length, velocity, spread_rate)

    @property
    def k(self) -> float:
        return 1.5 * self.beta * self.mass

    @property
    def a(self) -> float:
        return 2.0 * self.k / self.half_length0 + self.spread_rate0**2

    def _expanding_time(self, g):
        """Time from the minimum half length (or from g0 if p0 >= 0) to g."""
        k, a = self.k, self.a
        return (_F(a * g, k) - _F(self._g_start * a, k)) / a**1.5

    @property
    def _g_start(self):
        return self.half_length0 if self.spread_rate0 >= 0 else 2.0 * self.k / self.a

    @property
    def _t_offset(self):
        """Time at which the expanding branch starts (> 0 for p0 < 0)."""
        if self.spread_rate0 >= 0:
            return 0.0
        return self._expanding_time(self.half_length0)

    def half_length(self, t):
        """g(t), by solving (29) with Brent's method."""
        t = np.asarray(t, dtype=float)
        out = np.empty(t.shape)
        for i, ti in np.ndenumerate(t):
            tau = ti - self._t_offset if self.spread_rate0 >= 0 else abs(ti - self._t_offset)
            if self.k == 0.0:
                out[i] = self.half_length0 + self.spread_rate0 * ti
                continue
            g0 = self._g_start
            if tau == 0.0:
                out[i] = g0
                continue
            # Imported only here: scipy.optimize costs ~0.4 s of start-up, and the
            # cases above (every release at t = 0) need no root.
            from scipy.optimize import brentq

            # g' <= sqrt(a), so g <= g0 + sqrt(a) tau brackets the root.
            hi = g0 + math.sqrt(self.a) * tau + 1e-12
            out[i] = brentq(lambda g: self._expanding_time(g) - tau, g0, hi, xtol=1e-14, rtol=1e-15)
        return out if out.shape else float(out)

    def spread_rate(self, t):
        """g'(t) = +-sqrt(a - 2k/g) (27)."""
        g = np.asarray(self.half_length(t))
        rate = np.sqrt(np.maximum(self.a - 2.0 * self.k / g, 0.0))
        sign = np.where(np.asarray(t) < self._t_offset, -1.0, 1.0)
        rate = sign * rate
        return rate if rate.shape else float(rate)

    def centre_velocity(self, t):
        return self.velocity0 + self.acceleration * np.asarray(t, dtype=float)

    def centre(self, t):
        t = np.asarray(t, dtype=float)
        return self.centre0 + self.velocity0 * t + 0.5 * self.acceleration * t * t

    def front(self, t):
        return self.centre(t) + self.half_length(t)

    def tail(self, t):
        return self.centre(t) - self.half_length(t)

    def peak(self, t):
        return 0.75 * self.mass / np.asarray(self.half_length(t))

    def valid(self, t) -> bool:
        """(32): u > 0 everywhere, i.e. g'(t) < u0(t)."""
        return bool(np.all(self.spread_rate(t) < self.centre_velocity(t)))

    def _eta(self, x, t):
        return (np.asarray(x, dtype=float) - self.centre(t)) / self.half_length(t)

    def h(self, x, t):
        eta = self._eta(x, t)
        return np.where(np.abs(eta) <= 1.0, self.peak(t) * (1.0 - eta * eta), 0.0)

    def u(self, x, t):
        """Velocity inside the cap (extended linearly outside it)."""
        return self.centre_velocity(t) + self._eta(x, t) * self.spread_rate(t)

    def m(self, x, t):
        return self.h(x, t) * self.u(x, t)

    def cell_averages(self, edges, t):
        """Exact averages of h and m = h u over the cells [edges[j], edges[j+1]].

        Returns
        -------
        h, m : ndarray
        """
        edges = np.asarray(edges, dtype=float)
        c, g = float(self.centre(t)), float(self.half_length(t))
        p, u0, gp = float(self.peak(t)), float(self.centre_velocity(t)), float(self.spread_rate(t))
        e = np.clip((edges - c) / g, -1.0, 1.0)
        # int (1 - eta^2) d eta and int eta (1 - eta^2) d eta, in eta; dx = g d eta.
        H1 = e - e**3 / 3.0
        H2 = e**2 / 2.0 - e**4 / 4.0
        width = np.diff(edges)
        hint = p * g * np.diff(H1)
        mint = p * g * (u0 * np.diff(H1) + gp * np.diff(H2))
        return hint / width, mint / width
