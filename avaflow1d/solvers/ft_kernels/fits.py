"""Where the margins are and what their cells hold: the layout of the margin cells, the
profile and velocity fitted to the cells behind each margin (`Margin`), the partition
(75) of a margin cell, a margin's acceleration (54), and the room check."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import kernels as K
from ..margins import locate, margin_fit, profile_fraction, velocity_fit, wedge_fraction
from .table import (ESCAPE, FTF_XMIN, FTI_VCELLS, KIND_EDGE, KIND_FAN, MF_KIND,
                    MF_SIGMA, MF_U, MF_X, OK, SHORT, _MGF, Margin)

__all__ = ["margin_fits"]


@njit(cache=True)
def _interp(coef, set_, field, x, x0, dx):
    """Linear interpolation of ``coef[set_, field]`` (on the padded centres) at x."""
    n = coef.shape[2]
    r = (x - x0) / dx
    i = int(math.floor(r))
    if i < 0:
        return coef[set_, field, 0]
    if i >= n - 1:
        return coef[set_, field, n - 1]
    f = r - i
    return (1.0 - f) * coef[set_, field, i] + f * coef[set_, field, i + 1]


@njit(cache=True)
def _resist(coef, i, u, has_resist, has_u2):
    """Friction limit per unit thickness at padded centre i with speed u >= 0."""
    if not has_resist:
        return 0.0
    r = coef[K.CENTRE, K.RESIST, i]
    if has_u2:
        r = max(r + coef[K.CENTRE, K.RESIST_U2, i] * u * u, 0.0)
    return r


@njit(cache=True)
def _layout(marg, nm, x0, dx, L):
    """Margin cells and the far end of each margin's body.

    Returns P, d (per margin: padded index of the margin cell, distance of the
    margin from the cell's inner face) and other (padded index of the body's other
    end: the paired margin's cell, or the ghost beyond the domain boundary).
    """
    P = np.empty(nm, np.int64)
    d = np.empty(nm)
    other = np.empty(nm, np.int64)
    for k in range(nm):
        P[k], d[k] = locate(marg[k, MF_X], int(marg[k, MF_SIGMA]), x0, dx)
    for k in range(nm):
        if marg[k, MF_SIGMA] > 0:
            other[k] = P[k - 1] if k > 0 and marg[k - 1, MF_SIGMA] < 0 else 0
        else:
            other[k] = P[k + 1] if k + 1 < nm and marg[k + 1, MF_SIGMA] > 0 else L - 1
    return P, d, other


@njit(cache=True)
def _fit(h, m, k, marg, P, d, other, x0, dx, vcells, h_dry):
    """The `Margin` of row k: its cell, the fitted profile and the outward velocity.

    An edge margin's velocity is fitted to its inner cells (`velocity_fit`); a
    finite-depth (fan) margin carries its own (the Riemann invariant along it).
    """
    s = int(marg[k, MF_SIGMA])
    Pk = P[k]
    room = s * (Pk - other[k]) - 1
    inner = max(0, min(2, room))
    i1, i2 = Pk - s, Pk - 2 * s
    a = b = 0.0
    if inner >= 1:
        a, b = margin_fit(d[k], dx, h[i1], h[i2] if inner == 2 else 0.0, inner == 2)
    cells = min(vcells, max(room, 0))
    u = u_s = math.nan
    if inner == 2 and a > 0.0 and cells >= 2:
        u, u_s = velocity_fit(h, m, Pk, s, cells, d[k], dx, a, b, h_dry)
    if not (math.isfinite(u) and math.isfinite(u_s)):
        j = i1 if inner >= 1 else Pk
        u = s * K._velocity(h[j], m[j], h_dry)
        u_s = 0.0
    kind = int(marg[k, MF_KIND])
    if kind == KIND_FAN or marg[k, MF_U] == 0.0:
        # A fan carries its velocity; an edge at rest stays at rest until its own
        # forces move it (`_keeps_course`), whatever the material behind does.
        u = s * marg[k, MF_U]
    if not a > 0.0:
        a = 2.0 * h[Pk] * dx / (d[k] * d[k])
    return Margin(s, Pk, s * marg[k, MF_X], s * (x0 + Pk * dx), d[k], u, u_s, a, b, inner, kind)


@njit(cache=True)
def _fit_all(hh, mm, marg, nm, P, d, other, x0, dx, vcells, h_dry):
    """The `Margin` of every row as a flat array of `_MGF` values each (no list of
    records: numba would compile reflected-list code for it)."""
    mf = np.empty(nm * _MGF)
    for k in range(nm):
        mg = _fit(hh, mm, k, marg, P, d, other, x0, dx, vcells, h_dry)
        row = (float(mg.sigma), float(mg.P), mg.xi, mg.xi_c, mg.d, mg.u, mg.u_s, mg.a, mg.b,
               float(mg.inner), float(mg.kind))
        for f in range(_MGF):
            mf[_MGF * k + f] = row[f]
    return mf


@njit(cache=True)
def _mg(mf, k):
    """The `Margin` of row k of a flat array from `_fit_all`."""
    o = _MGF * k
    return Margin(int(mf[o]), int(mf[o + 1]), mf[o + 2], mf[o + 3], mf[o + 4], mf[o + 5],
                  mf[o + 6], mf[o + 7], mf[o + 8], int(mf[o + 9]), int(mf[o + 10]))


@njit(cache=True)
def _fraction(mg, face_wedge):
    """Part of the margin cell's content beyond its centre (alpha, (75))."""
    if face_wedge or not (mg.a > 0.0) or mg.xi <= mg.xi_c:
        return wedge_fraction(mg.xi, mg.xi_c, mg.d)
    f = profile_fraction(mg.a, mg.b, mg.d, mg.xi - mg.xi_c)
    return wedge_fraction(mg.xi, mg.xi_c, mg.d) if f < 0.0 else f


@njit(cache=True)
def _holds(coef, x, x0, dx, has_resist):
    """True where friction can hold material at rest at x: |drive| <= friction limit."""
    if not has_resist:
        return False
    return abs(_interp(coef, K.CENTRE, K.DRIVE, x, x0, dx)) <= _interp(coef, K.CENTRE, K.RESIST, x, x0,
                                                                        dx)


@njit(cache=True)
def _point_forces(sigma, x, a, u, coef, x0, dx, has_resist, has_u2):
    """(drive, r) at a margin at x: its outward driving acceleration (gravity, and the
    pressure -beta dh/dxi of a profile a s + b s^2 behind it) and its friction limit
    per unit mass (54).  Pass a = 0 for a fan (`_forces`).
    """
    drive = sigma * _interp(coef, K.CENTRE, K.DRIVE, x, x0, dx)
    if a > 0.0:
        # h >= 0 behind a margin: its pressure pushes outward or not at all (a fit
        # with a < 0 is a profile that dips below 0 next to the margin).
        drive += _interp(coef, K.CENTRE, K.BETA_ACT, x, x0, dx) * a
    if not has_resist:
        return drive, 0.0
    r = _interp(coef, K.CENTRE, K.RESIST, x, x0, dx)
    if has_u2:
        r = max(r + _interp(coef, K.CENTRE, K.RESIST_U2, x, x0, dx) * u * u, 0.0)
    return drive, r


@njit(cache=True)
def _forces(mg, coef, x0, dx, has_resist, has_u2):
    """`_point_forces` of the `Margin` mg.

    A fan margin's tip is a rarefaction tip, h ~ s^2, so its pressure term is 0:
    only gravity and friction change its velocity.
    """
    a = mg.a if mg.kind == KIND_EDGE else 0.0
    return _point_forces(mg.sigma, mg.sigma * mg.xi, a, mg.u, coef, x0, dx, has_resist, has_u2)


@njit(cache=True)
def _keeps_course(sigma, x, a, u_now, u_fit, coef, x0, dx, has_resist, has_u2):
    """False where an edge margin's fitted velocity u_fit would contradict its own motion.

    u_now is the margin's outward velocity after its update.  A margin at rest
    (friction held it or stopped it) starts again only by its own forces, which the
    update has applied; a moving one turns back only where its own forces (gravity,
    the pressure of its profile, friction as a threshold) turn it.  Material behind
    a margin may slow down or flow back, but at the margin pressure pushes outward
    and friction only stops: a front decelerating on flat ground stops, it does not
    retreat into its deposit (docs/rest.md, section 3).
    """
    if u_now == 0.0:
        return u_fit == 0.0
    if u_fit * u_now >= 0.0:
        return True
    drive, r = _point_forces(sigma, x, a, 0.0, coef, x0, dx, has_resist, has_u2)
    return drive * u_fit > 0.0 and abs(drive) > r


@njit(cache=True)
def _motion(mg, coef, x0, dx, has_resist, has_u2, dt):
    """(v, acc, stopped): the mean outward speed of the margin over a step of dt, its
    mean acceleration and whether friction stopped it, with Coulomb friction as a
    threshold (docs/rest.md, section 1).

    Friction stops a moving margin but never reverses it within the step: a margin
    that friction stops at t_s < dt moves u t_s / 2 and ends the step at rest (before,
    u + dt acc overshot through 0 and the next step's friction pushed it back, so a
    stopped front crept forward for ever).  Moving on, it is the constant-acceleration
    step of (55).
    """
    drive, r = _forces(mg, coef, x0, dx, has_resist, has_u2)
    u = mg.u
    if u == 0.0:
        acc = math.copysign(max(abs(drive) - r, 0.0), drive)
        return 0.5 * dt * acc, acc, False
    acc = drive - math.copysign(r, u)
    u_new = u + dt * acc
    if u_new * u > 0.0 or r == 0.0:
        return u + 0.5 * dt * acc, acc, False
    # Reverses within the step: friction stops it at t_s (when friction is what
    # decelerates it: then |trial| <= limit) or it turns with the drive beyond.
    trial = u + dt * drive
    if abs(trial) <= dt * r or trial * u > 0.0:
        t_s = min(max(-u / acc, 0.0), dt) if acc != 0.0 else dt
        return 0.5 * u * t_s / dt, -u / dt, True
    return u + 0.5 * dt * acc, acc, False


@njit(cache=True)
def _room(marg, nm, P, other, L):
    """`SHORT` if a body spans fewer than three cells, `ESCAPE` if a margin cell or the
    two behind it are not cells of the grid, else `OK`."""
    for k in range(nm):
        s = int(marg[k, MF_SIGMA])
        if s * (P[k] - other[k]) < 3 and (other[k] != 0 and other[k] != L - 1):
            return SHORT
        # (A margin at a wall sits on the wall face, with its margin cell the wall cell.)
        if not (0 <= P[k] <= L - 1 and 1 <= P[k] - 2 * s <= L - 2):
            return ESCAPE
    return OK


@njit(cache=True)
def _fits(h, m, parity, marg, nm, fto, dx, h_dry, x_min):
    """Rows (i, xi, d, u, u_s, a, b, short) of the margins of a state: i the array
    index of the margin cell, short 1 where its body spans fewer than three cells."""
    n = len(h)
    L = n + 2
    x0 = x_min - (0.5 + 0.5 * parity) * dx
    P, d, other = _layout(marg, nm, x0, dx, L)
    # Flat (nm * 8): a 2-d allocation would compile numba's shape-error formatting.
    out = np.empty(nm * 8)
    for k in range(nm):
        # On the unpadded arrays: padded index P is array index P - 1.
        mg = _fit(h, m, k, marg, P - 1, d, other - 1, x0 + dx, dx, fto[FTI_VCELLS], h_dry)
        short = mg.sigma * (P[k] - other[k]) < 3 and other[k] != 0 and other[k] != L - 1
        out[8 * k], out[8 * k + 1], out[8 * k + 2], out[8 * k + 3] = mg.P, mg.xi, mg.d, mg.u
        out[8 * k + 4], out[8 * k + 5], out[8 * k + 6] = mg.u_s, mg.a, mg.b
        out[8 * k + 7] = 1.0 if short else 0.0
    return out


@njit(cache=True)
def margin_fits(h, m, parity, marg, nm, fto, fopt, ftf):
    """The fitted margins of a state: (i, xi, d, u, u_s, a, b, short) for each margin in turn
    (a flat array of 8 values per margin; i the array index of its margin cell)."""
    return _fits(h, m, parity, marg, nm, fto, fopt[K.FOPT_DX], fopt[K.FOPT_H_DRY], ftf[FTF_XMIN])
