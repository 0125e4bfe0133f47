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
* Earth pressure by the strain rate the kick produces: a cell takes K_pass only if
  it shrinks over the kick even with K_pass, K_act otherwise (`switching_kick`), and a cell in between the K that keeps it
  rigid (`reactive_kick`); a cell at rest keeps the K it came to rest with.
* Boundaries follow one rule for every backend (docs/lagrangian.md, "Boundaries").

Coulomb friction is a threshold on each kick: it reduces |u| by at most the kick's
friction impulse and stops, but never reverses, a node.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError, SimulationFailed, StepRejected
from ..keys import Key
from .base import Backend, Observation
from .chain import (EXTRAPOLATED, FREE, OPEN, WALL, ZERO_GRADIENT, Ends, active_cells, kick, margin_depth,
                    margin_slope, node_gradients, node_thickness, pressure_terms, reactive_kick,
                    switching_kick)
from .chain_grid import cut_at_open_ends, momentum_on_grid, profile, reconstruct, remap, remap_hermite
from .noc import resistance

__all__ = ["Lagrangian", "LagrangianState", "Ends", "active_cells", "node_gradients", "margin_slope",
           "margin_depth", "pressure_terms", "switching_kick", "kick", "remap", "reconstruct", "remap_hermite",
           "profile", "momentum_on_grid", "node_thickness", "cut_at_open_ends", "FREE", "WALL",
           "ZERO_GRADIENT", "EXTRAPOLATED", "OPEN", "SHOCK_COMPRESSION"]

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
    theta : ndarray, shape (N,), optional
        Each cell's share of K_pass in the last step's kick (None: K_act everywhere,
        as at t = 0).  A cell at rest keeps it (`Lagrangian._kick`).
    """

    b: np.ndarray
    u: np.ndarray
    lag: float = 0.0
    left: str = FREE
    right: str = FREE
    theta: np.ndarray | None = None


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
        self._controlled = o["dt"] is None and not self.paper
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
        # The chain spans the material only: empty cells at its ends (a table whose
        # first or last points have h = 0) would be margins with nothing in them.
        wet = np.flatnonzero(volume > 0.0)
        if wet[0] > 0 or wet[-1] < self.cells - 1:
            lo, hi = float(b0[wet[0]]), float(b0[wet[-1] + 1])
            self.support = (lo, hi)
            b0 = np.linspace(lo, hi, self.cells + 1)
            volume = np.asarray(p.initial.integrals(b0)[0], dtype=float)
        # One body only: empty cells inside the chain have no mass and no margins, and
        # the nodes next to them are not margins either, so such cells close up or
        # blow apart (the step collapsed).  Refused before the run.
        empty = np.flatnonzero(~(volume > 0.0))
        if empty.size:
            j = int(empty[0])
            raise SceneError(
                "release", f"holds separate bodies (no material between x = {b0[j]:.6g} and "
                f"{b0[j + 1]:.6g}): the lagrangian solver moves one body; use noc or noc-ft")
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
        self._volume_cache = None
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
        u_half, theta = self._kick(state.b, state.u, 0.5 * (state.lag + dt), left, right, state.theta)
        b = state.b + dt * u_half
        # A margin that reaches a wall stops on it (the material piles against it).
        if self.side["left"] == "wall" and left == FREE and b[0] <= p.x_min:
            b[0], u_half[0], left = p.x_min, 0.0, WALL
        if self.side["right"] == "wall" and right == FREE and b[-1] >= p.x_max:
            b[-1], u_half[-1], right = p.x_max, 0.0, WALL
        # The step length comes from the lagged velocities; a kick that closes a cell
        # far faster (a fast impact on a wall: the cell against it is compressed
        # before its pressure can answer) would invert it, and a margin that reaches a wall is put on
        # it with the nodes behind it possibly beyond.  Such a step is taken again,
        # shorter: no cell loses more than half its width in one step.  (Not with a
        # fixed `dt` or the published scheme: their steps are the user's.)
        w0, w1 = np.diff(state.b), np.diff(b)
        if self._controlled and np.any(w1 < 0.5 * w0):
            j = int(np.argmin(w1 / w0))
            raise StepRejected(0.5 * dt, f"material cell {j + 1} would close by more than half "
                                          f"in one step (x = {0.5 * (b[j] + b[j + 1]):.6g})")
        # Material that went on beyond an open end and has come inside now has an
        # edge next to vacuum: a margin.
        if self.side["left"] == "open" and left in (ZERO_GRADIENT, EXTRAPOLATED) and b[0] > p.x_min:
            left = FREE
        if self.side["right"] == "open" and right in (ZERO_GRADIENT, EXTRAPOLATED) and b[-1] < p.x_max:
            right = FREE
        return LagrangianState(b, u_half, float(dt), left, right, theta)

    def _volumes(self, state):
        """The chain cut at the open ends, h on the grid and the volume that crossed each end.

        Computed once per state.  Needs no velocities (the cut does not depend on
        them), so the driver's budget, which asks every step, costs no extra kick.

        Returns
        -------
        b, volume, ends, slopes, h, inflow_left, inflow_right
            The chain inside the domain, its node values of h (None for the
            piecewise-constant output), the cell averages on the grid and the volume
            that has crossed each end.
        """
        cached = self._volume_cache
        if cached is not None and cached[0] is state:
            return cached[1]
        p = self.problem
        b, _, volume, ends, gone = cut_at_open_ends(state.b, state.u, self.volume, Ends(state.left, state.right),
                                                    p.x_min, p.x_max, self.side["left"] == "open",
                                                    self.side["right"] == "open")
        edges = self._grid_edges
        hn = None
        if volume.size == 0:
            hint = np.zeros(p.cells)
            below = above = 0.0
        elif self.paper:
            hint, below, above = remap(b, volume / np.diff(b), edges)
        else:
            hn = reconstruct(b, volume / np.diff(b), ends)
            hint, below, above = remap_hermite(b, volume, hn, edges)
        # F is monotone, so only rounding could make a difference negative.
        hint = np.maximum(hint, 0.0)
        result = (b, volume, ends, hn, hint / p.dx, self._outside0["left"] - below - gone["left"],
                  self._outside0["right"] - above - gone["right"])
        self._volume_cache = (state, result)
        return result

    def _gridded(self, state):
        """The state on the grid as `observe` reports it, computed once per state.

        Returns b, volume, u0, h, m, inflow_left, inflow_right: the chain inside the
        domain, the velocities at t^n, the cell averages on the grid and the volume
        that has crossed each end.
        """
        cached = self._grid_cache
        if cached is not None and cached[0] is state:
            return cached[1]
        p = self.problem
        b, volume, ends, hn, h, inflow_left, inflow_right = self._volumes(state)
        u0 = self.synchronised(state)
        _, u, _, _, _ = cut_at_open_ends(state.b, u0, self.volume, Ends(state.left, state.right),
                                         p.x_min, p.x_max, self.side["left"] == "open",
                                         self.side["right"] == "open")
        if volume.size == 0:
            mint = np.zeros(p.cells)
        elif self.paper:
            mint, _, _ = remap(b, volume / np.diff(b) * 0.5 * (u[:-1] + u[1:]), self._grid_edges)
        else:
            mint = momentum_on_grid(b, volume, hn, u, self._grid_edges)
        result = (b, volume, u0, h, mint / p.dx, inflow_left, inflow_right)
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

    def boundary_volumes(self, state):
        return self._volumes(state)[5:7]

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
        return self._kick(state.b, state.u, 0.5 * state.lag, state.left, state.right, state.theta)[0]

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

    def _kick(self, b, u, duration, left, right, resting_theta=None):
        """Node velocities after a kick of `duration`, and each cell's share of K_pass.

        `resting_theta` is the previous kick's K of each cell, which a cell whose two
        nodes are at rest keeps.
        """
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
            # K_pass where a cell shrinks even with it, K_act where it stretches even
            # with K_act, and in between the K that keeps it rigid (`reactive_kick`).
            # With the two bounds only, cells behind a stopping front took K_act and
            # problem 3's deposit came out 7 % of its travel short of noc's.  A cell
            # at rest keeps the K it came to rest with: the pressure that holds a pile
            # (giving it K_act, as noc's k_rest, let a pile held by a wall on a slope
            # steeper than delta slide again once it stopped, and creep); a release
            # at rest starts with K_act everywhere, so a step still slumps as noc's.
            kept = np.zeros(len(theta)) if resting_theta is None else resting_theta
            new, theta = reactive_kick(u, a0, dl, dr, limit, duration, held, np.where(held, kept, theta))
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
        return new, np.asarray(theta, dtype=float).copy()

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
