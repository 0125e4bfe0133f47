"""Third-order reconstruction: central WENO quadratics with the smoothness switch, positivity,
the velocity near dry cells, walls and resting cells (docs/third_order.md, "The step", 1)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import kernels as k
from .setup import FOPT_EPS, FOPT_SWITCH, IOPT_LINEAR, _WALL


@njit(cache=True, error_model="numpy")
def cweno3(w, linear, eps_rel, switch, out):
    """Central WENO quadratics of cells 1 .. len(w)-2 of the averages w, into out[0:3].

    out[0], out[1], out[2] are c0, c1, c2 of R_j(y) = c0 + c1 y + c2 y^2 (each keeps
    the cell average).  The weights are omega = C + theta (omega_nl - C): C the
    optimal weights (1/4, 1/4, 1/2), omega_nl the nonlinear ones with indicators
    scaled by their sum, theta = min(1, (sigma/switch)^2) with the dimensionless

        sigma_j = max(|D_{j+1} - D_j|, |D_j - D_{j-1}|) / max(|D_{j-1}|, |D_j|, |D_{j+1}|)

    of the second differences D: O(dx) where the data are smooth (0 on a
    parabola, also at its crest), O(1) at jumps and kinks (docs/third_order.md).
    """
    n = len(w) - 2
    d2 = np.empty(n)
    for i in range(n):
        d2[i] = w[i + 2] - 2.0 * w[i + 1] + w[i]
    for i in range(n):
        a = w[i + 1] - w[i]
        b = w[i + 2] - w[i + 1]
        d = d2[i]
        wl, wr, wc = 0.25, 0.25, 0.5
        if not linear:
            dl = d2[i - 1] if i > 0 else d
            dr = d2[i + 1] if i < n - 1 else d
            top = max(abs(dl), max(abs(d), abs(dr)))
            theta = 0.0
            if top > 0.0:
                sigma = max(abs(dr - d), abs(d - dl)) / top
                theta = min(1.0, (sigma / switch) ** 4)
            if theta > 0.0:
                isl = a * a
                isr = b * b
                isc = (13.0 / 3.0) * d * d + 0.25 * (a + b) * (a + b)
                total = isl + isr + isc
                if total > 0.0:
                    # Indicators relative to their sum: the weights are then
                    # invariant under scaling of w (no absolute eps).
                    al = 0.25 / (eps_rel + isl / total) ** 2
                    ar = 0.25 / (eps_rel + isr / total) ** 2
                    ac = 0.5 / (eps_rel + isc / total) ** 2
                    s = al + ar + ac
                    wl = 0.25 + theta * (al / s - 0.25)
                    wr = 0.25 + theta * (ar / s - 0.25)
                    wc = 0.5 + theta * (ac / s - 0.5)
        out[0, i] = w[i + 1] - wc * d / 12.0
        out[1, i] = wl * a + wr * b + wc * 0.5 * (a + b)
        out[2, i] = wc * d

@njit(cache=True, error_model="numpy")
def quadratic_minimum(c0, c1, c2):
    """Minimum of c0 + c1 y + c2 y^2 over -1/2 <= y <= 1/2."""
    lo = min(c0 - 0.5 * c1 + 0.25 * c2, c0 + 0.5 * c1 + 0.25 * c2)
    if c2 > 0.0:
        y = -c1 / (2.0 * c2)
        if -0.5 < y < 0.5:
            lo = min(lo, c0 - 0.25 * c1 * c1 / c2)
    return lo

@njit(cache=True, error_model="numpy")
def reconstruct(hp, mp, parity, rest, has_rest, iopt, fopt):
    """Quadratics of h and m on the padded cells 1 .. n+2 (ghosts from `kernels.pad`).

    Returns rc with rc[0] the coefficients (c0, c1, c2) of h and rc[1] those of m,
    shape (2, 3, len(hp) - 2).  Beyond `cweno3`:

    - positivity: where R_h dips below 0 in its cell, both quadratics are scaled
      about their averages until min R_h = 0 (Zhang & Shu 2010; keeps the average
      and the order);
    - near a dry cell (scaled, or a neighbour with h <= h_dry), m = u_j R_h with
      the cell's mean velocity u_j = m_j/h_j: the average is kept and the point
      velocities stay bounded where h is tiny;
    - resting cells (``rest[j]`` not NaN, docs/rest.md) take c1 = rest[j],
      c2 = 0 for h and m = 0, which splits them back into the halves they were
      made of.
    """
    Lc = len(hp) - 2
    n = Lc - 2
    h_dry = fopt[k.FOPT_H_DRY]
    linear = iopt[IOPT_LINEAR] != 0
    eps, switch = fopt[FOPT_EPS], fopt[FOPT_SWITCH]
    out = np.empty((2, 3, Lc))
    cweno3(hp, linear, eps, switch, out[0])
    cweno3(mp, linear, eps, switch, out[1])
    for i in range(Lc):
        hb, mb = hp[i + 1], mp[i + 1]
        if hb <= h_dry:
            out[0, 0, i], out[0, 1, i], out[0, 2, i] = hb, 0.0, 0.0
            out[1, 0, i], out[1, 1, i], out[1, 2, i] = mb, 0.0, 0.0
            continue
        lo = quadratic_minimum(out[0, 0, i], out[0, 1, i], out[0, 2, i])
        near_dry = hp[i] <= h_dry or hp[i + 2] <= h_dry
        if lo < 0.0:
            near_dry = True
            # (1 - 1e-12): rounding must not take the scaled minimum below 0.
            theta = hb / (hb - lo) * (1.0 - 1e-12)
            for f in range(2):
                mean = hb if f == 0 else mb
                out[f, 0, i] = mean + theta * (out[f, 0, i] - mean)
                out[f, 1, i] *= theta
                out[f, 2, i] *= theta
        if near_dry:
            u = mb / hb
            for c in range(3):
                out[1, c, i] = u * out[0, c, i]
    # Walls: a ghost's quadratics mirror its partner's exactly (the switch of a ghost
    # sees one second difference fewer), so the cell that straddles the wall stays
    # symmetric and no mass crosses it.
    for side in range(2):
        if (iopt[k.IOPT_LEFT] if side == 0 else iopt[k.IOPT_RIGHT]) != _WALL:
            continue
        ghost = 0 if side == 0 else Lc - 1
        inner = 1 + parity if side == 0 else n - parity
        for f in range(2):
            sign = 1.0 if f == 0 else -1.0
            out[f, 0, ghost] = sign * out[f, 0, inner]
            out[f, 1, ghost] = -sign * out[f, 1, inner]
            out[f, 2, ghost] = sign * out[f, 2, inner]
    if has_rest:
        for i in range(1, n + 1):
            if not np.isnan(rest[i - 1]):
                out[0, 0, i], out[0, 1, i], out[0, 2, i] = hp[i + 1], rest[i - 1], 0.0
                out[1, 0, i], out[1, 1, i], out[1, 2, i] = mp[i + 1], 0.0, 0.0
    return out

@njit(cache=True, error_model="numpy")
def point_value(rc, f, i, y):
    """R_i of field f (0: h, 1: m) at y (units of dx from the centre)."""
    return rc[f, 0, i] + y * (rc[f, 1, i] + y * rc[f, 2, i])

@njit(cache=True, error_model="numpy")
def half_contents(rc, f, i):
    """Integrals over the left and right halves of cell i (per dx) of field f."""
    base = 0.5 * rc[f, 0, i] + rc[f, 2, i] / 24.0
    return base - 0.125 * rc[f, 1, i], base + 0.125 * rc[f, 1, i]
