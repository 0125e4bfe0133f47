"""The travelling shock (jump conditions (9)-(14); docs/theory.md, "Exact solutions")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TravellingShock"]


@dataclass(frozen=True)
class TravellingShock:
    """A single 1-shock between constant states on a track with s_x = 0.

    Index "+" is the upslope (left) state, "-" the downslope (right) one.

    Parameters
    ----------
    beta : float
        eps g cos(zeta) K.
    h_left, u_left, h_right, u_right : float
        The two states; they must satisfy the jump condition (11).
    x0 : float
        Shock position at t = 0.
    """

    beta: float
    h_left: float
    u_left: float
    h_right: float
    u_right: float
    x0: float

    @classmethod
    def from_downslope(cls, beta, h_right, u_right, h_left, x0):
        """The shock whose upslope state is set by (12) from the downslope state.

        Examples
        --------
        >>> s = TravellingShock.from_downslope(1.84477, 0.9, 0.1, 0.3, 24.0)
        >>> round(s.u_left, 5), round(s.speed, 5)
        (1.31483, -0.50742)
        """
        H = h_right / h_left
        u_left = u_right + (H - 1.0) / H * math.sqrt(beta * h_right * (H + 1.0) / 2.0)
        return cls(beta, h_left, u_left, h_right, u_right, x0)

    @property
    def ratio(self) -> float:
        return self.h_right / self.h_left

    @property
    def speed(self) -> float:
        """V = (H u- - u+)/(H - 1) (13)."""
        H = self.ratio
        return (H * self.u_right - self.u_left) / (H - 1.0)

    def jump_residual(self) -> float:
        """Left minus right of (11); 0 for an exact shock."""
        H = self.ratio
        lhs = (self.u_left - self.u_right) ** 2
        rhs = self.beta * self.h_left * (H - 1.0) ** 2 * (H + 1.0) / (2.0 * H)
        return lhs - rhs

    def position(self, t):
        return self.x0 + self.speed * np.asarray(t, dtype=float)

    def h(self, x, t):
        return np.where(np.asarray(x) < self.position(t), self.h_left, self.h_right)

    def u(self, x, t):
        return np.where(np.asarray(x) < self.position(t), self.u_left, self.u_right)

    def m(self, x, t):
        return self.h(x, t) * self.u(x, t)

    def cell_averages(self, edges, t):
        """Exact averages of h and m over the cells [edges[j], edges[j+1]]."""
        edges = np.asarray(edges, dtype=float)
        xs = float(self.position(t))
        left = np.clip(xs, edges[:-1], edges[1:]) - edges[:-1]
        frac = left / np.diff(edges)
        h = frac * self.h_left + (1 - frac) * self.h_right
        m = frac * self.h_left * self.u_left + (1 - frac) * self.h_right * self.u_right
        return h, m
