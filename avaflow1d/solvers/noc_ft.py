"""NOC with front tracking of the vacuum margins (paper section 4, (50)-(77)).

The interior is the `Noc` scheme.  The backend keeps every vacuum margin of the
scene -- the front and the tail of each body of material -- and, in every
staggered substep, replaces the NT update of the two new cells around each margin
by the tracking update (72)-(74) (`avaflow1d.solvers.ft_kernels`, compiled; the
margin geometry is `avaflow1d.solvers.margins`).  What the paper leaves open is
decided in docs/front_tracking.md:

- a margin where h vanishes smoothly (an *edge*: the cap) moves with the velocity
  fitted to its inner cells; a margin born at finite depth (a *fan*: a dam break, a
  block) leaves at its dry-bed Riemann speed u + 2 sqrt(beta h), follows the exact
  local Riemann solution while its rarefaction is narrower than `riemann_cells`
  cells, and then carries its velocity, which only gravity and friction change;
- a body that touches a domain boundary has no margin there (that side is the
  boundary's); a margin that comes within three cells of a boundary is retired
  (the material reaches the boundary, which then lets it out or holds it, with the
  exact mass budget); two margins of neighbouring bodies that meet are retired
  (the bodies merge); a body that separates from a wall gets a tail there;
- the run says which margins it tracks and which it does not, in one line on
  stderr and in the Dataset attribute ``front_tracking``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import SimulationFailed, StepRejected
from ..exact.cap import SimilarityCap
from ..keys import Key
from . import margins as _geometry
from .base import Observation
from .margins import centroid, classify, crossing, lemma_weight, margin_source_weights, wedge_fraction
from .noc import CFL_LIMIT, Noc, NocState, margins_by_threshold, resistance, threshold_friction

__all__ = ["NocFt", "NocFtState", "lemma_weight", "classify", "crossing", "wedge_fraction",
           "margin_fit", "margin_source_weights", "centroid"]

#: Two margins of neighbouring bodies closer than this (in cells) are retired: the
#: bodies merge.  A body narrower than this is advanced as a similarity cap.
_ROOM = 3
#: A body touching a wall separates from it (a tail is born there) when the wall
#: cell holds less than this fraction of the body's largest thickness.
_SEPARATION = 1e-3
#: A release whose h rises from 0 to its depth over at most this many cells is, for
#: the grid, a jump: its margin is born at finite depth (docs/front_tracking.md,
#: "Two kinds of margins").
TAPER_CELLS = 1.0
#: A body splits where a layer inside it is thinner than _SEPARATION of its largest
#: thickness over at least this many cells (two margins closer than 2 _ROOM + 1
#: cells would merge again).
_GAP = 2 * _ROOM + 2
#: A fan's tip is overtaken when the material behind it moves outward faster than
#: the margin by more than this fraction of the margin's speed plus its birth's
#: wave speed sqrt(beta h_e).
_SURGE = 0.2
#: The front of a linear taper of width w released at rest runs, once its tip is a
#: rarefaction tip, like a dam break from the top of the taper less TAPER_LAG w
#: (measured: docs/front_tracking.md, section 3).
TAPER_LAG = 1.0


def margin_fit(d, dx, w1, w2=None):
    """q(s) = a s + b s^2 with averages w1 over [d, d + dx] and w2 over [d + dx, d + 2 dx].

    s is the distance from the margin into the material; without w2 the fit is
    linear (b = 0).  Returns (a, b).
    """
    return _geometry.margin_fit(d, dx, w1, 0.0 if w2 is None else w2, w2 is not None)


@dataclass(frozen=True)
class NocFtState(NocState):
    """`NocState` plus the tracked margins.

    Attributes
    ----------
    margins : ndarray
        The margin table (rows sorted by position, fields `ft_kernels.MF_*`).
    t : float
        Time of the state (fan margins follow their exact solution by age).
    x_front, x_tail, u_front, u_tail : float
        The outermost front and tail and their velocities (NaN where that side
        is not tracked; `NocFt.observe` then reports the side by threshold).
    """

    margins: np.ndarray = field(default_factory=lambda: np.empty((0, 10)))
    t: float = 0.0
    x_front: float = math.nan
    x_tail: float = math.nan
    u_front: float = math.nan
    u_tail: float = math.nan


class NocFt(Noc):
    """NOC scheme with every vacuum margin tracked (paper section 4)."""

    name = "noc-ft"
    description = "NOC staggered scheme with front tracking of every vacuum margin (Tai et al. 2002, sec. 4)"
    OPTIONS = tuple(k for k in Noc.OPTIONS if k.name not in ("vacuum", "h_min")) + (
        Key("near_margin", "choice", "quadratic", "Slope in the cell next to a margin cell: one-sided "
            "quadratic (second order there; behind a fan, a rarefaction tip, the one-sided "
            "difference), the quadratic anchored at the margin, a one-sided difference, the "
            "paper's linear WENO, or the interior reconstruction.",
            choices=("quadratic", "anchored", "linear", "weno2", "interior")),
        Key("margin_momentum", "choice", "extrapolated", "Momentum of a margin cell after each "
            "substep: from the fitted velocity (edge margins) or the Riemann invariant (margins "
            "born at finite depth), or as computed by the conservative update.",
            choices=("extrapolated", "conserved")),
        Key("velocity_cells", "int", 4, "Inner cells over which an edge margin's velocity is fitted "
            "(linear in the distance, weighted by h^3).", minimum=2, maximum=12),
        Key("source_quadrature", "choice", "lemma", "Sources in the two cells at a margin: the "
            "paper's Lemma 4.1 weights (66), (68), or the time integral of the mass in each cell "
            "(exact per unit mass for a uniform acceleration).", choices=("lemma", "mass")),
        Key("face_value", "choice", "fit", "h at the crossed face (70): from the margin cell's "
            "wedge (51) or from the profile fitted to the inner cells.", choices=("fit", "wedge")),
        Key("empty_fraction", "number", 0.02, "A new margin cell narrower than this fraction of dx "
            "hands its content to its inner neighbour (the margin itself does not move).",
            minimum=0.0, maximum=0.5),
        Key("margin_band", "int", 0, "Cells behind the margin cells of a spreading body where the "
            "limited linear reconstructions (minmod, vanleer, superbee, weno2) are replaced by MC "
            "slopes (van Leer behind a tail); 6 keeps coarse margins within a cell, 0 (default) "
            "keeps the interior reconstruction everywhere (docs/front_tracking.md).",
            minimum=0, maximum=20),
        Key("riemann_cells", "number", 8.0, "A margin born at finite depth follows the exact "
            "dry-bed Riemann solution until its rarefaction spans this many cells.",
            minimum=1.0, maximum=64.0),
    )
    OUTPUTS = ("u_front", "u_tail")

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        from . import ft_kernels as F   # numba loads with the backend, not at import

        self._F = F
        if self._k3 is not None:
            from .ft_kernels import order3

            self._F3 = order3
        o = self.options
        fto = np.zeros(F.FTI_SIZE, np.int64)
        fto[F.FTI_NEAR] = F.NEAR[o["near_margin"]]
        fto[F.FTI_MOMENTUM] = o["margin_momentum"] == "conserved"
        fto[F.FTI_VCELLS] = o["velocity_cells"]
        fto[F.FTI_SOURCE] = o["source_quadrature"] == "mass"
        fto[F.FTI_FACE] = o["face_value"] == "wedge"
        fto[F.FTI_BAND] = o["margin_band"]
        fto[F.FTI_THIRD] = self._k3 is not None
        ftf = np.zeros(F.FTF_SIZE)
        ftf[F.FTF_EMPTY] = o["empty_fraction"]
        ftf[F.FTF_RIEMANN] = o["riemann_cells"]
        ftf[F.FTF_XMIN] = problem.x_min
        self._fto, self._ftf = fto, ftf
        # Without any margin the scheme is `noc` with its cut-off vacuum.
        self._iopt_captured = self._iopt.copy()
        self._iopt_captured[self._k.IOPT_CUTOFF] = 1
        if self._k3 is not None:
            self._iopt3_captured = self._iopt3.copy()
            self._iopt3_captured[self._k.IOPT_CUTOFF] = 1
        self._initial_margins, self._untracked = self._release_margins()
        #: A body may leave a wall at any step (`_separations`): look at every step.
        self._walls = "wall" in (problem.left, problem.right)
        self._events = []
        self._reported = False

    # -- margins of the release ----------------------------------------------------------
    def _vacuum(self):
        return "tracked"

    def _vacuum_threshold(self):
        # Used on captured sides only (no margin left there): noc's default.
        return 1e-4 * self.problem.h_scale

    def _bodies(self):
        """(start, end) of each body of the release (x_min/x_max where it reaches them)."""
        p = self.problem
        ini = p.initial
        lo, hi = ini.support
        lo, hi = max(lo, p.x_min), min(hi, p.x_max)
        if hasattr(ini, "hp"):          # a table: gaps where h is 0 between two points
            x, hp = ini.x, ini.hp
            bodies, start = [], None
            for j in range(len(x)):
                if start is None and (hp[j] > 0.0 or (j + 1 < len(x) and hp[j + 1] > 0.0)):
                    start = x[j]
                if start is not None and hp[j] == 0.0 and j > 0 and x[j] > start and \
                        (j + 1 == len(x) or hp[j + 1] == 0.0):
                    bodies.append((start, x[j]))
                    start = None
            if start is not None:
                bodies.append((start, x[-1]))
            return [(max(a, p.x_min), min(b, p.x_max)) for a, b in bodies if b > p.x_min and a < p.x_max]
        return [(lo, hi)] if hi > lo else []

    def _release_margins(self):
        """The margin table at t = 0 and the list of sides that are not tracked."""
        F, p, dx = self._F, self.problem, self.dx
        rows, untracked, notes, feet = [], [], [], []
        ini = p.initial
        for a, b in self._bodies():
            for sigma, edge in ((-1, a), (1, b)):
                # The margin cell needs a cell of the domain beyond it.
                if (sigma < 0 and edge < p.x_min + dx) or (sigma > 0 and edge > p.x_max - dx):
                    where = "upslope" if sigma < 0 else "downslope"
                    untracked.append(f"{'tail' if sigma < 0 else 'front'} at x = {edge:.6g}: the "
                                     f"material reaches the {where} boundary ({p.left if sigma < 0 else p.right})")
                    continue
                row = np.zeros(F.MF_SIZE)
                row[F.MF_SIGMA], row[F.MF_X] = sigma, edge
                he = ini.edge_thickness(edge, sigma)
                ue = float(ini.u(np.array([edge - sigma * 1e-9 * dx]))[0])
                width, h_top, u_top = ini.taper(edge, sigma)
                if he > 0.0:
                    notes.append("h jumps to 0 at the edge")
                elif width <= TAPER_CELLS * dx:
                    # A taper the grid cannot see is a jump to it: the margin is born at
                    # finite depth, where the taper's front runs from.
                    notes.append(f"taper {width:.3g} <= {TAPER_CELLS:g} dx = {TAPER_CELLS * dx:.3g}, "
                                 f"a jump in the cells")
                    he, ue = h_top, u_top
                    foot, edge = edge, edge - sigma * (1.0 + TAPER_LAG) * width
                    feet.append((edge, foot))
                    row[F.MF_X] = edge
                else:
                    notes.append("h vanishes at the edge" + (
                        "" if math.isinf(width) else f" (taper {width:.3g} = {width / dx:.3g} dx in the cells)"))
                if he > 0.0:
                    c = self.physics.coefficients(np.array([edge]))
                    beta = float(c.beta_act[0])
                    R = sigma * ue + 2.0 * math.sqrt(beta * he)
                    acc = sigma * float(c.drive[0])
                    if c.resist is not None:
                        r = float(resistance(c, np.array([abs(ue)]))[0])
                        acc -= math.copysign(r, R) if R != 0.0 else math.copysign(min(r, abs(acc)), acc)
                    row[F.MF_KIND] = F.KIND_FAN
                    row[F.MF_T0], row[F.MF_XI0], row[F.MF_HE] = 0.0, sigma * edge, he
                    row[F.MF_VE], row[F.MF_ACC], row[F.MF_BETA] = sigma * ue, acc, beta
                    row[F.MF_U] = sigma * R
                else:
                    row[F.MF_KIND] = F.KIND_EDGE
                    row[F.MF_T0] = math.nan
                    row[F.MF_U] = ue
                rows.append(row)
        table = np.array(rows).reshape(len(rows), F.MF_SIZE)
        order = np.argsort(table[:, F.MF_X], kind="stable")
        table, notes = table[order], [notes[k] for k in order]
        # Bodies released closer than the margins' room are one body for the grid
        # (the rule of `_topology` for bodies that meet): their facing margins are
        # not tracked, and the material between them is the interior's.
        keep = np.ones(len(table), bool)
        for j in range(len(table) - 1):
            if table[j, F.MF_SIGMA] > 0 > table[j + 1, F.MF_SIGMA] and \
                    table[j + 1, F.MF_X] - table[j, F.MF_X] < 2 * _ROOM * dx:
                keep[j] = keep[j + 1] = False
                untracked.append(f"front at x = {table[j, F.MF_X]:.6g} and tail at x = {table[j + 1, F.MF_X]:.6g}: "
                                 f"the bodies are released fewer than {2 * _ROOM} cells apart (one body for the grid)")
        gone = {float(x) for x in table[~keep, F.MF_X]}
        self._kind_notes = [n for n, k in zip(notes, keep) if k]
        # (margin, foot) of each margin born at a taper the grid cannot see.
        self._taper_feet = [(x, foot) for x, foot in feet if float(x) not in gone]
        return table[keep], untracked

    # -- protocol --------------------------------------------------------------------
    def initial_state(self):
        p = self.problem
        h, m = p.initial.cell_averages(p.edges)
        for x, foot in self._taper_feet:
            # The taper's material beyond the margin cell joins it: the cells beyond a
            # margin cell are empty, and the mass is the release's exactly.
            sigma = 1 if foot > x else -1
            j, k = (min(max(self._cell(v, sigma), 0), len(h) - 1) for v in (x, foot))
            lo, hi = (j + 1, k + 1) if k > j else (k, j)
            if hi > lo:
                h[j] += h[lo:hi].sum()
                m[j] += m[lo:hi].sum()
                h[lo:hi] = 0.0
                m[lo:hi] = 0.0
        marg = self._initial_margins.copy()
        state = NocFtState(h, m, 0, margins=marg, t=0.0)
        if len(marg):
            fits = self._F.margin_fits(h, m, 0, marg, len(marg), self._fto, self._fopt, self._ftf)
            for k in range(len(marg)):
                if marg[k, self._F.MF_KIND] == self._F.KIND_EDGE:
                    if self._short(state):   # a short release: its own velocity at the margin
                        marg[k, self._F.MF_U] = float(p.initial.u(np.array([marg[k, self._F.MF_X]]))[0])
                    else:
                        marg[k, self._F.MF_U] = marg[k, self._F.MF_SIGMA] * fits[8 * k + 3]
        self._report()
        return self._summarise(state)

    def _report(self):
        """Say once which margins are tracked and which are not."""
        if self._reported:
            return
        self._reported = True
        if self._untracked:
            print("avaflow1d: warning: noc-ft does not track " + "; ".join(self._untracked),
                  file=sys.stderr)

    def run_attributes(self):
        """What was tracked, for the Dataset (attribute ``front_tracking``)."""
        F = self._F
        kinds = []
        for row, note in zip(self._initial_margins, self._kind_notes):
            side = "front" if row[F.MF_SIGMA] > 0 else "tail"
            how = ("born at finite depth: Riemann start, carried velocity" if row[F.MF_KIND] == F.KIND_FAN
                   else "edge: fitted velocity")
            kinds.append(f"{side} at x = {row[F.MF_X]:.6g} tracked from t = 0 ({how}; {note})")
        text = "; ".join(kinds + [f"not tracked: {u}" for u in self._untracked]
                         + [e for _, e in self._events]) or "no margin"
        return {"front_tracking": text}

    def max_step(self, state):
        return 2.0 * self.problem.cfl * self.dx / max(self._max_speed(state), 1e-300)

    def _max_speed(self, state):
        speed = super()._max_speed(state)
        for u in state.margins[:, 2].tolist():    # MF_U
            speed = max(speed, abs(u))
        return speed

    def observe(self, state):
        assert state.parity == 0
        p = self.problem
        tail, front = state.x_tail, state.x_front
        if not (math.isfinite(tail) and math.isfinite(front)):
            t_thr, f_thr = margins_by_threshold(p.centres, state.h, self.margin_threshold, p.x_min, p.x_max)
            tail = tail if math.isfinite(tail) else t_thr
            front = front if math.isfinite(front) else f_thr
        return Observation(state.h.copy(), state.m.copy(), front, tail, state.inflow_left,
                           state.inflow_right, scalars={"u_front": state.u_front, "u_tail": state.u_tail})

    def grid_state(self, state):
        # The state is on the domain cells after every full step (as for noc).
        return state.h, state.m

    def check(self, state, t):
        super().check(state, t)
        for x in state.margins[:, 1].tolist():   # MF_X
            if not math.isfinite(x):
                raise SimulationFailed(f"a margin position is not finite at t = {t:.6g}", time=t)

    def compile_plan(self):
        from .plans import NOC_FT, NOC_FT3

        return NOC_FT if self._k3 is None else NOC_FT3

    # -- the step --------------------------------------------------------------------
    def step(self, state, dt):
        F = self._F
        marg = state.margins
        nm = len(marg)
        if nm == 0:
            return self._captured_step(state, dt)
        rest = state.rest
        rest_in = self._no_rest if rest is None else rest
        if self._k3 is not None:
            status, h, m, rest, any_rest, left, right, marg, speed, done = self._F3.ft_step3(
                state.h, state.m, rest_in, rest is not None, marg, nm, state.t, self._coef_array[0],
                self._coef_array[1], self._coef3[0], self._coef3[1], self._iopt3, self._fopt3,
                self._fto, self._ftf, dt)
        else:
            status, h, m, rest, any_rest, left, right, marg, speed, done = F.ft_step(
                state.h, state.m, rest_in, rest is not None, marg, nm, state.t, self._coef_array[0],
                self._coef_array[1], self._iopt, self._fopt, self._fto, self._ftf, dt)
        if status == F.REJECT:
            raise StepRejected(0.9 * 2.0 * CFL_LIMIT * self.dx / speed,
                               f"a Courant number of {0.5 * dt * speed / self.dx:.3f} > {CFL_LIMIT}")
        if status == F.ESCAPE:
            raise SimulationFailed(f"a tracked margin would leave the grid at t = {state.t:.6g}",
                                   time=state.t)
        if status == F.SHORT:
            return self._substeps(state, dt)
        new = NocFtState(h, m, 0, state.inflow_left + left, state.inflow_right + right,
                         rest if any_rest else None, margins=marg, t=state.t + dt,
                         **self._outermost(marg))
        if self._quiet_step(new, state.margins) and self._gap(new) is None and not self._overtaken(new):
            return new
        return self._summarise(self._topology(new, state.margins))

    def _quiet_step(self, new, before):
        """True when nothing can have changed the margins' topology in this step
        (the usual case: a few comparisons instead of `_topology`)."""
        p, dx = self.problem, self.dx
        marg = new.margins
        if len(marg) != len(before) or self._walls:
            return False
        # Plain Python on the few rows (numpy's reductions cost more on arrays this small).
        rows = marg.tolist()                      # rows of (sigma, x, u, ...)
        old_x = before[:, 1].tolist()
        lo, hi = p.x_min + dx, p.x_max - dx
        gap = 2 * (_ROOM + 1) * dx
        for j, (s, x, u) in enumerate(r[:3] for r in rows):
            if x < lo or x > hi:
                return False                      # in a boundary cell (`_topology`)
            if u == 0.0 and s * (x - old_x[j]) < 0.0:
                return False                      # an edge sliding back (`_merge_empty_resting`)
            if j + 1 < len(rows) and s > 0 > rows[j + 1][0] and rows[j + 1][1] - x < gap:
                return False                      # two bodies close
        return True


    def _captured_step(self, state, dt):
        """A step without any margin: `noc` with its cut-off vacuum."""
        rest = state.rest
        rest_in = self._no_rest if rest is None else rest
        if self._k3 is not None:
            status, h, m, rest, any_rest, left, right, speed = self._k3.step(
                state.h, state.m, rest_in, rest is not None, self._coef3[0], self._coef3[1], self._iopt3_captured,
                self._fopt3, dt)
        else:
            status, h, m, rest, any_rest, left, right, speed = self._k.step(
                state.h, state.m, rest_in, rest is not None, self._coef_array[0], self._coef_array[1],
                self._iopt_captured, self._fopt, dt)
        if status:
            raise self._rejected(0.5 * dt, speed)
        return replace(state, h=h, m=m, inflow_left=state.inflow_left + left,
                       inflow_right=state.inflow_right + right, rest=rest if any_rest else None,
                       t=state.t + dt)

    def _substeps(self, state, dt):
        """The two substeps one by one: a body narrower than three cells is advanced
        as a similarity cap (`_short_step`)."""
        half = 0.5 * dt
        start = state
        for _ in range(2):
            state = self._one_substep(state, half)
        # An open end lets material leave, never enter (docs/numerics.md, "Boundaries").
        h, m = state.h.copy(), state.m.copy()
        rest = np.full(len(h), np.nan) if state.rest is None else state.rest.copy()
        left, right = self._k.no_entry(h, m, rest, state.inflow_left - start.inflow_left,
                                       state.inflow_right - start.inflow_right, self._iopt, self._fopt)
        state = replace(state, h=h, m=m, inflow_left=start.inflow_left + left,
                        inflow_right=start.inflow_right + right,
                        rest=None if np.isnan(rest).all() else rest)
        return self._summarise(self._topology(state, None))

    def _one_substep(self, state, dt):
        F = self._F
        if self._short(state):
            if len(state.margins) != 2:
                raise SimulationFailed(f"a body narrower than three cells among several bodies at "
                                       f"t = {state.t:.6g}: refine the grid", time=state.t)
            return self._short_step(state, dt)
        rest = state.rest
        coef = self._coef_array[state.parity]
        rest_in = self._no_rest if rest is None else rest
        if self._k3 is not None:
            status, h, m, rest, any_rest, left, right, marg, speed = self._F3.ft_substep3(
                state.h, state.m, state.parity, rest_in, rest is not None, state.margins,
                len(state.margins), state.t, coef, self._coef3[state.parity], self._iopt3,
                self._fopt3, self._fto, self._ftf, dt)
        else:
            status, h, m, rest, any_rest, left, right, marg, speed = F.ft_substep(
                state.h, state.m, state.parity, rest_in, rest is not None, state.margins,
                len(state.margins), state.t, coef, self._iopt, self._fopt, self._fto, self._ftf, dt)
        if status == F.REJECT:
            raise StepRejected(0.9 * CFL_LIMIT * self.dx / speed,
                               f"margin Courant number {speed * dt / self.dx:.3f} > {CFL_LIMIT}")
        if status != F.OK:
            raise SimulationFailed(f"a tracked margin would leave the grid at t = {state.t:.6g}",
                                   time=state.t)
        return NocFtState(h, m, 1 - state.parity, state.inflow_left + left, state.inflow_right + right,
                          rest if any_rest else None, margins=marg, t=state.t + dt)

    def _short(self, state):
        F = self._F
        marg = state.margins
        x0 = self.problem.x_min - (0.5 + 0.5 * state.parity) * self.dx
        for j in range(len(marg) - 1):
            if marg[j, F.MF_SIGMA] < 0 < marg[j + 1, F.MF_SIGMA]:
                Pt, _ = _geometry.locate(marg[j, F.MF_X], -1, x0, self.dx)
                Pf, _ = _geometry.locate(marg[j + 1, F.MF_X], 1, x0, self.dx)
                if Pf - Pt < _ROOM:
                    return True
        return False

    def _short_step(self, state, dt):
        """An avalanche within three cells, advanced as the parabolic similarity cap.

        With margin cells adjacent (or one) the wedges (51) and the fits have no
        inner cells.  The content is then taken as the similarity cap (docs/theory.md,
        "Exact solutions") of the same mass,
        margins and margin velocities: its centre moves with the mean velocity
        under the mean driving and friction, its half length g with
        g'' = 3 beta M / (2 g^2) (24)-(26); its exact cell averages on the new grid,
        scaled to the mass to rounding, are the new state.  Mass is exact and h >= 0;
        once the cap covers more cells the tracking update takes over.
        """
        F, dx = self._F, self.dx
        marg = state.margins.copy()
        x_tail, x_front = marg[0, F.MF_X], marg[1, F.MF_X]
        u_tail, u_front = marg[0, F.MF_U], marg[1, F.MF_U]
        mass = float(state.h.sum()) * dx
        centre = 0.5 * (x_front + x_tail)
        g = 0.5 * (x_front - x_tail)
        u = float(state.m.sum()) * dx / mass
        spread = 0.5 * (u_front - u_tail)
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
        marg[0, F.MF_X], marg[1, F.MF_X] = centre_new - g_new, centre_new + g_new
        marg[0, F.MF_U], marg[1, F.MF_U] = u_new - spread_new, u_new + spread_new
        return NocFtState(h * scale, m * scale, parity, state.inflow_left, state.inflow_right,
                          margins=marg, t=state.t + dt)

    # -- changes of topology between steps ---------------------------------------------------
    def _topology(self, state, before):
        """Retire margins that reach a boundary or the next body; give a body that
        separates from a wall a tail there."""
        F, p, dx = self._F, self.problem, self.dx
        marg = state.margins
        n = len(state.h)
        keep = np.ones(len(marg), bool)
        P = [self._cell(marg[j, F.MF_X], int(marg[j, F.MF_SIGMA])) for j in range(len(marg))]
        for j in range(len(marg)):
            s = marg[j, F.MF_SIGMA]
            # A margin in the boundary cell moving towards the boundary: the material
            # reaches it (a margin just born at a wall moves away from it).
            towards = s * marg[j, F.MF_U] > 0.0
            if s > 0 and P[j] >= n - 1 and towards:
                keep[j] = False
                self._event(state.t, f"front reached the downslope boundary ({p.right}) at "
                                     f"t = {state.t:.6g}, x = {marg[j, F.MF_X]:.6g}: captured from then on")
            elif s < 0 and P[j] <= 0 and towards:
                keep[j] = False
                self._event(state.t, f"tail reached the upslope boundary ({p.left}) at "
                                     f"t = {state.t:.6g}, x = {marg[j, F.MF_X]:.6g}: captured from then on")
            # The last margin of a body whose other side already belongs to a boundary
            # (its front left through an open end, or it lies against a wall) needs
            # _ROOM cells of material between it and that boundary: closer, the body
            # is leaving (or piled there) and the rest of it is captured.
            elif s < 0 and j == len(marg) - 1 and P[j] >= n - 1 - _ROOM:
                keep[j] = False
                self._event(state.t, f"tail came within {_ROOM} cells of the downslope boundary "
                                     f"({p.right}) at t = {state.t:.6g}, x = {marg[j, F.MF_X]:.6g}: "
                                     f"the body's rest is captured from then on")
            elif s > 0 and j == 0 and P[j] <= _ROOM:
                keep[j] = False
                self._event(state.t, f"front came within {_ROOM} cells of the upslope boundary "
                                     f"({p.left}) at t = {state.t:.6g}, x = {marg[j, F.MF_X]:.6g}: "
                                     f"the body's rest is captured from then on")
        for j in range(len(marg) - 1):
            if marg[j, F.MF_SIGMA] > 0 > marg[j + 1, F.MF_SIGMA] and P[j + 1] - P[j] < 2 * _ROOM:
                keep[j] = keep[j + 1] = False
                self._event(state.t, f"two bodies met at t = {state.t:.6g}, x = {marg[j, F.MF_X]:.6g}: "
                                     f"their margins there are captured from then on")
        if not keep.all():
            marg = marg[keep]
        state = self._merge_empty_resting(replace(state, margins=marg), before)
        state = self._separations(state, state.margins)
        return self._surges(self._splits(state))

    def _cell(self, x, sigma):
        """Array index of the cell of a margin at x (`margins.locate`: material on its
        inner side)."""
        return _geometry.locate(x, sigma, self.problem.x_min - 0.5 * self.dx, self.dx)[0] - 1

    def _overtaken(self, state):
        """Rows of the fans whose material two or three cells behind the margin moves
        outward faster than the margin: a surge has caught the rarefaction tip."""
        F = self._F
        marg, h, m = state.margins, state.h, state.m
        n = len(h)
        caught = []
        for k, row in enumerate(marg):
            if row[F.MF_KIND] != F.KIND_FAN:
                continue
            s = int(row[F.MF_SIGMA])
            P = self._cell(row[F.MF_X], s)
            if not _ROOM < P < n - 1 - _ROOM:
                continue      # the boundary's cells: `_topology` retires it there
            # (Behind a rarefaction tip u = u_F - 2 sqrt(beta h) < u_F; the margin
            # allows for the under-resolved tip's few per cent.)
            slack = _SURGE * (abs(row[F.MF_U]) + math.sqrt(row[F.MF_BETA] * row[F.MF_HE]))
            if any(h[i] > 0.0 and s * m[i] / h[i] > s * row[F.MF_U] + slack for i in (P - 2 * s, P - 3 * s)):
                caught.append(k)
        return caught

    def _surges(self, state):
        """A fan whose tip a surge has caught (`_overtaken`) is captured from then on.

        Its tip is no longer a rarefaction tip, so its carried velocity is wrong (the
        surge would run through the margin), and an edge's fitted velocity behind a
        shock at a dry front is not reliable either (measured: docs/front_tracking.md,
        section 11); the captured front is noc's.
        """
        F = self._F
        caught = self._overtaken(state)
        if not caught:
            return state
        marg = state.margins
        for k in caught:
            self._event(state.t, f"{'front' if marg[k, F.MF_SIGMA] > 0 else 'tail'} at x = {marg[k, F.MF_X]:.6g} "
                                 f"overtaken by a faster surge at t = {state.t:.6g}: captured from then on")
        return self._summarise(replace(state, margins=np.delete(marg, caught, axis=0)))

    def _gap(self, state):
        """(first, last) cells of the widest run of at least _GAP cells inside one body
        where h < _SEPARATION of the body's largest thickness, with material on both sides and
        _ROOM cells between the run and each margin cell; None if there is none."""
        F = self._F
        marg, h = state.margins, state.h
        n = len(h)
        if len(marg) == 0:
            return None
        # The cells of each body: from its tail's cell (or x_min) to its front's (the
        # cell a margin on a face belongs to does not matter: the search keeps _ROOM
        # cells off each margin).
        sig = marg[:, F.MF_SIGMA].tolist()
        cells = ((marg[:, F.MF_X] - self.problem.x_min) // self.dx).astype(np.int64).tolist()
        starts = ([0] if sig[0] > 0 else []) + [c for c, q in zip(cells, sig) if q < 0]
        ends = [c for c, q in zip(cells, sig) if q > 0] + ([n - 1] if sig[-1] < 0 else [])
        best = None
        for a, b in zip(starts, ends):
            lo, hi = a + _ROOM + 1, b - _ROOM - 1
            if hi - lo < _GAP:
                continue
            inner = h[lo:hi + 1]
            threshold = _SEPARATION * h[a:b + 1].max()
            if not inner.min() < threshold:
                continue          # the usual case: one reduction, no split
            seg = inner < threshold
            if seg.all():
                continue
            # Runs of thin cells with a wet cell on each side (inside the segment).
            edges = np.flatnonzero(np.diff(np.concatenate([[0], seg.astype(np.int8), [0]])))
            for i, j in zip(edges[::2], edges[1::2]):
                if j - i >= _GAP and i > 0 and j < len(seg) and (best is None or j - i > best[1] - best[0] + 1):
                    best = (lo + i, lo + j - 1)
        return best

    def _splits(self, state):
        """Where a layer inside a body has thinned to nothing over _GAP cells (a cap
        split by a ridge, a body leaving a deposit behind on a slope), the body is
        two: a front is born at the run's upslope end and a tail at its downslope
        end, tracked from then on; the run's contents join the cells beside it
        (mass and momentum kept)."""
        gap = self._gap(state)
        if gap is None:
            return state
        F, p, dx = self._F, self.problem, self.dx
        a, b = gap
        h, m = state.h.copy(), state.m.copy()
        mid = (a + b + 1) // 2
        h[a - 1] += h[a:mid].sum()
        m[a - 1] += m[a:mid].sum()
        h[b + 1] += h[mid:b + 1].sum()
        m[b + 1] += m[mid:b + 1].sum()
        h[a:b + 1] = 0.0
        m[a:b + 1] = 0.0
        rows = []
        for sigma, x, inner in ((1, p.x_min + a * dx, a - 1), (-1, p.x_min + (b + 1) * dx, b + 1)):
            row = np.zeros(F.MF_SIZE)
            row[F.MF_SIGMA], row[F.MF_KIND], row[F.MF_T0] = sigma, F.KIND_EDGE, math.nan
            row[F.MF_X] = x
            row[F.MF_U] = m[inner] / h[inner]
            rows.append(row)
        marg = np.vstack([state.margins] + [r[None, :] for r in rows])
        marg = marg[np.argsort(marg[:, F.MF_X], kind="stable")]
        self._event(state.t, f"a body split at t = {state.t:.6g}: h < {_SEPARATION:g} of its largest "
                             f"thickness over [{p.x_min + a * dx:.6g}, {p.x_min + (b + 1) * dx:.6g}]; a front "
                             f"and a tail are born at its ends, tracked from then on")
        return self._summarise(replace(state, h=h, m=m, margins=marg, rest=None))

    def _merge_empty_resting(self, state, before):
        """A margin that slid back into material at rest moves onto its inner face.

        When the friction test of the resting update (docs/rest.md, section 3) does
        not hold a margin whose material is at rest, the margin moves but its cells
        keep no momentum: the edge would creep into its deposit without momentum
        for ever.  The margin cell's content is put into the inner cell (mass kept)
        and the margin on that cell's outer face, where the pressure of the full
        cells behind decides whether the edge is held.
        """
        F, p, dx = self._F, self.problem, self.dx
        marg = state.margins
        if before is None or len(before) != len(marg):
            return state
        h, m = state.h, state.m
        n = len(h)
        x0 = p.x_min - 0.5 * dx
        changed = False
        for j in range(len(marg)):
            s = int(marg[j, F.MF_SIGMA])
            # Only a margin that retreated into its deposit (a sliver sliding back).
            if s * (marg[j, F.MF_X] - before[j, F.MF_X]) >= 0.0 or before[j, F.MF_SIGMA] != s:
                continue
            P, d = _geometry.locate(marg[j, F.MF_X], s, x0, dx)
            c = P - 1
            i1, i2 = c - s, c - 2 * s
            if not (0 <= min(c, i2) and max(c, i2) < n) or d == dx:
                continue
            # The margin cell may carry the inward momentum of its own slide (it keeps
            # the momentum its update gave it, docs/front_tracking.md section 7): a sliver
            # sliding back into resting material joins it all the same, and that small
            # inward momentum is dropped, as the friction holding the cells it joins
            # would take it (margin momentum is reset, not conserved: section 5, 4).
            if marg[j, F.MF_U] != 0.0 or s * m[c] > 0.0 or m[i1] != 0.0 or m[i2] != 0.0 or h[c] <= 0.0:
                continue
            if not changed:
                h, m, marg, changed = h.copy(), m.copy(), marg.copy(), True
            h[i1] += h[c]
            h[c] = 0.0
            m[c] = 0.0
            marg[j, F.MF_X] = p.x_min + (i1 + (1 if s > 0 else 0)) * dx
        if not changed:
            return state
        return replace(state, h=h, m=m, margins=marg, rest=None)

    def _separations(self, state, marg):
        """A tail (front) at an upslope (downslope) wall where the body leaves it.

        When the wall cell holds less than `_SEPARATION` of the body's largest
        thickness and the material next to it moves away, the wall cell's content
        joins its neighbour (mass and momentum kept) and a margin is born on the
        face between them, so that the cells on the wall stay empty while it is
        tracked.  Returns the state with the new margin table.
        """
        F, p, dx = self._F, self.problem, self.dx
        h, m = state.h, state.m
        n = len(h)
        born = []
        if p.left == "wall" and (len(marg) == 0 or marg[0, F.MF_SIGMA] > 0) and h[0] > 0.0:
            stop = n if len(marg) == 0 else max(int((marg[0, F.MF_X] - p.x_min) / dx), 1)
            if h[0] < _SEPARATION * h[:stop].max() and m[1] > 0.0:
                born.append((-1, 0, 1))
        if p.right == "wall" and (len(marg) == 0 or marg[-1, F.MF_SIGMA] < 0) and h[-1] > 0.0:
            start = 0 if len(marg) == 0 else min(int((marg[-1, F.MF_X] - p.x_min) / dx), n - 1)
            if h[-1] < _SEPARATION * h[start:].max() and m[-2] < 0.0:
                born.append((1, n - 1, n - 2))
        if not born:
            return state
        h, m = h.copy(), m.copy()
        for sigma, wall, inner in born:
            h[inner] += h[wall]
            m[inner] += m[wall]
            h[wall] = m[wall] = 0.0
            row = np.zeros(F.MF_SIZE)
            row[F.MF_SIGMA], row[F.MF_KIND], row[F.MF_T0] = sigma, F.KIND_EDGE, math.nan
            row[F.MF_X] = p.x_min + dx if sigma < 0 else p.x_max - dx
            row[F.MF_U] = m[inner] / h[inner]
            marg = np.vstack([row[None, :], marg]) if sigma < 0 else np.vstack([marg, row[None, :]])
            self._event(state.t, f"{'tail' if sigma < 0 else 'front'} born at the "
                                 f"{'upslope' if sigma < 0 else 'downslope'} wall at t = {state.t:.6g} "
                                 f"(the material left it): tracked from then on")
        return replace(state, h=h, m=m, margins=marg, rest=None)

    def _event(self, t, text):
        self._events.append((t, text))
        print(f"avaflow1d: warning: noc-ft: {text}", file=sys.stderr)

    @staticmethod
    def _outermost(marg):
        """x_front, u_front, x_tail, u_tail of the outermost tracked front and tail (NaN if none)."""
        # Fields MF_SIGMA, MF_X, MF_U = 0, 1, 2 (`ft_kernels`).
        nan = math.nan
        front = (float(marg[-1, 1]), float(marg[-1, 2])) if len(marg) and marg[-1, 0] > 0 else (nan, nan)
        tail = (float(marg[0, 1]), float(marg[0, 2])) if len(marg) and marg[0, 0] < 0 else (nan, nan)
        return dict(x_front=front[0], u_front=front[1], x_tail=tail[0], u_tail=tail[1])

    def _summarise(self, state):
        """The state with its outermost tracked front and tail recorded."""
        return replace(state, **self._outermost(state.margins))
