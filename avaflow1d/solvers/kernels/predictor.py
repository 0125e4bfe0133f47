"""The half-step predictor (44)-(48) of the NT step: K per cell, point values at t + dt/2,
friction as a threshold, walls.

The loops are kept short, one concern each, with the options tested outside them:
a loop body with option branches in it compiles to code two to five times slower
(the compiler stops unswitching and vectorising).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .boundaries import _mirror_slopes, _wall_value
from .layout import (
    BETA_ACT, BETA_PASS, CENTRE, DBETA_ACT, DBETA_PASS, DRIVE, FOPT_DX, FOPT_H_DRY, FOPT_H_MIN,
    FOPT_ROUNDING, FOPT_WENO_EPS, IOPT_JACOBIAN_FREE, IOPT_LEFT, IOPT_RECON, IOPT_RESIST,
    IOPT_REST_ACTIVE, IOPT_RIGHT, IOPT_SWITCHING, IOPT_U2, IOPT_WET_DRY, RESIST, RESIST_U2, _WALL,
)
from .pointwise import _friction, _held, _velocity
from .reconstruction import slopes, _wet_dry


@njit(cache=True, error_model="numpy")
def _choose_beta(dh, dm, u, mc, b_act, b_pass, rest_active, rounding):
    """K from sign(du/dx) in each cell: h u' = m' - u h' (docs/numerics.md, "Earth pressure switching").

    Differences at rounding level count as du/dx = 0, so K does not hang on the
    last bit; a cell without momentum takes the rest value.
    """
    L = len(u)
    beta = np.empty(L)
    for i in range(L):
        du = dm[i] - u[i] * dh[i]
        if abs(du) <= rounding * (abs(dm[i]) + abs(u[i] * dh[i])):
            du = 0.0
        brest = b_act[i] if rest_active else b_pass[i]
        if mc[i] == 0.0:
            beta[i] = brest
        elif du > 0.0:
            beta[i] = b_act[i]
        elif du < 0.0:
            beta[i] = b_pass[i]
        else:
            beta[i] = brest
    return beta

@njit(cache=True, error_model="numpy")
def predict(hp, mp, dh, dm, ch, cm, quadratic, rest, has_rest, parity, coef, iopt, fopt, dt):
    """Half-step predictor (44)-(48) on the padded cells 1 .. n+2.

    dh and ch are modified in place: the slope guard |dh| <= 2h, and the stored
    resting slopes (`rest`, length n, NaN where a cell is not at rest) where
    `has_rest`.  Returns beta, hs, ms (predicted point values at t + dt/2).
    """
    L = len(hp) - 2
    n = L - 2
    dx, h_dry = fopt[FOPT_DX], fopt[FOPT_H_DRY]
    switching = iopt[IOPT_SWITCHING] != 0
    has_u2 = iopt[IOPT_U2] != 0
    b_act, b_pass = coef[CENTRE, BETA_ACT], coef[CENTRE, BETA_PASS]
    drive, resist, resist_u2 = coef[CENTRE, DRIVE], coef[CENTRE, RESIST], coef[CENTRE, RESIST_U2]
    h = hp[1:L + 1]
    m = mp[1:L + 1]
    if parity == 0:
        # h is not mirror-symmetric at a wall (a pile against it rises to it):
        # the cell next to the wall takes its one-sided slope, not the mirror's 0.
        if iopt[IOPT_LEFT] == _WALL:
            dh[1] = h[2] - h[1]
            ch[1] = 0.0
        if iopt[IOPT_RIGHT] == _WALL:
            dh[n] = h[n] - h[n - 1]
            ch[n] = 0.0
    wet_dry = iopt[IOPT_WET_DRY] != 0
    if wet_dry:
        near = _wet_dry(h, m, dh, dm, ch, cm, quadratic, fopt[FOPT_H_MIN], h_dry)
    else:
        near = np.zeros(L, np.bool_)
    # The slope guard keeps the reconstructed h >= 0 in every cell.
    for i in range(L):
        lim = 2.0 * h[i]
        dh[i] = min(max(dh[i], -lim), lim)
    if has_rest:
        # Material at rest is split back into exactly the halves it came from.
        for i in range(1, n + 1):
            if not np.isnan(rest[i - 1]):
                dh[i] = rest[i - 1]
                ch[i] = 0.0
    # A wall's ghosts mirror the slopes their cells ended up with, so the cell
    # formed across the wall is symmetric and nothing crosses it.
    if iopt[IOPT_LEFT] == _WALL:
        _mirror_slopes(dh, dm, ch, cm, np.int64(0), 1 + parity, 1 if parity == 1 else -1)
    if iopt[IOPT_RIGHT] == _WALL:
        _mirror_slopes(dh, dm, ch, cm, n + 1, n - parity, n if parity == 1 else -1)
    # Point values at the centres: the cell averages unless R_j is quadratic.
    hc, mc = h, m
    if quadratic:
        hc = np.empty(L)
        mc = np.empty(L)
        for i in range(L):
            hc[i] = max(h[i] - ch[i] / 12.0, 0.0)
            mc[i] = m[i] - cm[i] / 12.0
    u = np.empty(L)
    for i in range(L):
        u[i] = _velocity(hc[i], mc[i], h_dry)
    beta = b_act
    dbeta = coef[CENTRE, DBETA_ACT]   # zeros on a straight track
    if switching:
        beta = _choose_beta(dh, dm, u, mc, b_act, b_pass, iopt[IOPT_REST_ACTIVE] != 0,
                            fopt[FOPT_ROUNDING])
        dbeta = coef[CENTRE, DBETA_PASS].copy()
        for i in range(L):
            if beta[i] == b_act[i]:
                dbeta[i] = coef[CENTRE, DBETA_ACT, i]
    hs = np.empty(L)
    ms = np.empty(L)
    if iopt[IOPT_JACOBIAN_FREE] != 0:
        # Limited slopes of the flux at the padded cells (48).
        fm = np.empty(L + 2)
        for j in range(L + 2):
            bj = beta[min(max(j - 1, 0), L - 1)]
            fm[j] = mp[j] * _velocity(hp[j], mp[j], h_dry) + 0.5 * bj * hp[j] * hp[j]
        kind = iopt[IOPT_RECON] if iopt[IOPT_RECON] != 7 else 0   # central3: central flux slopes
        sh = slopes(mp, kind, fopt[FOPT_WENO_EPS])
        sm = slopes(fm, kind, fopt[FOPT_WENO_EPS])
        for i in range(L):
            hs[i] = max(hc[i] + 0.5 * dt * (-sh[i] / dx), 0.0)
            ms[i] = mc[i] + 0.5 * dt * (-sm[i] / dx + hc[i] * drive[i])
        if wet_dry:
            # Near a dry front the flux slopes of (48) are not tied to the
            # reconstruction of h: take the Jacobian form (47) with it.
            for i in range(L):
                if near[i]:
                    hs[i] = max(hc[i] + 0.5 * dt * (-dm[i] / dx), 0.0)
                    mt = -((beta[i] * hc[i] - u[i] * u[i]) * dh[i] + 2.0 * u[i] * dm[i]) / dx
                    mt = mt - 0.5 * hc[i] * hc[i] * dbeta[i]
                    ms[i] = mc[i] + 0.5 * dt * (mt + hc[i] * drive[i])
    else:
        for i in range(L):
            hs[i] = max(hc[i] + 0.5 * dt * (-dm[i] / dx), 0.0)
            mt = -((beta[i] * hc[i] - u[i] * u[i]) * dh[i] + 2.0 * u[i] * dm[i]) / dx
            mt = mt - 0.5 * hc[i] * hc[i] * dbeta[i]
            ms[i] = mc[i] + 0.5 * dt * (mt + hc[i] * drive[i])
    if iopt[IOPT_RESIST] != 0:   # friction as a threshold
        if has_u2:   # the limit grows with u^2 on a curved track
            for i in range(L):
                r = max(resist[i] + resist_u2[i] * u[i] * u[i], 0.0)
                ms[i] = _friction(ms[i], 0.5 * dt * hc[i] * r)
        else:
            for i in range(L):
                ms[i] = _friction(ms[i], 0.5 * dt * hc[i] * resist[i])
        if switching:
            # Material at rest stays at rest if any K between K_act and K_pass
            # lets friction hold it (docs/numerics.md, "Rest at walls").
            dact, dpass = coef[CENTRE, DBETA_ACT], coef[CENTRE, DBETA_PASS]
            for i in range(L):
                if mc[i] == 0.0 and ms[i] != 0.0:
                    source = hc[i] * drive[i]
                    t_act = source - (b_act[i] * hc[i] * dh[i] / dx + 0.5 * hc[i] * hc[i] * dact[i])
                    t_pass = source - (b_pass[i] * hc[i] * dh[i] / dx + 0.5 * hc[i] * hc[i] * dpass[i])
                    if _held(t_act, t_pass, hc[i] * resist[i]):
                        ms[i] = 0.0
    # Walls: the predicted ghost state mirrors the inner one (gravity does not
    # mirror by itself), so no mass crosses the wall; a staggered cell centred on
    # a wall has no mass flux at its centre, and its pressure is the wall's.
    if iopt[IOPT_LEFT] == _WALL:
        hs[0], ms[0] = hs[1 + parity], -ms[1 + parity]
        if parity == 1:
            ms[1] = 0.0
            hs[1] = max(hs[1] + _wall_value(hc[1], hc[2]) - hc[1], 0.0)
    if iopt[IOPT_RIGHT] == _WALL:
        hs[n + 1], ms[n + 1] = hs[n - parity], -ms[n - parity]
        if parity == 1:
            ms[n] = 0.0
            hs[n] = max(hs[n] + _wall_value(hc[n], hc[n - 1]) - hc[n], 0.0)
    return beta, hs, ms
