"""The tracking update (72)-(74) of the two new cells around one margin, and the test
whether friction holds a margin whose material is at rest (docs/rest.md, section 3)."""

from __future__ import annotations

import math

from numba import njit

from .. import kernels as K
from ..margins import centroid, classify, crossing, margin_source_weights
from .fits import _fraction, _resist
from .table import _KMODE, FTF_EMPTY, FTI_FACE, FTI_SOURCE, FTI_THIRD, KIND_FAN, Update


@njit(cache=True)
def _tip(mg, tau, u0, acc, u1, du1):
    """An edge margin's tip at time tau into the step, at the crossed face xi_c: h, the
    outward u, and the content beyond the face (an integral of h over [xi_c, margin]).

    The margin follows xi + u0 tau + acc tau^2 / 2. Near it h = a s + b s^2 (s the
    distance from the margin) and u = u_M - u1 s, u1 the outward stretching rate; the
    mass and momentum equations (1) in the margin's frame give, to first order in s,
    da/dt = -2 a u1, db/dt = -3 b u1 and du1/dt = -u1^2 - 2 beta b (the pressure
    gradient beta (a + 2 b s)), so a and b decay as exp(-2, -3 int u1).
    """
    sf = mg.xi + u0 * tau + 0.5 * acc * tau * tau - mg.xi_c
    u = mg.u + tau * acc
    if not sf > 0.0:
        return 0.0, u, 0.0
    e = u1 * tau + 0.5 * du1 * tau * tau
    a = mg.a * math.exp(-2.0 * e)
    b = mg.b * math.exp(-3.0 * e)
    h = max(a * sf + b * sf * sf, 0.0)
    q = max(sf * sf * (0.5 * a + b * sf / 3.0), 0.0)
    return h, u - (u1 + du1 * tau) * sf, q


@njit(cache=True)
def _crossing_time(mg, u0, acc, dt):
    """The time in [0, dt] at which the path xi + u0 t + acc t^2 / 2 meets xi_c (the
    path's two ends are on either side of it: bisection)."""
    lo, hi = 0.0, dt
    below = mg.xi <= mg.xi_c
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (mg.xi + u0 * mid + 0.5 * acc * mid * mid <= mg.xi_c) == below:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def _face_integrals(mg, case, dt, v, acc, beta_face):
    """Third-order time integrals over the step at an edge margin's crossed face xi_c:
    of the mass flux h u, of m u, of h^2 / 2 and of the content beyond the face, by
    Simpson's rule over the part of the step the face is wet (the tip of `_tip` on the
    margin's quadratic path, the crossing time on that path).  Returns the four
    integrals, the wet duration and h, u at its middle."""
    u0 = v - 0.5 * acc * dt
    u1 = -mg.u_s
    # Material at rest stays at rest where friction holds the margin (its acceleration
    # is then 0 too): the pressure's share of du1/dt is held as the margin's is.
    du1 = 0.0 if mg.u == 0.0 and u1 == 0.0 and acc == 0.0 else -u1 * u1 - 2.0 * beta_face * mg.b
    if case == 1:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, mg.u
    ta, tb = 0.0, dt
    if case == 3:
        ta = _crossing_time(mg, u0, acc, dt)
    elif case == 4:
        tb = _crossing_time(mg, u0, acc, dt)
    mass = conv = press = content = 0.0
    h_mid = u_mid = 0.0
    for j in range(3):
        tau = ta + 0.5 * j * (tb - ta)
        w = (tb - ta) * (4.0 / 6.0 if j == 1 else 1.0 / 6.0)
        h, u, q = _tip(mg, tau, u0, acc, u1, du1)
        mass += w * h * u
        conv += w * h * u * u
        press += w * 0.5 * h * h
        content += w * q
        if j == 1:
            h_mid, u_mid = h, u
    return mass, conv, press, content, tb - ta, h_mid, u_mid


@njit(cache=True)
def _region_content(mg, tau, u0, acc, xi_inner):
    """The content (an integral of h) of the tip's profile between the inner node and
    the margin at time tau into the step (`_tip`'s evolution, u1 constant)."""
    S = mg.xi + u0 * tau + 0.5 * acc * tau * tau - xi_inner
    e = -mg.u_s * tau
    a = mg.a * math.exp(-2.0 * e)
    b = mg.b * math.exp(-3.0 * e)
    return S * S * (0.5 * a + b * S / 3.0)


@njit(cache=True)
def _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, v, acc, alpha, coef,
            dx, fto, ftf, has_resist, has_u2, h_dry, kmode):
    """(72)-(74) for a margin moving with outward speed v and acceleration acc.

    hh, mm, dh, dm, beta, hs, ms, fh are the substep's padded arrays (dh, dm the
    slopes that give the half contents h/2 +- dh/8, hs, ms the mid-step predicted
    values, fh the interior mass flux after the draining limiter); conv and press
    hold, at the inner node, the time integrals (per dt) of m u and h^2/2, so that
    the momentum flux there is conv + beta press; alpha is the part (75) of the
    margin cell's content beyond its centre.  kmode 0 takes the predictor's K at
    the inner node and K_act at the face; 1 and 2 take K_act or K_pass at both
    (the two ends of the K range of a cell at rest).  Returns an `Update`.
    """
    lam = dt / dx
    s, P = mg.sigma, mg.P
    i1 = P - s
    xi_new = mg.xi + v * dt
    case = classify(mg.xi, xi_new, mg.xi_c)
    dt_t, tau = crossing(case, dt, mg.xi, v, mg.xi_c)
    xi_inner = mg.xi_c - dx
    w_inner, w_c = margin_source_weights(case, dt, dt_t, mg.xi, xi_new, xi_inner, mg.xi_c)

    # Value at the crossed face (70), (71); the velocity extrapolated in time and space.
    h_P, m_P = hh[P], s * mm[P]
    s_face = max(mg.xi + v * tau - mg.xi_c, 0.0)
    if fto[FTI_FACE] == 0:
        h_t = max(mg.a * s_face + mg.b * s_face * s_face, 0.0) if case != 1 else 0.0
    else:
        h_t = 2.0 * h_P * dx / (mg.d * mg.d) * s_face if case != 1 else 0.0
    beta_face = coef[K.CENTRE, K.BETA_PASS if kmode == 2 else K.BETA_ACT, P]
    beta1 = beta[i1]
    if kmode == 1:
        beta1 = coef[K.CENTRE, K.BETA_ACT, i1]
    elif kmode == 2:
        beta1 = coef[K.CENTRE, K.BETA_PASS, i1]
    if mg.kind == KIND_FAN:
        # Behind a rarefaction tip the invariant u + 2 sqrt(beta h) is the margin's velocity.
        u_t = mg.u + tau * acc - 2.0 * math.sqrt(beta_face * h_t)
        if u_t < 0.0 <= mg.u + tau * acc and has_resist and \
                abs(coef[K.CENTRE, K.DRIVE, P]) <= coef[K.CENTRE, K.RESIST, P]:
            # Friction stops the tip's material where it can hold it; it never turns
            # it back (`tip_momentum`).
            u_t = 0.0
    else:
        u_t = mg.u + tau * acc + s_face * mg.u_s
    # The face's time integrals: dt~ times the value at t~ (second order), or at third
    # order those of `_face_integrals` at an edge margin.
    edge3 = fto[FTI_THIRD] != 0 and mg.kind != KIND_FAN
    third = edge3 and case != 1
    if third:
        M_t, C_t, Pr_t, Q_t, dt_t, h_t, u_t = _face_integrals(mg, case, dt, v, acc, beta_face)
    else:
        m_t = h_t * u_t
        f_t = m_t * u_t + 0.5 * beta_face * h_t * h_t
        Q_t = w_c * h_t
    drive_face = s * coef[K.CENTRE, K.DRIVE, P]
    # The interior predictor at the inner node (the lemma's node).
    hs1, ms1 = hs[i1], ms[i1]
    us1 = K._velocity(hs1, ms1, h_dry)
    fh1 = s * fh[i1]
    fm1 = conv[i1] + beta1 * press[i1]
    drive1 = s * coef[K.CENTRE, K.DRIVE, i1]

    half_h = 0.5 * hh[i1] + s * 0.125 * dh[i1]
    half_m = s * 0.5 * mm[i1] + 0.125 * dm[i1]
    # The face cannot take more than the inner new cell holds (the draining limiter
    # of the interior, applied to the face's mass flux and the momentum it carries).
    avail = half_h + (1.0 - alpha) * h_P + lam * fh1
    if third:
        if M_t > dx * avail:
            scale = max(avail, 0.0) * dx / M_t * (1.0 - 1e-14)
            M_t *= scale
            C_t *= scale
        flux_h, flux_m = M_t / dx, (C_t + beta_face * Pr_t) / dx
    else:
        if dt_t * m_t > dx * avail:
            m_t = max(avail, 0.0) * dx / dt_t * (1.0 - 1e-14)
            f_t = m_t * u_t + 0.5 * beta_face * h_t * h_t
        flux_h, flux_m = dt_t / dx * m_t, dt_t / dx * f_t
    h_in = half_h + (1.0 - alpha) * h_P + lam * fh1 - flux_h
    h_out = alpha * h_P + flux_h
    if edge3 and fto[FTI_SOURCE] == 0:
        # The time integral of the content between the inner node and the margin:
        # Simpson's rule, its ends the contents before and after the step and the
        # curvature in time from the tip's profile (`_region_content`); the lemma's
        # weight (66) takes that profile as linear, an O(dx^3) error per step.
        u0 = v - 0.5 * acc * dt
        c0 = _region_content(mg, 0.0, u0, acc, xi_inner)
        c1 = _region_content(mg, 0.5 * dt, u0, acc, xi_inner)
        c2 = _region_content(mg, dt, u0, acc, xi_inner)
        ends = 0.5 * dx * (half_h + h_P + h_in + h_out)
        total = max(dt * (ends + (2.0 / 3.0) * (c1 - 0.5 * (c0 + c2))), Q_t)
        src_in = (total * drive1 - Q_t * drive_face) / dx
        src_out = Q_t * drive_face / dx
        res_in0, res_in1 = total, Q_t
        res_out = Q_t / dx
    elif fto[FTI_SOURCE] == 0:
        # (64)-(69): exact for a source linear in x that vanishes on the margin.
        src_in = (w_inner * hs1 * drive1 - Q_t * drive_face) / dx
        src_out = Q_t * drive_face / dx
        res_in0, res_in1 = w_inner * hs1, Q_t
        res_out = Q_t / dx
    else:
        # Time integrals of the mass in the two parts of the margin region.
        total = 0.5 * dt * (half_h + h_P + h_in + h_out)
        if case == 1:
            outer = 0.0
        elif case == 2:
            outer = 0.5 * dt * (alpha * h_P + h_out)
        elif case == 3:
            outer = dt_t * h_out / 3.0
        else:
            outer = dt_t * alpha * h_P / 3.0
        src_in = (total - outer) * drive1
        src_out = outer * drive_face
        res_in0, res_in1 = total - outer, 0.0
        res_out = outer
    # The margin cell's momentum beyond its centre: alpha m_P where the velocity is
    # uniform; at third order with the fitted velocity u + u_s s, whose mean over the
    # part beyond the centre (centroid c_out) differs from that over the cell (c_all)
    # by u_s (c_out - c_all): an O(dx^2) share of m_P otherwise.
    m_beyond, m_within = alpha * m_P, (1.0 - alpha) * m_P
    if edge3 and alpha > 0.0 and mg.a > 0.0:
        c_all = centroid(0.0, mg.d, mg.a, mg.b)
        c_out = centroid(0.0, mg.xi - mg.xi_c, mg.a, mg.b)
        m_beyond += alpha * h_P * mg.u_s * (c_out - c_all)
        m_within = m_P - m_beyond
    m_in = half_m + m_within + lam * fm1 - flux_m + src_in
    m_out = m_beyond + flux_m + src_out
    trial_in, trial_out = m_in, m_out
    lim_in = lim_out = 0.0
    if has_resist:
        r1 = _resist(coef, i1, abs(us1), has_resist, has_u2)
        rf = _resist(coef, P, abs(u_t), has_resist, has_u2)
        if fto[FTI_SOURCE] == 0:
            lim_in = max(res_in0 * r1 - res_in1 * rf, 0.0) / dx
        else:
            lim_in = res_in0 * r1
        lim_out = res_out * rf
        m_in = K._friction(m_in, lim_in)
        m_out = K._friction(m_out, lim_out)

    # As in the interior corrector: a thin cell's velocity is bounded by the largest
    # wave speed of what it was made of (here the inner node, the face and the margin).
    ub = max(abs(us1) + math.sqrt(max(beta[i1], 0.0) * hs1), abs(u_t) + math.sqrt(beta_face * h_t),
             abs(v), abs(mg.u))
    m_in = min(max(m_in, -ub * h_in), ub * h_in)
    m_out = min(max(m_out, -ub * h_out), ub * h_out)
    if s < 0:
        inner_new, outer_new = P - parity, P - 1 - parity
    else:
        inner_new, outer_new = P - 1 - parity, P - parity
    part_out = (1.0 - alpha) * h_P
    if case == 1 or case == 4:
        # Case IV leaves a residue in the outer cell (O(dx^3)); it joins the margin cell.
        part_out += h_out
        h_in, m_in, h_out, m_out = h_in + h_out, m_in + m_out, 0.0, 0.0
        margin_new = inner_new
    else:
        margin_new = outer_new
        if xi_new - mg.xi_c < ftf[FTF_EMPTY] * dx or h_out <= 0.0:
            # Nearly empty new margin cell: its content (possibly slightly negative)
            # joins the inner cell; the margin keeps its position.
            part_out += h_out
            h_in, m_in, h_out, m_out = h_in + h_out, m_in + m_out, 0.0, 0.0
    return Update(s * xi_new, s * (mg.u + dt * acc), case, inner_new, outer_new, margin_new,
                  h_in, s * m_in, h_out, s * m_out, half_h, part_out, trial_in, trial_out, lim_in,
                  lim_out)


@njit(cache=True)
def _resting(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, coef, dx, fto, ftf,
             rest_old, has_rest_old, has_resist, has_u2, h_dry, switching):
    """The update of a margin whose material is at rest, if friction holds it.

    Returns (held, update, rest_slope): the margin is tried as staying where it
    is (v = 0, no acceleration); it stands if the Coulomb threshold leaves both
    new cells with m = 0 exactly.  See docs/rest.md, section 3: the inner new
    cell then stores the split 4 (p_out - p_in) (outward sign) of its two parts.
    """
    s, P = mg.sigma, mg.P
    i1 = P - s
    empty = Update(0.0, 0.0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if not (mg.u == 0.0 and mg.u_s == 0.0 and mm[P] == 0.0 and mm[i1] == 0.0 and ms[i1] == 0.0):
        return False, empty, 0.0
    alpha = _fraction(mg, fto[FTI_FACE] == 1)
    h_P = hh[P]
    if mg.xi > mg.xi_c and has_rest_old and 0 <= P - 1 < len(rest_old) \
            and math.isfinite(rest_old[P - 1]) and h_P > 0.0:
        # The margin cell was formed at rest from the inner cell's half and the old
        # margin cell (case I): its outer part is exactly that margin cell.
        outer = min(max(0.5 * h_P + s * 0.125 * rest_old[P - 1], 0.0), h_P)
        alpha = outer / h_P
    r = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, 0.0, 0.0, alpha, coef, dx,
                fto, ftf, has_resist, has_u2, h_dry, _KMODE[0])
    if r.m_in != 0.0 or r.m_out != 0.0:
        if not switching:
            return False, empty, 0.0
        # At rest the earth pressure may be anything between K_act and K_pass: held
        # if some K in that range lets friction hold both cells (as in the interior).
        ra = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, 0.0, 0.0, alpha, coef, dx,
                     fto, ftf, has_resist, has_u2, h_dry, _KMODE[1])
        rp = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, 0.0, 0.0, alpha, coef, dx,
                     fto, ftf, has_resist, has_u2, h_dry, _KMODE[2])
        if not (K._held(ra.trial_in, rp.trial_in, max(ra.limit_in, rp.limit_in))
                and K._held(ra.trial_out, rp.trial_out, max(ra.limit_out, rp.limit_out))):
            return False, empty, 0.0
        r = Update(r.x, r.u, r.case, r.inner_new, r.outer_new, r.margin_new, r.h_in, 0.0, r.h_out,
                   0.0, r.part_in, r.part_out, r.trial_in, r.trial_out, r.limit_in, r.limit_out)
    return True, r, s * 4.0 * (r.part_out - r.part_in)
