"""The noc-ft step: `ft_advance` takes one or two elementary substeps; `ft_substep` and
`ft_step` (the pair of one driver step) are its Python-level calls."""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import kernels as K
from .finish import _finish, _held_inner, _held_nodes, _margin_contents, _node_fluxes
from .fits import _fit_all, _layout, _mg, _room
from .slopes import _margin_slopes
from .table import _FLAGS, FTF_RIEMANN, FTF_XMIN, FTI_VCELLS, MF_SIGMA, MF_U, OK, REJECT

__all__ = ["ft_substep", "ft_step", "ft_advance"]


@njit(cache=True)
def _scalars(iopt, fopt, ftf):
    """(dx, h_dry, Courant limit, has_resist, has_u2, switching, riemann_cells, x_min)."""
    return (fopt[K.FOPT_DX], fopt[K.FOPT_H_DRY], fopt[K.FOPT_CFL_LIMIT], iopt[K.IOPT_RESIST] != 0,
            iopt[K.IOPT_U2] != 0, iopt[K.IOPT_SWITCHING] != 0, ftf[FTF_RIEMANN], ftf[FTF_XMIN])


@njit(cache=True)
def _frame(h, m, parity, marg, nm, iopt, fopt, fto, ftf):
    """The padded state of a substep and its margins: (status, L, x0, hp, mp, P, d, other,
    mf) with x0 the first padded centre and mf the fitted margins (`_fit_all`); status
    `SHORT` or `ESCAPE` when the margins leave no room (`_room`), and then mf is empty."""
    dx, h_dry, x_min = fopt[K.FOPT_DX], fopt[K.FOPT_H_DRY], ftf[FTF_XMIN]
    L = len(h) + 2
    x0 = x_min - (0.5 + 0.5 * parity) * dx
    hp, mp = K.pad(h, m, parity, iopt, fopt)
    P, d, other = _layout(marg, nm, x0, dx, L)
    status = _room(marg, nm, P, other, L)
    if status != OK:
        return status, L, x0, hp, mp, P, d, other, np.empty(0)
    mf = _fit_all(hp[1:L + 1], mp[1:L + 1], marg, nm, P, d, other, x0, dx, fto[FTI_VCELLS], h_dry)
    return status, L, x0, hp, mp, P, d, other, mf


@njit(cache=True)
def _midstep_speed(h, m, marg, nm, coef, iopt, fopt):
    """The largest wave or margin speed after the first substep (the second must obey it)."""
    speed = K.max_speed(h, m, coef, iopt[K.IOPT_SWITCHING] != 0, fopt[K.FOPT_H_DRY])
    for k in range(nm):
        speed = max(speed, abs(marg[k, MF_U]))
    return speed


def ft_substep(h, m, parity, rest, has_rest, marg, nm, t, coef, iopt, fopt, fto, ftf, dt):
    """One elementary noc-ft step of length dt from the state h, m at parity `parity`.

    Returns (status, h_new, m_new, rest_new, any_rest, left, right, marg_new,
    speed): `marg_new` holds the margins after the step (positions, velocities;
    the fan fields unchanged); `speed` is a margin speed when status is `REJECT`.
    On any status but `OK` the state returned is the one given.  A Python call
    of `ft_advance`.
    """
    st, h, m, rest, any_rest, left, right, marg, speed, done = ft_advance(
        h, m, parity, 1, rest, has_rest, marg, nm, t, coef, coef, iopt, fopt, fto, ftf, dt)
    return st, h, m, rest, any_rest, left, right, marg, speed


def ft_step(h, m, rest, has_rest, marg, nm, t, coef0, coef1, iopt, fopt, fto, ftf, dt):
    """The pair of substeps of one noc-ft step of length dt (parity 0 to 0).

    Returns (status, h, m, rest, any_rest, left, right, marg, speed, substeps_done):
    on `REJECT` speed is the largest speed found; on `SHORT` or `ESCAPE` the state
    returned is the one before the substep that could not be taken
    (substeps_done says how many were).  A Python call of `ft_advance`.
    """
    return ft_advance(h, m, 0, 2, rest, has_rest, marg, nm, t, coef0, coef1, iopt, fopt, fto, ftf,
                      0.5 * dt)


@njit(cache=True)
def ft_advance(h, m, parity, count, rest, has_rest, marg, nm, t, coef0, coef1, iopt, fopt, fto, ftf,
               dt):
    """`count` elementary noc-ft steps of length dt from the state h, m at `parity`.

    coef0 and coef1 are the coefficients of the parity-0 and parity-1 cells.
    Before every substep but the first the largest wave or margin speed is
    checked against the Courant limit; after a pair the open ends take back
    what entered (`no_entry`).

    Returns (status, h, m, rest, any_rest, left, right, marg, speed, done): on a
    status other than `OK` the state is the one before the substep that could
    not be taken, `done` the number of substeps taken, and on `REJECT` speed the
    speed that broke the limit.

    The substep is written out in the loop, not called: numba links a copy of
    every callee into each caller and optimises it again (see
    `avaflow1d.solvers.kernels.advance`).
    """
    dx, h_dry, lam_cfl, has_resist, has_u2, switching, W, x_min = _scalars(iopt, fopt, ftf)
    recon = iopt[K.IOPT_RECON]
    eps = fopt[K.FOPT_WENO_EPS]
    left, right = 0.0, 0.0
    for done in range(count):
        coef = coef0 if parity == 0 else coef1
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
        dh = np.empty(L)
        ch = np.empty(L)
        dm = np.empty(L)
        cm = np.empty(L)
        quadratic = K.reconstruct(hp, recon, eps, dh, ch)
        K.reconstruct(mp, recon, eps, dm, cm)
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
        beta, hs, ms = K.predict(hp, mp, dh, dm, ch, cm, quadratic, rest, has_rest, parity, coef,
                                 iopt, fopt, dt)
        for k in range(nm):        # fluxes at margin cells come from the tracking update only
            for i in (P[k], P[k] + int(marg[k, MF_SIGMA])):
                if 0 <= i < L:
                    hs[i] = 0.0
                    ms[i] = 0.0
        first = 0 if parity == 0 else 1
        n_new = L - 1 if parity == 0 else L - 3
        content, m_content = K.new_contents(hh, mm, dh, dm, first, n_new)
        _margin_contents(content, m_content, hh, mm, dh, dm, mf, nm, parity, n_new, fto)
        h_new, m_new, fh, rest_new, any_rest, l, g = K.correct(
            hh, dh, dm, ch, cm, quadratic, beta, hs, ms, content, m_content, parity, coef, iopt, fopt,
            dt)
        # Resting margins whose inner node alone was given a momentum (docs/rest.md, 3):
        # the corrector again without it, kept if the margins' update accepts it.
        held = _held_nodes(mf, nm, mm, ms, m_new, parity)
        taken = False
        if held.any():
            ms2 = ms.copy()
            for i in _held_inner(mf, held):
                ms2[i] = 0.0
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
                h_new, m_new, rest_new, any_rest, marg_new, l, g = h3, m3, r3, a3, marg3, l2, g2
                taken = True
        if not taken:
            conv, press = _node_fluxes(mf, nm, fh, hs, ms, h_dry)
            status, h_new, m_new, rest_new, any_rest, marg_new, speed, ok = _finish(
                mf, nm, marg, hh, mm, dh, dm, beta, hs, ms, fh, conv, press,
                h_new, m_new, rest_new, any_rest, parity, dt, t, coef, x0, dx, fto, ftf, rest,
                has_rest, has_resist, has_u2, h_dry, lam_cfl, x_min, W, held, _FLAGS[0], switching)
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
