"""The Nessyahu-Tadmor non-oscillatory central (NOC) scheme (SPEC section 4).

One elementary step maps cell averages on a grid to the grid staggered by dx/2;
`Noc.step` takes two of them, so every state the driver sees lives on the cells of
``[domain]``.  The kernels are pure functions of numpy arrays; the backend object
only holds the coefficient arrays of the fixed point sets and the options.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationFailed, StepRejected
from ..physics.flux import velocity
from ..scene.schema import Key
from .base import Backend, Observation
from .rest import apply_rest_slopes, resting_slopes
from .reconstruct import RECONSTRUCTIONS, SLOPES

__all__ = ["Noc", "NocState", "margins_by_threshold"]

#: Hard stability limit of the staggered scheme (SPEC (49)).
CFL_LIMIT = 0.5
#: Relative size below which a velocity difference is taken as zero (choice of K).
_ROUNDING = 1e-10


@dataclass(frozen=True)
class NocState:
    """Cell averages and the mass budget of the boundaries.

    Attributes
    ----------
    h, m : ndarray
        Cell averages; on the domain cells when `parity` is 0, on the staggered
        cells centred on the faces (one more cell) when 1.
    inflow_left, inflow_right : float
        Mass that has entered through x_min and x_max since t = 0 (exact at
        parity 0).
    rest : ndarray or None
        Resting slopes of h (`avaflow1d.solvers.rest`).
    """

    h: np.ndarray
    m: np.ndarray
    parity: int = 0
    inflow_left: float = 0.0
    inflow_right: float = 0.0
    #: Slopes of h that split resting cells back into the halves they were made of
    #: (NaN where a cell is not at rest; None: none at rest), see `rest.py`.
    rest: np.ndarray | None = None


def threshold_friction(m_trial, limit):
    """Apply Coulomb friction as a threshold: stop if |m| <= limit, else reduce |m|.

    Friction never reverses the momentum of a step (SPEC section 1).
    """
    return np.sign(m_trial) * np.maximum(np.abs(m_trial) - limit, 0.0)


def resistance(coef, u):
    """Friction limit per unit thickness at points with velocity u (>= 0)."""
    r = coef.resist
    if coef.resist_u2 is not None:
        r = np.maximum(r + coef.resist_u2 * u * u, 0.0)
    return r


def margins_by_threshold(x, h, threshold, x_min, x_max):
    """Tail and front: where h, interpolated between centres, crosses `threshold`.

    Returns NaN for both when no cell exceeds it; a margin beyond the outermost
    centre is put on the domain boundary.
    """
    wet = np.flatnonzero(h > threshold)
    if wet.size == 0:
        return np.nan, np.nan
    j, k = wet[-1], wet[0]
    dx = x[1] - x[0]
    if j == len(h) - 1:
        front = x_max
    else:
        front = x[j] + (h[j] - threshold) / (h[j] - h[j + 1]) * dx
    if k == 0:
        tail = x_min
    else:
        tail = x[k] - (h[k] - threshold) / (h[k] - h[k - 1]) * dx
    return float(tail), float(front)


def _drain(content, fh, convective, lam, first):
    """Scale the mass fluxes leaving a new cell so that it cannot go negative.

    New cell k lies between the old cells first + k and first + k + 1; the mass
    flux at an old centre is taken from its upwind (donor) new cell.  Where the
    outflow of a cell exceeds its content, its outgoing fluxes (and the
    convective momentum they carry) are scaled by content/outflow: the
    draining-time idea of Bollermann, Chen, Kurganov and Noelle (2013).  It is
    conservative and inactive wherever the cell keeps mass.
    """
    k = np.arange(len(content))
    left, right = fh[first + k], fh[first + k + 1]
    outflow = lam * (np.maximum(right, 0.0) + np.maximum(-left, 0.0))
    short = outflow > content
    if not short.any():
        return fh, convective
    # (1 - 1e-14) keeps the result >= 0 despite rounding.
    theta = np.ones(len(content))
    theta[short] = content[short] / outflow[short] * (1.0 - 1e-14)
    factor = np.ones(len(fh))
    centres = first + np.arange(len(content) + 1)       # old centres between new cells
    donor_left = k                                       # new cell left of centre first + k + 1
    pos = fh[centres[1:]] > 0.0
    factor[centres[1:][pos]] = theta[donor_left[pos]]
    neg = fh[centres[:-1]] < 0.0
    factor[centres[:-1][neg]] = theta[k[neg]]
    return fh * factor, convective * factor


@dataclass(frozen=True)
class _Stage:
    """What the predictor of one substep hands to the corrector.

    Arrays are on the padded cells 1 .. n+2 (index 0 and n+1 are ghosts): the
    averages h, m, undivided slopes dh, dm, curvatures ch, cm (None if linear),
    the predictor's beta and the predicted point values hs, ms at t + dt/2.
    """

    state: NocState
    n: int
    kinds: dict
    coef: dict
    h: np.ndarray
    m: np.ndarray
    dh: np.ndarray
    dm: np.ndarray
    ch: np.ndarray | None
    cm: np.ndarray | None
    beta: np.ndarray
    hs: np.ndarray
    ms: np.ndarray


@dataclass(frozen=True)
class _Fluxes:
    """The corrector's mass flux fh at the padded centres (after the draining
    limiter) and the predicted point values hs, ms it came from."""

    fh: np.ndarray
    hs: np.ndarray
    ms: np.ndarray


class Noc(Backend):
    """Staggered NOC scheme with limited, central or central-WENO reconstructions.

    With a quadratic reconstruction (weno3, central3) the staggered averages are
    still exact integrals (the centred quadratic part has zero mean over each half
    cell), and the predictor and the quarter-point sources use the point values of
    R_j (SPEC 4.1).
    """

    name = "noc"
    description = "Nessyahu-Tadmor staggered central scheme (TVD limiters or central slopes)"
    OPTIONS = (
        Key("reconstruction", "choice", "minmod", "Reconstruction: TVD-limited or unlimited central "
            "slopes, central WENO (weno2 linear, weno3 quadratic) or the unlimited quadratic central3.",
            choices=tuple(SLOPES)),
        Key("predictor", "choice", "jacobian", "Half-step predictor: Jacobian times slopes (47) or "
            "limited flux slopes (48).", choices=("jacobian", "jacobian-free")),
        Key("vacuum", "choice", "cut-off", "Dry cells: cut-off (cells below h_min are emptied into "
            "their deeper neighbour, mass kept) or thin-layer (a film of h_min everywhere at t = 0).",
            choices=("cut-off", "thin-layer")),
        Key("h_min", "length", None, "Vacuum threshold [default: 1e-4 x largest initial thickness].",
            minimum=0.0, exclusive_minimum=True),
        Key("margin_threshold", "length", None, "Thickness defining the reported front and tail "
            "[default: 1e-3 x largest initial thickness].", minimum=0.0, exclusive_minimum=True),
        Key("k_rest", "choice", "active", "Earth pressure where du/dx = 0 (switching only).",
            choices=("active", "passive")),
    )

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        p = problem
        o = self.options
        # noc-ft has no vacuum threshold options (.get).
        self.h_min = o.get("h_min") if o.get("h_min") is not None else 1e-4 * p.h_scale
        self.margin_threshold = (
            o.get("margin_threshold") if o.get("margin_threshold") is not None else 1e-3 * p.h_scale
        )
        self.h_dry = 1e-12 * p.h_scale
        self.reconstruction = RECONSTRUCTIONS[o["reconstruction"]]
        self.slope = self.reconstruction.slope
        self.dx = p.dx
        self.physics = p.physics
        self.switching = p.physics.switching
        self._coef = [self._point_sets(parity) for parity in (0, 1)]
        h0, m0 = p.initial.cell_averages(p.edges)
        self._inflow = {"left": (h0[0], m0[0]), "right": (h0[-1], m0[-1])}

    # -- fixed point sets ------------------------------------------------------
    def _point_sets(self, parity):
        """Coefficients at the padded centres and at their quarter points."""
        p, dx = self.problem, self.dx
        n = p.cells + parity
        first = p.x_min + (0.5 if parity == 0 else 0.0) * dx - 2 * dx
        centres = first + np.arange(n + 4) * dx
        phys = self.physics
        return {
            "centre": phys.coefficients(centres[1:-1]),
            "right": phys.coefficients(centres[1:-1] + 0.25 * dx),
            "left": phys.coefficients(centres[1:-1] - 0.25 * dx),
        }

    # -- protocol ----------------------------------------------------------------
    def initial_state(self):
        h, m = self.problem.initial.cell_averages(self.problem.edges)
        if self.options["vacuum"] == "thin-layer":
            h = np.maximum(h, self.h_min)
        else:
            h, m = self._cutoff(h.copy(), m.copy(), 0, len(h))
        return NocState(h, m, 0)

    def steps_per_call(self):
        return 2

    def max_step(self, state):
        return 2.0 * self.problem.cfl * self.dx / max(self._max_speed(state), 1e-300)

    def step(self, state, dt):
        half = 0.5 * dt
        mid = self._substep(state, half)
        speed = self._max_speed(mid)
        if half * speed / self.dx > CFL_LIMIT:
            raise StepRejected(
                2.0 * self.problem.cfl * self.dx / speed,
                f"Courant number {half * speed / self.dx:.3f} > {CFL_LIMIT} in the second half step",
            )
        return self._substep(mid, half)

    def observe(self, state):
        assert state.parity == 0
        x = self.problem.centres
        tail, front = margins_by_threshold(x, state.h, self.margin_threshold, self.problem.x_min,
                                           self.problem.x_max)
        return Observation(state.h.copy(), state.m.copy(), front, tail,
                           state.inflow_left, state.inflow_right)

    def check(self, state, t):
        bad = ~np.isfinite(state.h) | ~np.isfinite(state.m)
        what = "a non-finite value"
        if not bad.any():
            bad = state.h < 0.0
            what = "a negative thickness"
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            x = self.problem.x_min + (j + (0.5 if state.parity == 0 else 0.0)) * self.dx
            raise SimulationFailed(
                f"{what} (h = {state.h[j]:.6g}, m = {state.m[j]:.6g}) at t = {t:.6g} in cell {j} "
                f"(x = {x:.6g})",
                time=t, where=f"cell {j}, x = {x:.6g}",
            )

    # -- the scheme ----------------------------------------------------------------
    def _max_speed(self, state):
        c = self._coef[state.parity]["centre"]
        u = velocity(state.h, state.m, self.h_dry)
        beta = c.beta_pass[1:-1] if self.switching else c.beta_act[1:-1]
        beta = np.maximum(beta, c.beta_act[1:-1])
        return float(np.max(np.abs(u) + np.sqrt(beta * np.maximum(state.h, 0.0)), initial=0.0))

    def _pad(self, w, parity, side_kind, inflow, sign):
        """Two ghost cells on each side of w for the boundary kinds."""
        out = np.empty(len(w) + 4)
        out[2:-2] = w
        for side in ("left", "right"):
            kind = side_kind[side]
            cells = w if side == "left" else w[::-1]
            if kind == "free":
                g = (cells[0], cells[0])
            elif kind == "outflow":
                e = (4.0 * cells[0] - cells[1]) / 3.0
                g = (e, e)
            elif kind == "inflow":
                g = (inflow[side], inflow[side])
            else:  # wall: mirror about the face (parity 0) or the centre (parity 1)
                off = parity
                g = (sign * cells[off], sign * cells[off + 1])
            if side == "left":
                out[1], out[0] = g
            else:
                out[-2], out[-1] = g
        return out

    def _substep(self, state, dt):
        """One staggered NT step of length dt (SPEC (42)-(47))."""
        return self._correct(self._predict(state, dt), dt)

    def _reconstruct(self, state, hp, mp):
        """Slopes and curvatures (d, c) of h and m on the padded cells 1 .. n+2.

        c is None for a piecewise-linear reconstruction.  `NocFt` overrides this
        to put the margin-cell reconstruction (51) in place.
        """
        dh, ch = self.reconstruction.coefficients(hp)
        dm, cm = self.reconstruction.coefficients(mp)
        return dh, dm, ch, cm

    def _predict(self, state, dt):
        """Reconstruction and half-step predictor (44)-(47) of one substep."""
        dx = self.dx
        parity = state.parity
        kinds = {"left": self.problem.left, "right": self.problem.right}
        n = len(state.h)
        hp = self._pad(state.h, parity, kinds, {s: v[0] for s, v in self._inflow.items()}, 1.0)
        mp = self._pad(state.m, parity, kinds, {s: v[1] for s, v in self._inflow.items()}, -1.0)
        for side, idx, edge in (("left", [0, 1], 2), ("right", [-1, -2], -3)):
            if kinds[side] == "outflow":
                # h extrapolated (82), but never below 0; the ghosts move with the
                # boundary cell's velocity, so a thinning tail cannot leave a ghost
                # with momentum and no mass.
                hp[idx] = np.maximum(hp[idx], 0.0)
                mp[idx] = hp[idx] * velocity(hp[edge], mp[edge], self.h_dry)
        coef = self._coef[parity]
        cc = coef["centre"]
        h, m = hp[1:-1], mp[1:-1]            # cells with a full stencil: 0 and n+1 are ghosts
        dh, dm, ch, cm = self._reconstruct(state, hp, mp)
        dh = np.clip(dh, -2.0 * h, 2.0 * h)  # keeps the reconstructed h >= 0 in every cell
        if state.rest is not None:
            # Material at rest is split back into exactly the halves it came from.
            stored = np.concatenate([[np.nan], state.rest, [np.nan]])
            dh = apply_rest_slopes(dh, stored)
            if ch is not None:
                ch = np.where(np.isnan(stored), ch, 0.0)
        # Point values at the centres: the cell averages unless R_j is quadratic.
        hc = h if ch is None else np.maximum(h - ch / 12.0, 0.0)
        mc = m if cm is None else m - cm / 12.0
        u = velocity(hc, mc, self.h_dry)

        beta = cc.beta_act
        if self.switching:
            beta = self._predictor_beta(cc, dh, dm, u, mc)
        # Predictor (47)/(48): w + dt/2 w_t, friction as a threshold.
        if self.options["predictor"] == "jacobian":
            ht = -dm / dx
            mt = -((beta * hc - u * u) * dh + 2.0 * u * dm) / dx
            if cc.dbeta_act is not None:
                dbeta = cc.dbeta_act if not self.switching else np.where(beta == cc.beta_act,
                                                                         cc.dbeta_act, cc.dbeta_pass)
                mt = mt - 0.5 * hc * hc * dbeta
        else:
            fh = mp
            up = velocity(hp, mp, self.h_dry)
            beta_p = np.concatenate([[beta[0]], beta, [beta[-1]]])
            fm = mp * up + 0.5 * beta_p * hp * hp
            ht = -self.slope(fh) / dx
            mt = -self.slope(fm) / dx
        hs = np.maximum(hc + 0.5 * dt * ht, 0.0)
        ms = mc + 0.5 * dt * (mt + hc * cc.drive)
        if cc.resist is not None:
            ms = threshold_friction(ms, 0.5 * dt * hc * resistance(cc, u))
        # Walls: the predicted ghost state mirrors the inner one (gravity does not
        # mirror by itself), so no mass crosses the wall; a staggered cell centred
        # on a wall has no mass flux at its centre.
        if kinds["left"] == "wall":
            hs[0], ms[0] = hs[1 + parity], -ms[1 + parity]
            if parity == 1:
                ms[1] = 0.0
        if kinds["right"] == "wall":
            hs[n + 1], ms[n + 1] = hs[n - parity], -ms[n - parity]
            if parity == 1:
                ms[n] = 0.0
        return _Stage(state, n, kinds, coef, h, m, dh, dm, ch, cm, beta, hs, ms)

    def _new_contents(self, stage, a, b):
        """NT averages (42) of the new cells between padded cells a and b = a + 1."""
        hc = 0.5 * (stage.h[a] + stage.h[b]) + 0.125 * (stage.dh[a] - stage.dh[b])
        mc = 0.5 * (stage.m[a] + stage.m[b]) + 0.125 * (stage.dm[a] - stage.dm[b])
        return hc, mc

    def _correct(self, stage, dt):
        """Corrector (42), (43), (45) of one substep from the predicted `stage`."""
        dx, lam = self.dx, dt / self.dx
        state, n, kinds = stage.state, stage.n, stage.kinds
        parity = state.parity
        cc, cr, cl = stage.coef["centre"], stage.coef["right"], stage.coef["left"]
        h, dh, dm, beta = stage.h, stage.dh, stage.dm, stage.beta
        hs, ms = stage.hs, stage.ms
        us = velocity(hs, ms, self.h_dry)
        pressure = 0.5 * hs * hs
        convective = ms * us

        # New cells between a and b = a + 1.
        a = np.arange(0, n + 1) if parity == 0 else np.arange(1, n)
        b = a + 1
        if self.switching:
            ba, bb = self._corrector_beta(cc, us, hs, a, b)
        else:
            ba, bb = beta[a], beta[b]
        content, m_content = self._new_contents(stage, a, b)
        fh, convective = _drain(content, ms, convective, lam, a[0])
        ms = fh
        fm_a = convective[a] + ba * pressure[a]
        fm_b = convective[b] + bb * pressure[b]
        h_new = content - lam * (fh[b] - fh[a])
        # Quarter points (45): predicted centre value plus the reconstruction's
        # increment from x_j to x_j +- dx/4 (c (1/16 - 0) for a quadratic).
        qh_a, qh_b = 0.25 * dh[a], -0.25 * dh[b]
        qm_a, qm_b = 0.25 * dm[a], -0.25 * dm[b]
        if stage.ch is not None:
            qh_a, qh_b = qh_a + stage.ch[a] / 16.0, qh_b + stage.ch[b] / 16.0
            qm_a, qm_b = qm_a + stage.cm[a] / 16.0, qm_b + stage.cm[b] / 16.0
        hq1 = np.maximum(hs[a] + qh_a, 0.0)
        hq2 = np.maximum(hs[b] + qh_b, 0.0)
        q1, q2 = cr.take(a), cl.take(b)
        m_new = (m_content - lam * (fm_b - fm_a)
                 + 0.5 * dt * (hq1 * q1.drive + hq2 * q2.drive))
        if cc.resist is not None:
            mq1 = ms[a] + qm_a
            mq2 = ms[b] + qm_b
            limit = 0.5 * dt * (hq1 * resistance(q1, velocity(hq1, mq1, self.h_dry))
                                + hq2 * resistance(q2, velocity(hq2, mq2, self.h_dry)))
            m_new = threshold_friction(m_new, limit)
        # Near a dry front the momentum average is not tied to the tiny mass left:
        # bound the new velocity by the parents' largest wave speed.
        speed = np.abs(us) + np.sqrt(np.maximum(beta, cc.beta_pass) * hs)
        u_bound = np.maximum(speed[a], speed[b])
        m_new = np.clip(m_new, -u_bound * h_new, u_bound * h_new)
        new_parity = 1 - parity
        if new_parity == 1:
            if kinds["left"] == "wall":
                m_new[0] = 0.0
            if kinds["right"] == "wall":
                m_new[-1] = 0.0

        # Mass through the boundaries (see docs/numerics.md): exact over a pair of steps.
        first, last = 1, n
        if parity == 0:
            left = dx * (-(0.5 * h[first] - 0.125 * dh[first]) + lam * ms[first])
            right = dx * (-(0.5 * h[last] + 0.125 * dh[last]) - lam * ms[last])
        else:
            left = dx * (0.5 * h[first] + 0.125 * dh[first] + lam * ms[first])
            right = dx * (0.5 * h[last] - 0.125 * dh[last] - lam * ms[last])

        rest = resting_slopes(h, dh, ms, m_new, a, b)
        if self.options.get("vacuum", "tracked") == "cut-off":
            # Staggered cells straddling a boundary keep their content, so the
            # boundary budget stays exact.
            lo, hi = (0, len(h_new)) if new_parity == 0 else (1, len(h_new) - 1)
            before = h_new.copy()
            h_new, m_new = self._cutoff(h_new, m_new, lo, hi)
            rest[h_new != before] = np.nan
        if np.isnan(rest).all():
            rest = None
        new = NocState(h_new, m_new, new_parity, state.inflow_left + left, state.inflow_right + right,
                       rest)
        return self._finish(stage, dt, new, _Fluxes(fh, hs, stage.ms))

    def _finish(self, stage, dt, new, fluxes):
        """Hook after the corrector (front tracking patches the margin cells here)."""
        return new

    def _predictor_beta(self, cc, dh, dm, u, m):
        # sign(du/dx) in a cell: h u' = m' - u h'.  Differences at rounding level
        # count as du/dx = 0, so the choice of K does not hang on the last bit.
        du = dm - u * dh
        du = np.where(np.abs(du) <= _ROUNDING * (np.abs(dm) + np.abs(u * dh)), 0.0, du)
        rest = cc.beta_act if self.options["k_rest"] == "active" else cc.beta_pass
        beta = np.where(du > 0.0, cc.beta_act, np.where(du < 0.0, cc.beta_pass, rest))
        return np.where(m == 0.0, rest, beta)

    def _corrector_beta(self, cc, us, hs, a, b):
        """One K per new cell from sign(u_b - u_a) (SPEC 6.4), used for both its fluxes."""
        du = us[b] - us[a]
        du = np.where(np.abs(du) <= _ROUNDING * (np.abs(us[a]) + np.abs(us[b])), 0.0, du)
        rest = self.options["k_rest"] == "active"
        active = np.where(du > 0.0, True, np.where(du < 0.0, False, rest))
        ba = np.where(active, cc.beta_act[a], cc.beta_pass[a])
        bb = np.where(active, cc.beta_act[b], cc.beta_pass[b])
        return ba, bb

    def _cutoff(self, h, m, lo, hi):
        """Empty cells with 0 < h < h_min into their deeper neighbour (mass and momentum kept)."""
        hs, ms = h[lo:hi], m[lo:hi]
        small = np.flatnonzero((hs < self.h_min) & (hs != 0.0))
        if small.size == 0:
            return h, m
        n = len(hs)
        left = np.where(small > 0, small - 1, small + 1)
        right = np.where(small < n - 1, small + 1, small - 1)
        target = np.where(hs[left] >= hs[right], left, right)
        amount_h, amount_m = hs[small].copy(), ms[small].copy()
        hs[small] = 0.0
        ms[small] = 0.0
        np.add.at(hs, target, amount_h)
        np.add.at(ms, target, amount_m)
        return h, m
