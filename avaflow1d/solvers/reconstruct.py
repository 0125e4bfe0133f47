"""Reconstructions of cell averages: undivided slopes w'_j and WENO curvatures.

Every slope function takes an array of cell averages ``w`` (length L, ghost
cells included) and returns the slopes of cells 1 .. L-2 (length L-2).  The
piecewise-linear reconstruction in cell j is ``w_j + (x - x_j) w'_j / dx``; the
quadratic central WENO (`weno3`) adds a centred curvature term (`Reconstruction`).
The arithmetic is the compiled `avaflow1d.solvers.kernels.reconstruct`, the one the
NT step uses; these functions are its numpy-level entry points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SLOPES", "RECONSTRUCTIONS", "Reconstruction", "weno2", "weno3",
           "weno3_coefficients", "one_sided_quadratic", "half_contents", "point_value"]


def _kernel_reconstruct(w, name):
    """Slopes and curvatures of the padded averages w from the compiled kernel."""
    from . import kernels   # numba loads on first use, not at import

    w = np.ascontiguousarray(w, dtype=float)
    d, c = np.empty(len(w) - 2), np.empty(len(w) - 2)
    kernels.reconstruct(w, kernels.RECON[name], WENO_EPS, d, c)
    return d, c


def central(w):
    """Unlimited central slope (w_{j+1} - w_{j-1}) / 2."""
    return _kernel_reconstruct(w, "central")[0]


def minmod(w):
    """minmod(a, b) of the one-sided differences: the smaller if of one sign, else 0."""
    return _kernel_reconstruct(w, "minmod")[0]


def mc(w):
    """Monotonised central: minmod(2a, (a + b)/2, 2b)."""
    return _kernel_reconstruct(w, "mc")[0]


def vanleer(w):
    """van Leer's harmonic limiter 2ab/(a + b) for ab > 0."""
    return _kernel_reconstruct(w, "vanleer")[0]


def superbee(w):
    """Roe's superbee: the larger of minmod(2a, b) and minmod(a, 2b)."""
    return _kernel_reconstruct(w, "superbee")[0]


#: Slope functions by reconstruction name.
SLOPES = {
    "central": central,
    "minmod": minmod,
    "mc": mc,
    "vanleer": vanleer,
    "superbee": superbee,
}


# -- central WENO (Levy, Puppo & Russo 1999; docs/numerics.md, "Reconstructions") --
#: Regularisation eps_w of the smoothness indicators (Levy, Puppo & Russo 1999).
#: It is absolute, for data of order one: where the squared differences fall below
#: it (a smooth crest), the weights return to the linear ones C_k, which is what
#: keeps weno3 from clipping the cap's maximum.  The usual ~1e-6 is too small for the
#: thin cap of Table I (h ~ 0.2, differences ~ 1e-3 per cell at 400 cells): weno3
#: then leaves 3 local maxima on the crest at t = 8 (minmod: 4); 1e-5 leaves one
#: (tests/test_weno.py) and keeps the shock's overshoot at 4.6e-4 (1e-4 gives
#: 1.1e-3).
WENO_EPS = 1e-5


def weno2(w):
    """Piecewise-linear central WENO slope omega_L (b - a) + omega_R (c - b).

    Linear weights C_L = C_R = 1/2, smoothness indicators IS = (difference)^2.
    """
    return _kernel_reconstruct(w, "weno2")[0]


def weno3_coefficients(w):
    """Slope B and curvature C of the central WENO quadratic R_j (docs/numerics.md, "Reconstructions").

    R_j(y) = w_j - C/12 + B y/dx + C (y/dx)^2 keeps the cell average w_j.  The
    weights are C_L = C_R = 1/4, C_C = 1/2 with the smoothness indicators
    a^2, b^2 and 13/3 (b - a)^2 + (a + b)^2/4 (a, b the one-sided differences).

    Returns
    -------
    slope, curvature : ndarray
        Both of length ``len(w) - 2``.
    """
    return _kernel_reconstruct(w, "weno3")


def central3_coefficients(w):
    """Slope and curvature of the quadratic P_C with the averages of cells j-1, j, j+1.

    The unlimited counterpart of `weno3` (its central polynomial alone): point
    values third-order accurate in smooth flow, no control of oscillations.
    """
    return _kernel_reconstruct(w, "central3")


def weno3(w):
    """Slope at the centre of the central WENO quadratic (see `weno3_coefficients`)."""
    return weno3_coefficients(w)[0]


def one_sided_quadratic(w0, w1, w2):
    """Slope at the centre of cell 0 exact for quadratics: (3 w0 - 4 w1 + w2)/2.

    w1, w2 are the next two cells away from the margin side (so for a front at
    the right, w1 = w_{j-1}, w2 = w_{j-2} and the result is the undivided slope
    d/dx times dx; for a tail, pass the right neighbours and negate).
    """
    return 0.5 * (3.0 * w0 - 4.0 * w1 + w2)


@dataclass(frozen=True)
class Reconstruction:
    """A reconstruction of cell averages: per-cell slope and curvature.

    In cell j, ``R_j(y) = w_j - c_j/12 + d_j y/dx + c_j (y/dx)^2``, ``y = x - x_j``
    (c = 0 for the piecewise-linear ones).  The centred quadratic part
    ``c ((y/dx)^2 - 1/12)`` integrates to zero over each half cell, so the
    staggered averages of (42) depend on d only; c enters the point values.

    Attributes
    ----------
    name : str
    slope : callable
        ``w -> d`` on cells 1 .. L-2 of the padded averages.
    coefficients : callable
        ``w -> (d, c)``; c is None for a linear reconstruction.
    """

    name: str
    slope: object
    coefficients: object

    @property
    def quadratic(self):
        return self.name in _QUADRATIC


def _linear(slope):
    return lambda w: (slope(w), None)


#: Slope functions by reconstruction name.
SLOPES["weno2"] = weno2
SLOPES["weno3"] = weno3

SLOPES["central3"] = central

_QUADRATIC = {"weno3": weno3_coefficients, "central3": central3_coefficients}

#: Reconstructions by name (the piecewise-linear ones and the quadratic weno3, central3).
RECONSTRUCTIONS = {
    name: Reconstruction(name, f, _QUADRATIC.get(name, _linear(f))) for name, f in SLOPES.items()
}


def half_contents(w, d):
    """Averages over dx of the left and right halves of each cell: w/2 -+ d/8."""
    return 0.5 * w - 0.125 * d, 0.5 * w + 0.125 * d


def point_value(w, d, c, y):
    """R_j at y (in units of dx) from the centre; c may be None."""
    out = w + d * y
    if c is not None:
        out = out + c * (y * y - 1.0 / 12.0)
    return out
