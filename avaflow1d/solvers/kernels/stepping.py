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
