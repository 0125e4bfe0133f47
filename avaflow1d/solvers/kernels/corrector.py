"""The corrector (42), (43), (45) of the NT step: NT averages of the new cells, the draining
limiter, fluxes and sources, the friction threshold, the velocity bound, walls, the
resting split, the boundary budget and the vacuum cut-off.

The loops are kept short, one concern each, with the options tested outside them
(see `avaflow1d.solvers.kernels.predictor`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .layout import (
    BETA_ACT, BETA_PASS, CENTRE, DRIVE, FOPT_DX, FOPT_H_DRY, FOPT_H_MIN, FOPT_ROUNDING, IOPT_CUTOFF,
    IOPT_LEFT, IOPT_RESIST, IOPT_REST_ACTIVE, IOPT_RIGHT, IOPT_SWITCHING, IOPT_U2, IOPT_WET_DRY,
    LEFT, RESIST, RESIST_U2, RIGHT, _WALL,
)
from .pointwise import _friction, _held, _velocity


@njit(cache=True, error_model="numpy")
def new_contents(h, m, dh, dm, first, count):
    """NT averages (42) of the new cells between padded cells first + k and first + k + 1."""
    A = slice(first, first + count)
    B = slice(first + 1, first + 1 + count)
    h_a, h_b, m_a, m_b = h[A], h[B], m[A], m[B]
    dh_a, dh_b, dm_a, dm_b = dh[A], dh[B], dm[A], dm[B]
    hc = np.empty(count)
    mc = np.empty(count)
    for k in range(count):
        hc[k] = 0.5 * (h_a[k] + h_b[k]) + 0.125 * (dh_a[k] - dh_b[k])
        mc[k] = 0.5 * (m_a[k] + m_b[k]) + 0.125 * (dm_a[k] - dm_b[k])
    return hc, mc

@njit(cache=True, error_model="numpy")
def cutoff(h, m, lo, hi, h_min):
    """Empty cells lo <= j < hi with 0 < h < h_min into their deeper neighbour.

    Mass and momentum are kept.  Targets are chosen from the values before any
    cell is emptied.  Returns True if a cell changed.
    """
    hv, mv = h[lo:hi], m[lo:hi]
    n = hi - lo
    small = np.empty(n, np.int64)
    target = np.empty(n, np.int64)
    count = 0
    for j in range(n):
        v = hv[j]
        if v < h_min and v != 0.0:
            left = j - 1 if j > 0 else j + 1
            right = j + 1 if j < n - 1 else j - 1
            small[count] = j
            target[count] = left if hv[left] >= hv[right] else right
            count += 1
    if count == 0:
        return False
    amount_h = np.empty(count)
    amount_m = np.empty(count)
    for k in range(count):
        amount_h[k] = hv[small[k]]
        amount_m[k] = mv[small[k]]
        hv[small[k]] = 0.0
        mv[small[k]] = 0.0
    for k in range(count):
        hv[target[k]] += amount_h[k]
        mv[target[k]] += amount_m[k]
    return True

@njit(cache=True, error_model="numpy")
def cutoff_new_cells(h_new, m_new, rest, parity, h_min):
    """The vacuum cut-off (`cutoff`) on the new cells of a substep, in place.

    Staggered cells straddling a boundary keep their content, so the boundary
    budget stays exact; a cell the cut-off changes is no longer at rest (its
    `rest` slope becomes NaN).

    Returns
    -------
    changed : bool
        Whether the cut-off changed a cell.
    resting : bool
        Whether a cell the cut-off left alone is at rest (meaningful when `changed`).
    """
    count = len(h_new)
    lo = 0 if parity == 1 else 1
    hi = count if parity == 1 else count - 1
    before = h_new.copy()
    if not cutoff(h_new, m_new, lo, hi, h_min):
        return False, False
    resting = False
    for k in range(count):
        if h_new[k] != before[k]:
            rest[k] = np.nan
        elif not np.isnan(rest[k]):
            resting = True
    return True, resting


@njit(cache=True, error_model="numpy")
def correct(h, dh, dm, ch, cm, quadratic, beta, hs, ms, content, m_content, parity, coef, iopt, fopt,
            dt):
    """Corrector (42), (43), (45) of one substep.

    h, dh, dm, ch, cm, beta, hs, ms live on the padded cells 1 .. n+2 (index 0
    and n+1 are ghosts); content, m_content are the NT averages of the new cells
    (new cell k lies between padded cells first + k and first + k + 1).  ch, cm
    are read only when `quadratic`.

    Returns
    -------
    h_new, m_new : ndarray
    fh : ndarray
        Mass flux at the padded centres after the draining limiter.
    rest : ndarray
        Resting slopes of the new cells (NaN where not at rest).
    any_rest : bool
    left, right : float
        Mass that entered through x_min and x_max in this substep.
    """
    L = len(h)
    n = L - 2
    dx, h_dry = fopt[FOPT_DX], fopt[FOPT_H_DRY]
    lam = dt / dx
    half = 0.5 * dt
    has_u2 = iopt[IOPT_U2] != 0
    first = 0 if parity == 0 else 1
    count = n + 1 if parity == 0 else n - 1
    b_pass = coef[CENTRE, BETA_PASS]
    # New cell k lies between the old cells first + k ("a") and first + k + 1
    # ("b"): loops run over views, so that their indices are provably >= 0 (a
    # signed offset in an index costs a wrap-around test that stops vectorising).
    A = slice(first, first + count)
    B = slice(first + 1, first + 1 + count)
    us = np.empty(L)
    for i in range(L):
        us[i] = _velocity(hs[i], ms[i], h_dry)
    # Draining limiter (Bollermann, Chen, Kurganov & Noelle 2013): where the
    # outflow of a new cell exceeds its content, its outgoing fluxes (and the
    # momentum they carry) are scaled by content/outflow.  Conservative, and
    # inactive wherever a cell keeps mass.
    fh = ms.copy()
    factor = np.ones(L)
    short = False
    ms_a, ms_b = ms[A], ms[B]
    for k in range(count):
        outflow = lam * (max(ms_b[k], 0.0) + max(-ms_a[k], 0.0))
        if outflow > content[k]:
            short = True
    if short:
        for k in range(count):
            outflow = lam * (max(ms_b[k], 0.0) + max(-ms_a[k], 0.0))
            if outflow > content[k]:
                # (1 - 1e-14) keeps the result >= 0 despite rounding.
                theta = content[k] / outflow * (1.0 - 1e-14)
                if ms_b[k] > 0.0:
                    factor[first + k + 1] = theta
                if ms_a[k] < 0.0:
                    factor[first + k] = theta
        for i in range(L):
            fh[i] = ms[i] * factor[i]
    # Momentum flux at each old centre, as seen from the new cell to its right
    # (flux_a) and to its left (flux_b).
    flux_a = np.empty(L)
    flux_b = np.empty(L)
    chosen_active = np.empty(count, np.bool_)
    if iopt[IOPT_SWITCHING] != 0:
        # One K per new cell from sign(u_b - u_a), used for both its fluxes
        # (docs/numerics.md, "Earth pressure switching").
        b_act = coef[CENTRE, BETA_ACT]
        rest_active = iopt[IOPT_REST_ACTIVE] != 0
        rounding = fopt[FOPT_ROUNDING]
        us_a, us_b = us[A], us[B]
        act_a, act_b, pass_a, pass_b = b_act[A], b_act[B], b_pass[A], b_pass[B]
        hs_a, hs_b, fa_, fb_ = hs[A], hs[B], factor[A], factor[B]
        out_a, out_b = flux_a[A], flux_b[B]
        for k in range(count):
            du = us_b[k] - us_a[k]
            if abs(du) <= rounding * (abs(us_a[k]) + abs(us_b[k])):
                du = 0.0
            active = True if du > 0.0 else (False if du < 0.0 else rest_active)
            chosen_active[k] = active
            ka = act_a[k] if active else pass_a[k]
            kb = act_b[k] if active else pass_b[k]
            out_a[k] = ms_a[k] * us_a[k] * fa_[k] + ka * (0.5 * hs_a[k] * hs_a[k])
            out_b[k] = ms_b[k] * us_b[k] * fb_[k] + kb * (0.5 * hs_b[k] * hs_b[k])
    else:
        for i in range(L):
            f = ms[i] * us[i] * factor[i] + beta[i] * (0.5 * hs[i] * hs[i])
            flux_a[i] = f
            flux_b[i] = f
    # Quarter-point thickness (45): predicted centre value plus the
    # reconstruction's increment from x_j to x_j +- dx/4 (c/16 for a quadratic).
    hs_a, hs_b, dh_a, dh_b = hs[A], hs[B], dh[A], dh[B]
    hq1 = np.empty(count)
    hq2 = np.empty(count)
    if quadratic:
        ch_a, ch_b = ch[A], ch[B]
        for k in range(count):
            hq1[k] = max(hs_a[k] + (0.25 * dh_a[k] + ch_a[k] / 16.0), 0.0)
            hq2[k] = max(hs_b[k] + (-0.25 * dh_b[k] + ch_b[k] / 16.0), 0.0)
    else:
        for k in range(count):
            hq1[k] = max(hs_a[k] + 0.25 * dh_a[k], 0.0)
            hq2[k] = max(hs_b[k] - 0.25 * dh_b[k], 0.0)
    drive_r, drive_l = coef[RIGHT, DRIVE][A], coef[LEFT, DRIVE][B]
    fh_a, fh_b, fx_a, fx_b = fh[A], fh[B], flux_a[A], flux_b[B]
    h_new = np.empty(count)
    m_new = np.empty(count)
    for k in range(count):
        h_new[k] = content[k] - lam * (fh_b[k] - fh_a[k])
        m_new[k] = (m_content[k] - lam * (fx_b[k] - fx_a[k])
                    + half * (hq1[k] * drive_r[k] + hq2[k] * drive_l[k]))
    if iopt[IOPT_RESIST] != 0:
        resist_r, resist_l = coef[RIGHT, RESIST][A], coef[LEFT, RESIST][B]
        u2_r, u2_l = coef[RIGHT, RESIST_U2][A], coef[LEFT, RESIST_U2][B]
        m_trial = m_new.copy()
        limit = np.empty(count)
        if has_u2:   # the limit grows with u^2 at the quarter points
            dm_a, dm_b = dm[A], dm[B]
            mq1 = np.empty(count)
            mq2 = np.empty(count)
            if quadratic:
                cm_a, cm_b = cm[A], cm[B]
                for k in range(count):
                    mq1[k] = fh_a[k] + (0.25 * dm_a[k] + cm_a[k] / 16.0)
                    mq2[k] = fh_b[k] + (-0.25 * dm_b[k] + cm_b[k] / 16.0)
            else:
                for k in range(count):
                    mq1[k] = fh_a[k] + 0.25 * dm_a[k]
                    mq2[k] = fh_b[k] - 0.25 * dm_b[k]
            for k in range(count):
                q1, q2 = hq1[k], hq2[k]
                v1, v2 = _velocity(q1, mq1[k], h_dry), _velocity(q2, mq2[k], h_dry)
                r1 = max(resist_r[k] + u2_r[k] * v1 * v1, 0.0)
                r2 = max(resist_l[k] + u2_l[k] * v2 * v2, 0.0)
                limit[k] = half * (q1 * r1 + q2 * r2)
                m_new[k] = _friction(m_new[k], limit[k])
        else:
            for k in range(count):
                limit[k] = half * (hq1[k] * resist_r[k] + hq2[k] * resist_l[k])
                m_new[k] = _friction(m_new[k], limit[k])
        if iopt[IOPT_SWITCHING] != 0:
            # A cell stops if friction can stop it with any K between K_act and
            # K_pass (docs/numerics.md, "Rest at walls"): the trial momentum is
            # affine in the K of the cell, so its two ends decide.
            b_act = coef[CENTRE, BETA_ACT]
            act_a, act_b, pass_a, pass_b = b_act[A], b_act[B], b_pass[A], b_pass[B]
            hs_a, hs_b = hs[A], hs[B]
            for k in range(count):
                if m_new[k] != 0.0:
                    pa, pb = 0.5 * hs_a[k] * hs_a[k], 0.5 * hs_b[k] * hs_b[k]
                    ka = act_a[k] if chosen_active[k] else pass_a[k]
                    kb = act_b[k] if chosen_active[k] else pass_b[k]
                    t_act = m_trial[k] - lam * ((act_b[k] - kb) * pb - (act_a[k] - ka) * pa)
                    t_pass = m_trial[k] - lam * ((pass_b[k] - kb) * pb - (pass_a[k] - ka) * pa)
                    if _held(t_act, t_pass, limit[k]):
                        m_new[k] = 0.0
    # Near a dry front the momentum average is not tied to the tiny mass left:
    # bound the new velocity by the parents' largest wave speed (with the
    # velocity-consistent reconstruction: by their dry-bed front speed |u| + 2c).
    c_factor = 2.0 if iopt[IOPT_WET_DRY] != 0 else 1.0
    speed = np.empty(L)
    for i in range(L):
        speed[i] = abs(us[i]) + c_factor * np.sqrt(max(beta[i], b_pass[i]) * hs[i])
    sp_a, sp_b = speed[A], speed[B]
    for k in range(count):
        ub = max(sp_a[k], sp_b[k])
        m_new[k] = min(max(m_new[k], -ub * h_new[k]), ub * h_new[k])
    if parity == 0:   # the new cells are staggered: walls sit on their centres
        if iopt[IOPT_LEFT] == _WALL:
            m_new[0] = 0.0
        if iopt[IOPT_RIGHT] == _WALL:
            m_new[count - 1] = 0.0
    else:
        # The cells next to a wall: the wall takes any momentum into it (a
        # one-sided constraint, docs/numerics.md), so a pile against it can stop.
        if iopt[IOPT_LEFT] == _WALL:
            m_new[0] = max(m_new[0], 0.0)
        if iopt[IOPT_RIGHT] == _WALL:
            m_new[count - 1] = min(m_new[count - 1], 0.0)
    # Resting split (docs/rest.md §2): a cell formed without any flux remembers the
    # slope that splits it back into the halves it was made of.
    h_a, h_b = h[A], h[B]
    rest = np.empty(count)
    any_rest = False
    for k in range(count):
        if fh_a[k] == 0.0 and fh_b[k] == 0.0 and m_new[k] == 0.0:
            rest[k] = 4.0 * ((0.5 * h_b[k] - 0.125 * dh_b[k]) - (0.5 * h_a[k] + 0.125 * dh_a[k]))
            any_rest = True
        else:
            rest[k] = np.nan
    # Mass through the boundaries (docs/numerics.md): exact over a pair of steps.
    if parity == 0:
        left = dx * (-(0.5 * h[1] - 0.125 * dh[1]) + lam * fh[1])
        right = dx * (-(0.5 * h[n] + 0.125 * dh[n]) - lam * fh[n])
    else:
        left = dx * (0.5 * h[1] + 0.125 * dh[1] + lam * fh[1])
        right = dx * (0.5 * h[n] - 0.125 * dh[n] - lam * fh[n])
    if iopt[IOPT_CUTOFF] != 0:
        changed, resting = cutoff_new_cells(h_new, m_new, rest, parity, fopt[FOPT_H_MIN])
        if changed:
            any_rest = resting
    return h_new, m_new, fh, rest, any_rest, left, right
