"""Third-order corrector: the exact staggered averages of the quadratics and the update with
Simpson's rule in time and space (docs/third_order.md, "The step", 3-5)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import kernels as k
from ..kernels import cutoff_new_cells, _friction, _velocity
from .reconstruction import half_contents, point_value
from .setup import BETA_ACT, BETA_PASS, C, DRIVE, R, RESIST, RESIST_U2, _WALL


@njit(cache=True, error_model="numpy")
def new_contents(rc, first, count):
    """Exact averages of the quadratics over the new cells between padded cells first + k, + k + 1.

    (c0_a + c0_b)/2 + (c1_a - c1_b)/8 + (c2_a + c2_b)/24 for h and m.
    """
    hc = np.empty(count)
    mc = np.empty(count)
    for j in range(count):
        a = first + j
        b = a + 1
        hc[j] = 0.5 * (rc[0, 0, a] + rc[0, 0, b]) + 0.125 * (rc[0, 1, a] - rc[0, 1, b]) + (
            rc[0, 2, a] + rc[0, 2, b]) / 24.0
        mc[j] = 0.5 * (rc[1, 0, a] + rc[1, 0, b]) + 0.125 * (rc[1, 1, a] - rc[1, 1, b]) + (
            rc[1, 2, a] + rc[1, 2, b]) / 24.0
    return hc, mc

@njit(cache=True, error_model="numpy")
def correct(rc, beta, pv, content, m_content, parity, coef, iopt, fopt, dt):
    """Staggered update of one substep from the predicted point values.

    Parameters are as returned by `reconstruct`, `predict` and `new_contents`
    (new cell k lies between padded cells first + k and first + k + 1, first = 0 at
    parity 0 and 1 at parity 1).

    Returns
    -------
    h_new, m_new : ndarray
    fh : ndarray
        Time-averaged mass flux (Simpson) at the padded centres after the draining
        limiter: the new h is content - dt/dx (fh_b - fh_a).
    rest : ndarray
        Resting slopes of the new cells (NaN where not at rest).
    any_rest : bool
    left, right : float
        Mass that entered through x_min and x_max in this substep.
    """
    Lc = rc.shape[2]
    n = Lc - 2
    dx, h_dry = fopt[k.FOPT_DX], fopt[k.FOPT_H_DRY]
    # The fields h, m and the first inner cell as int64 values, not literals (a
    # literal argument compiles a specialisation of its own).
    field_h, field_m, first_cell = np.int64(0), np.int64(1), np.int64(1)
    lam = dt / dx
    first = 0 if parity == 0 else 1
    count = n + 1 if parity == 0 else n - 1
    b_act, b_pass = coef[C, BETA_ACT], coef[C, BETA_PASS]
    wt0, wt1 = 1.0 / 6.0, 4.0 / 6.0
    # Simpson in time of the mass flux at the centres.
    fh = np.empty(Lc)
    for i in range(Lc):
        fh[i] = wt0 * (pv[0, 1, i] + pv[2, 1, i]) + wt1 * pv[1, 1, i]
    # Draining limiter (as in `kernels.correct`): outgoing fluxes of a new cell
    # that would take out more than it holds are scaled by content/outflow.
    factor = np.ones(Lc)
    short = False
    for j in range(count):
        a = first + j
        if lam * (max(fh[a + 1], 0.0) + max(-fh[a], 0.0)) > content[j]:
            short = True
    if short:
        for j in range(count):
            a = first + j
            outflow = lam * (max(fh[a + 1], 0.0) + max(-fh[a], 0.0))
            if outflow > content[j]:
                theta = content[j] / outflow * (1.0 - 1e-14)
                if fh[a + 1] > 0.0:
                    factor[a + 1] = theta
                if fh[a] < 0.0:
                    factor[a] = theta
        for i in range(Lc):
            fh[i] *= factor[i]
    # Convective momentum flux and the pressure integral h^2/2 (Simpson in time).
    conv = np.empty(Lc)
    press = np.empty(Lc)
    for i in range(Lc):
        cv = 0.0
        pr = 0.0
        for j in range(3):
            w = wt1 if j == 1 else wt0
            hh, mm = pv[j, 0, i], pv[j, 1, i]
            cv += w * mm * _velocity(hh, mm, h_dry)
            pr += w * 0.5 * hh * hh
        conv[i] = cv * factor[i]
        press[i] = pr
    # Source and friction densities integrated in time (Simpson) at each centre and
    # at each right face, and the largest wave speed of each cell over the step.
    drive_c = np.zeros(Lc)
    fric_c = np.zeros(Lc)
    drive_f = np.zeros(Lc)
    fric_f = np.zeros(Lc)
    speed = np.zeros(Lc)
    dc, rcf, qc = coef[C, DRIVE], coef[C, RESIST], coef[C, RESIST_U2]
    df, rf, qf = coef[R, DRIVE], coef[R, RESIST], coef[R, RESIST_U2]
    for t in range(3):
        w = wt1 if t == 1 else wt0
        for i in range(Lc):
            hh, mm = pv[t, 0, i], pv[t, 1, i]
            uu = _velocity(hh, mm, h_dry)
            drive_c[i] += w * hh * dc[i]
            fric_c[i] += w * hh * max(rcf[i] + qc[i] * uu * uu, 0.0)
            bmax = max(b_act[i], b_pass[i])
            speed[i] = max(speed[i], abs(uu) + np.sqrt(bmax * max(hh, 0.0)))
        for i in range(Lc - 1):
            # At the face: the mean of the two one-sided values of the quadratics
            # at t, moved on by the mean of the two centres' predicted changes
            # (their difference from the face's own is O(dt dx^2)).
            hh = max(0.5 * (point_value(rc, field_h, i, 0.5) + point_value(rc, field_h, i + 1, -0.5)
                            + (pv[t, 0, i] - pv[0, 0, i]) + (pv[t, 0, i + 1] - pv[0, 0, i + 1])), 0.0)
            mm = 0.5 * (point_value(rc, field_m, i, 0.5) + point_value(rc, field_m, i + 1, -0.5)
                        + (pv[t, 1, i] - pv[0, 1, i]) + (pv[t, 1, i + 1] - pv[0, 1, i + 1]))
            uu = _velocity(hh, mm, h_dry)
            drive_f[i] += w * hh * df[i]
            fric_f[i] += w * hh * max(rf[i] + qf[i] * uu * uu, 0.0)
    switching = iopt[k.IOPT_SWITCHING] != 0
    rest_active = iopt[k.IOPT_REST_ACTIVE] != 0
    rounding = fopt[k.FOPT_ROUNDING]
    h_new = np.empty(count)
    m_new = np.empty(count)
    rest = np.empty(count)
    any_rest = False
    for j in range(count):
        a = first + j
        b = a + 1
        if switching:
            # One K per new cell from sign(u_b - u_a) at mid-step (docs/rest.md).
            ua = _velocity(pv[1, 0, a], pv[1, 1, a], h_dry)
            ub = _velocity(pv[1, 0, b], pv[1, 1, b], h_dry)
            du = ub - ua
            if abs(du) <= rounding * (abs(ua) + abs(ub)):
                du = 0.0
            active = True if du > 0.0 else (False if du < 0.0 else rest_active)
            ka = b_act[a] if active else b_pass[a]
            kb = b_act[b] if active else b_pass[b]
        else:
            ka = beta[a]
            kb = beta[b]
        flux_a = conv[a] + ka * press[a]
        flux_b = conv[b] + kb * press[b]
        # Sources: Simpson in time x Simpson in space over [x_a, x_a + dx/2, x_b].
        drive = wt0 * (drive_c[a] + drive_c[b]) + wt1 * drive_f[a]
        fric = wt0 * (fric_c[a] + fric_c[b]) + wt1 * fric_f[a]
        h_new[j] = content[j] - lam * (fh[b] - fh[a])
        m_trial = m_content[j] - lam * (flux_b - flux_a) + dt * drive
        mnew = _friction(m_trial, dt * fric)
        # Velocity bound at dry fronts: the parents' largest wave speed.
        ubound = max(speed[a], speed[b])
        m_new[j] = min(max(mnew, -ubound * h_new[j]), ubound * h_new[j])
        # Resting split: a cell formed without any flux remembers its halves.
        if fh[a] == 0.0 and fh[b] == 0.0 and m_new[j] == 0.0:
            pl = half_contents(rc, field_h, a)[1]
            pr = half_contents(rc, field_h, b)[0]
            rest[j] = 4.0 * (pr - pl)
            any_rest = True
        else:
            rest[j] = np.nan
    if parity == 0:   # the new cells are staggered: walls sit on their centres
        if iopt[k.IOPT_LEFT] == _WALL:
            m_new[0] = 0.0
        if iopt[k.IOPT_RIGHT] == _WALL:
            m_new[count - 1] = 0.0
    # Mass through the boundaries, exact over a pair of substeps (docs/numerics.md).
    if parity == 0:
        left = dx * (-half_contents(rc, field_h, first_cell)[0] + lam * fh[1])
        right = dx * (-half_contents(rc, field_h, n)[1] - lam * fh[n])
    else:
        left = dx * (half_contents(rc, field_h, first_cell)[1] + lam * fh[1])
        right = dx * (half_contents(rc, field_h, n)[0] - lam * fh[n])
    # A wall is closed: its terms cancel over a pair of substeps up to rounding.
    if iopt[k.IOPT_LEFT] == _WALL:
        left = 0.0
    if iopt[k.IOPT_RIGHT] == _WALL:
        right = 0.0
    if iopt[k.IOPT_CUTOFF] != 0:
        changed, resting = cutoff_new_cells(h_new, m_new, rest, parity, fopt[k.FOPT_H_MIN])
        if changed:
            any_rest = resting
    return h_new, m_new, fh, rest, any_rest, left, right
