"""The Lagrangian moving-mesh scheme (the paper's (33)-(40), (80); docs/lagrangian.md).

N material cells between boundaries ("nodes") b_0 < ... < b_N; cell j = [b_j, b_{j+1}]
(0-based) keeps its volume V_j, so h_j = V_j / (b_{j+1} - b_j) (34).  The nodes move
with velocities that live at half time levels (leapfrog, (35)-(36)).

Variable-step leapfrog
----------------------
The driver equalises steps before every output time, so consecutive steps need not
have the same length.  The state holds b at t^n, the node velocities u at
t^n - lag/2 and `lag`, the length of the previous step.  A step of length dt is

    u^{n+1/2} = u^{n-1/2} + (lag + dt)/2 * a(b^n, u^{n-1/2})      (kick)
    b^{n+1}   = b^n + dt * u^{n+1/2}                                (drift, (35))

i.e. velocity Verlet with the closing half kick of the previous step (lag/2) and
the opening half kick of this one (dt/2) merged; it is second order for any
sequence of step lengths and is the paper's leapfrog (36) when they are all equal.
At t = 0, lag = 0 and u = u^0, so the first step is the half-Euler start
u^{1/2} = u^0 + (dt/2) a(b^0, u^0).  Outputs use the velocities synchronised to
t^n by the half kick u^{n-1/2} + (lag/2) a(b^n, u^{n-1/2}).

What differs from the paper (docs/lagrangian.md derives each; `paper_scheme = true`
restores the published scheme for the first three)
----------------------------------------------------------------------------------
* h_x at a node is the derivative of the quadratic that has the averages of three
  neighbouring cells (both such stencils, averaged); it is (39) on uniform cells and
  exact for quadratic h on any cells.  At a free margin it is the slope at h = 0 of
  the quadratic through the averages of the two outer cells.
* A free margin never moves faster than the escape speed of the material behind it,
  u_M <= u + 2 sqrt(beta h) at the inner node (Riemann invariant of the dry-bed
  problem), so a finite-depth edge runs at the dam-break speed.
* Earth pressure at zero strain rate is a threshold like Coulomb friction: a cell
  takes K_act if it stretches over the kick, K_pass if it shrinks, and any K in
  between that keeps it rigid otherwise (solved per kick).
* Boundaries follow one rule for every backend (docs/lagrangian.md, "Boundaries").

Coulomb friction is a threshold on each kick: it reduces |u| by at most the kick's
friction impulse and stops, but never reverses, a node.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError, SimulationFailed
from ..keys import Key
from .base import Backend, Observation
from .noc import resistance, threshold_friction

__all__ = ["Lagrangian", "LagrangianState", "Ends", "active_cells", "node_gradients", "margin_slope",
           "margin_depth", "pressure_terms", "switching_kick", "kick", "remap", "reconstruct", "remap_hermite", "profile",
           "momentum_on_grid"]

#: Relative size below which a velocity difference counts as zero (choice of K).
_ROUNDING = 1e-10

#: End kinds of the chain of material cells.  FREE: a margin (h = 0 at the node);
#: WALL: the node is held on a wall; ZERO_GRADIENT / EXTRAPOLATED: the material goes
#: on beyond the node (a ghost cell: copy, or the extrapolation (82)).
FREE, WALL, ZERO_GRADIENT, EXTRAPOLATED = "free", "wall", "zero-gradient", "extrapolated"
#: Kept for code that still names the open end as one kind.
OPEN = ZERO_GRADIENT
#: Compression (u_j - u_{j+1}) / sqrt(beta h_j) of a cell above which it holds a shock.
SHOCK_COMPRESSION = 0.5


@dataclass(frozen=True)
class LagrangianState:
    """Node positions at t^n and velocities at t^n - lag/2.

    Attributes
    ----------
    b : ndarray, shape (N + 1,)
        Cell boundaries at t^n.
    u : ndarray, shape (N + 1,)
        Node velocities at t^n - lag/2.
    lag : float
        Length of the previous step (0 at t = 0, where u is u^0).
    left, right : str
        End kinds of the chain (FREE, WALL, ZERO_GRADIENT, EXTRAPOLATED).
    """

    b: np.ndarray
    u: np.ndarray
    lag: float = 0.0
    left: str = FREE
    right: str = FREE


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
    wl, hl = _ghost(ends.left, b[1] - b[0], h[0], h[1])
    wr, hr = _ghost(ends.right, b[-1] - b[-2], h[-1], h[-2])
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


def remap(b, density, edges):
    """Exact integrals over the grid cells of a piecewise-constant density on the material cells.

    Parameters
    ----------
    b : ndarray, shape (N + 1,)
        Increasing material cell boundaries.
    density : ndarray, shape (N,)
        Value in each material cell (h_j, or h_j times a velocity).
    edges : ndarray, shape (K + 1,)
        Grid cell edges.

    Returns
    -------
    inside : ndarray, shape (K,)
        Integral of the density over each grid cell.
    below, above : float
        Integral left of edges[0] and right of edges[-1].

    Notes
    -----
    The running integral F(x) is piecewise linear with the values cumsum(density w)
    at the b_j, so the overlap integrals are differences of np.interp.
    """
    cum = np.concatenate([[0.0], np.cumsum(density * np.diff(b))])
    total = cum[-1]
    F = np.interp(edges, b, cum, left=0.0, right=total)
    return np.diff(F), float(F[0]), float(total - F[-1])


def reconstruct(b, h, ends):
    """Node values of the conservative reconstruction of h on the material cells.

    The reconstruction is the derivative of the cubic Hermite interpolant of the
    cumulative volume F (exact at the nodes) with slopes F'(b_n) = h_n from
    `node_thickness`, limited to h_n <= 3 min(h_{n-1}, h_n) (the cells on both sides)
    so that F is monotone on every cell (Fritsch-Carlson): h >= 0 everywhere, every
    cell keeps its volume, and quadratic h is reproduced exactly.

    Returns
    -------
    ndarray, shape (N + 1,)
    """
    hn = node_thickness(b, h, ends)
    cap = np.full(len(b), np.inf)
    cap[:-1] = 3.0 * h
    cap[1:] = np.minimum(cap[1:], 3.0 * h)
    return np.minimum(hn, cap)


def remap_hermite(b, cell_integral, slopes, edges):
    """Integrals over the grid cells of the density whose primitive is a cubic Hermite on b.

    Parameters
    ----------
    b : ndarray, shape (N + 1,)
    cell_integral : ndarray, shape (N,)
        Integral of the density over each material cell.
    slopes : ndarray, shape (N + 1,)
        The density at the nodes (the primitive's slopes).
    edges : ndarray, shape (K + 1,)

    Returns
    -------
    inside : ndarray, shape (K,)
    below, above : float
        Integral left of edges[0] and right of edges[-1].
    """
    cum = np.concatenate([[0.0], np.cumsum(cell_integral)])
    total = cum[-1]
    x = np.asarray(edges, dtype=float)
    j = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 2)
    w = b[j + 1] - b[j]
    t = np.clip((x - b[j]) / w, 0.0, 1.0)
    t2, t3 = t * t, t * t * t
    F = ((2 * t3 - 3 * t2 + 1) * cum[j] + (t3 - 2 * t2 + t) * w * slopes[j]
         + (-2 * t3 + 3 * t2) * cum[j + 1] + (t3 - t2) * w * slopes[j + 1])
    F = np.where(x <= b[0], 0.0, np.where(x >= b[-1], total, F))
    return np.diff(F), float(F[0]), float(total - F[-1])


def profile(b, volume, slopes, x):
    """The reconstructed density at points x (the derivative of the Hermite primitive).

    On material cell j, with t = (x - b_j)/w_j and s the node values,
    h = 6 t (1 - t) V_j/w_j + (3t^2 - 4t + 1) s_j + (3t^2 - 2t) s_{j+1}; 0 outside.
    """
    x = np.asarray(x, dtype=float)
    j = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 2)
    w = b[j + 1] - b[j]
    t = (x - b[j]) / w
    h = 6.0 * t * (1.0 - t) * volume[j] / w + (3 * t * t - 4 * t + 1) * slopes[j] + (3 * t * t - 2 * t) * slopes[j + 1]
    return np.where((x < b[0]) | (x > b[-1]), 0.0, h)


def momentum_on_grid(b, volume, slopes, u, edges):
    """Integrals over the grid cells of h u: the reconstructed h times u linear between nodes.

    Exact (two-point Gauss rule on every piece between consecutive nodes and edges:
    the product is a cubic).
    """
    edges = np.asarray(edges, dtype=float)
    inner = edges[(edges > b[0]) & (edges < b[-1])]
    knots = np.union1d(b, inner)
    a, c = knots[:-1], knots[1:]
    mid, half = 0.5 * (a + c), 0.5 * (c - a)
    total = np.zeros(len(a))
    for g in (-1.0 / math.sqrt(3.0), 1.0 / math.sqrt(3.0)):
        x = mid + g * half
        j = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 2)
        t = (x - b[j]) / (b[j + 1] - b[j])
        total += half * profile(b, volume, slopes, x) * ((1.0 - t) * u[j] + t * u[j + 1])
    owner = np.searchsorted(edges, mid, side="right") - 1
    keep = (owner >= 0) & (owner < len(edges) - 1)
    return np.bincount(owner[keep], total[keep], minlength=len(edges) - 1)


class Lagrangian(Backend):
    """Material cells of fixed volume moved by a leapfrog in the velocity form (36)."""

    name = "lagrangian"
    description = "Lagrangian moving mesh: material cells of fixed volume, leapfrog velocities"
    # Shocks are approximate (the velocity form does not conserve momentum), and two
    # bodies that meet close the empty cells between them (docs/lagrangian.md).
    handles_shocks = False
    OPTIONS = (
        Key("cells", "int", None, "Number of material cells [default: the number of grid cells "
            "the release covers].", minimum=2),
        Key("dt", "time", None, "Fixed time step [default: controlled by [solver] cfl, "
            "dt sqrt(beta h)/w <= cfl].", minimum=0.0, exclusive_minimum=True),
        Key("k_gradient", "bool", True, "Keep the gradient-of-K term -(h/2) d(eps cos(zeta) K)/dx "
            "of (36) (the original Savage-Hutter code drops it)."),
        Key("viscosity", "diffusivity", "0 m^2/s", "Artificial viscosity mu of mu d^2u/dx^2 "
            "(0.01-0.03 in the literature; off by default).", minimum=0.0,
            default_dimensionless=0.0),
        Key("shock_viscosity", "number", 1.0, "Coefficient c of the compression (von Neumann-"
            "Richtmyer) viscosity q = h (c du^2 + (c/4) sqrt(beta h) |du|) of shrinking cells; "
            "0: off (docs/lagrangian.md).", minimum=0.0),
        Key("paper_scheme", "bool", False, "The published scheme: two-point gradients (39), the "
            "linear margin rule, K from the lagged strain rate, no escape-speed bound and no "
            "compression viscosity; the gridded output piecewise constant (docs/lagrangian.md)."),
    )

    OUTPUTS = ("compression", "node_x", "node_u", "cell_h")

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        p = problem
        o = self.options
        self.physics = p.physics
        self._compression = 0.0
        self._warned = False
        self.k_gradient = bool(o["k_gradient"])
        self.viscosity = float(o["viscosity"] or 0.0)
        self.paper = bool(o["paper_scheme"])
        self.q = 0.0 if self.paper else float(o["shock_viscosity"])
        lo, hi = p.initial.support
        lo, hi = max(lo, p.x_min), min(hi, p.x_max)
        if not hi > lo:
            raise SceneError("release", f"lies outside the domain [{p.x_min:g}, {p.x_max:g}]")
        self.support = (lo, hi)
        cells = o["cells"]
        if cells is None:
            cells = max(2, int(round((hi - lo) / p.dx)))
        self.cells = int(cells)
        b0 = np.linspace(lo, hi, self.cells + 1)
        hint, _ = p.initial.integrals(b0)
        volume = np.asarray(hint, dtype=float)
        if not volume.sum() > 0.0:
            raise SceneError("release", "holds no material (zero thickness everywhere)")
        # Each side: how the domain boundary acts ("wall", "open": material may leave,
        # nothing enters; "inflow": material enters) and the chain's end kind at t = 0.
        # The material goes on beyond an end where it reaches it at a finite depth (a
        # cap whose edge lies on the boundary has a margin there, h = 0).
        edge_h = np.asarray(p.initial.h(np.array([p.x_min, p.x_max])), dtype=float)
        touches = {"left": lo <= p.x_min and edge_h[0] > 0.0, "right": hi >= p.x_max and edge_h[1] > 0.0}
        h_edge, m_edge = p.initial.cell_averages(p.edges)
        self.side, ends, self._inflow = {}, {}, {}
        for side in ("left", "right"):
            kind = p.left if side == "left" else p.right
            if kind == "wall":
                # A chain that reaches a wall starts on it, even where h = 0 there (a
                # margin on the wall face is held like a full edge; `_released` lets go).
                self.side[side] = "wall"
                on_wall = lo <= p.x_min if side == "left" else hi >= p.x_max
                ends[side] = WALL if on_wall else FREE
                continue
            if kind == "inflow":
                i = 0 if side == "left" else -1
                h_in = float(h_edge[i])
                u_in = float(m_edge[i] / h_in) if h_in > 0.0 else 0.0
                inward = u_in > 0.0 if side == "left" else u_in < 0.0
                if touches[side] and h_in > 0.0:
                    if not inward:
                        raise SceneError(
                            f"boundaries.{side}",
                            f"is inflow, but the release's state there (h = {h_in:.6g}, u = {u_in:.6g}) "
                            "flows out of the domain, so nothing can enter: the lagrangian solver "
                            "needs a state flowing in (or use outflow)")
                    self.side[side] = "inflow"
                    self._inflow[side] = (h_in, u_in)
                    ends[side] = ZERO_GRADIENT
                    continue
            # free, outflow, or inflow of vacuum: material may leave, nothing enters.
            self.side[side] = "open"
            if touches[side]:
                ends[side] = EXTRAPOLATED if kind == "outflow" else ZERO_GRADIENT
            else:
                ends[side] = FREE
        self._ends0 = Ends(ends["left"], ends["right"])
        # Material of an inflow end: cells of the release's width beyond the
        # boundary, enough for the last output time, moved at the boundary state
        # until they are inside.
        width = (hi - lo) / self.cells
        t_end = float(max(p.scene.output.times)) if p.scene.output.times else 0.0
        self._reservoir = {"left": 0, "right": 0}
        for side, (h_in, u_in) in self._inflow.items():
            self._reservoir[side] = int(math.ceil(abs(u_in) * t_end * 1.1 / width)) + 2
        nl, nr = self._reservoir["left"], self._reservoir["right"]
        b_left = lo - width * np.arange(nl, 0, -1)
        b_right = hi + width * np.arange(1, nr + 1)
        self._b0 = np.concatenate([b_left, b0, b_right])
        vl = np.full(nl, self._inflow.get("left", (0.0, 0.0))[0] * width)
        vr = np.full(nr, self._inflow.get("right", (0.0, 0.0))[0] * width)
        self.volume = np.concatenate([vl, volume, vr])
        self.total = float(self.volume.sum())
        self._grid_edges = p.edges
        self._grid_cache = None
        #: Volume outside the domain at t = 0 (the inflow material).
        self._outside0 = {"left": float(vl.sum()), "right": float(vr.sum())}

    # -- protocol ----------------------------------------------------------------
    def initial_state(self):
        """Nodes equally spaced over the support; u per (80); inflow material at its state."""
        nl, nr = self._reservoir["left"], self._reservoir["right"]
        b = self._b0
        inner = b[nl:len(b) - nr]
        c = 0.5 * (inner[:-1] + inner[1:])
        # Dual intervals [c_j, c_{j+1}], half intervals at the ends.
        dual = np.concatenate([[inner[0]], c, [inner[-1]]])
        hi, mi = self.problem.initial.integrals(dual)
        point = np.asarray(self.problem.initial.u(inner), dtype=float)
        wet = hi > 0.0
        u_inner = np.where(wet, mi / np.where(wet, hi, 1.0), point)
        u = np.concatenate([np.full(nl, self._inflow.get("left", (0.0, 0.0))[1]), u_inner,
                            np.full(nr, self._inflow.get("right", (0.0, 0.0))[1])])
        ends = self._ends0
        if ends.left == WALL:
            u[0] = 0.0
        if ends.right == WALL:
            u[-1] = 0.0
        return LagrangianState(b.copy(), u, 0.0, ends.left, ends.right)

    def max_step(self, state):
        if self.options["dt"] is not None:
            return float(self.options["dt"])
        b, u = state.b, state.u
        w = np.diff(b)
        h = self.volume / w
        coef = self.physics.coefficients(0.5 * (b[:-1] + b[1:]))
        beta = np.maximum(coef.beta_act, coef.beta_pass)
        # Wave speed relative to the material, plus the closing speed of the nodes.
        speed = np.sqrt(beta * h) + np.maximum(u[:-1] - u[1:], 0.0)
        dt = self.problem.cfl * float(np.min(w / np.maximum(speed, 1e-300)))
        if self.viscosity > 0.0:
            dt = min(dt, float(np.min(w)) ** 2 / (2.0 * self.viscosity))
        return dt

    def step(self, state, dt):
        p = self.problem
        left, right = self._released(state)
        u_half = self._kick(state.b, state.u, 0.5 * (state.lag + dt), left, right)
        b = state.b + dt * u_half
        # A margin that reaches a wall stops on it (the material piles against it).
        if self.side["left"] == "wall" and left == FREE and b[0] <= p.x_min:
            b[0], u_half[0], left = p.x_min, 0.0, WALL
        if self.side["right"] == "wall" and right == FREE and b[-1] >= p.x_max:
            b[-1], u_half[-1], right = p.x_max, 0.0, WALL
        # Material that went on beyond an open end and has come inside now has an
        # edge next to vacuum: a margin.
        if self.side["left"] == "open" and left in (ZERO_GRADIENT, EXTRAPOLATED) and b[0] > p.x_min:
            left = FREE
        if self.side["right"] == "open" and right in (ZERO_GRADIENT, EXTRAPOLATED) and b[-1] < p.x_max:
            right = FREE
        return LagrangianState(b, u_half, float(dt), left, right)

    def _gridded(self, state):
        """The state on the grid as `observe` reports it, computed once per state.

        Returns b, h, m, inflow_left, inflow_right: the chain inside the domain, the
        cell averages on the grid and the volume that has crossed each end (the
        driver's budget and the per-step accumulators ask for these every step).
        """
        cached = self._grid_cache
        if cached is not None and cached[0] is state:
            return cached[1]
        p = self.problem
        u0 = self.synchronised(state)
        b, u, volume, ends, gone = self._inside(state.b, u0, Ends(state.left, state.right))
        edges = self._grid_edges
        if volume.size == 0:
            hint = mint = np.zeros(p.cells)
            below = above = 0.0
        elif self.paper:
            h = volume / np.diff(b)
            hint, below, above = remap(b, h, edges)
            mint, _, _ = remap(b, h * 0.5 * (u[:-1] + u[1:]), edges)
        else:
            hn = reconstruct(b, volume / np.diff(b), ends)
            hint, below, above = remap_hermite(b, volume, hn, edges)
            mint = momentum_on_grid(b, volume, hn, u, edges)
        # F is monotone, so only rounding could make a difference negative.
        hint = np.maximum(hint, 0.0)
        result = (b, volume, u0, hint / p.dx, mint / p.dx, self._outside0["left"] - below - gone["left"],
                  self._outside0["right"] - above - gone["right"])
        self._grid_cache = (state, result)
        return result

    def observe(self, state):
        p = self.problem
        b0 = state.b
        b, volume, u0, h, m, inflow_left, inflow_right = self._gridded(state)
        h_cell = self.volume / np.diff(b0)
        native = {"node_x": b0.copy(), "node_u": u0, "cell_h": h_cell}
        # Margins of the material inside the domain (the domain ends where the
        # material goes on beyond them, as a captured scheme reports it).
        if volume.size == 0 or b[-1] <= p.x_min or b[0] >= p.x_max:
            front = tail = np.nan
        else:
            front, tail = min(float(b[-1]), p.x_max), max(float(b[0]), p.x_min)
        compression, self._compression = self._compression, 0.0
        return Observation(h.copy(), m.copy(), front, tail, mass_inflow_left=inflow_left,
                           mass_inflow_right=inflow_right, scalars={"compression": compression},
                           native=native)

    def _inside(self, b, u, ends):
        """The chain as the grid sees it at an open end: material that has left is gone.

        A cell beyond an open end has left the domain; of the cell across it, the part
        beyond the boundary has (its material spread evenly, as the nodes carry it:
        the velocity is linear between them).  `_kick` keeps the velocity at the
        boundary pointing out, so what has left only grows.  Inflow ends keep the whole
        chain (the inflow material is outside until it crosses).

        Returns
        -------
        b, u, volume, ends, gone
            The chain for the output (cut at the open boundaries) and the volume gone
            through each end.
        """
        p = self.problem
        volume = self.volume
        gone = {"left": 0.0, "right": 0.0}
        n = len(volume)
        lo, hi = 0, n
        cut_left = self.side["left"] == "open" and b[0] < p.x_min
        cut_right = self.side["right"] == "open" and b[-1] > p.x_max
        if not (cut_left or cut_right):
            return b, u, volume, ends, gone
        vol = volume.copy()
        bb, uu = b.copy(), u.copy()
        left, right = ends.left, ends.right
        if cut_left:
            j = int(np.searchsorted(b, p.x_min, side="right")) - 1      # the cell across x_min
            if j >= n:
                gone["left"] = float(volume.sum())
                return b[:1], u[:1], volume[:0], ends, gone
            t = (p.x_min - b[j]) / (b[j + 1] - b[j])
            gone["left"] = float(volume[:j].sum() + t * volume[j])
            vol[j] = (1.0 - t) * volume[j]
            uu[j] = (1.0 - t) * u[j] + t * u[j + 1]
            bb[j] = p.x_min
            lo, left = j, ZERO_GRADIENT
        if cut_right:
            j = int(np.searchsorted(b, p.x_max, side="left")) - 1       # the cell across x_max
            if j < 0:
                gone["right"] = float(volume.sum())
                return b[:1], u[:1], volume[:0], ends, gone
            t = (p.x_max - b[j]) / (b[j + 1] - b[j])
            gone["right"] = float(volume[j + 1:].sum() + (1.0 - t) * volume[j])
            vol[j] -= (1.0 - t) * volume[j]
            uu[j + 1] = (1.0 - t) * u[j] + t * u[j + 1]
            bb[j + 1] = p.x_max
            hi, right = j + 1, ZERO_GRADIENT
        return bb[lo:hi + 1], uu[lo:hi + 1], vol[lo:hi], Ends(left, right), gone

    def boundary_volumes(self, state):
        return self._gridded(state)[5:7]

    def grid_state(self, state):
        return self._gridded(state)[3:5]

    def check(self, state, t):
        b, u = state.b, state.u
        p = self.problem
        bad = ~np.isfinite(b) | ~np.isfinite(u)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise SimulationFailed(
                f"a non-finite value (b = {b[j]:.6g}, u = {u[j]:.6g}) at t = {t:.6g} at cell "
                f"boundary {j}", time=t, where=f"boundary {j}")
        w = np.diff(b)
        bad = ~(w > 0.0)
        if bad.any():
            j = int(np.flatnonzero(bad)[0]) + 1
            raise SimulationFailed(
                f"material cell {j} inverted (b_{j} - b_{j - 1} = {w[j - 1]:.6g}, "
                f"b_{j - 1} = {b[j - 1]:.6g}) at t = {t:.6g}", time=t,
                where=f"cell {j}, x = {0.5 * (b[j - 1] + b[j]):.6g}")
        for side, beyond, x in (("left", b < p.x_min, p.x_min), ("right", b > p.x_max, p.x_max)):
            if self.side[side] == "wall" and beyond.any():
                j = int(np.flatnonzero(beyond)[0 if side == "right" else -1])
                raise SimulationFailed(
                    f"material crossed the wall at x = {x:.6g} (boundaries.{side} = \"wall\"): "
                    f"cell boundary {j} at {b[j]:.6g} at t = {t:.6g}", time=t, where=f"boundary {j}")
        self._note_shocks(state, t)
        nl, nr = self._reservoir["left"], self._reservoir["right"]
        if (nl and b[0] >= p.x_min) or (nr and b[-1] <= p.x_max):
            side = "left" if nl and b[0] >= p.x_min else "right"
            raise SimulationFailed(
                f"the inflow material prepared for boundaries.{side} (enough for the last output "
                f"time) ran out at t = {t:.6g}", time=t, where=f"boundaries.{side}")

    def _note_shocks(self, state, t):
        """Record the compression of the cells; say once per run when a shock has formed."""
        b, u = state.b, state.u
        h = self.volume / np.diff(b)
        closing = u[:-1] - u[1:]
        if not np.any(closing > 0.0):
            return
        coef = self.physics.coefficients(0.5 * (b[:-1] + b[1:]))
        sound = np.sqrt(np.maximum(coef.beta_act, coef.beta_pass) * h)
        wet = (closing > 0.0) & (sound > 0.0)
        if not wet.any():
            return
        ratio = np.where(wet, closing / np.where(wet, sound, 1.0), 0.0)
        j = int(np.argmax(ratio))
        self._compression = max(self._compression, float(ratio[j]))
        if ratio[j] > SHOCK_COMPRESSION and not self._warned:
            self._warned = True
            x = 0.5 * (b[j] + b[j + 1])
            print(f"avaflow1d: warning: lagrangian: a shock formed near x = {x:.6g} at t = {t:.6g}; "
                  "its speed and the state behind it are approximate here (docs/lagrangian.md)",
                  file=sys.stderr)

    # -- the scheme ----------------------------------------------------------------
    def synchronised(self, state):
        """Node velocities at t^n: the closing half kick of the last step."""
        if state.lag == 0.0:
            return state.u.copy()
        return self._kick(state.b, state.u, 0.5 * state.lag, state.left, state.right)

    def _released(self, state):
        """End kinds for the next kick: a node held on a wall lets go when it would move off it.

        The test is the node's acceleration as a free margin (gravity, friction and the
        margin's pressure gradient): it is held while that points into the wall.
        """
        left, right = state.left, state.right
        if WALL not in (left, right):
            return left, right
        b = state.b
        w = np.diff(b)
        h = self.volume / w
        passive = ~active_cells(state.u)
        for side, i, c1, c2, sign in (("left", 0, 0, 1, 1.0), ("right", -1, -1, -2, -1.0)):
            if (left if side == "left" else right) != WALL:
                continue
            coef = self.physics.coefficients(b[[i]])
            beta = coef.beta_pass[0] if passive[c1] else coef.beta_act[0]
            slope = 2.0 * h[c1] / w[c1] if self.paper else margin_slope(w[c1], w[c2], h[c1], h[c2])
            # Outward from the wall is +x at the left, -x at the right.
            away = sign * float(coef.drive[0]) - beta * slope
            if coef.resist is not None:
                away -= float(resistance(coef, np.zeros(1))[0])
            if away > 0.0:
                if side == "left":
                    left = FREE
                else:
                    right = FREE
        return left, right

    def _kick(self, b, u, duration, left, right):
        p = self.problem
        ends = Ends(left, right)
        coef_b = self.physics.coefficients(b)
        coef_c = self.physics.coefficients(0.5 * (b[:-1] + b[1:]))
        a0, dl, dr, limit = pressure_terms(b, u, self.volume, coef_b, coef_c, ends, self.k_gradient,
                                           self.viscosity, self.paper, self.q)
        # Prescribed nodes: held on a wall, or inflow material still outside.
        fixed = np.zeros(len(b), dtype=bool)
        value = np.zeros(len(b))
        if left == WALL:
            fixed[0] = True
        if right == WALL:
            fixed[-1] = True
        if "left" in self._inflow:
            out = b < p.x_min
            fixed |= out
            value[out] = self._inflow["left"][1]
        if "right" in self._inflow:
            out = b > p.x_max
            fixed |= out
            value[out] = self._inflow["right"][1]
        if fixed.any():
            u = np.where(fixed, value, u)
            a0 = np.where(fixed, 0.0, a0)
            dl = np.where(fixed, 0.0, dl)
            dr = np.where(fixed, 0.0, dr)
            if limit is not None:
                limit = np.where(fixed, 0.0, limit)
        passive = (~active_cells(u)).astype(float)
        switching = coef_b.switching and not self.paper and np.any(dl != 0.0) | np.any(dr != 0.0)
        if switching:
            # A cell whose material is at rest takes K_act, as noc's default k_rest.
            held = (u[1:] == 0.0) & (u[:-1] == 0.0)
            new, theta = switching_kick(u, a0, dl, dr, limit, duration, held)
        else:
            theta = passive if coef_b.switching else np.zeros(len(b) - 1)
            accel = a0.copy()
            accel[1:] += dl[1:] * theta
            accel[:-1] += dr[:-1] * theta
            new = kick(u, accel, limit, duration)
        if fixed.any():
            new = np.where(fixed, value, new)
        if not self.paper:
            new = self._escape_speed(b, new, coef_b, theta, ends)
        # Nothing enters through an open end: material beyond it never turns back, and
        # the velocity at the boundary (linear between the nodes of the cell across it)
        # points out, so no part of that cell comes back in (`_inside`).
        if self.side["left"] == "open" and b[0] < p.x_min:
            out = b < p.x_min
            new[out] = np.minimum(new[out], 0.0)
            j = int(np.searchsorted(b, p.x_min, side="right")) - 1
            if j < len(b) - 1:
                t = (p.x_min - b[j]) / (b[j + 1] - b[j])
                if t < 1.0 and (1.0 - t) * new[j] + t * new[j + 1] > 0.0:
                    new[j] = -t * new[j + 1] / (1.0 - t)
                # ... and never piles up against it (the cells beyond it do not shrink).
                new[:j + 1] = np.minimum.accumulate(new[:j + 1][::-1])[::-1]
        if self.side["right"] == "open" and b[-1] > p.x_max:
            out = b > p.x_max
            new[out] = np.maximum(new[out], 0.0)
            j = int(np.searchsorted(b, p.x_max, side="left")) - 1
            if j >= 0:
                t = (p.x_max - b[j]) / (b[j + 1] - b[j])
                if t > 0.0 and (1.0 - t) * new[j] + t * new[j + 1] < 0.0:
                    new[j + 1] = -(1.0 - t) * new[j] / t
                new[j + 1:] = np.maximum.accumulate(new[j + 1:])
        return new

    def _escape_speed(self, b, u, coef_b, theta, ends):
        """Free margins no faster than u + 2 sqrt(beta h) at the inner node (front; tail mirrored)."""
        if len(b) < 3:
            return u
        w = np.diff(b)
        h = self.volume / w
        for end, margin, inner, c1, c2, sign in ((ends.left, 0, 1, 0, 1, -1.0), (ends.right, -1, -2, -1, -2, 1.0)):
            if end != FREE:
                continue
            beta = coef_b.beta_act[margin] + theta[c1] * (coef_b.beta_pass[margin] - coef_b.beta_act[margin])
            depth = margin_depth(w[c1], w[c2], h[c1], h[c2])
            bound = u[inner] + sign * 2.0 * math.sqrt(max(beta, 0.0) * depth)
            u[margin] = min(u[margin], bound) if sign > 0 else max(u[margin], bound)
        return u
