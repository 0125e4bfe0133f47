"""Piecewise-linear reconstructions: undivided slopes w'_j of cell averages.

Every function takes an array of cell averages ``w`` (length L, ghost cells
included) and returns the slopes of cells 1 .. L-2 (length L-2).  The
reconstruction in cell j is ``w_j + (x - x_j) w'_j / dx``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SLOPES", "minmod2", "minmod3"]


def minmod2(a, b):
    """minmod(a, b): the smaller in magnitude if of one sign, else 0."""
    return np.where(a * b > 0.0, np.where(np.abs(a) < np.abs(b), a, b), 0.0)


def minmod3(a, b, c):
    return minmod2(a, minmod2(b, c))


def _differences(w):
    d = np.diff(w)
    return d[:-1], d[1:]


def central(w):
    """Unlimited central slope (w_{j+1} - w_{j-1}) / 2."""
    a, b = _differences(w)
    return 0.5 * (a + b)


def minmod(w):
    a, b = _differences(w)
    return minmod2(a, b)


def mc(w):
    """Monotonised central: minmod(2a, (a + b)/2, 2b)."""
    a, b = _differences(w)
    return minmod3(2.0 * a, 0.5 * (a + b), 2.0 * b)


def vanleer(w):
    """van Leer's harmonic limiter 2ab/(a + b) for ab > 0."""
    a, b = _differences(w)
    ab = a * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ab > 0.0, 2.0 * ab / np.where(ab > 0.0, a + b, 1.0), 0.0)
    return s


def superbee(w):
    a, b = _differences(w)
    s1 = minmod2(2.0 * a, b)
    s2 = minmod2(a, 2.0 * b)
    return np.where(np.abs(s1) > np.abs(s2), s1, s2)


#: Slope functions by reconstruction name.
SLOPES = {
    "central": central,
    "minmod": minmod,
    "mc": mc,
    "vanleer": vanleer,
    "superbee": superbee,
}
