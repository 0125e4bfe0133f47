"""The chain of material cells of the Lagrangian backend (docs/lagrangian.md).

N material cells between nodes b_0 < ... < b_N; cell j = [b_j, b_{j+1}] keeps its
volume V_j.  Here: the end kinds of the chain, h and its gradient at the nodes
(the paper's (39) and the cubic of the cumulative volume), the right-hand side of
the velocity equation (36) as an affine function of each cell's earth pressure,
and the kicks of the leapfrog with Coulomb friction as a threshold and K switched
by the strain rate the kick produces.  Pure functions of numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .noc import resistance, threshold_friction

__all__ = ["FREE", "WALL", "ZERO_GRADIENT", "EXTRAPOLATED", "OPEN", "Ends", "active_cells",
           "margin_slope", "margin_depth", "node_gradients", "node_thickness", "pressure_terms", "kick",
           "switching_kick", "reactive_kick"]

#: Relative size below which a velocity difference counts as zero (choice of K).
_ROUNDING = 1e-10

#: End kinds of the chain of material cells.  FREE: a margin (h = 0 at the node);
#: WALL: the node is held on a wall; ZERO_GRADIENT / EXTRAPOLATED: the material goes
#: on beyond the node (a ghost cell: copy, or the extrapolation (82)).
FREE, WALL, ZERO_GRADIENT, EXTRAPOLATED = "free", "wall", "zero-gradient", "extrapolated"
#: Kept for code that still names the open end as one kind.
OPEN = ZERO_GRADIENT


@dataclass(frozen=True)
class Ends:
    """End kinds of the chain of material cells (FREE, WALL, ZERO_GRADIENT, EXTRAPOLATED)."""

    left: str = FREE
    right: str = FREE


def active_cells(u):
    """True for the cells that stretch (u_{j+1} >= u_j; rounding counts as equal).

    Parameters
    ----------
    u : ndarray, shape (N + 1,)
        Node velocities.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    du = u[1:] - u[:-1]
    tiny = _ROUNDING * (np.abs(u[1:]) + np.abs(u[:-1]))
    return du >= -tiny


def margin_slope(w1, w2, h1, h2):
    """|dh/ds| at a margin: h(s) = a s + A s^2 (s into the material) fitted to two cells.

    Parameters
    ----------
    w1, h1 : float or ndarray
        Width and thickness of the margin cell, [0, w1] in s.
    w2, h2 : float or ndarray
        The same for its inner neighbour, [w1, w1 + w2].

    Returns
    -------
    a : float or ndarray
        dh/ds at s = 0 (positive for material thickening inwards).

    Notes
    -----
    Matching the two cell averages, a w1/2 + A w1^2/3 = h1 and
    a (w1 + S)/2 + A (S^2 + S w1 + w1^2)/3 = h2 with S = w1 + w2, gives
    a = 2 (h1 (S^2 + S w1 + w1^2) - h2 w1^2) / (w1 S^2).  Exact for a linear tip (the
    parabolic cap) and a quadratic one (Ritter's fan, a = 0).
    """
    s = w1 + w2
    return 2.0 * (h1 * (s * s + s * w1 + w1 * w1) - h2 * w1 * w1) / (w1 * s * s)


def margin_depth(w1, w2, h1, h2):
    """Thickness at the inner node of a margin cell from the fit of `margin_slope`.

    Bounded to [0, max(h1, h2)] (the fit may overshoot at a step).
    """
    a = margin_slope(w1, w2, h1, h2)
    curvature = 3.0 * (h1 - 0.5 * a * w1) / (w1 * w1)
    return float(min(max(a * w1 + curvature * w1 * w1, 0.0), max(h1, h2)))


def _ghost(kind, w, h, h_next):
    """Width and thickness of the ghost cell beyond an end of the chain."""
    if kind == FREE:
        return 0.0, 0.0          # zero width, h = 0: the condition h(margin) = 0
    if kind == EXTRAPOLATED:
        return w, max((4.0 * h - h_next) / 3.0, 0.0)
    return w, h                  # wall (mirror) or zero gradient (copy)


def _extended(b, h, ends):
    """Nodes and cells with one ghost cell at each end."""
    # A chain of one cell (what is left inside the domain of a body leaving through
    # an open end) extrapolates from that cell alone.
    inner_l = h[1] if len(h) > 1 else h[0]
    inner_r = h[-2] if len(h) > 1 else h[-1]
    wl, hl = _ghost(ends.left, b[1] - b[0], h[0], inner_l)
    wr, hr = _ghost(ends.right, b[-1] - b[-2], h[-1], inner_r)
    bb = np.concatenate([[b[0] - wl], b, [b[-1] + wr]])
    hh = np.concatenate([[hl], h, [hr]])
    return bb, hh


def node_gradients(b, h, ends, paper=False):
    """dh/dx at every node.

    Parameters
    ----------
    b : ndarray, shape (N + 1,)
    h : ndarray, shape (N,)
    ends : Ends
    paper : bool
        Use (39): two-point differences between centres, and +-2 h/w at a free margin.

    Returns
    -------
    ndarray, shape (N + 1,)
        At a wall end the value is that of the mirrored ghost (0); it is not used.

    Notes
    -----
    Not `paper`: the cumulative volume F is known exactly at the nodes, and h = F'.
    The cubic through F at four consecutive nodes (three cells) gives h_x = F'' at a
    node; the two stencils that contain a node in their interior are averaged.  On
    uniform cells each equals (h_{j+1} - h_j)/w, i.e. (39); on any cells both are exact
    for quadratic h.  Ghost cells close the stencils at the ends (`_ghost`).
    """
    w = np.diff(b)
    bb, hh = _extended(b, h, ends)
    if paper:
        c = 0.5 * (bb[:-1] + bb[1:])
        g = np.diff(hh) / np.maximum(np.diff(c), 1e-300)
        if ends.left == FREE:
            g[0] = 2.0 * h[0] / w[0]
        if ends.right == FREE:
            g[-1] = -2.0 * h[-1] / w[-1]
        return g
    # Divided differences of F: F[x_k, x_{k+1}] = hh[k].
    d2 = np.diff(hh) / (bb[2:] - bb[:-2])
    d3 = np.diff(d2) / (bb[3:] - bb[:-3])
    n = len(b) - 1
    i = np.arange(n + 1)
    g = np.empty(n + 1)
    # Stencil of extended cells i-1, i, i+1 (node i is its third point) and i, i+1, i+2
    # (node i is its second point); second derivative of the Newton cubic.
    k = i[1:]
    left = 2.0 * d2[k - 1] + 2.0 * d3[k - 1] * ((bb[k + 1] - bb[k - 1]) + (bb[k + 1] - bb[k]))
    k = i[:-1]
    right = 2.0 * d2[k] + 2.0 * d3[k] * ((bb[k + 1] - bb[k]) + (bb[k + 1] - bb[k + 2]))
    g[1:-1] = 0.5 * (left[:-1] + right[1:])
    g[0] = right[0]
    g[-1] = left[-1]
    return g


def node_thickness(b, h, ends):
    """h at every node: F' of the same cubics as `node_gradients` (averaged), >= 0.

    At a free margin it is 0.
    """
    bb, hh = _extended(b, h, ends)
    d2 = np.diff(hh) / (bb[2:] - bb[:-2])
    d3 = np.diff(d2) / (bb[3:] - bb[:-3])
    n = len(b) - 1
    k = np.arange(1, n + 1)
    x2, x1, x0 = bb[k + 1], bb[k], bb[k - 1]
    left = hh[k - 1] + d2[k - 1] * ((x2 - x0) + (x2 - x1)) + d3[k - 1] * (x2 - x0) * (x2 - x1)
    k = np.arange(0, n)
    x0, x1, x2 = bb[k], bb[k + 1], bb[k + 2]
    right = hh[k] + d2[k] * (x1 - x0) + d3[k] * (x1 - x0) * (x1 - x2)
    out = np.empty(n + 1)
    out[1:-1] = 0.5 * (left[:-1] + right[1:])
    out[0] = right[0]
    out[-1] = left[-1]
    if ends.left == FREE:
        out[0] = 0.0
    if ends.right == FREE:
        out[-1] = 0.0
    return np.maximum(out, 0.0)


def pressure_terms(b, u, volume, coef_b, coef_c, ends, k_gradient=True, viscosity=0.0, paper=False,
                   shock_viscosity=0.0):
    """The right-hand side of (36) as an affine function of the cells' earth pressure.

    With theta_j in [0, 1] the share of K_pass in cell j's K (beta_j = beta_act +
    theta_j (beta_pass - beta_act)), the node accelerations without friction are

        a_n = a0_n + left_n theta_{n-1} + right_n theta_n.

    Parameters
    ----------
    b, u : ndarray, shape (N + 1,)
        Node positions and (lagged) velocities.
    volume : ndarray, shape (N,)
    coef_b, coef_c : Coefficients
        Physics coefficients at the nodes and at the cell centres.
    ends : Ends
    k_gradient : bool
        Keep the term -(1/2) h_{j+1/2} d(beta)/dx of (36), (40).
    viscosity : float
        mu of the artificial viscosity mu d^2u/dx^2 (interior nodes only).
    paper : bool
        Gradients by (39) and the paper's margin rule (`node_gradients`).
    shock_viscosity : float
        c of the compression viscosity q_j = h_j (c du_j^2 + (c/4) sqrt(beta h_j) |du_j|)
        of a shrinking cell (du_j = u_{j+1} - u_j < 0), a pressure added to the cell.

    Returns
    -------
    a0, left, right : ndarray, shape (N + 1,)
    limit : ndarray or None
        Friction deceleration bound tan(delta)(g cos zeta + kappa u^2) (None: no friction).
    """
    w = np.diff(b)
    h = volume / w
    c = 0.5 * (b[:-1] + b[1:])
    g = node_gradients(b, h, ends, paper)
    ba, dbn = coef_b.beta_act, coef_b.beta_pass - coef_b.beta_act
    bca, dbc = coef_c.beta_act, coef_c.beta_pass - coef_c.beta_act
    a0 = coef_b.drive.astype(float, copy=True)
    left = np.zeros_like(a0)
    right = np.zeros_like(a0)
    # beta at a node: the mean of its two cells' (39); at an end, its one cell's.
    a0 -= ba * g
    left[1:-1] = -0.5 * dbn[1:-1] * g[1:-1]
    right[1:-1] = -0.5 * dbn[1:-1] * g[1:-1]
    left[-1] = -dbn[-1] * g[-1]
    right[0] = -dbn[0] * g[0]
    if k_gradient:
        # (40) between the centres; no term at an end (h = 0 at a margin, the
        # ghost has the end cell's K otherwise).
        dc = c[1:] - c[:-1]
        half = 0.25 * (h[1:] + h[:-1]) / dc
        a0[1:-1] -= half * (bca[1:] - bca[:-1])
        left[1:-1] += half * dbc[:-1]
        right[1:-1] -= half * dbc[1:]
    if viscosity:
        span = b[2:] - b[:-2]
        du = np.diff(u) / w
        a0[1:-1] += viscosity * 2.0 * (du[1:] - du[:-1]) / span
    if shock_viscosity:
        du = np.minimum(np.diff(u), 0.0)
        sound = np.sqrt(np.maximum(coef_c.beta_act, coef_c.beta_pass) * h)
        q = h * (shock_viscosity * du * du - 0.25 * shock_viscosity * sound * du)
        if np.any(q > 0.0):
            # Node mass: the dual cell [c_j, c_{j+1}]; half the end cell at an end.
            # (A node between two empty cells carries no mass and feels no q.)
            mass = 0.5 * (h[1:] + h[:-1]) * (c[1:] - c[:-1])
            a0[1:-1] -= np.where(mass > 0.0, (q[1:] - q[:-1]) / np.where(mass > 0.0, mass, 1.0), 0.0)
            if ends.left == FREE and volume[0] > 0.0:
                a0[0] -= q[0] / (0.5 * volume[0])
            if ends.right == FREE and volume[-1] > 0.0:
                a0[-1] += q[-1] / (0.5 * volume[-1])
    limit = None
    if coef_b.resist is not None:
        limit = resistance(coef_b, u)
    return a0, left, right, limit


def kick(u, accel, limit, duration):
    """u + duration * accel, with friction as a threshold (never reverses u).

    Parameters
    ----------
    u, accel : ndarray
    limit : ndarray or None
        Friction deceleration bound (>= 0).
    duration : float

    Returns
    -------
    ndarray
    """
    trial = u + duration * accel
    if limit is None:
        return trial
    return threshold_friction(trial, duration * limit)


def _threshold(v, r):
    return np.sign(v) * np.maximum(np.abs(v) - r, 0.0)


def switching_kick(u, a0, left, right, limit, duration, held=None, iterations=20):
    """One kick with each cell's K chosen by the strain rate that the kick produces.

    A cell takes K_pass only if it shrinks over the kick even with K_pass in it, and
    K_act otherwise (so also where it is at rest: K_act is the resting value, as noc's
    default ``k_rest``).  A cell therefore never pushes with K_pass while it
    stretches, which would feed energy into an odd-even mode (docs/lagrangian.md).
    The choice couples neighbouring cells through their shared node; it is iterated
    (Jacobi) until it repeats.

    Parameters
    ----------
    u : ndarray, shape (N + 1,)
    a0, left, right : ndarray, shape (N + 1,)
        `pressure_terms`.
    limit : ndarray or None
    duration : float
    held : ndarray of bool, shape (N,), optional
        Cells that keep K_act whatever the kick does (material at rest).
    iterations : int
        Upper bound of the iteration.

    Returns
    -------
    u_new : ndarray, shape (N + 1,)
    theta : ndarray, shape (N,)
        1 where K_pass was taken, else 0.
    """
    n = len(u) - 1
    r = np.zeros_like(u) if limit is None else duration * limit
    base = u + duration * a0
    ql = duration * left
    qr = duration * right
    theta = np.zeros(n)

    def trial(th):
        v = base.copy()
        v[1:] += ql[1:] * th
        v[:-1] += qr[:-1] * th
        return v

    for _ in range(iterations):
        # Each cell's strain with K_pass in it, its neighbours as they are.
        v = trial(theta)
        vl = v[:-1] + qr[:-1] * (1.0 - theta)
        vr = v[1:] + ql[1:] * (1.0 - theta)
        shrink = _threshold(vr, r[1:]) - _threshold(vl, r[:-1]) < 0.0
        if held is not None:
            shrink &= ~held
        new = shrink.astype(float)
        if np.array_equal(new, theta):
            break
        theta = new
    # Should the iteration not have settled: no cell keeps K_pass while it does not
    # shrink (theta only decreases here, so this ends).
    while True:
        f = _threshold(trial(theta), r)
        wrong = (theta > 0.0) & (np.diff(f) >= 0.0)
        if not wrong.any():
            return f, theta
        theta = np.where(wrong, 0.0, theta)


def _tridiagonal(sub, diag, sup, rhs):
    """Solve a tridiagonal system by elimination without pivoting (Thomas).

    Parameters
    ----------
    sub, diag, sup, rhs : ndarray, shape (n,)
        Row j reads sub[j] x[j-1] + diag[j] x[j] + sup[j] x[j+1] = rhs[j]
        (sub[0] and sup[-1] are not used).

    Returns
    -------
    ndarray or None
        None where a pivot vanishes or the result is not finite (the caller keeps
        its last iterate).
    """
    n = len(diag)
    c = np.empty(n)
    d = np.empty(n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        pivot = diag[0]
        if pivot == 0.0:
            return None
        c[0], d[0] = sup[0] / pivot, rhs[0] / pivot
        for j in range(1, n):
            pivot = diag[j] - sub[j] * c[j - 1]
            if pivot == 0.0:
                return None
            c[j] = sup[j] / pivot
            d[j] = (rhs[j] - sub[j] * d[j - 1]) / pivot
        for j in range(n - 2, -1, -1):
            d[j] -= c[j] * d[j + 1]
    if not np.all(np.isfinite(d)):
        return None
    return d


def reactive_kick(u, a0, left, right, limit, duration, held=None, start=None, iterations=40):
    """One kick with each cell's K anywhere in [K_act, K_pass] that its strain rate allows.

    Earth pressure as a threshold, like Coulomb friction: a cell that shrinks over the
    kick even with K_pass takes K_pass, one that stretches even with K_act takes K_act,
    and a cell in between takes the K that keeps it rigid over the kick (zero strain
    rate).  This is the limit noc's switching by the sign of du/dx reaches in such a
    cell (it alternates between K_act and K_pass), so the deposit behind a stopping
    front is held by the same pressure (docs/lagrangian.md, "Problem 3").

    Parameters
    ----------
    u : ndarray, shape (N + 1,)
    a0, left, right : ndarray, shape (N + 1,)
        `pressure_terms`.
    limit : ndarray or None
    duration : float
    held : ndarray of bool, shape (N,), optional
        Cells that keep their `start` value whatever the kick does (material at rest).
    start : ndarray, shape (N,), optional
        First guess of theta (e.g. `switching_kick`'s); the value of the held cells.
    iterations : int
        Upper bound of the active-set iteration.

    Returns
    -------
    u_new : ndarray, shape (N + 1,)
    theta : ndarray, shape (N,)
        The share of K_pass in each cell's K, in [0, 1].

    Notes
    -----
    The strain e_j = v_{j+1} - v_j after friction is piecewise linear and
    non-decreasing in theta_j.  Each iteration classes the cells (K_pass, K_act, or
    rigid) at the current theta and solves the rigid cells' linearised e = 0, a
    tridiagonal system, with the other cells' theta fixed; it stops when the classes
    (and which nodes friction holds) repeat.  Should it not settle, the last theta (in
    [0, 1], so a pressure between the two bounds) is used.
    """
    n = len(u) - 1
    r = np.zeros_like(u) if limit is None else duration * limit
    base = u + duration * a0
    ql = duration * left
    qr = duration * right
    theta = np.zeros(n) if start is None else np.clip(np.asarray(start, dtype=float), 0.0, 1.0)
    free_ok = np.ones(n, dtype=bool) if held is None else ~held

    def trial(th):
        v = base.copy()
        v[1:] += ql[1:] * th
        v[:-1] += qr[:-1] * th
        return v

    previous = None
    for _ in range(iterations):
        t = trial(theta)
        moving = np.abs(t) > r
        mu = moving.astype(float)
        e = np.diff(np.where(moving, t - np.sign(t) * r, 0.0))
        # d e_j / d theta_j, theta_{j+1}, theta_{j-1} where friction does not hold the node.
        diag = mu[1:] * ql[1:] - mu[:-1] * qr[:-1]
        sup = np.zeros(n)
        sub = np.zeros(n)
        sup[:-1] = mu[1:-1] * qr[1:-1]
        sub[1:] = -mu[1:-1] * ql[1:-1]
        e1 = e + diag * (1.0 - theta)
        e0 = e - diag * theta
        kind = np.where(e1 < 0.0, 1, np.where(e0 >= 0.0, 0, 2))
        # A cell whose K does not move its nodes (both held by friction) and that does
        # not deform is rigid at the K it has: keep it (3).  Reclassing it by the sign
        # of its zero strain (K_act) would set its nodes moving again, and the
        # iteration would alternate without settling.
        kind = np.where(~(diag > 0.0) & (e == 0.0), 3, kind)
        kind = np.where(free_ok, kind, 3)
        key = (kind.tobytes(), moving.tobytes())
        if key == previous:
            break
        previous = key
        rigid = kind == 2
        fixed = np.where(kind == 1, 1.0, np.where(kind == 3, theta, 0.0))
        if not rigid.any():
            theta = fixed
            continue
        # Linearised at the current theta: e = lin + sub theta_{j-1} + diag theta_j + sup theta_{j+1}.
        lin = e - diag * theta
        lin[:-1] -= sup[:-1] * theta[1:]
        lin[1:] -= sub[1:] * theta[:-1]
        # Only the rigid cells are unknowns (usually a few runs of them): the other
        # cells' fixed theta goes to the right-hand side.
        idx = np.flatnonzero(rigid)
        rhs = -lin[idx]
        before = np.zeros(len(idx), dtype=bool)
        before[1:] = np.diff(idx) == 1
        after = np.zeros(len(idx), dtype=bool)
        after[:-1] = before[1:]
        lo = idx > 0
        rhs[lo & ~before] -= sub[idx[lo & ~before]] * fixed[idx[lo & ~before] - 1]
        hi = idx < n - 1
        rhs[hi & ~after] -= sup[idx[hi & ~after]] * fixed[idx[hi & ~after] + 1]
        solved = _tridiagonal(np.where(before, sub[idx], 0.0), diag[idx], np.where(after, sup[idx], 0.0), rhs)
        if solved is None:
            break
        theta = fixed.copy()
        theta[idx] = np.clip(solved, 0.0, 1.0)
    return _threshold(trial(theta), r), theta
