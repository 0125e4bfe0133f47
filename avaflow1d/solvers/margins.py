"""Geometry of a tracked vacuum margin: pure, compiled scalar functions.

Everything here is written in the *outward frame* xi = sigma x of one margin
(sigma = +1 at a front, -1 at a tail), where the margin moves towards larger xi;
s >= 0 is the distance from the margin into the material.  The functions are the
pieces of the tracking update of docs/front_tracking.md (paper (50)-(77)): where
the margin sits on the grid, the profile fitted to the cells behind it, the crossing
cases I-IV with their source weights, and the exact dry-bed Riemann solution used
while a finite-depth margin's rarefaction is narrower than a few cells.

They are numba functions (``cache=True``), called from the compiled noc-ft step
(`avaflow1d.solvers.ft_kernels`) and, for tests and numpy callers, directly.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["ON_FACE", "lemma_weight", "classify", "crossing", "wedge_fraction",
           "margin_source_weights", "margin_fit", "centroid", "locate", "profile_fraction",
           "fan_primitives", "fan_integrals", "fan_width", "tip_momentum", "velocity_fit"]

#: A margin closer than this (relative to dx) to a face is put on the face.
ON_FACE = 1e-12


@njit(cache=True)
def lemma_weight(tau, a, b):
    """Weight of Lemma 4.1: (tau/3)(a^2 + ab + b^2)/(a + b), 0 if a + b <= 0.

    Over Q = {t0 < t < t0 + tau, x0 < x < x0 + a + (b - a)(t - t0)/tau} the
    integral of a source linear in x that vanishes on the moving edge is
    ``lemma_weight(tau, a, b) * s(x0, t0 + tau/2)`` exactly.
    """
    total = a + b
    if not total > 0.0:
        return 0.0
    return tau / 3.0 * (a * a + a * b + b * b) / total


@njit(cache=True)
def classify(xi_old, xi_new, xi_c):
    """Case of (57)-(60): 1 (I) .. 4 (IV) for a margin moving from xi_old to xi_new.

    The margin cell is (xi_c - dx/2, xi_c + dx/2]; a margin on xi_c counts as
    being in the inner half, so u = 0 on the centre is case I.
    """
    if xi_old <= xi_c:
        return 1 if xi_new <= xi_c else 3
    return 2 if xi_new > xi_c else 4


@njit(cache=True)
def crossing(case, dt, xi_old, v, xi_c):
    """Wet duration dt~ of the face xi_c and its mid time t~ - t^n, (60), (76), (77)."""
    if case == 1:
        return 0.0, 0.0
    if case == 2:
        return dt, 0.5 * dt
    t_star = min(max((xi_c - xi_old) / v, 0.0), dt)
    if case == 3:
        return dt - t_star, 0.5 * (dt + t_star)
    return t_star, 0.5 * t_star


@njit(cache=True)
def wedge_fraction(xi_old, xi_c, d):
    """alpha (75): the part of the wedge (51) beyond xi_c; 0 if the margin is not."""
    if xi_old <= xi_c:
        return 0.0
    r = (xi_old - xi_c) / d
    return r * r


@njit(cache=True)
def margin_source_weights(case, dt, dt_t, xi_old, xi_new, xi_inner, xi_c):
    """omega of (66) at the inner node and of (68) at the crossed face xi_c (with 1/3)."""
    w_inner = lemma_weight(dt, xi_old - xi_inner, xi_new - xi_inner)
    if case == 1:
        w_c = 0.0
    elif case == 2:
        w_c = lemma_weight(dt, xi_old - xi_c, xi_new - xi_c)
    elif case == 3:
        w_c = dt_t / 3.0 * (xi_new - xi_c)
    else:
        w_c = dt_t / 3.0 * (xi_old - xi_c)
    return w_inner, w_c


@njit(cache=True)
def margin_fit(d, dx, w1, w2, two):
    """q(s) = a s + b s^2 with averages w1 over [d, d + dx] and w2 over [d + dx, d + 2 dx].

    s is the distance from the margin into the material.  With ``two`` False the
    fit is linear (b = 0) through w1 alone.  Returns (a, b).
    """
    s0, s1, s2 = d, d + dx, d + 2.0 * dx
    p1, q1 = 0.5 * (s0 + s1), (s0 * s0 + s0 * s1 + s1 * s1) / 3.0
    if not two:
        return w1 / p1, 0.0
    p2, q2 = 0.5 * (s1 + s2), (s1 * s1 + s1 * s2 + s2 * s2) / 3.0
    det = p1 * q2 - p2 * q1
    return (w1 * q2 - w2 * q1) / det, (p1 * w2 - p2 * w1) / det


@njit(cache=True)
def centroid(s0, dx, a, b):
    """Distance from the margin of the centroid of q(s) = a s + b s^2 on [s0, s0 + dx]."""
    s1 = s0 + dx
    mass = a * (s1**2 - s0**2) / 2.0 + b * (s1**3 - s0**3) / 3.0
    moment = a * (s1**3 - s0**3) / 3.0 + b * (s1**4 - s0**4) / 4.0
    return moment / mass if mass > 0.0 else s0 + 0.5 * dx


@njit(cache=True)
def locate(x_m, sigma, x0, dx):
    """Padded index P of the margin cell and the margin's distance d from its inner face.

    Padded centre P is at x0 + P dx.  A front lies in (x_P - dx/2, x_P + dx/2], a
    tail in [x_P - dx/2, x_P + dx/2); a margin on the inner face makes the inner
    cell the (full) margin cell, d = dx.
    """
    r = (x_m - x0) / dx
    if sigma > 0:
        P = int(math.ceil(r - 0.5))
        d = x_m - (x0 + (P - 0.5) * dx)
    else:
        P = int(math.floor(r + 0.5))
        d = (x0 + (P + 0.5) * dx) - x_m
    if d <= ON_FACE * dx:
        P -= sigma
        d = dx
    return P, d


@njit(cache=True)
def profile_fraction(a, b, d, beyond):
    """Part of q(s) = a s + b s^2 on [0, d] that lies within ``beyond`` of the margin.

    The content of a margin cell whose wet part is [0, d] (s from the margin)
    splits at the cell centre into the part nearer the margin (the alpha of (75)
    for this profile) and the rest.  Returns a value in [0, 1], or -1 if the
    profile holds no mass on [0, d].
    """
    total = a * d * d / 2.0 + b * d**3 / 3.0
    if not total > 0.0:
        return -1.0
    part = a * beyond * beyond / 2.0 + b * beyond**3 / 3.0
    return min(max(part / total, 0.0), 1.0)


# -- the dry-bed Riemann problem ------------------------------------------------------

@njit(cache=True)
def fan_width(tau, he, beta):
    """Width 3 sqrt(beta he) tau of the rarefaction of a finite-depth margin at age tau."""
    return 3.0 * math.sqrt(beta * he) * tau


@njit(cache=True)
def fan_primitives(xi, xi0, tau, he, ve, beta, acc):
    """Primitives H(xi), M(xi) of h and h v of the dry-bed Riemann solution.

    The state (he, ve) (outward velocity ve) fills xi < xi0 at age 0 and vacuum
    the rest; the frame accelerates with the uniform outward acceleration acc
    (gravity less friction), in which the solution is Ritter's: a centred fan
    between xi0 + (ve - c) tau and the margin xi0 + (ve + 2c) tau (c = sqrt(beta he)),
    with h = (R - eta)^2 / (9 beta), v = (R + 2 eta)/3, R = ve + 2c, eta the fan
    coordinate; lab velocities add acc tau, positions acc tau^2 / 2.  H and M are
    0 at the fan's back edge, so differences give the cell integrals.
    """
    c = math.sqrt(beta * he)
    R = ve + 2.0 * c
    shift = xi0 + 0.5 * acc * tau * tau
    xi1 = shift + (ve - c) * tau           # back edge of the fan
    w1 = 3.0 * c
    if tau <= 0.0:                         # age 0: the step itself
        H = he * (min(xi, xi0) - xi0)
        M = he * ve * (min(xi, xi0) - xi0)
    elif xi <= xi1:
        H = he * (xi - xi1)
        M = he * ve * (xi - xi1)
    else:
        eta = min((xi - shift) / tau, R)
        w = R - eta
        k = tau / (27.0 * beta)
        H = k * (w1**3 - w**3)
        M = k * ((R * w1**3 - 0.5 * w1**4) - (R * w**3 - 0.5 * w**4))
    return H, M + acc * tau * H


@njit(cache=True)
def fan_integrals(xi_a, xi_b, xi0, tau, he, ve, beta, acc):
    """Integrals of h and of h v (outward) over [xi_a, xi_b] of `fan_primitives`' solution."""
    Ha, Ma = fan_primitives(xi_a, xi0, tau, he, ve, beta, acc)
    Hb, Mb = fan_primitives(xi_b, xi0, tau, he, ve, beta, acc)
    return Hb - Ha, Mb - Ma


@njit(cache=True)
def tip_momentum(a, b, d, content, u_margin, beta, held=False):
    """Outward momentum of a margin cell whose material is a rarefaction tip.

    Behind a margin born at finite depth the Riemann invariant u + 2 sqrt(beta h)
    is the margin velocity (paper (8); docs/front_tracking.md, "Finite-depth
    margins"), so u = u_margin - 2 sqrt(beta h).  With h distributed as
    q(s) = a s + b s^2 on the wet part [0, d], scaled to hold `content` (an
    integral, h times length), the momentum is
    content u_margin - 2 sqrt(beta) int q^(3/2) (six-point Gauss quadrature).
    With `held` (friction can hold material at rest there) and u_margin >= 0, u is
    max(u_margin - 2 sqrt(beta h), 0): the invariant is carried by material that
    friction decelerates, which it stops but never turns back.
    """
    total = a * d * d / 2.0 + b * d**3 / 3.0
    if not (total > 0.0 and content > 0.0):
        return content * u_margin
    scale = content / total
    x = (-0.9324695142031521, -0.6612093864662645, -0.2386191860831969,
         0.2386191860831969, 0.6612093864662645, 0.9324695142031521)
    w = (0.1713244923791704, 0.3607615730481386, 0.4679139345726910,
         0.4679139345726910, 0.3607615730481386, 0.1713244923791704)
    # sqrt(q) is capped where friction stops the material: 2 sqrt(beta q) <= u_margin.
    cap = 0.5 * u_margin / math.sqrt(beta) if held and u_margin >= 0.0 and beta > 0.0 else math.inf
    acc = 0.0
    for k in range(6):
        s = 0.5 * d * (x[k] + 1.0)
        q = max(scale * (a * s + b * s * s), 0.0)
        acc += w[k] * q * min(math.sqrt(q), cap)
    return content * u_margin - 2.0 * math.sqrt(beta) * 0.5 * d * acc


@njit(cache=True)
def velocity_fit(h, m, P, sigma, count, d, dx, a, b, h_dry):
    """Outward velocity u at the margin and du/ds, fitted over `count` inner cells.

    The inner cells are P - sigma, P - 2 sigma, ... of the averages h, m (m in
    the lab frame).  A cell velocity m/h is u at the cell's h-weighted centroid
    (from q(s) = a s + b s^2), not its centre: where h = O(dx) the difference is
    O(dx), which makes the paper's (53) first order there.  Near the margin the
    error of m/h grows like 1/h, so the straight line u + s du/ds is fitted by
    least squares with weights h^3, which lets the deeper cells dominate.
    Returns (nan, nan) when fewer than two cells hold material.
    """
    sw = sc = su = scc = scu = 0.0
    used = 0
    for k in range(count):
        j = P - (k + 1) * sigma
        hk = h[j]
        if hk > h_dry:
            uk = sigma * m[j] / hk
            ck = centroid(d + k * dx, dx, a, b)
            w = hk * hk * hk
            sw += w
            sc += w * ck
            su += w * uk
            scc += w * ck * ck
            scu += w * ck * uk
            used += 1
    if used < 2:
        return math.nan, math.nan
    det = sw * scc - sc * sc
    if not det > 0.0:
        return math.nan, math.nan
    u_s = (sw * scu - sc * su) / det
    return (su - u_s * sc) / sw, u_s
