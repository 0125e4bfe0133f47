"""An elementary NT step (`substep`) and the pair of them that is one `Noc` step (`step`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .boundaries import no_entry, pad
from .corrector import correct, new_contents
from .layout import (
    BETA_ACT, BETA_PASS, CENTRE, FOPT_CFL_LIMIT, FOPT_DX, FOPT_H_DRY, FOPT_WENO_EPS, IOPT_RECON,
    IOPT_SWITCHING, IOPT_WET_DRY,
)
from .pointwise import _velocity
from .predictor import predict
from .reconstruction import reconstruct, reconstruct_pair


def substep(h, m, parity, rest, has_rest, coef, iopt, fopt, dt):
    """One elementary NT step of length dt: pad, reconstruct, predict, correct.

    Returns h_new, m_new, rest_new, any_rest, left, right (see `correct`).  A
    Python call of `advance`, which holds the compiled step.
    """
    status, h, m, rest, any_rest, left, right, speed = advance(
        h, m, parity, 1, rest, has_rest, coef, coef, iopt, fopt, dt)
    return h, m, rest, any_rest, left, right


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

def step(h, m, rest, has_rest, coef0, coef1, iopt, fopt, dt):
    """The pair of substeps of one `Noc` step of length dt (from parity 0 to 0).

    Returns (status, h, m, rest, any_rest, left, right, speed): status 0 on
    success, 1 if the second half step would break the hard CFL limit; speed is
    then the largest wave speed after the first half step.  A Python call of
    `advance`.
    """
    return advance(h, m, 0, 2, rest, has_rest, coef0, coef1, iopt, fopt, 0.5 * dt)


@njit(cache=True, error_model="numpy")
def advance(h, m, parity, count, rest, has_rest, coef0, coef1, iopt, fopt, dt):
    """`count` elementary NT steps of length dt from the state h, m at `parity`.

    Each is pad, reconstruct, predict, correct (paper (42)-(48)); before every
    one but the first the largest wave speed is checked against the hard CFL
    limit, and after a pair the open ends take back what entered (`no_entry`).
    coef0 and coef1 are the coefficients of the parity-0 and parity-1 cells.

    Returns (status, h, m, rest, any_rest, left, right, speed): status 0 on
    success, 1 if a later substep would break the CFL limit (the state is then
    the one before it and speed the wave speed that broke it).

    One compiled function holds the substep and its loop: numba links a copy of
    every callee into each caller and optimises it again, so a substep function
    called by a pair function would cost a second copy of the whole step
    (seconds of the first run) for no speed.
    """
    eps = fopt[FOPT_WENO_EPS]
    kind = iopt[IOPT_RECON]
    left, right, speed = 0.0, 0.0, 0.0
    for s in range(count):
        coef = coef0 if parity == 0 else coef1
        if s > 0:
            speed = max_speed(h, m, coef, iopt[IOPT_SWITCHING] != 0, fopt[FOPT_H_DRY])
            if dt * speed / fopt[FOPT_DX] > fopt[FOPT_CFL_LIMIT]:
                return 1, h, m, rest, has_rest, left, right, speed
        hp, mp = pad(h, m, parity, iopt, fopt)
        L = len(hp) - 2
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
        beta, hs, ms = predict(hp, mp, dh, dm, ch, cm, quadratic, rest, has_rest, parity, coef,
                               iopt, fopt, dt)
        first = 0 if parity == 0 else 1
        n_new = L - 1 if parity == 0 else L - 3
        content, m_content = new_contents(hh, mm, dh, dm, first, n_new)
        h, m, fh, rest, has_rest, l, g = correct(hh, dh, dm, ch, cm, quadratic, beta, hs, ms, content,
                                                 m_content, parity, coef, iopt, fopt, dt)
        left += l
        right += g
        parity = 1 - parity
    if count == 2:
        left, right = no_entry(h, m, rest, left, right, iopt, fopt)
    return 0, h, m, rest, has_rest, left, right, speed
