"""The Lagrangian moving-mesh scheme (SPEC section 3, the paper's (33)-(40), (80)).

N material cells between boundaries b_0 < ... < b_N; cell j = [b_{j-1}, b_j] keeps
its volume V_j, so h_j = V_j / (b_j - b_{j-1}) (34).  The boundaries move with
velocities that live at half time levels (leapfrog, (35)-(36)).

Variable-step leapfrog
----------------------
The driver equalises steps before every output time, so consecutive steps need not
have the same length.  The state holds b at t^n, the boundary velocities u at
t^n - lag/2 and `lag`, the length of the previous step.  A step of length dt is

    u^{n+1/2} = u^{n-1/2} + (lag + dt)/2 * a(b^n, u^{n-1/2})      (kick)
    b^{n+1}   = b^n + dt * u^{n+1/2}                                (drift, (35))

i.e. velocity Verlet with the closing half kick of the previous step (lag/2) and
the opening half kick of this one (dt/2) merged; it is second order for any
sequence of step lengths and is the paper's leapfrog (36) when they are all equal.
At t = 0, lag = 0 and u = u^0, so the first step is the half-Euler start
u^{1/2} = u^0 + (dt/2) a(b^0, u^0) of SPEC section 3.  Outputs use the velocities
synchronised to t^n by the half kick u^{n-1/2} + (lag/2) a(b^n, u^{n-1/2}).

Coulomb friction is a threshold on each kick (SPEC section 1): it reduces |u| by
at most the kick's friction impulse and stops, but never reverses, a boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SceneError, SimulationFailed
from ..scene.schema import Key
from .base import Backend, Observation
from .noc import resistance, threshold_friction

__all__ = ["Lagrangian", "LagrangianState", "Ends", "active_cells", "acceleration", "kick", "remap"]

#: Relative size below which a velocity difference counts as zero (choice of K).
_ROUNDING = 1e-10

#: End kinds of the material domain.
FREE, OPEN, WALL = "free", "open", "wall"


@dataclass(frozen=True)
class LagrangianState:
    """Boundary positions at t^n and velocities at t^n - lag/2.

    Attributes
    ----------
    b : ndarray, shape (N + 1,)
        Cell boundaries at t^n.
    u : ndarray, shape (N + 1,)
        Boundary velocities at t^n - lag/2.
    lag : float
        Length of the previous step (0 at t = 0, where u is u^0).
    """

    b: np.ndarray
    u: np.ndarray
    lag: float = 0.0


@dataclass(frozen=True)
class Ends:
    """How the two end boundaries move: `FREE` margin, `OPEN` (inflow/outflow) or `WALL`."""

    left: str = FREE
    right: str = FREE


def active_cells(u):
    """True for the cells that stretch (u_j >= u_{j-1}; rounding counts as equal).

    Parameters
    ----------
    u : ndarray, shape (N + 1,)
        Boundary velocities.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    du = u[1:] - u[:-1]
    tiny = _ROUNDING * (np.abs(u[1:]) + np.abs(u[:-1]))
    return du >= -tiny


def acceleration(b, u, volume, coef_b, coef_c, ends, k_gradient=True, viscosity=0.0):
    """Right-hand side of (36) without friction, and the friction limit.

    Parameters
    ----------
    b, u : ndarray, shape (N + 1,)
        Boundary positions and (lagged) velocities.
    volume : ndarray, shape (N,)
        Cell volumes V_j.
    coef_b, coef_c : Coefficients
        Physics coefficients at the boundaries and at the cell centres.
    ends : Ends
    k_gradient : bool
        Keep the term -(1/2) h_{j+1/2} d(beta)/dx of (36), (40).
    viscosity : float
        mu of the artificial viscosity mu d^2u/dx^2 (interior boundaries only).

    Returns
    -------
    accel : ndarray, shape (N + 1,)
        Driving minus pressure terms (plus viscosity); 0 at a wall end.
    limit : ndarray or None, shape (N + 1,)
        Friction deceleration bound tan(delta)(g cos zeta + kappa u^2) (None: no friction).
    """
    w = np.diff(b)
    h = volume / w
    c = 0.5 * (b[:-1] + b[1:])
    active = active_cells(u)
    # beta = eps g cos(zeta) K: the cell's K, evaluated at its centre and at its boundaries.
    beta_c = np.where(active, coef_c.beta_act, coef_c.beta_pass)
    ba, bp = coef_b.beta_act, coef_b.beta_pass
    beta_left_of = np.where(active, ba[1:], bp[1:])    # cell j's K at its right boundary b_j
    beta_right_of = np.where(active, ba[:-1], bp[:-1])  # cell j's K at its left boundary b_{j-1}

    accel = coef_b.drive.astype(float, copy=True)
    # Interior boundaries: mean K of the two cells (39), (40).
    dc = c[1:] - c[:-1]
    beta_mid = 0.5 * (beta_left_of[:-1] + beta_right_of[1:])
    accel[1:-1] -= beta_mid * (h[1:] - h[:-1]) / dc
    if k_gradient:
        accel[1:-1] -= 0.25 * (h[1:] + h[:-1]) * (beta_c[1:] - beta_c[:-1]) / dc
    if viscosity:
        span = b[2:] - b[:-2]
        du = np.diff(u) / w
        accel[1:-1] += viscosity * 2.0 * (du[1:] - du[:-1]) / span
    # Ends: a free margin has h = 0 at the margin point itself, so the one-sided
    # gradient is 2 h/w and the K-gradient term vanishes (h_{1/2} = h/2 times a
    # difference across no cell); an open end has dh/dx = 0, so du/dt = s.
    if ends.left == FREE:
        accel[0] -= beta_right_of[0] * 2.0 * h[0] / w[0]
    if ends.right == FREE:
        accel[-1] += beta_left_of[-1] * 2.0 * h[-1] / w[-1]
    limit = None
    if coef_b.resist is not None:
        limit = resistance(coef_b, u)
    if ends.left == WALL:
        accel[0] = 0.0
        if limit is not None:
            limit[0] = 0.0
    if ends.right == WALL:
        accel[-1] = 0.0
        if limit is not None:
            limit[-1] = 0.0
    return accel, limit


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


class Lagrangian(Backend):
    """Material cells of fixed volume moved by a leapfrog in the velocity form (36)."""

    name = "lagrangian"
    description = "Lagrangian moving mesh: material cells of fixed volume, leapfrog velocities"
    # The velocity form puts shocks in the wrong place and cells invert where they
    # form (docs/lagrangian.md).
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
    )

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        p = problem
        o = self.options
        self.physics = p.physics
        self.h_dry = 1e-12 * p.h_scale
        self.k_gradient = bool(o["k_gradient"])
        self.viscosity = float(o["viscosity"] or 0.0)
        lo, hi = p.initial.support
        lo, hi = max(lo, p.x_min), min(hi, p.x_max)
        if not hi > lo:
            raise SceneError("release", f"lies outside the domain [{p.x_min:g}, {p.x_max:g}]")
        self.support = (lo, hi)
        cells = o["cells"]
        if cells is None:
            cells = max(2, int(round((hi - lo) / p.dx)))
        self.cells = int(cells)
        # An end is open (inflow/outflow) or a wall only where the material touches
        # the domain boundary; anywhere else it is a free margin.
        touches = {"left": lo <= p.x_min, "right": hi >= p.x_max}
        kinds = {"left": p.left, "right": p.right}
        end = {}
        for side in ("left", "right"):
            if touches[side] and kinds[side] in ("inflow", "outflow"):
                end[side] = OPEN
            elif touches[side] and kinds[side] == "wall":
                end[side] = WALL
            else:
                end[side] = FREE
        self.ends = Ends(end["left"], end["right"])
        b0 = np.linspace(lo, hi, self.cells + 1)
        self._b0 = b0
        hint, _ = p.initial.integrals(b0)
        self.volume = np.asarray(hint, dtype=float)
        self.total = float(self.volume.sum())
        self._grid_edges = p.edges
        self._last_acceleration = None

    # -- protocol ----------------------------------------------------------------
    def initial_state(self):
        """Boundaries equally spaced over the support; u per (80)."""
        b = self._b0
        c = 0.5 * (b[:-1] + b[1:])
        # Dual intervals [c_j, c_{j+1}], half intervals at the ends.
        dual = np.concatenate([[b[0]], c, [b[-1]]])
        hi, mi = self.problem.initial.integrals(dual)
        point = np.asarray(self.problem.initial.u(b), dtype=float)
        wet = hi > 0.0
        u = np.where(wet, mi / np.where(wet, hi, 1.0), point)
        if self.ends.left == WALL:
            u[0] = 0.0
        if self.ends.right == WALL:
            u[-1] = 0.0
        return LagrangianState(b.copy(), u, 0.0)

    def max_step(self, state):
        if self.options["dt"] is not None:
            return float(self.options["dt"])
        b, u = state.b, state.u
        w = np.diff(b)
        h = self.volume / w
        coef = self.physics.coefficients(0.5 * (b[:-1] + b[1:]))
        beta = np.maximum(coef.beta_act, coef.beta_pass)
        # Wave speed relative to the material, plus the closing speed of the boundaries.
        speed = np.sqrt(beta * h) + np.maximum(u[:-1] - u[1:], 0.0)
        dt = self.problem.cfl * float(np.min(w / np.maximum(speed, 1e-300)))
        if self.viscosity > 0.0:
            dt = min(dt, float(np.min(w)) ** 2 / (2.0 * self.viscosity))
        return dt

    def step(self, state, dt):
        u_half = self._kick(state.b, state.u, 0.5 * (state.lag + dt))
        b = state.b + dt * u_half
        return LagrangianState(b, u_half, float(dt))

    def observe(self, state):
        b = state.b
        u = self.synchronised(state)
        h_cell = self.volume / np.diff(b)
        u_cell = 0.5 * (u[:-1] + u[1:])
        edges = self.problem.edges
        dx = self.problem.dx
        hint, below, above = remap(b, h_cell, edges)
        mint, _, _ = remap(b, h_cell * u_cell, edges)
        native = {
            "node_x": (("node",), b.copy(),
                       {"long_name": "position of the material cell boundaries", "kind": "length"}),
            "node_u": (("node",), u,
                       {"long_name": "velocity of the material cell boundaries", "kind": "velocity"}),
            "cell_h": (("cell",), h_cell,
                       {"long_name": "thickness of the material cells", "kind": "length"}),
        }
        # F is monotone, so only rounding could make a difference negative.
        hint = np.maximum(hint, 0.0)
        return Observation(hint / dx, mint / dx, float(b[-1]), float(b[0]),
                           mass_inflow_left=-below, mass_inflow_right=-above, native=native)

    def boundary_volumes(self, state):
        # observe's remap at the two ends only: the driver asks after every step.
        b = state.b
        cum = np.concatenate([[0.0], np.cumsum(self.volume / np.diff(b) * np.diff(b))])
        ends = np.interp([self.problem.x_min, self.problem.x_max], b, cum, left=0.0, right=cum[-1])
        return -float(ends[0]), -float(cum[-1] - ends[1])

    def grid_state(self, state):
        # observe()'s h and m (the same operations, so the same numbers) without
        # its native arrays: accumulators ask for them every step.
        b = state.b
        u = self.synchronised(state)
        h_cell = self.volume / np.diff(b)
        edges = self._grid_edges
        hint, _, _ = remap(b, h_cell, edges)
        mint, _, _ = remap(b, h_cell * (0.5 * (u[:-1] + u[1:])), edges)
        dx = self.problem.dx
        return np.maximum(hint, 0.0) / dx, mint / dx

    def check(self, state, t):
        b, u = state.b, state.u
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

    # -- the scheme ----------------------------------------------------------------
    def synchronised(self, state):
        """Boundary velocities at t^n: the closing half kick of the last step."""
        if state.lag == 0.0:
            return state.u.copy()
        return self._kick(state.b, state.u, 0.5 * state.lag)

    def _kick(self, b, u, duration):
        # The synchronising half kick of an observation and the next step's kick
        # start from the same (b, u) arrays (states are never changed in place):
        # their acceleration is computed once.
        memo = self._last_acceleration
        if memo is not None and memo[0] is b and memo[1] is u:
            accel, limit = memo[2], memo[3]
        else:
            coef_b = self.physics.coefficients(b)
            coef_c = self.physics.coefficients(0.5 * (b[:-1] + b[1:]))
            accel, limit = acceleration(b, u, self.volume, coef_b, coef_c, self.ends,
                                        self.k_gradient, self.viscosity)
            self._last_acceleration = (b, u, accel, limit)
        return kick(u, accel, limit, duration)
