"""The reconstruction near the margins: the margin cells and the vacuum beyond them, the
near-margin rule (option ``near_margin``) and the MC band behind a spreading body's
margins (option ``margin_band``)."""

from __future__ import annotations

from numba import njit

from .. import kernels as K
from ..margins import margin_fit
from .fits import _mg
from .table import _BANDED, _WENO3, FTI_BAND, FTI_NEAR, KIND_FAN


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
            mode = fto[FTI_NEAR]
            if mode == 0 and mg.kind == KIND_FAN:
                # Behind a rarefaction tip (h ~ s^2, thin over many cells) the one-sided
                # quadratic slope steepens the tip into a flat shelf with MC slopes;
                # the one-sided difference follows it (docs/front_tracking.md, "Near
                # a margin").
                mode = 2
            slope, curv = _near(w, i1, s, mg, room, sign, d_[i1], c_int, mode, dx, weno_eps)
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
