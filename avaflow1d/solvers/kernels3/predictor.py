"""Third-order predictor: point values at t, t + dt/2 and t + dt by a Cauchy-Kovalevskaya
expansion, with friction as a threshold (docs/third_order.md, "The step", 2)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import kernels as k
from ..kernels import _choose_beta, _friction, _velocity
from .setup import BETA_ACT, BETA_PASS, C, C_X, C_XX, DRIVE, RESIST, RESIST_U2, _WALL


@njit(cache=True, error_model="numpy")
def _taylor(h, m, hx, mx, hxx, mxx, beta, bx, bxx, drive, drive_x, resist, resist_x, u2, u2_x,
            h_dry):
    """First and second time derivatives of (h, m) at a point (Cauchy-Kovalevskaya).

    With s = (0, h G - sgn(u) u2 m^2/h), G = drive - sgn(u) resist, and
    f = (m, m^2/h + beta h^2/2):  w_t = -f_x + s,
    w_tt = -(A_x w_t + A w_tx) + (ds/dw) w_t, all x-derivatives total.

    Returns ht, mt_free (m_t without friction), friction (>= 0: the friction
    rate h (resist + u2 u^2) that the threshold applies), htt, mtt.
    """
    if h <= h_dry:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    u = m / h
    ux = (mx - u * hx) / h
    sg = 1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0)
    G = drive - sg * resist
    Gx = drive_x - sg * resist_x
    # First derivatives.
    ht = -mx
    f2x = 2.0 * u * mx - u * u * hx + 0.5 * bx * h * h + beta * h * hx
    fr = max(resist + u2 * u * u, 0.0) * h
    mt_free = -f2x + h * drive
    mt = mt_free - sg * fr
    # Second derivatives.
    htx = -mxx
    f2xx = (2.0 * ux * mx + 2.0 * u * mxx - 2.0 * u * ux * hx - u * u * hxx
            + 0.5 * bxx * h * h + 2.0 * bx * h * hx + beta * (hx * hx + h * hxx))
    s2x = hx * G + h * Gx - sg * (u2_x * u * u * h + u2 * (2.0 * u * mx - u * u * hx))
    mtx = -f2xx + s2x
    a21 = beta * h - u * u
    a22 = 2.0 * u
    ax21 = bx * h + beta * hx - 2.0 * u * ux
    ax22 = 2.0 * ux
    htt = -mtx
    mtt = (-(ax21 * ht + ax22 * mt) - (a21 * htx + a22 * mtx)
           + (G + sg * u2 * u * u) * ht - 2.0 * sg * u2 * u * mt)
    return ht, mt_free, fr, htt, mtt

@njit(cache=True, error_model="numpy")
def predict(rc, parity, coef, iopt, fopt, dt):
    """Point values at the centres of the padded cells at t, t + dt/2 and t + dt.

    Returns
    -------
    beta : ndarray
        The predictor's beta at the centres (K per cell from sign(du/dx), as in
        `kernels.predict`).
    pv : ndarray, shape (3, 2, ncell)
        ``pv[time, field, cell]``: time 0, 1, 2 (t, t + dt/2, t + dt), field 0 (h)
        or 1 (m).

    Each value is the Taylor polynomial of degree 2 in time about t, with the
    friction as a threshold on the momentum (it never reverses it); material whose
    momentum is 0 in the whole cell and stays 0 keeps its h.  At walls the ghost
    values mirror the inner ones.
    """
    Lc = rc.shape[2]
    n = Lc - 2
    dx, h_dry = fopt[k.FOPT_DX], fopt[k.FOPT_H_DRY]
    b_act, b_pass = coef[C, BETA_ACT], coef[C, BETA_PASS]
    h2, h1, h0 = rc[0, 2], rc[0, 1], rc[0, 0]
    m2, m1, m0 = rc[1, 2], rc[1, 1], rc[1, 0]
    hc = np.empty(Lc)
    uc = np.empty(Lc)
    for i in range(Lc):
        hc[i] = max(h0[i], 0.0)
        uc[i] = _velocity(hc[i], m0[i], h_dry)
    beta = b_act
    if iopt[k.IOPT_SWITCHING] != 0:
        beta = _choose_beta(h1, m1, uc, m0, b_act, b_pass, iopt[k.IOPT_REST_ACTIVE] != 0,
                            fopt[k.FOPT_ROUNDING])
    # The x-derivatives of beta for each cell's K.
    bx = np.empty(Lc)
    bxx = np.empty(Lc)
    for i in range(Lc):
        field = BETA_ACT if beta[i] == b_act[i] else BETA_PASS
        bx[i] = coef[C_X, field, i]
        bxx[i] = coef[C_XX, field, i]
    d0, dxd = coef[C, DRIVE], coef[C_X, DRIVE]
    r0, rx = coef[C, RESIST], coef[C_X, RESIST]
    q0, qx = coef[C, RESIST_U2], coef[C_X, RESIST_U2]
    pv = np.empty((3, 2, Lc))
    idx2 = 1.0 / (dx * dx)
    tau1, tau2 = 0.5 * dt, dt
    for i in range(Lc):
        h = hc[i]
        m = m0[i] if h > h_dry else 0.0
        ht, mt_free, fr, htt, mtt = _taylor(h, m, h1[i] / dx, m1[i] / dx, 2.0 * h2[i] * idx2,
                                            2.0 * m2[i] * idx2, beta[i], bx[i], bxx[i], d0[i],
                                            dxd[i], r0[i], rx[i], q0[i], qx[i], h_dry)
        # Material whose momentum is 0 in the whole cell and stays 0 (held by
        # friction) keeps its h: nothing moves.
        still = m0[i] == 0.0 and m1[i] == 0.0 and m2[i] == 0.0
        mn1 = _friction(m + tau1 * mt_free + 0.5 * tau1 * tau1 * mtt, tau1 * fr)
        mn2 = _friction(m + tau2 * mt_free + 0.5 * tau2 * tau2 * mtt, tau2 * fr)
        pv[0, 0, i] = h
        pv[0, 1, i] = m
        pv[1, 0, i] = h if still and mn1 == 0.0 else max(h + tau1 * ht + 0.5 * tau1 * tau1 * htt, 0.0)
        pv[1, 1, i] = mn1
        pv[2, 0, i] = h if still and mn2 == 0.0 else max(h + tau2 * ht + 0.5 * tau2 * tau2 * htt, 0.0)
        pv[2, 1, i] = mn2
    # Walls: the ghost's predicted values mirror the inner cell's (gravity does
    # not mirror by itself); a staggered cell centred on a wall has no mass flux
    # at its centre.
    for side in range(2):
        kind = iopt[k.IOPT_LEFT] if side == 0 else iopt[k.IOPT_RIGHT]
        if kind != _WALL:
            continue
        ghost = 0 if side == 0 else Lc - 1
        inner = 1 + parity if side == 0 else n - parity
        for j in range(3):
            pv[j, 0, ghost] = pv[j, 0, inner]
            pv[j, 1, ghost] = -pv[j, 1, inner]
            if parity == 1:
                pv[j, 1, 1 if side == 0 else n] = 0.0
    return beta, pv
