"""Boundaries of the NT step: ghost cells of every boundary kind, the mirrored slopes and the
thickness of a wall, and the open end that lets nothing in (docs/numerics.md, "Boundaries")."""

from __future__ import annotations

import numpy as np
from numba import njit

from .layout import (
    FOPT_DX, FOPT_H_DRY, FOPT_IN_LH, FOPT_IN_LM, FOPT_IN_RH, FOPT_IN_RM, _FREE, _INFLOW, IOPT_LEFT,
    IOPT_RIGHT, _OUTFLOW,
)
from .pointwise import _velocity


@njit(cache=True, error_model="numpy")
def _ghosts(w, out, parity, kind_left, kind_right, in_left, in_right, sign):
    n = len(w)
    # A loop, not a slice assignment: that would compile numba's generic
    # broadcasting code (seconds of the first run) for one copy.
    for i in range(n):
        out[i + 2] = w[i]
    for side in range(2):
        kind = kind_left if side == 0 else kind_right
        c0 = w[0] if side == 0 else w[n - 1]
        c1 = w[1] if side == 0 else w[n - 2]
        if kind == _FREE:
            g0, g1 = c0, c0
        elif kind == _OUTFLOW:
            e = (4.0 * c0 - c1) / 3.0
            g0, g1 = e, e
        elif kind == _INFLOW:
            v = in_left if side == 0 else in_right
            g0, g1 = v, v
        else:  # wall: mirror about the face (parity 0) or the centre (parity 1)
            if side == 0:
                g0, g1 = sign * w[parity], sign * w[parity + 1]
            else:
                g0, g1 = sign * w[n - 1 - parity], sign * w[n - 2 - parity]
        if side == 0:
            out[1], out[0] = g0, g1
        else:
            out[n + 2], out[n + 3] = g0, g1

@njit(cache=True, error_model="numpy")
def pad(h, m, parity, iopt, fopt):
    """Two ghost cells on each side of h and m for the boundary kinds.

    An open end (`free`, `outflow`) lets material leave and nothing enter
    (docs/numerics.md, "Boundaries"): its ghosts carry the extrapolated
    thickness moving with the boundary cell's velocity while that points out of
    the domain, are at rest while it is 0, and are dry while it points in.
    """
    n = len(h)
    hp = np.empty(n + 4)
    mp = np.empty(n + 4)
    kl, kr = iopt[IOPT_LEFT], iopt[IOPT_RIGHT]
    _ghosts(h, hp, parity, kl, kr, fopt[FOPT_IN_LH], fopt[FOPT_IN_RH], 1.0)
    _ghosts(m, mp, parity, kl, kr, fopt[FOPT_IN_LM], fopt[FOPT_IN_RM], -1.0)
    h_dry = fopt[FOPT_H_DRY]
    if kl == _FREE or kl == _OUTFLOW:
        # Indices as int64 values, not literals (each literal would be a compilation).
        _open_ghosts(hp, mp, np.int64(2), np.int64(1), np.int64(0), h_dry)
    if kr == _FREE or kr == _OUTFLOW:
        _open_ghosts(hp, mp, n + 1, n + 2, n + 3, h_dry)
    return hp, mp

@njit(cache=True, error_model="numpy", inline="always")
def _open_ghosts(hp, mp, edge, g0, g1, h_dry):
    """Ghosts g0, g1 of an open end next to the boundary cell `edge`.

    h extrapolated (82) is never below 0, and the ghosts move with the boundary
    cell's velocity, so a thinning tail cannot leave a ghost with momentum and no
    mass; what would flow in through the end is taken back by `no_entry`.
    """
    u = _velocity(hp[edge], mp[edge], h_dry)
    for g in (g0, g1):
        hp[g] = max(hp[g], 0.0)
        mp[g] = hp[g] * u

@njit(cache=True, error_model="numpy", inline="always")
def _mirror_slopes(dh, dm, ch, cm, ghost, image, centred):
    """Slopes of a wall ghost from those of its mirror image (h even, m odd).

    `centred` >= 0 is a cell centred on the wall (parity 1): h is even about
    its centre, so its slope of h and curvature of m are 0.
    """
    dh[ghost] = -dh[image]
    dm[ghost] = dm[image]
    ch[ghost] = ch[image]
    cm[ghost] = -cm[image]
    if centred >= 0:
        dh[centred] = 0.0
        cm[centred] = 0.0

@njit(cache=True, error_model="numpy", inline="always")
def _wall_value(a, b):
    """h at a wall from the average a of the cell centred on it and b of its neighbour.

    The mirrored cell holds a kink, so its average is h at a quarter cell from
    the wall, not at the wall: the linear profile through both averages gives
    (4 a - b)/3, kept in [0, 2 a] so the half cell stays >= 0.
    """
    return min(max((4.0 * a - b) / 3.0, 0.0), 2.0 * a)

@njit(cache=True, error_model="numpy")
def no_entry(h, m, rest, left, right, iopt, fopt):
    """Take back what entered through an open end over a pair of substeps.

    The staggered closure of a `free` or `outflow` end can return a little more
    than left through it (the extrapolated ghost's share); that mass never
    crossed the boundary, so it is taken out of the cells next to it, velocity
    kept, and the end's budget term is set to what remains (<= 0).  h, m and
    rest (NaN where a cell is not at rest) are parity-0 arrays, changed in
    place.  Returns the corrected (left, right).
    """
    dx = fopt[FOPT_DX]
    n = len(h)
    for side in range(2):
        kind = iopt[IOPT_LEFT] if side == 0 else iopt[IOPT_RIGHT]
        amount = left if side == 0 else right
        if not (kind == _FREE or kind == _OUTFLOW) or not amount > 0.0:
            continue
        excess = amount / dx
        for k in range(n):
            j = k if side == 0 else n - 1 - k
            if excess <= 0.0:
                break
            take = min(excess, h[j])
            if take > 0.0:
                keep = (h[j] - take) / h[j]
                h[j] = h[j] - take
                m[j] = m[j] * keep
                excess -= take
                if len(rest) == n:
                    rest[j] = np.nan
        if side == 0:
            left = excess * dx
        else:
            right = excess * dx
    return left, right
