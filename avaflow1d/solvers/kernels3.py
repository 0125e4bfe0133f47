"""Compiled kernels of the third-order staggered scheme (``solver.order = 3``).

The step is the staggered central scheme of `avaflow1d.solvers.kernels` with every
second-order ingredient replaced by a third-order one (docs/third_order.md):

- `reconstruct`: central WENO quadratics R_j(y) = c0 + c1 y + c2 y^2
  (y = (x - x_j)/dx) with the smoothness switch on the weights, the positivity
  scaling of h and the resting split;
- `predict`: point values at the cell centres at t, t + dt/2 and t + dt, by a
  Cauchy-Kovalevskaya expansion to second order in time, with Coulomb friction as
  a threshold;
- `new_contents`: the exact averages of the quadratics over the staggered cells;
- `correct`: the staggered update with Simpson's rule in time for the fluxes
  and in time and space for the sources, the draining limiter, the friction
  threshold on the whole momentum update, the velocity bound, the resting split,
  the boundary budget and the cut-off.

`substep` chains them; `step` takes the pair of substeps of one `Noc` step.  Ghost
cells, the choice of K per cell, the cut-off and the largest wave speed are the
functions of `kernels` (`pad`, `cutoff_new_cells`, `max_speed`), called, not copied.

Options are the integer and float arrays of `kernels` extended by the entries
below (`options`); coefficients are one array ``coef[set, field, cell]`` with the
sets `C`, `L`, `R` (values at the centre and the left and right faces of each
padded cell) and `C_X`, `C_XX` (first and second x-derivatives at the centre), and
the fields `BETA_ACT`, `BETA_PASS`, `DRIVE`, `RESIST`, `RESIST_U2` (`coefficients`).
Set 0 and fields 0, 1 are laid out as in `kernels`, so `kernels.max_speed` reads
this array too.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import kernels as k
from .kernels import _choose_beta, _friction, _velocity, cutoff_new_cells, max_speed, pad

__all__ = ["options", "coefficients", "reconstruct", "cweno3", "predict", "new_contents",
           "correct", "substep", "step", "half_contents", "point_value"]

# Integer options beyond those of `kernels`.
IOPT_LINEAR = k.IOPT_SIZE          # 1: linear (optimal) weights (central3); 0: CWENO3 with the switch
IOPT_SIZE = k.IOPT_SIZE + 1
# Float options beyond those of `kernels`.
FOPT_EPS = k.FOPT_SIZE             # regularisation of the nonlinear weights, relative to sum(IS)
FOPT_SWITCH = k.FOPT_SIZE + 1      # sigma_0 of the smoothness switch
FOPT_SIZE = k.FOPT_SIZE + 2

#: Default relative regularisation of the nonlinear weights.
EPS_REL = 1e-6
#: Default threshold sigma_0 of the smoothness switch.
SWITCH = 0.5

# Coefficient sets: values at the centre and the left and right faces; first and
# second x-derivatives at the centre.
C, L, R, C_X, C_XX = range(5)
SETS = 5
# Fields.
BETA_ACT, BETA_PASS, DRIVE, RESIST, RESIST_U2 = range(5)
FIELDS = 5
assert C == k.CENTRE and BETA_ACT == k.BETA_ACT and BETA_PASS == k.BETA_PASS

_WALL = k.SIDE["wall"]


# -- set-up (plain Python: called once per backend) ----------------------------------

def options(iopt, fopt, linear, eps_rel=None, switch=None):
    """The option arrays of `kernels` extended by the entries of this module."""
    eps_rel = EPS_REL if eps_rel is None else eps_rel
    switch = SWITCH if switch is None else switch
    i3 = np.zeros(IOPT_SIZE, np.int64)
    i3[:len(iopt)] = iopt
    i3[IOPT_LINEAR] = bool(linear)
    f3 = np.zeros(FOPT_SIZE)
    f3[:len(fopt)] = fopt
    f3[FOPT_EPS], f3[FOPT_SWITCH] = eps_rel, switch
    return i3, f3


def coefficients(physics, centres, dx):
    """``coef[set, field, cell]`` at the padded `centres` (see the module docstring).

    The x-derivatives are central differences over dx/4, second-order accurate:
    they enter the predictor multiplied by dt, and their smooth O(dt dx^2) error in
    the fluxes adds O(dx^4) to the local error of a step.  On a plane they are 0
    exactly.
    """
    centres = np.asarray(centres, float)
    q = dx / 4.0
    values = {}
    for i in (-2, -1, 0, 1, 2):
        c = physics.coefficients(centres + i * q)
        fields = (c.beta_act, c.beta_pass, c.drive, c.resist, c.resist_u2)
        values[i] = np.array([np.zeros_like(centres) if f is None else np.asarray(f, float)
                              for f in fields])
    coef = np.zeros((SETS, FIELDS, len(centres)))
    coef[C], coef[L], coef[R] = values[0], values[-2], values[2]
    coef[C_X] = (values[1] - values[-1]) / (2.0 * q)
    coef[C_XX] = (values[1] - 2.0 * values[0] + values[-1]) / (q * q)
    return coef


# -- reconstruction --------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def cweno3(w, linear, eps_rel, switch, out):
    """Central WENO quadratics of cells 1 .. len(w)-2 of the averages w, into out[0:3].

    out[0], out[1], out[2] are c0, c1, c2 of R_j(y) = c0 + c1 y + c2 y^2 (each keeps
    the cell average).  The weights are omega = C + theta (omega_nl - C): C the
    optimal weights (1/4, 1/4, 1/2), omega_nl the nonlinear ones with indicators
    scaled by their sum, theta = min(1, (sigma/switch)^2) with the dimensionless

        sigma_j = max(|D_{j+1} - D_j|, |D_j - D_{j-1}|) / max(|D_{j-1}|, |D_j|, |D_{j+1}|)

    of the second differences D: O(dx) where the data are smooth (0 on a
    parabola, also at its crest), O(1) at jumps and kinks (docs/third_order.md).
    """
    n = len(w) - 2
    d2 = np.empty(n)
    for i in range(n):
        d2[i] = w[i + 2] - 2.0 * w[i + 1] + w[i]
    for i in range(n):
        a = w[i + 1] - w[i]
        b = w[i + 2] - w[i + 1]
        d = d2[i]
        wl, wr, wc = 0.25, 0.25, 0.5
        if not linear:
            dl = d2[i - 1] if i > 0 else d
            dr = d2[i + 1] if i < n - 1 else d
            top = max(abs(dl), max(abs(d), abs(dr)))
            theta = 0.0
            if top > 0.0:
                sigma = max(abs(dr - d), abs(d - dl)) / top
                theta = min(1.0, (sigma / switch) ** 4)
            if theta > 0.0:
                isl = a * a
                isr = b * b
                isc = (13.0 / 3.0) * d * d + 0.25 * (a + b) * (a + b)
                total = isl + isr + isc
                if total > 0.0:
                    # Indicators relative to their sum: the weights are then
                    # invariant under scaling of w (no absolute eps).
                    al = 0.25 / (eps_rel + isl / total) ** 2
                    ar = 0.25 / (eps_rel + isr / total) ** 2
                    ac = 0.5 / (eps_rel + isc / total) ** 2
                    s = al + ar + ac
                    wl = 0.25 + theta * (al / s - 0.25)
                    wr = 0.25 + theta * (ar / s - 0.25)
                    wc = 0.5 + theta * (ac / s - 0.5)
        out[0, i] = w[i + 1] - wc * d / 12.0
        out[1, i] = wl * a + wr * b + wc * 0.5 * (a + b)
        out[2, i] = wc * d


@njit(cache=True, error_model="numpy")
def _minimum(c0, c1, c2):
    """Minimum of c0 + c1 y + c2 y^2 over -1/2 <= y <= 1/2."""
    lo = min(c0 - 0.5 * c1 + 0.25 * c2, c0 + 0.5 * c1 + 0.25 * c2)
    if c2 > 0.0:
        y = -c1 / (2.0 * c2)
        if -0.5 < y < 0.5:
            lo = min(lo, c0 - 0.25 * c1 * c1 / c2)
    return lo


@njit(cache=True, error_model="numpy")
def reconstruct(hp, mp, parity, rest, has_rest, iopt, fopt):
    """Quadratics of h and m on the padded cells 1 .. n+2 (ghosts from `kernels.pad`).

    Returns rc with rc[0] the coefficients (c0, c1, c2) of h and rc[1] those of m,
    shape (2, 3, len(hp) - 2).  Beyond `cweno3`:

    - positivity: where R_h dips below 0 in its cell, both quadratics are scaled
      about their averages until min R_h = 0 (Zhang & Shu 2010; keeps the average
      and the order);
    - near a dry cell (scaled, or a neighbour with h <= h_dry), m = u_j R_h with
      the cell's mean velocity u_j = m_j/h_j: the average is kept and the point
      velocities stay bounded where h is tiny;
    - resting cells (``rest[j]`` not NaN, docs/rest.md) take c1 = rest[j],
      c2 = 0 for h and m = 0, which splits them back into the halves they were
      made of.
    """
    Lc = len(hp) - 2
    n = Lc - 2
    h_dry = fopt[k.FOPT_H_DRY]
    linear = iopt[IOPT_LINEAR] != 0
    eps, switch = fopt[FOPT_EPS], fopt[FOPT_SWITCH]
    out = np.empty((2, 3, Lc))
    cweno3(hp, linear, eps, switch, out[0])
    cweno3(mp, linear, eps, switch, out[1])
    for i in range(Lc):
        hb, mb = hp[i + 1], mp[i + 1]
        if hb <= h_dry:
            out[0, 0, i], out[0, 1, i], out[0, 2, i] = hb, 0.0, 0.0
            out[1, 0, i], out[1, 1, i], out[1, 2, i] = mb, 0.0, 0.0
            continue
        lo = _minimum(out[0, 0, i], out[0, 1, i], out[0, 2, i])
        near_dry = hp[i] <= h_dry or hp[i + 2] <= h_dry
        if lo < 0.0:
            near_dry = True
            # (1 - 1e-12): rounding must not take the scaled minimum below 0.
            theta = hb / (hb - lo) * (1.0 - 1e-12)
            for f in range(2):
                mean = hb if f == 0 else mb
                out[f, 0, i] = mean + theta * (out[f, 0, i] - mean)
                out[f, 1, i] *= theta
                out[f, 2, i] *= theta
        if near_dry:
            u = mb / hb
            for c in range(3):
                out[1, c, i] = u * out[0, c, i]
    # Walls: a ghost's quadratics mirror its partner's exactly (the switch of a ghost
    # sees one second difference fewer), so the cell that straddles the wall stays
    # symmetric and no mass crosses it.
    for side in range(2):
        if (iopt[k.IOPT_LEFT] if side == 0 else iopt[k.IOPT_RIGHT]) != _WALL:
            continue
        ghost = 0 if side == 0 else Lc - 1
        inner = 1 + parity if side == 0 else n - parity
        for f in range(2):
            sign = 1.0 if f == 0 else -1.0
            out[f, 0, ghost] = sign * out[f, 0, inner]
            out[f, 1, ghost] = -sign * out[f, 1, inner]
            out[f, 2, ghost] = sign * out[f, 2, inner]
    if has_rest:
        for i in range(1, n + 1):
            if not np.isnan(rest[i - 1]):
                out[0, 0, i], out[0, 1, i], out[0, 2, i] = hp[i + 1], rest[i - 1], 0.0
                out[1, 0, i], out[1, 1, i], out[1, 2, i] = mp[i + 1], 0.0, 0.0
    return out


@njit(cache=True, error_model="numpy")
def point_value(rc, f, i, y):
    """R_i of field f (0: h, 1: m) at y (units of dx from the centre)."""
    return rc[f, 0, i] + y * (rc[f, 1, i] + y * rc[f, 2, i])


@njit(cache=True, error_model="numpy")
def half_contents(rc, f, i):
    """Integrals over the left and right halves of cell i (per dx) of field f."""
    base = 0.5 * rc[f, 0, i] + rc[f, 2, i] / 24.0
    return base - 0.125 * rc[f, 1, i], base + 0.125 * rc[f, 1, i]


# -- predictor ------------------------------------------------------------------------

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


# -- corrector --------------------------------------------------------------------------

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


@njit(cache=True, error_model="numpy")
def substep(h, m, parity, rest, has_rest, coef, iopt, fopt, dt):
    """One staggered step of length dt: pad, reconstruct, predict, correct.

    Returns h_new, m_new, rest_new, any_rest, left, right (see `correct`).
    """
    hp, mp = pad(h, m, parity, iopt, fopt)
    rc = reconstruct(hp, mp, parity, rest, has_rest, iopt, fopt)
    beta, pv = predict(rc, parity, coef, iopt, fopt, dt)
    Lc = rc.shape[2]
    first = 0 if parity == 0 else 1
    count = Lc - 1 if parity == 0 else Lc - 3
    content, m_content = new_contents(rc, first, count)
    h_new, m_new, fh, rest_new, any_rest, left, right = correct(
        rc, beta, pv, content, m_content, parity, coef, iopt, fopt, dt)
    return h_new, m_new, rest_new, any_rest, left, right


@njit(cache=True, error_model="numpy")
def step(h, m, rest, has_rest, coef0, coef1, iopt, fopt, dt):
    """The pair of substeps of one `Noc` step of length dt (from parity 0 to 0).

    Returns (status, h, m, rest, any_rest, left, right, speed) as `kernels.step`.
    """
    half = 0.5 * dt
    # int64 values, not literals (see `kernels.step`).
    even, odd = np.int64(0), np.int64(1)
    h1, m1, r1, any1, l1, g1 = substep(h, m, even, rest, has_rest, coef0, iopt, fopt, half)
    speed = max_speed(h1, m1, coef1, iopt[k.IOPT_SWITCHING] != 0, fopt[k.FOPT_H_DRY])
    if half * speed / fopt[k.FOPT_DX] > fopt[k.FOPT_CFL_LIMIT]:
        return 1, h1, m1, r1, any1, l1, g1, speed
    h2, m2, r2, any2, l2, g2 = substep(h1, m1, odd, r1, any1, coef1, iopt, fopt, half)
    return 0, h2, m2, r2, any2, l1 + l2, g1 + g2, speed
