"""The third-order step: `advance` takes one or two substeps; `substep` and `step` (the
pair of one `Noc` step) are its Python calls."""

from __future__ import annotations

from numba import njit

from .. import kernels as k
from ..kernels import max_speed, pad
from .corrector import correct, new_contents
from .predictor import predict
from .reconstruction import reconstruct


def substep(h, m, parity, rest, has_rest, coef, iopt, fopt, dt):
    """One staggered step of length dt: pad, reconstruct, predict, correct.

    Returns h_new, m_new, rest_new, any_rest, left, right (see `correct`).  A
    Python call of `advance`.
    """
    status, h, m, rest, any_rest, left, right, speed = advance(
        h, m, parity, 1, rest, has_rest, coef, coef, iopt, fopt, dt)
    return h, m, rest, any_rest, left, right


def step(h, m, rest, has_rest, coef0, coef1, iopt, fopt, dt):
    """The pair of substeps of one `Noc` step of length dt (from parity 0 to 0).

    Returns (status, h, m, rest, any_rest, left, right, speed) as `kernels.step`.
    A Python call of `advance`.
    """
    return advance(h, m, 0, 2, rest, has_rest, coef0, coef1, iopt, fopt, 0.5 * dt)


@njit(cache=True, error_model="numpy")
def advance(h, m, parity, count, rest, has_rest, coef0, coef1, iopt, fopt, dt):
    """`count` third-order substeps of length dt from the state h, m at `parity`.

    As `kernels.advance` (coefficients of the parity-0 and parity-1 cells, the
    CFL check before every substep but the first, `no_entry` after a pair), with
    the third-order pieces; one compiled function for the same reason.
    """
    left, right, speed = 0.0, 0.0, 0.0
    for s in range(count):
        coef = coef0 if parity == 0 else coef1
        if s > 0:
            speed = max_speed(h, m, coef, iopt[k.IOPT_SWITCHING] != 0, fopt[k.FOPT_H_DRY])
            if dt * speed / fopt[k.FOPT_DX] > fopt[k.FOPT_CFL_LIMIT]:
                return 1, h, m, rest, has_rest, left, right, speed
        hp, mp = pad(h, m, parity, iopt, fopt)
        rc = reconstruct(hp, mp, parity, rest, has_rest, iopt, fopt)
        beta, pv = predict(rc, parity, coef, iopt, fopt, dt)
        Lc = rc.shape[2]
        first = 0 if parity == 0 else 1
        n_new = Lc - 1 if parity == 0 else Lc - 3
        content, m_content = new_contents(rc, first, n_new)
        h, m, fh, rest, has_rest, l, g = correct(rc, beta, pv, content, m_content, parity, coef, iopt,
                                                 fopt, dt)
        left += l
        right += g
        parity = 1 - parity
    if count == 2:
        # An open end lets material leave, never enter (docs/numerics.md, "Boundaries").
        left, right = k.no_entry(h, m, rest, left, right, iopt, fopt)
    return 0, h, m, rest, has_rest, left, right, speed
