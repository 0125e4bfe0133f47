"""After the corrector: the NT contents of the new cells at each margin, the update of
every margin (moving or held at rest), the exact dry-bed Riemann averages under a
narrow rarefaction, and the margin cells' momentum from the fitted margins."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import kernels as K
from ..margins import fan_integrals, fan_width, tip_momentum
from .fits import _fits, _fraction, _holds, _interp, _keeps_course, _mg, _motion
from .table import (_KMODE, _MGF, ESCAPE, FTI_FACE, FTI_MOMENTUM, KIND_EDGE, KIND_FAN, MF_ACC,
                    MF_BETA, MF_HE, MF_KIND, MF_SIGMA, MF_T0, MF_U, MF_VE, MF_X, MF_XI0, OK,
                    REJECT)
from .update import _resting, _update


@njit(cache=True)
def _margin_contents(content, m_content, hh, mm, dh, dm, mf, nm, parity, count, fto):
    """The NT contents of the two new cells at each margin: the inner cell's half next
    to the margin cell (h/2 + sigma dh/8) and the margin cell's content split by the
    partition alpha (75)."""
    for k in range(nm):
        mg = _mg(mf, k)
        s, Pk = mg.sigma, mg.P
        alpha = _fraction(mg, fto[FTI_FACE] == 1)
        i1 = Pk - s
        inner = Pk - parity if s < 0 else Pk - 1 - parity
        outer = Pk - 1 - parity if s < 0 else Pk - parity
        if 0 <= inner < count:
            content[inner] = 0.5 * hh[i1] + s * 0.125 * dh[i1] + (1.0 - alpha) * hh[Pk]
            m_content[inner] = 0.5 * mm[i1] + s * 0.125 * dm[i1] + (1.0 - alpha) * mm[Pk]
        if 0 <= outer < count:
            content[outer] = alpha * hh[Pk]
            m_content[outer] = alpha * mm[Pk]


@njit(cache=True)
def _held_nodes(mf, nm, mm, ms, m_new, parity):
    """Margins whose material is at rest but whose inner node got a predicted momentum
    while the new cell beyond it was held (docs/rest.md, section 3)."""
    held = np.zeros(nm, np.bool_)
    for k in range(nm):
        mg = _mg(mf, k)
        s, Pk = mg.sigma, mg.P
        i1 = Pk - s
        inner_new = Pk - parity if s < 0 else Pk - 1 - parity
        oth = inner_new - s
        if (mg.u == 0.0 and mg.u_s == 0.0 and mm[Pk] == 0.0 and mm[i1] == 0.0 and ms[i1] != 0.0
                and 0 <= oth < len(m_new) and m_new[oth] == 0.0):
            held[k] = True
    return held


@njit(cache=True)
def _held_inner(mf, held):
    """The padded indices of the inner nodes of the margins flagged in `held`."""
    out = np.empty(int(held.sum()), np.int64)
    n = 0
    for k in range(len(held)):
        if held[k]:
            mg = _mg(mf, k)
            out[n] = mg.P - mg.sigma
            n += 1
    return out


@njit(cache=True)
def _node_fluxes(mf, nm, fh, hs, ms, h_dry):
    """conv (m u) and press (h^2/2) at each margin's inner node, by the midpoint rule of
    the second-order predictor (read only there)."""
    L = len(fh)
    conv = np.empty(L)
    press = np.empty(L)
    for k in range(nm):
        mg = _mg(mf, k)
        i1 = mg.P - mg.sigma
        if 0 <= i1 < L:
            conv[i1] = fh[i1] * K._velocity(hs[i1], ms[i1], h_dry)
            press[i1] = 0.5 * hs[i1] * hs[i1]
    return conv, press


@njit(cache=True)
def _overwrite_fan(h_new, m_new, k, marg, t_new, parity, x_min, dx):
    """Cells under a narrow rarefaction of margin k take the exact dry-bed Riemann
    averages, scaled to the mass the update left there (mass exact)."""
    s = int(marg[k, MF_SIGMA])
    tau = t_new - marg[k, MF_T0]
    he, ve, acc, beta, xi0 = marg[k, MF_HE], marg[k, MF_VE], marg[k, MF_ACC], marg[k, MF_BETA], \
        marg[k, MF_XI0]
    c = math.sqrt(beta * he)
    back = xi0 + 0.5 * acc * tau * tau + (ve - c) * tau - 2.0 * dx   # outward, behind the fan
    front = xi0 + 0.5 * acc * tau * tau + (ve + 2.0 * c) * tau
    n = len(h_new)
    total = 0.0
    exact = 0.0
    lo, hi = n, -1
    for j in range(n):
        left = x_min + (j - 0.5 * parity) * dx
        a_, b_ = (left, left + dx) if s > 0 else (-(left + dx), -left)
        if a_ >= back and a_ < front + dx:
            lo, hi = min(lo, j), max(hi, j)
    if hi < lo:
        return
    for j in range(lo, hi + 1):
        total += h_new[j]
    ints_h = np.empty(hi - lo + 1)
    ints_m = np.empty(hi - lo + 1)
    for j in range(lo, hi + 1):
        left = x_min + (j - 0.5 * parity) * dx
        a_, b_ = (left, left + dx) if s > 0 else (-(left + dx), -left)
        ih, im = fan_integrals(a_, b_, xi0, tau, he, ve, beta, acc)
        ints_h[j - lo], ints_m[j - lo] = ih, im
        exact += ih
    if not (exact > 0.0 and total > 0.0):
        return
    scale = total * dx / exact
    for j in range(lo, hi + 1):
        h_new[j] = ints_h[j - lo] * scale / dx
        m_new[j] = s * ints_m[j - lo] * scale / dx


@njit(cache=True)
def _finish(mf, nm, marg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, h_new, m_new, rest_new,
            any_rest,
            parity, dt, t, coef, x0, dx, fto, ftf, rest, has_rest, has_resist, has_u2, h_dry,
            lam_cfl, x_min, W, held, retry, switching):
    """The tracking update of every margin after the corrector, the vacuum, the
    rest splits, the narrow-fan overwrite and the margin cells' momentum."""
    # h_new, m_new and rest_new are the corrector's own arrays: changed in place.
    marg_new = marg.copy()
    nn = len(h_new)
    if any_rest:
        rest_out = rest_new
    else:
        rest_out = np.empty(nn)
        for j in range(nn):
            rest_out[j] = np.nan
    margin_new = np.empty(nm, np.int64)
    confirmed = True
    for k in range(nm):
        mg = _mg(mf, k)
        s = mg.sigma
        done, r, rslope = _resting(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt,
                                   coef, dx, fto, ftf, rest, has_rest, has_resist, has_u2,
                                   h_dry, switching)
        if retry and held[k]:
            oth = (mg.P - parity if s < 0 else mg.P - 1 - parity) - s
            if not (done and r.x == s * mg.xi and 0 <= oth < nn and m_new[oth] == 0.0):
                confirmed = False
        stopped = False
        if not done:
            rslope = math.nan
            if marg[k, MF_KIND] == KIND_FAN and math.isfinite(marg[k, MF_T0]) and \
                    fan_width(t + dt - marg[k, MF_T0], marg[k, MF_HE], marg[k, MF_BETA]) < W * dx:
                # While the rarefaction is narrow the margin follows the exact solution.
                tau0, tau1 = t - marg[k, MF_T0], t + dt - marg[k, MF_T0]
                c = math.sqrt(marg[k, MF_BETA] * marg[k, MF_HE])
                R, acc = marg[k, MF_VE] + 2.0 * c, marg[k, MF_ACC]
                v = R + 0.5 * acc * (tau0 + tau1)
            else:
                v, acc, stopped = _motion(mg, coef, x0, dx, has_resist, has_u2, dt)
            if abs(v) * dt > lam_cfl * dx:
                return REJECT, h_new, m_new, rest_out, any_rest, marg_new, abs(v), False
            r = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, v, acc,
                        _fraction(mg, fto[FTI_FACE] == 1), coef, dx, fto, ftf, has_resist,
                        has_u2, h_dry, _KMODE[0])
        for idx, hv, mv in ((r.inner_new, r.h_in, r.m_in), (r.outer_new, r.h_out, r.m_out)):
            if 0 <= idx < nn:
                h_new[idx] = hv
                m_new[idx] = mv
            elif hv != 0.0:
                return ESCAPE, h_new, m_new, rest_out, any_rest, marg_new, 0.0, False
        margin_new[k] = r.margin_new
        marg_new[k, MF_X] = r.x
        marg_new[k, MF_U] = 0.0 if stopped else r.u
        if stopped and marg[k, MF_KIND] == KIND_FAN:
            # Friction stopped a fan's front: its tip is a deposit's edge from now on,
            # which the pressure of the material behind may push on (an edge's
            # acceleration has the pressure term; a rarefaction tip's has none).
            marg_new[k, MF_KIND] = KIND_EDGE
            marg_new[k, MF_T0] = math.nan
        for idx in (r.inner_new, r.outer_new):
            if 0 <= idx < nn:
                rest_out[idx] = np.nan
        if done and 0 <= r.inner_new < nn:
            rest_out[r.inner_new] = rslope
    if retry and not confirmed:
        return OK, h_new, m_new, rest_out, any_rest, marg_new, 0.0, False
    # A narrow rarefaction: the exact dry-bed Riemann averages.
    t_new = t + dt
    parity_new = 1 - parity
    for k in range(nm):
        if marg[k, MF_KIND] == KIND_FAN and math.isfinite(marg[k, MF_T0]) and \
                fan_width(t - marg[k, MF_T0], marg[k, MF_HE], marg[k, MF_BETA]) < W * dx:
            _overwrite_fan(h_new, m_new, k, marg_new, t_new, parity_new, x_min, dx)
    # The margin cells' momentum, from the fitted velocity (edge) or the invariant (fan),
    # and an edge margin's velocity, fitted anew (a margin of a body narrower than
    # three cells keeps the velocity of its update: there is nothing to fit).
    fits = _fits(h_new, m_new, parity_new, marg_new, nm, fto, dx, h_dry, x_min)
    for k in range(nm):
        if fits[8 * k + 7] != 0.0:
            continue
        s = int(marg_new[k, MF_SIGMA])
        kind = marg_new[k, MF_KIND]
        if kind == KIND_EDGE:
            # An edge at rest after its update (held, or stopped by friction) stays at
            # rest, and one whose fit would turn it back against its own forces stops:
            # its cell keeps the momentum the update gave it (the friction threshold
            # has acted on it).  Otherwise the fitted velocity.
            if marg_new[k, MF_U] == 0.0 or not _keeps_course(
                    s, marg_new[k, MF_X], fits[8 * k + 5], s * marg_new[k, MF_U], fits[8 * k + 3],
                    coef, x0, dx, has_resist, has_u2):
                marg_new[k, MF_U] = 0.0
                continue
            marg_new[k, MF_U] = s * fits[8 * k + 3]
        j = int(fits[8 * k + 0])
        in_fan = kind == KIND_FAN and math.isfinite(marg[k, MF_T0]) and \
            fan_width(t - marg[k, MF_T0], marg[k, MF_HE], marg[k, MF_BETA]) < W * dx
        if fto[FTI_MOMENTUM] != 0 or in_fan or not (0 <= j < nn and h_new[j] > 0.0):
            continue
        if kind == KIND_EDGE and fits[8 * k + 3] == 0.0 and fits[8 * k + 4] == 0.0:
            # Material at rest behind the margin: the margin cell keeps the momentum
            # its update gave it (a fitted velocity of 0 would let an edge that
            # friction does not hold move without momentum, docs/rest.md, 3).
            continue
        if kind == KIND_FAN:
            beta_m = _interp(coef, K.CENTRE, K.BETA_ACT, marg_new[k, MF_X], x0, dx)
            m_new[j] = s * tip_momentum(fits[8 * k + 5], fits[8 * k + 6], fits[8 * k + 2], h_new[j] * dx,
                                        s * marg_new[k, MF_U], beta_m,
                                        _holds(coef, marg_new[k, MF_X], x0, dx, has_resist)) / dx
        else:
            m_new[j] = s * h_new[j] * (fits[8 * k + 3] + fits[8 * k + 4] * (2.0 / 3.0) * fits[8 * k + 2])
    any_out = any_rest
    for k in range(nm):
        if mf[_MGF * k + 5] == 0.0:  # a resting margin (u = 0) may have stored its split
            any_out = True
    return OK, h_new, m_new, rest_out, any_out, marg_new, 0.0, True
