"""The compiled noc-ft step with the third-order interior (``solver.order = 3``).

The same tracking update as the order-2 step (`step`) around the third-order
staggered step of `avaflow1d.solvers.kernels3` (docs/third_order.md): the margin
cells' quadratics are put in place before the predictor, the predicted point values
at the margin cells are zeroed, the contents of the two new cells at each margin
come from the margin partition, and after the corrector every margin's two new
cells are updated by `finish` with the Simpson fluxes of the interior at its
inner node (docs/front_tracking.md §9).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import kernels as K
from .. import kernels3 as K3
from .finish import _finish, _held_inner, _held_nodes, _margin_contents
from .fits import _mg
from .step import _frame, _midstep_speed, _scalars
from .table import _FLAGS, KIND_FAN, MF_SIGMA, OK, REJECT

__all__ = ["ft_substep3", "ft_step3", "ft_advance3"]


@njit(cache=True)
def _one_sided(rc, f, i1, s, w1, w2, w3, w4, room, linear, switch):
    """The quadratic of the cell next to a margin cell.

    With three cells behind it: the interior's centred quadratic (linear weights) with,
    beyond the cell, the average that the cubic through the four inner averages w1..w4
    has there, w0 = 4 w1 - 6 w2 + 4 w3 - w4.  Its point value is then exact for a cubic
    profile (the momentum h u at an edge is one where h is quadratic and u linear) and
    its half contents err as the interior's do, so that the errors of two neighbouring
    halves cancel in the staggered average as they do inside; the quadratic through
    w1..w3 alone errs by O(dx^3) in both, which the margin cells did not cancel.  The
    cubic's part, the third difference T = w1 - 3 w2 + 3 w3 - w4, enters with 1 - theta,
    theta = min(1, (|T| / (max first difference) / switch)^4): O(dx^2) where the four
    cells are smooth, 1 at a kink or jump (the back of a deposit), where w0 falls back to
    the quadratic's 3 w1 - 3 w2 + w3; with linear weights (central3) theta = 0.  With
    two cells behind it: that quadratic (exact for a quadratic profile); linear or
    constant with fewer."""
    if room >= 3:
        t3 = w1 - 3.0 * w2 + 3.0 * w3 - w4
        theta = 0.0
        top = max(abs(w1 - w2), max(abs(w2 - w3), abs(w3 - w4)))
        if not linear and top > 0.0:
            theta = min(1.0, (abs(t3) / top / switch) ** 4)
        w0 = 3.0 * w1 - 3.0 * w2 + w3 + (1.0 - theta) * t3
        c2 = 0.5 * (w0 - 2.0 * w1 + w2)
        rc[f, 2, i1] = c2
        rc[f, 1, i1] = s * 0.5 * (w0 - w2)
        rc[f, 0, i1] = w1 - c2 / 12.0
    elif room >= 2:
        c2 = 0.5 * (w1 - 2.0 * w2 + w3)
        rc[f, 2, i1] = c2
        rc[f, 1, i1] = s * 0.5 * (3.0 * w1 - 4.0 * w2 + w3)
        rc[f, 0, i1] = w1 - c2 / 12.0
    elif room == 1:
        rc[f, 0, i1], rc[f, 1, i1], rc[f, 2, i1] = w1, s * (w1 - w2), 0.0
    else:
        rc[f, 0, i1], rc[f, 1, i1], rc[f, 2, i1] = w1, 0.0, 0.0


@njit(cache=True)
def _margin_quadratics(rc, hh, mm, mf, other, nm, h_dry, rest, has_rest, linear, switch):
    """Margin cells (their average, no slope: the tracking update describes them), the
    empty cell beyond, and the one-sided quadratics of the cells next to them, kept
    >= 0 in h (scaled about the average, as the interior's) with u tied to h there."""
    L = rc.shape[2]
    # The fields as int64 values, not literals (each literal would be a compilation).
    h_field, m_field = np.int64(0), np.int64(1)
    for k in range(nm):
        mg = _mg(mf, k)
        s, P = mg.sigma, mg.P
        for f in range(2):
            rc[f, 0, P] = hh[P] if f == 0 else mm[P]
            rc[f, 1, P] = 0.0
            rc[f, 2, P] = 0.0
            if 0 <= P + s < L:
                rc[f, 0, P + s], rc[f, 1, P + s], rc[f, 2, P + s] = 0.0, 0.0, 0.0
        i1 = P - s
        if not (0 < i1 < L - 1) or s * (i1 - other[k]) <= 0:
            continue
        room = min(s * (i1 - other[k]) - 1, 3)
        if mg.kind == KIND_FAN:
            # Behind a rarefaction tip (h ~ s^2, thin over many cells) the one-sided
            # quadratic holds the tip up as a shelf; the one-sided difference follows
            # it (docs/front_tracking.md, "Near a margin").
            room = min(room, 1)
        i2, i3, i4 = i1 - s, i1 - 2 * s, i1 - 3 * s
        w2h = hh[i2] if room >= 1 else 0.0
        w3h = hh[i3] if room >= 2 else 0.0
        w4h = hh[i4] if room >= 3 else 0.0
        w2m = mm[i2] if room >= 1 else 0.0
        w3m = mm[i3] if room >= 2 else 0.0
        w4m = mm[i4] if room >= 3 else 0.0
        # A resting cell keeps the split it was made of (docs/rest.md), already in rc.
        resting1 = has_rest and 0 <= i1 - 1 < len(rest) and not np.isnan(rest[i1 - 1])
        resting2 = has_rest and 0 <= i2 - 1 < len(rest) and not np.isnan(rest[i2 - 1])
        if not resting1:
            _one_sided(rc, h_field, i1, float(s), hh[i1], w2h, w3h, w4h, room, linear, switch)
            _one_sided(rc, m_field, i1, float(s), mm[i1], w2m, w3m, w4m, room, linear, switch)
        if room >= 2 and s * (i2 - other[k]) > 1 and not resting2:
            # The next cell's own stencil (i3, i2, i1) is smooth, but the smoothness
            # switch of the WENO weights also reads the second difference at i1, which
            # holds the margin cell: it would leave the optimal weights there.
            for f in range(2):
                w = hh if f == 0 else mm
                c2 = 0.5 * (w[i2 + 1] - 2.0 * w[i2] + w[i2 - 1])
                rc[f, 2, i2] = c2
                rc[f, 1, i2] = 0.5 * (w[i2 + 1] - w[i2 - 1])
                rc[f, 0, i2] = w[i2] - c2 / 12.0
        if not resting1:
            _keep_positive(rc, i1, hh[i1], mm[i1], h_dry)
        if room >= 2 and s * (i2 - other[k]) > 1 and not resting2:
            _keep_positive(rc, i2, hh[i2], mm[i2], h_dry)


@njit(cache=True)
def _keep_positive(rc, i, hb, mb, h_dry):
    """A thin cell's quadratics: h >= 0 in the cell (Zhang-Shu scaling about the
    average, as the interior's), and m = u h with the cell's mean velocity u, so that
    point velocities stay bounded; a dry cell is constant."""
    if hb <= h_dry:
        for f in range(2):
            rc[f, 0, i] = hb if f == 0 else mb
            rc[f, 1, i] = 0.0
            rc[f, 2, i] = 0.0
        return
    lo = K3.quadratic_minimum(rc[0, 0, i], rc[0, 1, i], rc[0, 2, i])
    if lo < 0.0 or rc[0, 0, i] < 0.5 * hb:
        theta = 1.0 if lo >= 0.0 else hb / (hb - lo) * (1.0 - 1e-12)
        rc[0, 0, i] = hb + theta * (rc[0, 0, i] - hb)
        rc[0, 1, i] *= theta
        rc[0, 2, i] *= theta
        u = mb / hb
        for c in range(3):
            rc[1, c, i] = u * rc[0, c, i]


@njit(cache=True)
def _simpson_node_fluxes(mf, nm, pv, fh, h_dry):
    """conv (m u) and press (h^2/2) at each margin's inner node: Simpson in time over the
    predicted values, the convective part scaled as the draining limiter scaled fh."""
    L = pv.shape[2]
    conv = np.empty(L)
    press = np.empty(L)
    for k in range(nm):
        mg = _mg(mf, k)
        i1 = mg.P - mg.sigma
        if not (0 <= i1 < L):
            continue
        cv = pr = mass = 0.0
        for j in range(3):
            w = 4.0 / 6.0 if j == 1 else 1.0 / 6.0
            hj, mj = pv[j, 0, i1], pv[j, 1, i1]
            cv += w * mj * K._velocity(hj, mj, h_dry)
            pr += w * 0.5 * hj * hj
            mass += w * mj
        conv[i1] = cv * (fh[i1] / mass if mass != 0.0 else 1.0)
        press[i1] = pr
    return conv, press


def ft_substep3(h, m, parity, rest, has_rest, marg, nm, t, coef, coef3, iopt, fopt, fto, ftf, dt):
    """One elementary third-order noc-ft step; arguments and results as
    `ft_kernels.ft_substep`, with ``coef3``, ``iopt``, ``fopt`` those of `kernels3`.
    A Python call of `ft_advance3`."""
    st, h, m, rest, any_rest, left, right, marg, speed, done = ft_advance3(
        h, m, parity, 1, rest, has_rest, marg, nm, t, coef, coef, coef3, coef3, iopt, fopt, fto, ftf,
        dt)
    return st, h, m, rest, any_rest, left, right, marg, speed


def ft_step3(h, m, rest, has_rest, marg, nm, t, coef0, coef1, c30, c31, iopt, fopt, fto, ftf, dt):
    """The pair of third-order substeps of one noc-ft step (as `ft_kernels.ft_step`).
    A Python call of `ft_advance3`."""
    return ft_advance3(h, m, 0, 2, rest, has_rest, marg, nm, t, coef0, coef1, c30, c31, iopt, fopt,
                       fto, ftf, 0.5 * dt)


@njit(cache=True)
def ft_advance3(h, m, parity, count, rest, has_rest, marg, nm, t, coef0, coef1, c30, c31, iopt, fopt,
                fto, ftf, dt):
    """`count` third-order noc-ft substeps of length dt from parity `parity`; arguments
    and results as `ft_kernels.ft_advance`, with c30, c31 the `kernels3` coefficients
    of the parity-0 and parity-1 cells."""
    dx, h_dry, lam_cfl, has_resist, has_u2, switching, W, x_min = _scalars(iopt, fopt, ftf)
    left, right = 0.0, 0.0
    for done in range(count):
        coef = coef0 if parity == 0 else coef1
        coef3 = c30 if parity == 0 else c31
        if done > 0:
            speed = _midstep_speed(h, m, marg, nm, coef, iopt, fopt)
            if dt * speed / dx > lam_cfl:
                return REJECT, h, m, rest, has_rest, left, right, marg, speed, done
        status, L, x0, hp, mp, P, d, other, mf = _frame(h, m, parity, marg, nm, iopt, fopt, fto,
                                                        ftf)
        if status != OK:
            return status, h, m, rest, has_rest, left, right, marg.copy(), 0.0, done
        hh = hp[1:L + 1]
        mm = mp[1:L + 1]
        rc = K3.reconstruct(hp, mp, parity, rest, has_rest, iopt, fopt)
        _margin_quadratics(rc, hh, mm, mf, other, nm, h_dry, rest, has_rest,
                           iopt[K3.IOPT_LINEAR] != 0, fopt[K3.FOPT_SWITCH])
        beta, pv = K3.predict(rc, parity, coef3, iopt, fopt, dt)
        for k in range(nm):        # fluxes at margin cells come from the tracking update only
            for i in (P[k], P[k] + int(marg[k, MF_SIGMA])):
                if 0 <= i < L:
                    for j in range(3):
                        pv[j, 0, i] = 0.0
                        pv[j, 1, i] = 0.0
        first = 0 if parity == 0 else 1
        n_new = L - 1 if parity == 0 else L - 3
        content, m_content = K3.new_contents(rc, first, n_new)
        # The slopes c1 give the half contents h/2 -+ c1/8 that the tracking update uses.
        dh = rc[0, 1].copy()
        dm = rc[1, 1].copy()
        _margin_contents(content, m_content, hh, mm, dh, dm, mf, nm, parity, n_new, fto)
        h_new, m_new, fh, rest_new, any_rest, l, g = K3.correct(
            rc, beta, pv, content, m_content, parity, coef3, iopt, fopt, dt)
        hs = pv[1, 0].copy()
        ms = pv[1, 1].copy()
        held = _held_nodes(mf, nm, mm, ms, m_new, parity)
        taken = False
        if held.any():
            # The corrector again with no momentum at those nodes (docs/rest.md, section 3).
            pv2 = pv.copy()
            for i in _held_inner(mf, held):
                pv2[:, 1, i] = 0.0
            h2, m2, fh2, r2, a2, l2, g2 = K3.correct(
                rc, beta, pv2, content, m_content, parity, coef3, iopt, fopt, dt)
            conv2, press2 = _simpson_node_fluxes(mf, nm, pv2, fh2, h_dry)
            status, h3, m3, r3, a3, marg3, sp3, ok = _finish(
                mf, nm, marg, hh, mm, dh, dm, beta, hs, pv2[1, 1].copy(), fh2, conv2, press2, h2, m2,
                r2, a2, parity, dt, t, coef, x0, dx, fto, ftf, rest, has_rest, has_resist, has_u2,
                h_dry, lam_cfl, x_min, W, held, _FLAGS[1], switching)
            if status == OK and ok:
                h_new, m_new, rest_new, any_rest, marg_new, l, g = h3, m3, r3, a3, marg3, l2, g2
                taken = True
        if not taken:
            conv, press = _simpson_node_fluxes(mf, nm, pv, fh, h_dry)
            status, h_new, m_new, rest_new, any_rest, marg_new, speed, ok = _finish(
                mf, nm, marg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, h_new, m_new, rest_new,
                any_rest, parity, dt, t, coef, x0, dx, fto, ftf, rest, has_rest, has_resist, has_u2,
                h_dry, lam_cfl, x_min, W, held, _FLAGS[0], switching)
            if status != OK:
                return status, h, m, rest, has_rest, left, right, marg.copy(), speed, done
        h, m, rest, has_rest, marg = h_new, m_new, rest_new, any_rest, marg_new
        left += l
        right += g
        t += dt
        parity = 1 - parity
    if count == 2:
        # An open end lets material leave, never enter (docs/numerics.md, "Boundaries").
        left, right = K.no_entry(h, m, rest, left, right, iopt, fopt)
    return OK, h, m, rest, has_rest, left, right, marg, 0.0, count
