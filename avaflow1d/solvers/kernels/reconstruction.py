"""Reconstruction of cell averages: limited, central and central-WENO slopes and curvatures,
and the positivity-preserving reconstruction at dry fronts (docs/numerics.md)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .pointwise import _minmod2, _velocity


@njit(cache=True, error_model="numpy", inline="always")
def _weno3_weights(a, b, eps):
    """Nonlinear weights (left, right, centre) of the central WENO quadratic, and their sum.

    a = w_j - w_{j-1} and b = w_{j+1} - w_j; the optimal weights 1/4, 1/4, 1/2
    over (eps + smoothness indicator)^2 (Levy, Puppo & Russo 1999; docs/numerics.md,
    "Reconstructions").
    """
    second = b - a
    ic = (13.0 / 3.0) * second * second + 0.25 * (a + b) ** 2
    al = 0.25 / (eps + a * a) ** 2
    ar = 0.25 / (eps + b * b) ** 2
    ac = 0.5 / (eps + ic) ** 2
    return al, ar, ac, al + ar + ac

@njit(cache=True, error_model="numpy")
def reconstruct(w, kind, eps, d, c):
    """Slopes d and curvatures c of cells 1 .. L-2 of the averages w (length L).

    c is set to 0 for the piecewise-linear kinds.  Returns True if the kind is
    quadratic (weno3, central3).
    """
    n = len(w) - 2
    for i in range(n):
        a = w[i + 1] - w[i]
        b = w[i + 2] - w[i + 1]
        ci = 0.0
        if kind == 0:
            s = 0.5 * (a + b)
        elif kind == 1:
            s = _minmod2(a, b)
        elif kind == 2:
            s = _minmod2(2.0 * a, _minmod2(0.5 * (a + b), 2.0 * b))
        elif kind == 3:
            ab = a * b
            s = 2.0 * ab / (a + b) if ab > 0.0 else 0.0
        elif kind == 4:
            s1 = _minmod2(2.0 * a, b)
            s2 = _minmod2(a, 2.0 * b)
            s = s1 if abs(s1) > abs(s2) else s2
        elif kind == 5:
            al = 0.5 / (eps + a * a) ** 2
            ar = 0.5 / (eps + b * b) ** 2
            s = (al * a + ar * b) / (al + ar)
        elif kind == 6:
            al, ar, ac, total = _weno3_weights(a, b, eps)
            s = (al * a + ar * b + ac * 0.5 * (a + b)) / total
            ci = ac / total * (b - a)
        else:
            s = 0.5 * (a + b)
            ci = b - a
        d[i] = s
        c[i] = ci
    return kind == 6 or kind == 7

@njit(cache=True, error_model="numpy")
def reconstruct_pair(h, m, kind, eps, dh, ch, dm, cm):
    """`reconstruct` of h and m; the WENO kinds weigh both with the weights of h."""
    if kind != 5 and kind != 6:
        quadratic = reconstruct(h, kind, eps, dh, ch)
        reconstruct(m, kind, eps, dm, cm)
        return quadratic
    n = len(h) - 2
    for i in range(n):
        a = h[i + 1] - h[i]
        b = h[i + 2] - h[i + 1]
        am = m[i + 1] - m[i]
        bm = m[i + 2] - m[i + 1]
        if kind == 5:
            al = 0.5 / (eps + a * a) ** 2
            ar = 0.5 / (eps + b * b) ** 2
            dh[i] = (al * a + ar * b) / (al + ar)
            dm[i] = (al * am + ar * bm) / (al + ar)
            ch[i] = 0.0
            cm[i] = 0.0
        else:
            al, ar, ac, total = _weno3_weights(a, b, eps)
            dh[i] = (al * a + ar * b + ac * 0.5 * (a + b)) / total
            ch[i] = ac / total * (b - a)
            dm[i] = (al * am + ar * bm + ac * 0.5 * (am + bm)) / total
            cm[i] = ac / total * (bm - am)
    return kind == 6

@njit(cache=True, error_model="numpy")
def slopes(w, kind, eps):
    """The slope part of `reconstruct` as a new array (length L-2)."""
    n = len(w) - 2
    d = np.empty(n)
    c = np.empty(n)
    reconstruct(w, kind, eps, d, c)
    return d

@njit(cache=True, error_model="numpy", inline="always")
def _positive(h, d, c, quadratic):
    """True if R(y) = h - c/12 + d y + c y^2 is >= 0 on the whole cell |y| <= 1/2."""
    if not quadratic:
        c = 0.0
    lo = h + c / 6.0 - 0.5 * abs(d)          # the lower end value
    if c > 0.0 and abs(d) < c:               # the vertex -d/(2c) lies inside
        lo = min(lo, h - c / 12.0 - 0.25 * d * d / c)
    return lo >= 0.0

@njit(cache=True, error_model="numpy")
def _wet_dry(h, m, dh, dm, ch, cm, quadratic, h_wet, h_dry):
    """Positivity-preserving reconstruction at dry fronts, with the velocity tied to h.

    Where the reconstruction of h would go negative somewhere in the cell, or the
    cell is thinner than h_wet, h is reconstructed linearly with its slope limited
    to |dh| <= 2 h and m as u_j h(x): the velocity is constant in the cell, so the
    halves and every point value carry the cell's own velocity (docs/numerics.md).
    Returns where it did so.
    """
    near = np.zeros(len(h), np.bool_)
    for i in range(len(h)):
        if h[i] < h_wet or not _positive(h[i], dh[i], ch[i], quadratic):
            near[i] = True
            lim = 2.0 * h[i]
            d = min(max(dh[i], -lim), lim)
            u = _velocity(h[i], m[i], h_dry)
            dh[i] = d
            dm[i] = u * d
            ch[i] = 0.0
            cm[i] = 0.0
    return near
