"""Initial data of a release: point values and exact integrals over cells."""

from __future__ import annotations

import numpy as np

from .exact.cap import SimilarityCap

__all__ = ["InitialProfile", "initial_profile"]


class InitialProfile:
    """h(x), u(x) of a release and the exact cell integrals of h and m = h u.

    Subclasses provide `h`, `u` and `integrals(edges) -> (int h, int m)` over the
    intervals [edges[j], edges[j+1]].
    """

    support = (-np.inf, np.inf)

    def h(self, x):
        raise NotImplementedError

    def u(self, x):
        raise NotImplementedError

    def integrals(self, edges):
        raise NotImplementedError

    def edge_thickness(self, x, sigma):
        """Thickness at an edge x of the material, as the limit from inside.

        sigma = +1 for a downslope edge (material at x-), -1 for an upslope one;
        0 where h vanishes continuously there, the jump's height at a dam edge.
        """
        raise NotImplementedError

    def taper(self, x, sigma):
        """(w, h_top, u_top): the rise of h from an edge x of the material into it.

        w is the width over which h rises linearly from its edge value to h_top
        (0 at a jump, inf at an edge where h vanishes smoothly, like a cap's);
        u_top is the velocity there.  A margin is a finite-depth one where the grid
        cannot see w (docs/front_tracking.md, section 3).
        """
        return 0.0, self.edge_thickness(x, sigma), float(self.u(np.array([x]))[0])

    def cell_averages(self, edges):
        """Exact averages of h and m over the cells between `edges`."""
        edges = np.asarray(edges, dtype=float)
        hi, mi = self.integrals(edges)
        width = np.diff(edges)
        return hi / width, mi / width



class _Cap(InitialProfile):
    def __init__(self, rel):
        self.rel = rel
        # The release is the similarity cap at t = 0 (acceleration plays no role).
        self.cap = SimilarityCap.from_release(0.0, 0.0, rel.centre, rel.half_length, rel.height,
                                              rel.velocity, rel.spread_rate)
        self.support = rel.support

    def h(self, x):
        return self.cap.h(x, 0.0)

    def u(self, x):
        eta = (np.asarray(x, float) - self.rel.centre) / self.rel.half_length
        return self.rel.velocity + self.rel.spread_rate * eta

    def integrals(self, edges):
        h, m = self.cap.cell_averages(edges, 0.0)
        w = np.diff(edges)
        return h * w, m * w

    def edge_thickness(self, x, sigma):
        return 0.0

    def taper(self, x, sigma):
        return np.inf, 0.0, float(self.u(np.array([x]))[0])



class _Riemann(InitialProfile):
    def __init__(self, rel):
        self.rel = rel
        # A dry side bounds the material (a dam break onto a dry bed).
        lo = rel.position if rel.left_h == 0.0 else -np.inf
        hi = rel.position if rel.right_h == 0.0 else np.inf
        self.support = (lo, hi)

    def h(self, x):
        return np.where(np.asarray(x) < self.rel.position, self.rel.left_h, self.rel.right_h)

    def u(self, x):
        return np.where(np.asarray(x) < self.rel.position, self.rel.left_u, self.rel.right_u)

    def edge_thickness(self, x, sigma):
        return float(self.rel.left_h if sigma > 0 else self.rel.right_h)

    def integrals(self, edges):
        r = self.rel
        left = np.clip(r.position, edges[:-1], edges[1:]) - edges[:-1]
        right = np.diff(edges) - left
        return (left * r.left_h + right * r.right_h,
                left * r.left_h * r.left_u + right * r.right_h * r.right_u)



class _Table(InitialProfile):
    def __init__(self, rel):
        self.x = np.asarray(rel.x, float)
        self.hp = np.asarray(rel.h, float)
        self.up = np.asarray(rel.u, float)
        self.support = (self.x[0], self.x[-1])

    def h(self, x):
        return np.interp(x, self.x, self.hp, left=0.0, right=0.0)

    def u(self, x):
        return np.interp(x, self.x, self.up, left=0.0, right=0.0)

    def integrals(self, edges):
        # Both h and h u are polynomials (degree 1 and 2) between merged breakpoints,
        # so Simpson's rule on each piece is exact.
        edges = np.asarray(edges, float)
        knots = np.union1d(edges, self.x[(self.x > edges[0]) & (self.x < edges[-1])])
        a, b = knots[:-1], knots[1:]
        mid = 0.5 * (a + b)

        def piece(f):
            return (b - a) / 6.0 * (f(a, +1) + 4.0 * f(mid, 0) + f(b, -1))

        # Ends are evaluated from inside each piece, so that jumps at the table's
        # ends fall between pieces.
        def m_in(x, side):
            return self._inside(self.hp, x, side) * self._inside(self.up, x, side)

        hp = piece(lambda x, s: self._inside(self.hp, x, s))
        mp = piece(m_in)
        owner = np.searchsorted(edges, a, side="right") - 1
        hi = np.bincount(owner, hp, minlength=len(edges) - 1)
        mi = np.bincount(owner, mp, minlength=len(edges) - 1)
        return hi, mi

    def edge_thickness(self, x, sigma):
        """The table's h at x from the side of the material (its own value at a point)."""
        return float(self._inside(self.hp, np.array([float(x)]), -sigma)[0])

    def taper(self, x, sigma):
        """The table's first segment inward from the edge x (one of its points)."""
        he = self.edge_thickness(x, sigma)
        i = int(np.argmin(np.abs(self.x - x)))
        if he > 0.0 or self.x[i] != x:
            return 0.0, he, float(self._inside(self.up, np.array([float(x)]), -sigma)[0])
        j = i - int(sigma)
        if not 0 <= j < len(self.x) or self.hp[j] <= 0.0:
            return np.inf, 0.0, float(self.up[i])
        return abs(float(self.x[j]) - float(x)), float(self.hp[j]), float(self.up[j])

    def _inside(self, values, x, side):
        """Piecewise-linear values at x, one-sided at the table's ends (0 outside)."""
        v = np.interp(x, self.x, values)
        lo, hi = self.x[0], self.x[-1]
        outside = (x < lo) | (x > hi) | ((x == lo) & (side < 0)) | ((x == hi) & (side > 0))
        return np.where(outside, 0.0, v)


def initial_profile(release) -> InitialProfile:
    """The `InitialProfile` of a scene's release."""
    return {"cap": _Cap, "riemann": _Riemann, "table": _Table}[release.kind](release)
