"""The compiled noc-ft step: NT interior plus the tracking update of every margin.

One elementary staggered step of `noc-ft` (docs/front_tracking.md) is one call of
`ft_substep`: the interior pieces of `avaflow1d.solvers.kernels` (ghosts,
reconstruction, predictor, NT contents, corrector) with the margin cells put in
place between them, then the tracking update (72)-(74) of the two new cells
around each margin, the vacuum beyond, the exact dry-bed Riemann solution near a
finite-depth margin while its rarefaction is narrow, and the reset of the margin
cells' momentum.  `ft_step` takes the pair of substeps of one driver step.

The margins travel as a table ``marg[k, field]`` (`MF_*` fields), sorted by
position, with ``nm`` rows in use; the tracking options as small integer and float
arrays (`FTI_*`, `FTF_*`), so every call has one type signature and compiles once.
Status codes: `OK`, `REJECT` (a margin or the second half step would break the
Courant limit; the returned speed gives the stable step), `SHORT` (a body spans
fewer than three cells: the caller advances it as a similarity cap) and `ESCAPE`
(a margin would leave the grid within the step).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from . import kernels as K
from .margins import (centroid, classify, crossing, fan_integrals, fan_width, lemma_weight, locate,
                      margin_fit, margin_source_weights, profile_fraction, tip_momentum,
                      velocity_fit, wedge_fraction)

__all__ = ["MF_SIZE", "FTI_SIZE", "FTF_SIZE", "KIND_EDGE", "KIND_FAN", "OK", "REJECT", "SHORT",
           "ESCAPE", "ft_substep", "ft_step", "margin_fits"]

# Margin table fields.
MF_SIGMA, MF_X, MF_U, MF_KIND, MF_T0, MF_XI0, MF_HE, MF_VE, MF_ACC, MF_BETA = range(10)
MF_SIZE = 10
#: Margin kinds: where h vanishes smoothly (the cap), or born at finite depth (a dam).
KIND_EDGE, KIND_FAN = 0, 1

# Integer tracking options.
FTI_NEAR, FTI_MOMENTUM, FTI_VCELLS, FTI_SOURCE, FTI_FACE, FTI_BAND = range(6)
FTI_SIZE = 6
NEAR = {"quadratic": 0, "anchored": 1, "linear": 2, "weno2": 3, "interior": 4}
# Float tracking options.
FTF_EMPTY, FTF_RIEMANN, FTF_XMIN, FTF_WENO2_EPS = range(4)
FTF_SIZE = 4

OK, REJECT, SHORT, ESCAPE = 0, 1, 2, 3

#: Reconstructions that the MC band near a margin replaces (limited linear slopes).
_BANDED = (K.RECON["minmod"], K.RECON["vanleer"], K.RECON["superbee"], K.RECON["weno2"])
_WENO3 = K.RECON["weno3"]
#: The K modes of `_update` as an array, so that calls pass int64 values, not literals.
_KMODE = np.arange(3, dtype=np.int64)
_FLAGS = np.array([False, True])

Margin = namedtuple("Margin", ("sigma", "P", "xi", "xi_c", "d", "u", "u_s", "a", "b", "inner",
                               "kind"))
"""One margin at the start of a substep, in its outward frame: padded index P of
the margin cell, margin xi and cell centre xi_c, distance d from the cell's inner
face, outward velocity u and du/ds (s the distance into the material), the profile
q(s) = a s + b s^2 fitted to the inner cells, the number of inner cells (0-2) that
fit had, and the kind (`KIND_EDGE`, `KIND_FAN`)."""

Update = namedtuple("Update", ("x", "u", "case", "inner_new", "outer_new", "margin_new",
                               "h_in", "m_in", "h_out", "m_out", "part_in", "part_out",
                               "trial_in", "trial_out", "limit_in", "limit_out"))
"""The tracking update of one margin: new position x and (lab) velocity u, the case
(1-4), the new indices of the inner and outer new cells and which of them is the new
margin cell, their contents (lab momentum) and the inner new cell's parts from the
inner cell and from the margin cell; the outward momenta before the friction
threshold and its limits (for the rest test)."""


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
    if kind == KIND_FAN:
        u = s * marg[k, MF_U]
    if not a > 0.0:
        a = 2.0 * h[Pk] * dx / (d[k] * d[k])
    return Margin(s, Pk, s * marg[k, MF_X], s * (x0 + Pk * dx), d[k], u, u_s, a, b, inner, kind)


#: Values per margin in the flat arrays of fitted margins (`_fit_all`, `_mg`).
_MGF = 11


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
def _acceleration(mg, coef, x0, dx, has_resist, has_u2):
    """Outward acceleration of the margin: drive - beta dh/dxi - friction (54).

    A fan margin's tip is a rarefaction tip, h ~ s^2, so its pressure term is 0:
    only gravity and friction change its velocity.
    """
    x = mg.sigma * mg.xi
    drive = mg.sigma * _interp(coef, K.CENTRE, K.DRIVE, x, x0, dx)
    if mg.kind == KIND_EDGE:
        drive += _interp(coef, K.CENTRE, K.BETA_ACT, x, x0, dx) * mg.a
    if not has_resist:
        return drive
    r = _interp(coef, K.CENTRE, K.RESIST, x, x0, dx)
    if has_u2:
        r = max(r + _interp(coef, K.CENTRE, K.RESIST_U2, x, x0, dx) * mg.u * mg.u, 0.0)
    if mg.u == 0.0:
        return math.copysign(max(abs(drive) - r, 0.0), drive)
    return drive - math.copysign(r, mg.u)


# -- the tracking update of one margin ---------------------------------------------------

@njit(cache=True)
def _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, v, acc, alpha, coef, x0,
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
    else:
        u_t = mg.u + tau * acc + s_face * mg.u_s
    m_t = h_t * u_t
    f_t = m_t * u_t + 0.5 * beta_face * h_t * h_t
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
    if dt_t * m_t > dx * avail:
        m_t = max(avail, 0.0) * dx / dt_t * (1.0 - 1e-14)
        f_t = m_t * u_t + 0.5 * beta_face * h_t * h_t
    h_in = half_h + (1.0 - alpha) * h_P + lam * fh1 - dt_t / dx * m_t
    h_out = alpha * h_P + dt_t / dx * m_t
    if fto[FTI_SOURCE] == 0:
        # (64)-(69): exact for a source linear in x that vanishes on the margin.
        src_in = (w_inner * hs1 * drive1 - w_c * h_t * drive_face) / dx
        src_out = w_c * h_t * drive_face / dx
        res_in0, res_in1 = w_inner * hs1, w_c * h_t
        res_out = w_c * h_t / dx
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
    m_in = half_m + (1.0 - alpha) * m_P + lam * fm1 - dt_t / dx * f_t + src_in
    m_out = alpha * m_P + dt_t / dx * f_t + src_out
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
def _resting(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, coef, x0, dx, fto, ftf,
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
    r = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, 0.0, 0.0, alpha, coef, x0, dx,
                fto, ftf, has_resist, has_u2, h_dry, _KMODE[0])
    if r.m_in != 0.0 or r.m_out != 0.0:
        if not switching:
            return False, empty, 0.0
        # At rest the earth pressure may be anything between K_act and K_pass: held
        # if some K in that range lets friction hold both cells (as in the interior).
        ra = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, 0.0, 0.0, alpha, coef, x0, dx,
                     fto, ftf, has_resist, has_u2, h_dry, _KMODE[1])
        rp = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, 0.0, 0.0, alpha, coef, x0, dx,
                     fto, ftf, has_resist, has_u2, h_dry, _KMODE[2])
        if not (K._held(ra.trial_in, rp.trial_in, max(ra.limit_in, rp.limit_in))
                and K._held(ra.trial_out, rp.trial_out, max(ra.limit_out, rp.limit_out))):
            return False, empty, 0.0
        r = Update(r.x, r.u, r.case, r.inner_new, r.outer_new, r.margin_new, r.h_in, 0.0, r.h_out,
                   0.0, r.part_in, r.part_out, r.trial_in, r.trial_out, r.limit_in, r.limit_out)
    return True, r, s * 4.0 * (r.part_out - r.part_in)


# -- reconstruction near the margins ----------------------------------------------------

@njit(cache=True)
def _near(w, i1, s, mg, room, sign, d_int, c_int, mode, dx, weno_eps):
    """Slope and curvature of the cell next to a margin cell (option ``near_margin``).

    The interior stencil of that cell holds the margin cell's average, which is
    not a sample of a smooth profile: the paper's linear WENO and one-sided
    differences are first order there; the one-sided quadratic slope
    (3 w_1 - 4 w_2 + w_3)/2, exact for the quadratic profile at a margin, is
    second order (docs/front_tracking.md, "Near a margin").
    """
    if room <= 0:
        return 0.0, 0.0
    if mode == 4:
        return d_int, c_int
    if mode == 3:
        a = w[i1] - w[i1 - 1]
        b = w[i1 + 1] - w[i1]
        al = 0.5 / (weno_eps + a * a) ** 2
        ar = 0.5 / (weno_eps + b * b) ** 2
        return (al * a + ar * b) / (al + ar), 0.0
    if mode == 1:
        qa, qb = margin_fit(mg.d, dx, sign * w[i1], sign * w[i1 - s], room >= 0)
        return -sign * s * (qa + 2.0 * qb * (mg.d + 0.5 * dx)) * dx, sign * qb * dx * dx
    if mode == 2 or room == 1:
        return s * (w[i1] - w[i1 - s]), 0.0
    return (s * 0.5 * (3.0 * w[i1] - 4.0 * w[i1 - s] + w[i1 - 2 * s]),
            w[i1] - 2.0 * w[i1 - s] + w[i1 - 2 * s])


@njit(cache=True)
def _margin_slopes(hh, mm, dh, dm, ch, cm, quadratic, mf, other, nm, recon, fto, dx, weno_eps,
                   band_ok):
    """Put the margin cells in place in the slopes: zero in the margin cells and the
    vacuum next to them (further out the averages are 0, and so are their slopes),
    the near-margin rule next to each margin cell, MC slopes in a band behind it
    for the limited linear reconstructions."""
    L = len(hh)
    for k in range(nm):
        mg = _mg(mf, k)
        for i in (mg.P, mg.P + mg.sigma):
            if 0 <= i < L:
                dh[i] = 0.0
                dm[i] = 0.0
                if quadratic:
                    ch[i] = 0.0
                    cm[i] = 0.0
    band = fto[FTI_BAND]
    banded = False
    for r in _BANDED:
        if recon == r:
            banded = True
    for k in range(nm):
        mg = _mg(mf, k)
        s, Pk = mg.sigma, mg.P
        i1 = Pk - s
        if not (0 < i1 < L - 1) or s * (i1 - other[k]) <= 0:
            continue
        room = s * (i1 - other[k]) - 1
        for field in range(2):
            w = hh if field == 0 else mm
            d_ = dh if field == 0 else dm
            sign = 1.0 if field == 0 else float(s)
            c_int = 0.0
            if quadratic:
                c_int = ch[i1] if field == 0 else cm[i1]
            slope, curv = _near(w, i1, s, mg, room, sign, d_[i1], c_int, fto[FTI_NEAR], dx,
                                weno_eps)
            d_[i1] = slope
            if quadratic:
                if field == 0:
                    ch[i1] = curv
                else:
                    cm[i1] = curv
            if quadratic and field == 1 and hh[i1] - ch[i1] / 12.0 < 0.5 * hh[i1]:
                # A thin tip cell whose point value h_j - c/12 nearly vanishes would get
                # a meaningless point velocity from m: its average is its point value.
                ch[i1] = 0.0
                cm[i1] = 0.0
            if band_ok[k] and (banded or (recon == _WENO3 and mg.kind == KIND_FAN)):
                # Limited slopes flatten or square the smooth profile behind a margin
                # (docs/front_tracking.md §6): MC there.
                for j in range(2, 2 + band):
                    i = Pk - j * s
                    if not (0 < i < L - 1) or s * (i - other[k]) <= 2:
                        break
                    a = w[i] - w[i - 1]
                    b = w[i + 1] - w[i]
                    if s > 0:    # MC behind a front, van Leer (smoother) behind a tail
                        d_[i] = K._minmod2(2.0 * a, K._minmod2(0.5 * (a + b), 2.0 * b))
                    else:
                        d_[i] = 2.0 * a * b / (a + b) if a * b > 0.0 else 0.0
                    if quadratic:
                        if field == 0:
                            ch[i] = 0.0
                        else:
                            cm[i] = 0.0


# -- one elementary step -----------------------------------------------------------------

@njit(cache=True)
def margin_fits(h, m, parity, marg, nm, fto, fopt, ftf):
    """The fitted margins of a state: (i, xi, d, u, u_s, a, b, short) for each margin in turn
    (a flat array of 8 values per margin; i the array index of its margin cell)."""
    return _fits(h, m, parity, marg, nm, fto, fopt[K.FOPT_DX], fopt[K.FOPT_H_DRY], ftf[FTF_XMIN])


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
def ft_substep(h, m, parity, rest, has_rest, marg, nm, t, coef, iopt, fopt, fto, ftf, dt):
    """One elementary noc-ft step of length dt from the state h, m at parity `parity`.

    Returns (status, h_new, m_new, rest_new, any_rest, left, right, marg_new,
    speed): `marg_new` holds the margins after the step (positions, velocities;
    the fan fields unchanged); `speed` is a margin speed when status is `REJECT`.
    """
    dx, h_dry = fopt[K.FOPT_DX], fopt[K.FOPT_H_DRY]
    lam_cfl = fopt[K.FOPT_CFL_LIMIT]
    recon = iopt[K.IOPT_RECON]
    eps = fopt[K.FOPT_WENO_EPS]
    has_resist = iopt[K.IOPT_RESIST] != 0
    has_u2 = iopt[K.IOPT_U2] != 0
    switching = iopt[K.IOPT_SWITCHING] != 0
    W = ftf[FTF_RIEMANN]
    x_min = ftf[FTF_XMIN]
    n = len(h)
    L = n + 2
    x0 = x_min - (0.5 + 0.5 * parity) * dx
    marg_new = marg.copy()
    hp, mp = K.pad(h, m, parity, iopt, fopt)
    dh = np.empty(L)
    ch = np.empty(L)
    dm = np.empty(L)
    cm = np.empty(L)
    quadratic = K.reconstruct(hp, recon, eps, dh, ch)
    K.reconstruct(mp, recon, eps, dm, cm)
    hh = hp[1:L + 1]
    mm = mp[1:L + 1]
    P, d, other = _layout(marg, nm, x0, dx, L)
    status = _room(marg, nm, P, other, L)
    if status != OK:
        return status, h, m, rest, has_rest, 0.0, 0.0, marg_new, 0.0
    mf = _fit_all(hh, mm, marg, nm, P, d, other, x0, dx, fto[FTI_VCELLS], h_dry)
    # The MC band only behind margins of bodies that spread with both ends moving: a
    # body one of whose margins has stopped is depositing, and its reconstruction
    # stays the interior's (docs/front_tracking.md §6).
    band_ok = np.zeros(nm, np.bool_)
    for k in range(nm):
        mg = _mg(mf, k)
        ok = mg.u != 0.0 and mg.u_s < 0.0
        j = k + 1 if mg.sigma < 0 else k - 1       # the body's other margin, if any
        if 0 <= j < nm:
            other_mg = _mg(mf, j)
            if other_mg.sigma == -mg.sigma:
                ok = ok and other_mg.u != 0.0 and other_mg.u_s < 0.0
        band_ok[k] = ok
    _margin_slopes(hh, mm, dh, dm, ch, cm, quadratic, mf, other, nm, recon, fto, dx, eps, band_ok)
    beta, hs, ms = K.predict(hp, mp, dh, dm, ch, cm, quadratic, rest, has_rest, parity, coef, iopt,
                             fopt, dt)
    for k in range(nm):        # fluxes at margin cells come from the tracking update only
        for i in (P[k], P[k] + int(marg[k, MF_SIGMA])):
            if 0 <= i < L:
                hs[i] = 0.0
                ms[i] = 0.0
    first = 0 if parity == 0 else 1
    count = L - 1 if parity == 0 else L - 3
    content, m_content = K.new_contents(hh, mm, dh, dm, first, count)
    _margin_contents(content, m_content, hh, mm, dh, dm, mf, nm, parity, count, fto)
    h_new, m_new, fh, rest_new, any_rest, left, right = K.correct(
        hh, dh, dm, ch, cm, quadratic, beta, hs, ms, content, m_content, parity, coef, iopt, fopt,
        dt)

    # Resting margins whose inner node alone was given a momentum (docs/rest.md, 3).
    held = _held_nodes(mf, nm, mm, ms, m_new, parity)
    if held.any():
        ms2 = ms.copy()
        for k in range(nm):
            if held[k]:
                mg = _mg(mf, k)
                ms2[mg.P - mg.sigma] = 0.0
        h2, m2, fh2, r2, a2, l2, g2 = K.correct(
            hh, dh, dm, ch, cm, quadratic, beta, hs, ms2, content, m_content, parity, coef, iopt,
            fopt, dt)
        conv2, press2 = _node_fluxes(mf, nm, fh2, hs, ms2, h_dry)
        status, h3, m3, r3, a3, marg3, sp3, ok = _finish(
            mf, nm, marg, hh, mm, dh, dm, beta, hs, ms2, fh2, conv2, press2,
            h2, m2, r2, a2, parity, dt, t,
            coef, x0, dx, fto, ftf, rest, has_rest, has_resist, has_u2, h_dry, lam_cfl, x_min, W,
            held, _FLAGS[1], switching)
        if status == OK and ok:
            return OK, h3, m3, r3, a3, l2, g2, marg3, 0.0
    conv, press = _node_fluxes(mf, nm, fh, hs, ms, h_dry)
    status, h_new, m_new, rest_new, any_rest, marg_new, speed, ok = _finish(
        mf, nm, marg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press,
        h_new, m_new, rest_new, any_rest, parity, dt, t, coef, x0, dx, fto, ftf, rest, has_rest, has_resist, has_u2, h_dry, lam_cfl,
        x_min, W, held, _FLAGS[0], switching)
    return status, h_new, m_new, rest_new, any_rest, left, right, marg_new, speed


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
                                   coef, x0, dx, fto, ftf, rest, has_rest, has_resist, has_u2,
                                   h_dry, switching)
        if retry and held[k]:
            oth = (mg.P - parity if s < 0 else mg.P - 1 - parity) - s
            if not (done and r.x == s * mg.xi and 0 <= oth < nn and m_new[oth] == 0.0):
                confirmed = False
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
                acc = _acceleration(mg, coef, x0, dx, has_resist, has_u2)
                v = mg.u + 0.5 * dt * acc
            if abs(v) * dt > lam_cfl * dx:
                return REJECT, h_new, m_new, rest_out, any_rest, marg_new, abs(v), False
            r = _update(mg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press, parity, dt, v, acc,
                        _fraction(mg, fto[FTI_FACE] == 1), coef, x0, dx, fto, ftf, has_resist,
                        has_u2, h_dry, _KMODE[0])
        for idx, hv, mv in ((r.inner_new, r.h_in, r.m_in), (r.outer_new, r.h_out, r.m_out)):
            if 0 <= idx < nn:
                h_new[idx] = hv
                m_new[idx] = mv
            elif hv != 0.0:
                return ESCAPE, h_new, m_new, rest_out, any_rest, marg_new, 0.0, False
        margin_new[k] = r.margin_new
        marg_new[k, MF_X] = r.x
        marg_new[k, MF_U] = r.u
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
                                        s * marg_new[k, MF_U], beta_m) / dx
        else:
            m_new[j] = s * h_new[j] * (fits[8 * k + 3] + fits[8 * k + 4] * (2.0 / 3.0) * fits[8 * k + 2])
    any_out = any_rest
    for k in range(nm):
        if mf[_MGF * k + 5] == 0.0:  # a resting margin (u = 0) may have stored its split
            any_out = True
    return OK, h_new, m_new, rest_out, any_out, marg_new, 0.0, True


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
def ft_step(h, m, rest, has_rest, marg, nm, t, coef0, coef1, iopt, fopt, fto, ftf, dt):
    """The pair of substeps of one noc-ft step of length dt (parity 0 to 0).

    Returns (status, h, m, rest, any_rest, left, right, marg, speed, substeps_done):
    on `REJECT` speed is the largest speed found; on `SHORT` or `ESCAPE` the state
    returned is the one before the substep that could not be taken
    (substeps_done says how many were).
    """
    half = 0.5 * dt
    # Parities and modes as int64 values, never literals: numba would compile a call
    # with a literal argument (and everything it calls) as a specialisation of its own.
    even, odd = np.int64(0), np.int64(1)
    st, h1, m1, r1, a1, l1, g1, mg1, sp = ft_substep(h, m, even, rest, has_rest, marg, nm, t, coef0,
                                                     iopt, fopt, fto, ftf, half)
    if st != OK:
        return st, h, m, rest, has_rest, 0.0, 0.0, marg, sp, 0
    speed = K.max_speed(h1, m1, coef1, iopt[K.IOPT_SWITCHING] != 0, fopt[K.FOPT_H_DRY])
    for k in range(nm):
        speed = max(speed, abs(mg1[k, MF_U]))
    if half * speed / fopt[K.FOPT_DX] > fopt[K.FOPT_CFL_LIMIT]:
        return REJECT, h1, m1, r1, a1, l1, g1, mg1, speed, 1
    st, h2, m2, r2, a2, l2, g2, mg2, sp = ft_substep(h1, m1, odd, r1, a1, mg1, nm, t + half, coef1,
                                                     iopt, fopt, fto, ftf, half)
    if st != OK:
        return st, h1, m1, r1, a1, l1, g1, mg1, sp, 1
    # An open end lets material leave, never enter (docs/numerics.md, "Boundaries").
    left, right = K.no_entry(h2, m2, r2, l1 + l2, g1 + g2, iopt, fopt)
    return OK, h2, m2, r2, a2, left, right, mg2, 0.0, 2
