"""Compiled kernels of the staggered NT scheme (SPEC (42)-(47)): the one source.

Every piece of an elementary NT step is one numba function on numpy arrays:
ghost cells (`pad`), reconstruction (`reconstruct`, `reconstruct_pair`, `slopes`),
the half-step predictor with the wet/dry reconstruction (`predict`), the NT
averages of the new cells (`new_contents`) and the corrector with the draining
limiter, the velocity bound, the resting split, the boundary budget and the
cut-off (`correct`).  `substep` chains them, `step` takes the pair of substeps of
one `Noc` step and closes the open ends (`no_entry`); `Noc` calls those (one
dispatch per step), `NocFt` calls the pieces through its hooks, and the
numpy-level functions of `avaflow1d.solvers.reconstruct` call `reconstruct`.
There is no second copy.  `IOPT_WET_DRY` switches on the wet/dry treatment of a
captured front (docs/numerics.md): `noc` sets it, tracked `noc-ft` runs do not.

The module imports numba, so it is imported only when a backend is built.
Compiled code is cached on disk (``cache=True``) next to this file.

Options travel as a small integer array (`IOPT_*` indices) and a float array
(`FOPT_*`), the x-dependent coefficients as one array ``coef[set, field, cell]``
(sets `CENTRE`, `RIGHT`, `LEFT` quarter points; fields `BETA_ACT` ...), so every
call has one type signature and compiles once.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["RECON", "SIDE", "pad", "reconstruct", "reconstruct_pair", "slopes", "predict",
           "new_contents", "correct", "substep", "no_entry", "step", "max_speed", "cutoff"]

#: Reconstruction codes.
RECON = {"central": 0, "minmod": 1, "mc": 2, "vanleer": 3, "superbee": 4, "weno2": 5, "weno3": 6,
         "central3": 7}
#: Boundary kinds.
SIDE = {"free": 0, "outflow": 1, "inflow": 2, "wall": 3}

# Integer options.
IOPT_RECON, IOPT_JACOBIAN_FREE, IOPT_SWITCHING, IOPT_REST_ACTIVE = 0, 1, 2, 3
IOPT_RESIST, IOPT_U2, IOPT_LEFT, IOPT_RIGHT, IOPT_CUTOFF = 4, 5, 6, 7, 8
IOPT_WET_DRY = 9
IOPT_SIZE = 10
# Float options.
FOPT_DX, FOPT_H_DRY, FOPT_H_MIN, FOPT_IN_LH, FOPT_IN_LM, FOPT_IN_RH, FOPT_IN_RM = range(7)
FOPT_WENO_EPS, FOPT_ROUNDING, FOPT_CFL_LIMIT = 7, 8, 9
FOPT_SIZE = 10
# Coefficient sets and fields.
CENTRE, RIGHT, LEFT = 0, 1, 2
BETA_ACT, BETA_PASS, DBETA_ACT, DBETA_PASS, DRIVE, RESIST, RESIST_U2 = range(7)
FIELDS = 7

_FREE, _OUTFLOW, _INFLOW, _WALL = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def _velocity(h, m, h_dry):
    return m / h if h > h_dry else 0.0


@njit(cache=True, error_model="numpy")
def _minmod2(a, b):
    if a * b > 0.0:
        return a if abs(a) < abs(b) else b
    return 0.0


@njit(cache=True, error_model="numpy")
def _friction(m, limit):
    """Coulomb friction as a threshold: never reverses m (SPEC section 1)."""
    r = abs(m) - limit
    if r > 0.0:
        return r if m > 0.0 else (-r if m < 0.0 else 0.0)
    return 0.0


@njit(cache=True, error_model="numpy")
def reconstruct(w, kind, eps, d, c):
    """Slopes d and curvatures c of cells 1 .. L-2 of the averages w (length L).

    c is set to 0 for the piecewise-linear kinds.  Returns True if the kind is
    quadratic (weno3, central3).
    """
    n = len(w) - 2
    for i in range(n):
        a = w[i + 1] - w[i]
        b = w[i + 2] - w[i + 1]
        ci = 0.0
        if kind == 0:
            s = 0.5 * (a + b)
        elif kind == 1:
            s = _minmod2(a, b)
        elif kind == 2:
            s = _minmod2(2.0 * a, _minmod2(0.5 * (a + b), 2.0 * b))
        elif kind == 3:
            ab = a * b
            s = 2.0 * ab / (a + b) if ab > 0.0 else 0.0
        elif kind == 4:
            s1 = _minmod2(2.0 * a, b)
            s2 = _minmod2(a, 2.0 * b)
            s = s1 if abs(s1) > abs(s2) else s2
        elif kind == 5:
            al = 0.5 / (eps + a * a) ** 2
            ar = 0.5 / (eps + b * b) ** 2
            s = (al * a + ar * b) / (al + ar)
        elif kind == 6:
            second = b - a
            ic = (13.0 / 3.0) * second * second + 0.25 * (a + b) ** 2
            al = 0.25 / (eps + a * a) ** 2
            ar = 0.25 / (eps + b * b) ** 2
            ac = 0.5 / (eps + ic) ** 2
            total = al + ar + ac
            s = (al * a + ar * b + ac * 0.5 * (a + b)) / total
            ci = ac / total * second
        else:
            s = 0.5 * (a + b)
            ci = b - a
        d[i] = s
        c[i] = ci
    return kind == 6 or kind == 7


@njit(cache=True, error_model="numpy")
def reconstruct_pair(h, m, kind, eps, dh, ch, dm, cm):
    """`reconstruct` of h and m; the WENO kinds weigh both with the weights of h."""
    if kind != 5 and kind != 6:
        quadratic = reconstruct(h, kind, eps, dh, ch)
        reconstruct(m, kind, eps, dm, cm)
        return quadratic
    n = len(h) - 2
    for i in range(n):
        a = h[i + 1] - h[i]
        b = h[i + 2] - h[i + 1]
        am = m[i + 1] - m[i]
        bm = m[i + 2] - m[i + 1]
        if kind == 5:
            al = 0.5 / (eps + a * a) ** 2
            ar = 0.5 / (eps + b * b) ** 2
            dh[i] = (al * a + ar * b) / (al + ar)
            dm[i] = (al * am + ar * bm) / (al + ar)
            ch[i] = 0.0
            cm[i] = 0.0
        else:
            second = b - a
            ic = (13.0 / 3.0) * second * second + 0.25 * (a + b) ** 2
            al = 0.25 / (eps + a * a) ** 2
            ar = 0.25 / (eps + b * b) ** 2
            ac = 0.5 / (eps + ic) ** 2
            total = al + ar + ac
            dh[i] = (al * a + ar * b + ac * 0.5 * (a + b)) / total
            ch[i] = ac / total * second
            dm[i] = (al * am + ar * bm + ac * 0.5 * (am + bm)) / total
            cm[i] = ac / total * (bm - am)
    return kind == 6


@njit(cache=True, error_model="numpy")
def slopes(w, kind, eps):
    """The slope part of `reconstruct` as a new array (length L-2)."""
    n = len(w) - 2
    d = np.empty(n)
    c = np.empty(n)
    reconstruct(w, kind, eps, d, c)
    return d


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
        _open_ghosts(hp, mp, np.int64(2), np.int64(1), np.int64(0), -1.0, h_dry)
    if kr == _FREE or kr == _OUTFLOW:
        _open_ghosts(hp, mp, n + 1, n + 2, n + 3, 1.0, h_dry)
    return hp, mp


@njit(cache=True, error_model="numpy")
def _open_ghosts(hp, mp, edge, g0, g1, normal, h_dry):
    """Ghosts g0, g1 of an open end next to the boundary cell `edge` (outward normal +-1).

    h extrapolated (82) is never below 0, and the ghosts move with the boundary
    cell's velocity, so a thinning tail cannot leave a ghost with momentum and no
    mass; material moving into the domain has nothing behind it outside.
    """
    u = _velocity(hp[edge], mp[edge], h_dry)
    for g in (g0, g1):
        hp[g] = max(hp[g], 0.0)
        mp[g] = hp[g] * u


# The loops below are kept short, one concern each, with the options tested
# outside them: a loop body with option branches in it compiles to code two to
# five times slower (the compiler stops unswitching and vectorising).

@njit(cache=True, error_model="numpy")
def _choose_beta(dh, dm, u, mc, b_act, b_pass, rest_active, rounding):
    """K from sign(du/dx) in each cell: h u' = m' - u h' (SPEC 6.4).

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
def _held(a, b, limit):
    """True if some trial between a and b lies within [-limit, limit]."""
    return min(a, b) <= limit and max(a, b) >= -limit


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def _positive(h, d, c, quadratic):
    """True if R(y) = h - c/12 + d y + c y^2 is >= 0 on the whole cell |y| <= 1/2."""
    if not quadratic:
        c = 0.0
    lo = h + c / 6.0 - 0.5 * abs(d)          # the lower end value
    if c > 0.0 and abs(d) < c:               # the vertex -d/(2c) lies inside
        lo = min(lo, h - c / 12.0 - 0.25 * d * d / c)
    return lo >= 0.0


@njit(cache=True, error_model="numpy")
def _wet_dry(h, m, dh, dm, ch, cm, quadratic, h_wet, h_dry):
    """Positivity-preserving reconstruction at dry fronts, with the velocity tied to h.

    Where the reconstruction of h would go negative somewhere in the cell, or the
    cell is thinner than h_wet, h is reconstructed linearly with its slope limited
    to |dh| <= 2 h and m as u_j h(x): the velocity is constant in the cell, so the
    halves and every point value carry the cell's own velocity (docs/numerics.md).
    Returns where it did so.
    """
    near = np.zeros(len(h), np.bool_)
    for i in range(len(h)):
        if h[i] < h_wet or not _positive(h[i], dh[i], ch[i], quadratic):
            near[i] = True
            lim = 2.0 * h[i]
            d = min(max(dh[i], -lim), lim)
            u = _velocity(h[i], m[i], h_dry)
            dh[i] = d
            dm[i] = u * d
            ch[i] = 0.0
            cm[i] = 0.0
    return near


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


@njit(cache=True, error_model="numpy")
def _wall_value(a, b):
    """h at a wall from the average a of the cell centred on it and b of its neighbour.

    The mirrored cell holds a kink, so its average is h at a quarter cell from
    the wall, not at the wall: the linear profile through both averages gives
    (4 a - b)/3, kept in [0, 2 a] so the half cell stays >= 0.
    """
    return min(max((4.0 * a - b) / 3.0, 0.0), 2.0 * a)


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
        # One K per new cell from sign(u_b - u_a), used for both its fluxes (SPEC 6.4).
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
    # Resting split (docs/rest.md, SPEC 6.4): a cell formed without any flux remembers the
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
        # Staggered cells straddling a boundary keep their content, so the
        # boundary budget stays exact.
        lo = 0 if parity == 1 else 1
        hi = count if parity == 1 else count - 1
        before = h_new.copy()
        if cutoff(h_new, m_new, lo, hi, fopt[FOPT_H_MIN]):
            any_rest = False
            for k in range(count):
                if h_new[k] != before[k]:
                    rest[k] = np.nan
                elif not np.isnan(rest[k]):
                    any_rest = True
    return h_new, m_new, fh, rest, any_rest, left, right


@njit(cache=True, error_model="numpy")
def substep(h, m, parity, rest, has_rest, coef, iopt, fopt, dt):
    """One elementary NT step of length dt: pad, reconstruct, predict, correct.

    Returns h_new, m_new, rest_new, any_rest, left, right (see `correct`).
    """
    hp, mp = pad(h, m, parity, iopt, fopt)
    L = len(hp) - 2
    eps = fopt[FOPT_WENO_EPS]
    kind = iopt[IOPT_RECON]
    dh = np.empty(L)
    ch = np.empty(L)
    dm = np.empty(L)
    cm = np.empty(L)
    if iopt[IOPT_WET_DRY] != 0:
        quadratic = reconstruct_pair(hp, mp, kind, eps, dh, ch, dm, cm)
    else:
        quadratic = reconstruct(hp, kind, eps, dh, ch)
        reconstruct(mp, kind, eps, dm, cm)
    hh = hp[1:L + 1]
    mm = mp[1:L + 1]
    beta, hs, ms = predict(hp, mp, dh, dm, ch, cm, quadratic, rest, has_rest, parity, coef, iopt,
                           fopt, dt)
    first = 0 if parity == 0 else 1
    count = L - 1 if parity == 0 else L - 3
    content, m_content = new_contents(hh, mm, dh, dm, first, count)
    h_new, m_new, fh, rest_new, any_rest, left, right = correct(
        hh, dh, dm, ch, cm, quadratic, beta, hs, ms, content, m_content, parity, coef, iopt, fopt, dt)
    return h_new, m_new, rest_new, any_rest, left, right


@njit(cache=True, error_model="numpy")
def max_speed(h, m, coef, switching, h_dry):
    """Largest |u| + sqrt(beta h) over the cells (beta the larger of K_act, K_pass)."""
    top = 0.0
    b_act, b_pass = coef[CENTRE, BETA_ACT], coef[CENTRE, BETA_PASS]
    for j in range(len(h)):
        b = b_act[j + 1]
        if switching:
            b = max(b_pass[j + 1], b)
        s = abs(_velocity(h[j], m[j], h_dry)) + np.sqrt(b * max(h[j], 0.0))
        if s > top:
            top = s
    return top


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


@njit(cache=True, error_model="numpy")
def step(h, m, rest, has_rest, coef0, coef1, iopt, fopt, dt):
    """The pair of substeps of one `Noc` step of length dt (from parity 0 to 0).

    Returns (status, h, m, rest, any_rest, left, right, speed): status 0 on
    success, 1 if the second half step would break the hard CFL limit; speed is
    then the largest wave speed after the first half step.
    """
    half = 0.5 * dt
    # The parities are passed as int64 values, not literals: numba compiles a
    # call with a literal argument as its own specialisation, so literal 0 and 1
    # would compile substep and everything it calls twice more.
    even, odd = np.int64(0), np.int64(1)
    h1, m1, r1, any1, l1, g1 = substep(h, m, even, rest, has_rest, coef0, iopt, fopt, half)
    speed = max_speed(h1, m1, coef1, iopt[IOPT_SWITCHING] != 0, fopt[FOPT_H_DRY])
    if half * speed / fopt[FOPT_DX] > fopt[FOPT_CFL_LIMIT]:
        return 1, h1, m1, r1, any1, l1, g1, speed
    h2, m2, r2, any2, l2, g2 = substep(h1, m1, odd, r1, any1, coef1, iopt, fopt, half)
    left, right = no_entry(h2, m2, r2, l1 + l2, g1 + g2, iopt, fopt)
    return 0, h2, m2, r2, any2, left, right, speed
