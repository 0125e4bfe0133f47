"""The third-order substep and the pair of them that is one `Noc` step."""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import kernels as k
from ..kernels import max_speed, pad
from .corrector import correct, new_contents
from .predictor import predict
from .reconstruction import reconstruct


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
    # An open end lets material leave, never enter (docs/numerics.md, "Boundaries").
    left, right = k.no_entry(h2, m2, r2, l1 + l2, g1 + g2, iopt, fopt)
    return 0, h2, m2, r2, any2, left, right, speed
