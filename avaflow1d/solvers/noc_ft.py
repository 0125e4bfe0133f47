"""NOC with front tracking of both vacuum margins (SPEC section 5, paper (50)-(77)).

The interior is the `Noc` scheme unchanged.  The backend keeps the positions of
the front and the tail and, in every staggered substep, replaces the NT update
of the two new cells around each margin by the tracking update (72)-(74):
the margin cell holds a wedge (51) that vanishes at the margin, the margin moves
with a velocity fitted to its inner neighbours, and the flux and source through
the face the margin may cross are integrated exactly over the part of the step
the face is wet (cases I-IV, weights (66), (68) with 1/3, values (70)-(71)).

The tail is the mirror image of the front.  The code handles both with one
routine written in the *outward frame* xi = sigma x (sigma = +1 at the front,
-1 at the tail), where the margin moves towards larger xi; in that frame mass
flux and momentum are multiplied by sigma, the momentum flux is unchanged and
the driving acceleration changes sign.  See docs/front_tracking.md for the
cases, the repairs made to the paper's recipe and the measured figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationFailed, StepRejected
from ..exact.cap import SimilarityCap
from ..physics.flux import velocity
from ..scene.schema import Key
from .base import Observation
from .noc import CFL_LIMIT, Noc, NocState, resistance, threshold_friction
from .reconstruct import one_sided_quadratic, weno2

__all__ = ["NocFt", "NocFtState", "lemma_weight", "classify", "crossing", "wedge_fraction",
           "margin_fit", "margin_source_weights", "velocity_fit", "centroid"]

#: A margin closer than this (relative to dx) to a face is put on the face.
_ON_FACE = 1e-12
#: The tracking update needs the margin cells this many cells apart (two full cells
#: between them: each margin's velocity fit and one-sided slope has inner cells of its
#: own); a shorter avalanche is advanced as a similarity cap (`NocFt._short_step`).
_MIN_CELLS = 3


@dataclass(frozen=True)
class NocFtState(NocState):
    """`NocState` plus the tracked margins.

    Attributes
    ----------
    x_front, x_tail : float
        Margin positions.
    u_front, u_tail : float
        Margin velocities at this time (fitted to the inner cells, SPEC 5.2).
    """

    x_front: float = math.nan
    x_tail: float = math.nan
    u_front: float = math.nan
    u_tail: float = math.nan


def _boundary_message(side, x, edge, when=""):
    return (f"the tracked {side} reached x = {x:.6g}, beyond the domain boundary x = {edge:.6g}{when}: "
            f"noc-ft has no outflow for a tracked margin; enlarge the domain")


# -- pure kernels (outward frame: the margin moves towards larger xi) ---------------

def lemma_weight(tau, a, b):
    """Weight of Lemma 4.1: (tau/3)(a^2 + ab + b^2)/(a + b).

    Over Q = {t0 < t < t0 + tau, x0 < x < x0 + a + (b - a)(t - t0)/tau} the
    integral of a source linear in x that vanishes on the moving edge is
    ``lemma_weight(tau, a, b) * s(x0, t0 + tau/2)`` exactly.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    total = a + b
    with np.errstate(invalid="ignore", divide="ignore"):
        w = tau / 3.0 * (a * a + a * b + b * b) / np.where(total > 0.0, total, 1.0)
    return np.where(total > 0.0, w, 0.0)


def classify(xi_old, xi_new, xi_c):
    """Case of (57)-(60): 1 (I) .. 4 (IV) for a margin moving from xi_old to xi_new.

    The margin cell is (xi_c - dx/2, xi_c + dx/2]; a margin on xi_c counts as
    being in the inner half, so u = 0 on the centre is case I.
    """
    if xi_old <= xi_c:
        return 1 if xi_new <= xi_c else 3
    return 2 if xi_new > xi_c else 4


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


def wedge_fraction(xi_old, xi_c, d):
    """alpha (75): the part of the wedge (51) beyond xi_c; 0 if the margin is not."""
    if xi_old <= xi_c:
        return 0.0
    return ((xi_old - xi_c) / d) ** 2


def margin_source_weights(case, dt, dt_t, xi_old, xi_new, xi_inner, xi_c):
    """omega of (66) at the inner node and of (68) at the crossed face xi_c."""
    w_inner = float(lemma_weight(dt, xi_old - xi_inner, xi_new - xi_inner))
    if case == 1:
        w_c = 0.0
    elif case == 2:
        w_c = float(lemma_weight(dt, xi_old - xi_c, xi_new - xi_c))
    elif case == 3:
        w_c = dt_t / 3.0 * (xi_new - xi_c)
    else:
        w_c = dt_t / 3.0 * (xi_old - xi_c)
    return w_inner, w_c


def margin_fit(d, dx, w1, w2=None):
    """q(s) = a s + b s^2 with averages w1 over [d, d + dx] and w2 over [d + dx, d + 2 dx].

    s is the distance from the margin into the material.  Without w2 the fit is
    linear (b = 0).

    Returns
    -------
    a, b : float
    """
    s0, s1, s2 = d, d + dx, d + 2.0 * dx
    p1, q1 = 0.5 * (s0 + s1), (s0 * s0 + s0 * s1 + s1 * s1) / 3.0
    if w2 is None:
        return w1 / p1, 0.0
    p2, q2 = 0.5 * (s1 + s2), (s1 * s1 + s1 * s2 + s2 * s2) / 3.0
    det = p1 * q2 - p2 * q1
    return (w1 * q2 - w2 * q1) / det, (p1 * w2 - p2 * w1) / det


def centroid(s0, dx, a, b):
    """Distance from the margin of the centroid of q(s) = a s + b s^2 on [s0, s0 + dx]."""
    s1 = s0 + dx
    mass = a * (s1**2 - s0**2) / 2.0 + b * (s1**3 - s0**3) / 3.0
    moment = a * (s1**3 - s0**3) / 3.0 + b * (s1**4 - s0**4) / 4.0
    return moment / mass if mass > 0.0 else s0 + 0.5 * dx


def velocity_fit(h, m, cells, d, dx, a, b, h_dry):
    """Outward velocity u at the margin and du/ds, fitted over the given inner cells.

    A cell velocity m/h is u at the cell's h-weighted centroid (not its centre:
    SPEC 5.1 found (53) with centres first order where h = O(dx)); near the
    margin its error grows like 1/h, so the straight line u + s du/ds is fitted by
    least squares with weights h^3, which lets the deeper cells dominate.

    Parameters
    ----------
    h, m : ndarray
        Averages (m in the outward frame).
    cells : ndarray of int
        Indices of the inner cells, nearest first.
    d, dx : float
        Margin's distance from the margin cell's inner face; cell width.
    a, b : float
        The profile q(s) = a s + b s^2 that gives the centroids.

    Returns
    -------
    u, u_s : float
        NaN when fewer than two cells hold material.
    """
    hh, mm = h[cells], m[cells]
    ok = hh > h_dry
    if np.count_nonzero(ok) < 2:
        return math.nan, math.nan
    uu = mm[ok] / hh[ok]
    cs = np.array([centroid(d + k * dx, dx, a, b) for k in range(len(cells))])[ok]
    w = hh[ok] ** 3
    sw, sc, su = w.sum(), (w * cs).sum(), (w * uu).sum()
    scc, scu = (w * cs * cs).sum(), (w * cs * uu).sum()
    det = sw * scc - sc * sc
    if not det > 0.0:
        return math.nan, math.nan
    u_s = (sw * scu - sc * su) / det
    return (su - u_s * sc) / sw, u_s


@dataclass(frozen=True)
class _Margin:
    """One margin at the start of a substep, in its outward frame.

    P is the padded index of the margin cell (as in the `_Stage` arrays), xi and
    xi_c the margin and the cell centre, d the margin's distance from the cell's
    inner face, u its outward velocity, u_s = du/ds (s the distance into the
    material), slope_h and curv_h the a, b of the profile q(s) = a s + b s^2 fitted
    to the two inner cells (slope_h = -dh/dxi at the margin), inner the number of
    full cells available for that fit.
    """

    sigma: int
    P: int
    xi: float
    xi_c: float
    d: float
    u: float
    u_s: float
    slope_h: float
    inner: int
    curv_h: float = 0.0


class NocFt(Noc):
    """NOC scheme with both vacuum margins tracked (SPEC section 5)."""

    name = "noc-ft"
    description = "NOC staggered scheme with front tracking of the front and tail (Tai et al. 2002, sec. 4)"
    OPTIONS = tuple(k for k in Noc.OPTIONS if k.name not in ("vacuum", "h_min", "margin_threshold")) + (
        Key("near_margin", "choice", "quadratic", "Slope in the cell next to a margin cell: one-sided "
            "quadratic (second order there), the quadratic anchored at the margin, a one-sided "
            "difference, the paper's linear WENO, or the interior reconstruction.",
            choices=("quadratic", "anchored", "linear", "weno2", "interior")),
        Key("margin_momentum", "choice", "extrapolated", "Momentum of a margin cell after each "
            "substep: h u with u extrapolated from the inner cells to the wedge's centroid "
            "(SPEC 5.1), or as computed by the conservative update.",
            choices=("extrapolated", "conserved")),
        Key("velocity_cells", "int", 4, "Inner cells over which the margin velocity is fitted "
            "(linear in the distance, weighted by h^3).", minimum=2, maximum=12),
        Key("source_quadrature", "choice", "lemma", "Sources in the two cells at a margin: the "
            "paper's Lemma 4.1 weights (66), (68), or the time integral of the mass in each cell "
            "(exact per unit mass for a uniform acceleration).", choices=("lemma", "mass")),
        Key("face_value", "choice", "fit", "h at the crossed face (70): from the margin cell's "
            "wedge (51) or from the profile fitted to the inner cells.", choices=("fit", "wedge")),
        Key("empty_fraction", "number", 0.02, "A new margin cell narrower than this fraction of dx "
            "hands its content to its inner neighbour (the margin itself does not move).",
            minimum=0.0, maximum=0.5),
    )
    OUTPUTS = {
        "u_front": ("velocity of the tracked front", "velocity"),
        "u_tail": ("velocity of the tracked tail", "velocity"),
    }

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        lo, hi = problem.initial.support
        self.h_min = 0.0
        self.margin_threshold = 0.0
        # A release without vacuum on both sides (a Riemann jump, a dam break) has
        # no pair of margins to track: it runs as plain `noc`, which reports its
        # margins by threshold; u_front and u_tail are NaN.
        self._plain = None
        self._margin_cache = None
        if not (np.isfinite(lo) and np.isfinite(hi)):
            own = {k.name for k in Noc.OPTIONS}
            self._plain = Noc(problem, **{k: v for k, v in self.options.items() if k in own and v is not None})

    # -- geometry ------------------------------------------------------------------
    def _x0(self, parity):
        """Position of padded centre 0; padded centre P is at x0 + P dx."""
        return self.problem.x_min - (0.5 + 0.5 * parity) * self.dx

    def _locate(self, x_m, sigma, parity):
        """Padded index of the margin cell and the margin's distance d from its inner face."""
        dx, x0 = self.dx, self._x0(parity)
        r = (x_m - x0) / dx
        if sigma > 0:   # front: x in (x_P - dx/2, x_P + dx/2]
            P = math.ceil(r - 0.5)
            d = x_m - (x0 + (P - 0.5) * dx)
        else:           # tail: x in [x_P - dx/2, x_P + dx/2)
            P = math.floor(r + 0.5)
            d = (x0 + (P + 0.5) * dx) - x_m
        if d <= _ON_FACE * dx:  # on the inner face: the inner cell is the (full) margin cell
            P -= sigma
            d = dx
        return P, d

    def _margin(self, h, m, x_m, sigma, parity, other_P):
        """Margin cell, d and the fitted velocity (SPEC 5.2, V2) from padded-index arrays."""
        dx = self.dx
        P, d = self._locate(x_m, sigma, parity)
        x0 = self._x0(parity)
        inner = max(0, min(2, sigma * (P - other_P) - 1))
        i1, i2 = P - sigma, P - 2 * sigma
        ah = bh = 0.0
        if inner >= 1:
            ah, bh = margin_fit(d, dx, h[i1], h[i2] if inner == 2 else None)
        cells = min(self.options["velocity_cells"], max(sigma * (P - other_P) - 1, 0))
        u = u_s = math.nan
        if inner == 2 and ah > 0.0 and cells >= 2:
            u, u_s = velocity_fit(h, sigma * m, P - sigma * np.arange(1, cells + 1), d, dx, ah, bh,
                                  self.h_dry)
        if not (math.isfinite(u) and math.isfinite(u_s)):
            # A short avalanche or no usable profile: nearest material, no gradient.
            j = i1 if inner >= 1 else P
            u = sigma * float(velocity(np.array(h[j]), np.array(m[j]), self.h_dry))
            u_s = 0.0
        if not ah > 0.0:
            ah = 2.0 * h[P] * dx / (d * d)
        xi = sigma * x_m
        return _Margin(sigma, P, xi, sigma * (x0 + P * dx), d, u, u_s, ah, inner, bh)

    def _margins(self, state):
        """The front and the tail of `state` (`_Margin`), computed once per state.

        Every hook of a substep asks for them; states are not changed once made,
        so the last answer is kept with the state it belongs to.
        """
        cached = self._margin_cache
        if cached is not None and cached[0] is state:
            return cached[1]
        margins = self._compute_margins(state)
        self._margin_cache = (state, margins)
        return margins

    def _compute_margins(self, state):
        h = np.concatenate([[0.0], state.h, [0.0]])
        m = np.concatenate([[0.0], state.m, [0.0]])
        P_front, _ = self._locate(state.x_front, 1, state.parity)
        P_tail, _ = self._locate(state.x_tail, -1, state.parity)
        if P_front - P_tail < _MIN_CELLS:
            raise ValueError("a short avalanche has no margin cells of its own (see _short)")
        front = self._margin(h, m, state.x_front, 1, state.parity, P_tail)
        tail = self._margin(h, m, state.x_tail, -1, state.parity, P_front)
        return front, tail

    def _acceleration(self, mg):
        """Outward acceleration of the margin: drive - beta dh/dxi - friction (54)."""
        x = np.array([mg.sigma * mg.xi])
        c = self.physics.coefficients(x)
        drive = mg.sigma * float(c.drive[0]) + float(c.beta_act[0]) * mg.slope_h
        if c.resist is None:
            return drive
        r = float(resistance(c, np.abs(np.array([mg.u])))[0])
        if mg.u == 0.0:
            return math.copysign(max(abs(drive) - r, 0.0), drive)
        return drive - math.copysign(r, mg.u)

    # -- protocol --------------------------------------------------------------------
    def step(self, state, dt):
        if self._plain is not None:
            return self._plain.step(state, dt)
        return super().step(state, dt)

    def initial_state(self):
        if self._plain is not None:
            return self._plain.initial_state()
        p = self.problem
        h, m = p.initial.cell_averages(p.edges)
        tail, front = (float(v) for v in p.initial.support)
        state = NocFtState(h, m, 0, x_front=front, x_tail=tail)
        return self._tidy(state, reset=False)

    def max_step(self, state):
        if self._plain is not None:
            return self._plain.max_step(state)
        return 2.0 * self.problem.cfl * self.dx / max(self._max_speed(state), 1e-300)

    def _max_speed(self, state):
        speed = super()._max_speed(state)
        return max(speed, abs(state.u_front), abs(state.u_tail))

    def observe(self, state):
        if self._plain is not None:
            obs = self._plain.observe(state)   # margins by threshold, as noc reports them
            obs.scalars = {"u_front": math.nan, "u_tail": math.nan}
            return obs
        assert state.parity == 0
        return Observation(state.h.copy(), state.m.copy(), state.x_front, state.x_tail,
                           state.inflow_left, state.inflow_right,
                           scalars={"u_front": state.u_front, "u_tail": state.u_tail})

    def check(self, state, t):
        super().check(state, t)
        if self._plain is not None:
            return
        for name, x in (("front", state.x_front), ("tail", state.x_tail)):
            if not math.isfinite(x):
                raise SimulationFailed(f"the {name} position is not finite at t = {t:.6g}", time=t)
        self._check_room(state, t)

    def _check_room(self, state, t=None):
        """A margin must stay inside the domain: noc-ft has no outflow for a tracked margin."""
        p = self.problem
        when = "" if t is None else f" at t = {t:.6g}"
        for side, x, edge, beyond in (("front", state.x_front, p.x_max, state.x_front > p.x_max),
                                      ("tail", state.x_tail, p.x_min, state.x_tail < p.x_min)):
            if beyond:
                raise SimulationFailed(_boundary_message(side, x, edge, when), time=t,
                                       where=f"{side}, x = {x:.6g}")

    # -- the substep -------------------------------------------------------------------
    def _substep(self, state, dt):
        self._check_room(state)
        if self._short(state):
            return self._short_step(state, dt)
        return self._correct(self._predict(state, dt), dt)

    def _short(self, state):
        P_front, _ = self._locate(state.x_front, 1, state.parity)
        P_tail, _ = self._locate(state.x_tail, -1, state.parity)
        return P_front - P_tail < _MIN_CELLS

    def _short_step(self, state, dt):
        """An avalanche within three cells, advanced as the parabolic similarity cap.

        With margin cells adjacent (or one) the wedges (51) and the fits have no
        inner cells.  The content is then taken as the cap (SPEC 2.2) of the same
        mass, margins and margin velocities: its centre moves with the mean
        velocity under the mean driving and friction, its half length g with
        g'' = 3 beta M / (2 g^2) (24)-(26); its exact cell averages on the new grid,
        scaled to the mass to rounding, are the new state.  Mass is exact and h >= 0;
        once the cap covers more cells the tracking update takes over.
        """
        dx = self.dx
        mass = float(state.h.sum()) * dx
        centre = 0.5 * (state.x_front + state.x_tail)
        g = 0.5 * (state.x_front - state.x_tail)
        u = float(state.m.sum()) * dx / mass
        spread = 0.5 * (state.u_front - state.u_tail)
        c = self.physics.coefficients(np.array([centre]))
        limit = 0.0 if c.resist is None else float(resistance(c, np.abs(np.array([u])))[0])
        u_new = float(threshold_friction(u + dt * float(c.drive[0]), dt * limit))
        g_mid = g + 0.5 * dt * spread
        spread_new = spread + dt * 1.5 * float(c.beta_act[0]) * mass / max(g_mid, 1e-3 * dx) ** 2
        g_new = g + 0.5 * dt * (spread + spread_new)
        if g_new < 0.05 * dx:   # explicit steps may overshoot the turning point of a contraction
            g_new, spread_new = 0.05 * dx, max(spread_new, 0.0)
        centre_new = centre + 0.5 * dt * (u + u_new)
        parity = 1 - state.parity
        p = self.problem
        edges = p.x_min - 0.5 * parity * dx + dx * np.arange(p.cells + parity + 1)
        # m is linear in (u, g'): the cap with u = 0, g' = 1 gives the eta-moment.
        h, moment = SimilarityCap(0.0, 0.0, mass, centre_new, g_new, 0.0, 1.0).cell_averages(edges, 0.0)
        m = u_new * h + spread_new * moment
        scale = mass / (float(h.sum()) * dx)
        return NocFtState(h * scale, m * scale, parity, state.inflow_left, state.inflow_right,
                          x_front=centre_new + g_new, x_tail=centre_new - g_new,
                          u_front=u_new + spread_new, u_tail=u_new - spread_new)

    def _reconstruct(self, state, hp, mp):
        dh, dm, ch, cm = super()._reconstruct(state, hp, mp)
        front, tail = self._margins(state)
        h, m = hp[1:-1], mp[1:-1]
        outside = np.ones(len(h), bool)
        outside[tail.P + 1:front.P] = False
        for arr in (dh, dm, ch, cm):
            if arr is not None:
                arr[outside] = 0.0          # margin cells and vacuum: the tracking update only
        for mg, other in ((front, tail), (tail, front)):
            i1 = mg.P - mg.sigma
            room = mg.sigma * (i1 - other.P) - 1   # full cells behind i1, up to the other margin cell
            for w, d_, c_, sign in ((h, dh, ch, 1.0), (m, dm, cm, mg.sigma)):
                old = (d_[i1], 0.0 if c_ is None else c_[i1])
                slope, curv = self._near_margin(w, i1, mg, room, sign, old)
                d_[i1] = slope
                if c_ is not None:
                    c_[i1] = curv
        return dh, dm, ch, cm

    def _near_margin(self, w, i1, mg, room, sign, interior):
        """Slope and curvature in the cell next to a margin cell (option ``near_margin``).

        The interior stencil of that cell contains the wedge's average, which is
        not a sample of a smooth profile: the paper's linear WENO, the interior
        slope and a one-sided difference are first order there (SPEC 5.1).  The
        one-sided quadratic slope (3 w_1 - 4 w_2 + w_3)/2, exact for the
        quadratic profile at a margin, restores second order; ``anchored`` uses the
        quadratic vanishing at the margin through the two inner cells' averages.
        """
        s, dx = mg.sigma, self.dx
        mode = self.options["near_margin"]
        if room <= 0:
            return 0.0, 0.0          # a lone cell between two margin cells: constant
        if mode == "interior":
            return interior
        if mode == "weno2":
            return float(weno2(w[i1 - 1:i1 + 2])[0]), 0.0
        if mode == "anchored":
            qa, qb = margin_fit(mg.d, dx, sign * w[i1], sign * w[i1 - s])
            return -sign * s * (qa + 2.0 * qb * (mg.d + 0.5 * dx)) * dx, sign * qb * dx * dx
        if mode == "linear" or room == 1:
            return s * (w[i1] - w[i1 - s]), 0.0
        return (s * one_sided_quadratic(w[i1], w[i1 - s], w[i1 - 2 * s]),
                w[i1] - 2.0 * w[i1 - s] + w[i1 - 2 * s])

    def _predict(self, state, dt):
        stage = super()._predict(state, dt)
        front, tail = self._margins(state)
        hs, ms = stage.hs.copy(), stage.ms.copy()
        # Fluxes at the margin cells' centres come from the tracking update only.
        hs[front.P:] = 0.0
        ms[front.P:] = 0.0
        hs[:tail.P + 1] = 0.0
        ms[:tail.P + 1] = 0.0
        return replace(stage, hs=hs, ms=ms)

    def _new_contents(self, stage, a, b):
        hc, mc = super()._new_contents(stage, a, b)
        parity = stage.state.parity
        for mg in self._margins(stage.state):
            s, P = mg.sigma, mg.P
            alpha = self._fraction(mg)
            i1 = P - s
            inner = P - parity if s < 0 else P - 1 - parity     # new index of the inner cell
            outer = P - 1 - parity if s < 0 else P - parity
            hc[inner] = 0.5 * stage.h[i1] + s * 0.125 * stage.dh[i1] + (1.0 - alpha) * stage.h[P]
            mc[inner] = 0.5 * stage.m[i1] + s * 0.125 * stage.dm[i1] + (1.0 - alpha) * stage.m[P]
            if 0 <= outer < len(hc):        # absent when the margin cell straddles a boundary
                hc[outer] = alpha * stage.h[P]
                mc[outer] = alpha * stage.m[P]
        return hc, mc

    def _finish(self, stage, dt, new, fluxes):
        held = self._held_inner_nodes(stage, fluxes, new)
        if held:
            again = self._hold_inner_nodes(stage, dt, held)
            if again is not None:
                return again
        state = stage.state
        parity = state.parity
        h_new, m_new = new.h.copy(), new.m.copy()
        front, tail = self._margins(state)
        out = {}
        for mg in (front, tail):
            out[mg.sigma] = self._track(stage, fluxes, dt, mg)
        # Everything beyond the new margin cells is vacuum.
        lo = out[-1]["margin_new"]
        hi = out[1]["margin_new"]
        for s, r in out.items():
            for idx, (hv, mv) in r["cells"].items():
                if 0 <= idx < len(h_new):
                    h_new[idx], m_new[idx] = hv, mv
                elif hv != 0.0:   # the margin would leave the grid (it is in a straddling cell)
                    p = self.problem
                    raise SimulationFailed(_boundary_message("front" if s > 0 else "tail", r["x"],
                                                             p.x_max if s > 0 else p.x_min),
                                           where=f"x = {r['x']:.6g}")
        if not (0 <= lo and hi < len(h_new)):
            raise SimulationFailed(_boundary_message("front" if hi >= len(h_new) else "tail",
                                                     out[1]["x"] if hi >= len(h_new) else out[-1]["x"],
                                                     self.problem.x_max if hi >= len(h_new) else self.problem.x_min))
        h_new[hi + 1:] = 0.0
        m_new[hi + 1:] = 0.0
        h_new[:lo] = 0.0
        m_new[:lo] = 0.0
        # Margins stay inside the domain, so nothing crosses a boundary: the NT
        # boundary terms, which assume NT contents in the boundary cells, do not apply.
        # Resting splits (docs/rest.md): the NT corrector's are valid in every cell it
        # formed, up to and including the one next to the inner new margin cell;
        # the two new cells at each margin are the tracking update's, and only a
        # margin at rest leaves one for its inner new cell (`_resting_margin`).
        rest = np.full(len(h_new), np.nan) if new.rest is None else new.rest.copy()
        rest[:max(out[-1]["inner"] + 1, 0)] = np.nan
        rest[max(out[1]["inner"], 0):] = np.nan
        for r in out.values():
            if r["rest"] is not None and 0 <= r["inner"] < len(rest):
                rest[r["inner"]] = r["rest"]
        if np.isnan(rest).all():
            rest = None
        tracked = NocFtState(h_new, m_new, 1 - parity, state.inflow_left, state.inflow_right,
                             rest, x_front=out[1]["x"], x_tail=out[-1]["x"],
                             u_front=out[1]["u"], u_tail=out[-1]["u"])
        return self._tidy(tracked, reset=True)

    def _held_inner_nodes(self, stage, fluxes, new):
        """Inner nodes of resting margins whose predicted momentum alone is not 0.

        The predictor's threshold (44)-(47) judges a cell by its own slope over
        half a step; the corrector's judges each new cell by the whole step's flux
        difference and gravity (SPEC 6.4).  At the inner cell of a resting margin
        (on a slope steeper than delta the deposit is held by its pressure
        gradient, which the two measure differently) the predictor may give the
        node a small momentum while friction holds the new cell on its far side:
        mass then crosses the node and both cells around it end at rest -- mass
        moving without momentum, a creep that dies away only slowly (problem 3 at
        360 cells: 8.6e-5 relative L1 from t = 24 to 240, docs/rest.md).

        Returns
        -------
        list of tuple
            (i1, inner_new, other, margin) for each margin whose material is at
            rest (no momentum in the margin cell and the inner cells) and whose inner
            node i1 has a predicted momentum while the NT new cell `other` beyond
            it (index in the new state) was held; `_hold_inner_nodes` retries those.
        """
        parity = stage.state.parity
        found = []
        for mg in self._margins(stage.state):
            s, P = mg.sigma, mg.P
            i1 = P - s
            inner_new = P - parity if s < 0 else P - 1 - parity
            other = inner_new - s
            if (mg.u == 0.0 and mg.u_s == 0.0 and stage.m[P] == 0.0 and stage.m[i1] == 0.0
                    and fluxes.ms[i1] != 0.0 and 0 <= other < len(new.m) and new.m[other] == 0.0):
                found.append((i1, inner_new, other, mg))
        return found

    def _hold_inner_nodes(self, stage, dt, held):
        """The substep again with no momentum at the given inner nodes, if friction holds.

        A cell at rest at t^n whose material is at rest at t^{n+1} on both sides
        of its node (both new cells it is split into keep m = 0 under the
        threshold) did not move during the step, so its mid-step momentum is 0.
        The corrector is rerun with that value (it is conservative as it stands);
        the result stands only if it confirms itself: the margin is held
        (`_resting_margin`, margin in place) and the new cell beyond the node still
        has m = 0.  Otherwise the first result is kept (None is returned).  Each
        retry zeroes at least one more of the two inner nodes, so it ends.
        """
        ms = stage.ms.copy()
        for i1, *_ in held:
            ms[i1] = 0.0
        again = self._correct(replace(stage, ms=ms), dt)
        for _, inner_new, other, mg in held:
            x = again.x_front if mg.sigma > 0 else again.x_tail
            if not (again.rest is not None and math.isfinite(again.rest[inner_new])
                    and again.m[other] == 0.0 and x == mg.sigma * mg.xi):
                return None
        return again

    def _track(self, stage, fluxes, dt, mg):
        """The update (72)-(74) of the two new cells around one margin.

        A margin whose material is at rest is first tried as staying where it is
        (`_resting_margin`); only if friction does not hold it does it move with
        its fitted velocity and acceleration (54), (55).
        """
        held = self._resting_margin(stage, fluxes, dt, mg)
        if held is not None:
            return held
        dx = self.dx
        acc = self._acceleration(mg)
        v = mg.u + 0.5 * dt * acc
        if abs(v) * dt > CFL_LIMIT * dx:
            raise StepRejected(0.9 * CFL_LIMIT * dx / abs(v),
                               f"margin Courant number {abs(v) * dt / dx:.3f} > {CFL_LIMIT}")
        return self._margin_update(stage, fluxes, dt, mg, v, acc, self._fraction(mg))

    def _resting_margin(self, stage, fluxes, dt, mg):
        """The update of a margin at rest, or None if its material is not at rest.

        The margin's material is at rest when the inner cells and the margin cell
        have no momentum (so the fitted u and du/ds are 0) and no mass crosses the
        inner node.  The update (72)-(74) is then taken with the margin fixed
        (v = 0, no acceleration: case I or II); it stands if the Coulomb threshold
        leaves both new cells with m = 0 exactly -- the same cell-integrated test
        that holds every interior cell, here with the pressure at the inner node
        (case I) or at the face (case II) as the driving force.  The point-wise
        acceleration (54) at the margin is not used: for a resting deposit its
        fitted h_x is not a property of the material (the profile at a stopped
        front need not be smooth), and it would move the margin of material that
        friction holds.

        Resting margins are split like resting interior cells (SPEC 6.4, item 2;
        docs/rest.md).  The inner new cell is made of two known parts, p_in from the
        inner cell and p_out from the margin cell; its stored slope 4 (p_out - p_in)
        (with the outward sign) hands p_out back to the margin's side next substep:
        as the inner cell's half (the new margin cell was the outer one, case II now
        and case I next) or, when the inner new cell becomes the margin cell (case I
        now, II next), as the part alpha beyond its centre in place of the fitted
        profile's.  The deposit then repeats itself every two substeps to rounding,
        with the margin where it stopped.  Mass is kept (the parts add up to the
        contents) and every part is >= 0.

        Returns
        -------
        dict or None
            As `_margin_update`, with ``"rest"`` the slope to store for the inner
            new cell.
        """
        s, P = mg.sigma, mg.P
        i1 = P - s
        if not (mg.u == 0.0 and mg.u_s == 0.0 and stage.m[P] == 0.0 and stage.m[i1] == 0.0
                and fluxes.ms[i1] == 0.0):
            return None
        alpha = self._fraction(mg)
        stored = stage.state.rest
        h_P = stage.h[P]
        if mg.xi > mg.xi_c and stored is not None and math.isfinite(stored[P - 1]) and h_P > 0.0:
            # The margin cell was formed at rest from the inner cell's half and the
            # old margin cell (case I): its outer part is exactly that margin cell.
            outer = min(max(0.5 * h_P + s * 0.125 * stored[P - 1], 0.0), h_P)
            alpha = outer / h_P
        r = self._margin_update(stage, fluxes, dt, mg, 0.0, 0.0, alpha)
        if any(mv != 0.0 for _, mv in r["cells"].values()):
            return None                   # friction does not hold it: the margin moves
        p_in, p_out = r["parts"]
        r["rest"] = s * 4.0 * (p_out - p_in)
        return r

    def _margin_update(self, stage, fluxes, dt, mg, v, acc, alpha):
        """(72)-(74) for a margin moving with speed v and acceleration acc (outward).

        Parameters
        ----------
        alpha : float
            Part (75) of the margin cell's content beyond its centre.

        Returns
        -------
        dict
            ``x``, ``u`` the new margin position and velocity, ``case``,
            ``margin_new`` and ``inner`` the new indices of the margin cell and of
            the inner new cell, ``cells`` the new (h, m) by index, ``parts`` the
            inner new cell's content from the inner cell and from the margin cell
            (they add up to it when no flux crosses), ``rest`` None.
        """
        dx, lam = self.dx, dt / self.dx
        s, P = mg.sigma, mg.P
        parity = stage.state.parity
        i1 = P - s
        cc = stage.coef["centre"]
        xi_new = mg.xi + v * dt
        case = classify(mg.xi, xi_new, mg.xi_c)
        dt_t, tau = crossing(case, dt, mg.xi, v, mg.xi_c)
        xi_inner = mg.xi_c - dx                    # centre of the inner neighbour, outward frame
        w_inner, w_c = margin_source_weights(case, dt, dt_t, mg.xi, xi_new, xi_inner, mg.xi_c)

        # Value at the crossed face (70), (71), velocity extrapolated in time and space (5.2).
        h_P, m_P = stage.h[P], s * stage.m[P]
        slope_w = 2.0 * h_P * dx / (mg.d * mg.d)
        s_face = max(mg.xi + v * tau - mg.xi_c, 0.0)
        if self.options["face_value"] == "fit":
            ah, bh = mg.slope_h, mg.curv_h
            h_t = max(ah * s_face + bh * s_face * s_face, 0.0) if case != 1 else 0.0
        else:
            h_t = slope_w * s_face if case != 1 else 0.0
        u_t = mg.u + tau * acc + s_face * mg.u_s
        m_t = h_t * u_t
        c_face = cc.take(slice(P, P + 1))
        beta_face = float(c_face.beta_act[0])
        f_t = m_t * u_t + 0.5 * beta_face * h_t * h_t
        drive_face = s * float(c_face.drive[0])
        # The interior predictor at the inner node (the lemma's node).
        hs1, ms1 = fluxes.hs[i1], fluxes.ms[i1]
        us1 = float(velocity(np.array(hs1), np.array(ms1), self.h_dry))
        fh1 = s * fluxes.fh[i1]
        fm1 = fluxes.fh[i1] * us1 + 0.5 * stage.beta[i1] * hs1 * hs1
        c1 = cc.take(slice(i1, i1 + 1))
        drive1 = s * float(c1.drive[0])

        half_h = 0.5 * stage.h[i1] + s * 0.125 * stage.dh[i1]
        half_m = s * 0.5 * stage.m[i1] + 0.125 * stage.dm[i1]
        h_in = half_h + (1.0 - alpha) * h_P + lam * fh1 - dt_t / dx * m_t
        h_out = alpha * h_P + dt_t / dx * m_t
        if self.options["source_quadrature"] == "lemma":
            # (64)-(69): exact for a source linear in x that vanishes on the margin.
            src_in = (w_inner * hs1 * drive1 - w_c * h_t * drive_face) / dx
            src_out = w_c * h_t * drive_face / dx
            res_in = (w_inner * hs1, w_c * h_t)
            res_out = w_c * h_t / dx
        else:
            # Time integrals of the mass in the two parts of the margin region: the
            # material near a margin stays there, so its force per unit mass must be
            # exact for a uniform acceleration whatever the profile's shape.
            total = 0.5 * dt * (half_h + h_P + h_in + h_out)
            outer = {1: 0.0, 2: 0.5 * dt * (alpha * h_P + h_out), 3: dt_t * h_out / 3.0,
                     4: dt_t * alpha * h_P / 3.0}[case]
            src_in = (total - outer) * drive1
            src_out = outer * drive_face
            res_in = (total - outer, 0.0)
            res_out = outer
        m_in = half_m + (1.0 - alpha) * m_P + lam * fm1 - dt_t / dx * f_t + src_in
        m_out = alpha * m_P + dt_t / dx * f_t + src_out
        if cc.resist is not None:
            r1 = float(resistance(c1, np.abs(np.array([us1])))[0])
            rf = float(resistance(c_face, np.abs(np.array([u_t])))[0])
            if self.options["source_quadrature"] == "lemma":
                lim_in = max(res_in[0] * r1 - res_in[1] * rf, 0.0) / dx
            else:
                lim_in = res_in[0] * r1
            m_in = float(threshold_friction(m_in, lim_in))
            m_out = float(threshold_friction(m_out, res_out * rf))

        inner_new = P - parity if s < 0 else P - 1 - parity
        outer_new = P - 1 - parity if s < 0 else P - parity
        part_out = (1.0 - alpha) * h_P
        if case in (1, 4):
            # Case IV leaves a residue in the outer cell (O(dx^3)); it joins the margin cell.
            part_out += h_out
            h_in, m_in, h_out, m_out = h_in + h_out, m_in + m_out, 0.0, 0.0
            margin_new = inner_new
        else:
            margin_new = outer_new
            if xi_new - mg.xi_c < self.options["empty_fraction"] * dx or h_out <= 0.0:
                # Nearly empty new margin cell: its content (possibly slightly
                # negative) joins the inner cell; the margin keeps its position.
                part_out += h_out
                h_in, m_in, h_out, m_out = h_in + h_out, m_in + m_out, 0.0, 0.0
        return {"x": s * xi_new, "u": s * (mg.u + dt * acc), "case": case, "margin_new": margin_new,
                "inner": inner_new, "parts": (half_h, part_out), "rest": None,
                "cells": {inner_new: (h_in, s * m_in), outer_new: (h_out, s * m_out)}}

    def _fraction(self, mg):
        """Part of the margin cell's content beyond its centre (alpha, (75))."""
        if self.options["face_value"] == "wedge" or not (mg.slope_h > 0.0) or mg.xi <= mg.xi_c:
            return wedge_fraction(mg.xi, mg.xi_c, mg.d)
        cum = lambda S: mg.slope_h * S * S / 2.0 + mg.curv_h * S**3 / 3.0
        total = cum(mg.d)
        if not total > 0.0:
            return wedge_fraction(mg.xi, mg.xi_c, mg.d)
        return min(max(cum(mg.xi - mg.xi_c) / total, 0.0), 1.0)

    def _tidy(self, state, reset):
        """Put margins on faces where they touch one, reset the margin cells' momentum
        (SPEC 5.1: u extrapolated to the wedge's centroid) and record the margin velocities."""
        if self._short(state):
            if not reset:   # a short initial release: its velocity at the margins
                u_f, u_t = (float(v) for v in self.problem.initial.u(np.array([state.x_front, state.x_tail])))
                state = replace(state, u_front=u_f, u_tail=u_t)
            return state
        h, m = state.h.copy(), state.m.copy()
        hp = np.concatenate([[0.0], h, [0.0]])
        front, tail = self._margins(replace(state, h=h, m=m))
        for mg in (front, tail):
            j = mg.P - 1                                  # state index of the margin cell
            if reset and hp[mg.P] > 0.0 and self.options["margin_momentum"] == "extrapolated":
                u_c = mg.u + mg.u_s * (2.0 / 3.0) * mg.d
                m[j] = mg.sigma * hp[mg.P] * u_c
        return replace(state, h=h, m=m, u_front=front.u, u_tail=-tail.u)
