"""The Nessyahu-Tadmor non-oscillatory central (NOC) scheme (paper (41)-(49); docs/numerics.md).

One elementary step maps cell averages on a grid to the grid staggered by dx/2;
`Noc.step` takes two of them, so every state the driver sees lives on the cells of
``[domain]``.  The kernels are pure functions of numpy arrays; the backend object
only holds the coefficient arrays of the fixed point sets and the options.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import OptionError, SimulationFailed, StepRejected
from ..keys import Key
from .base import Backend, Observation
from .reconstruct import SLOPES, WENO_EPS

__all__ = ["Noc", "NocState", "margins_by_threshold"]

#: Hard stability limit of the staggered scheme (49).
CFL_LIMIT = 0.5
#: Relative size below which a velocity difference is taken as zero (choice of K).
_ROUNDING = 1e-10
#: Mass through a wall or into an open end, relative to the mass, that counts as a
#: crossing (the budget is exact to rounding, about 1e-16 per step).
_CROSSING = 1e-10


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
        Resting slopes of h (docs/rest.md).
    """

    h: np.ndarray
    m: np.ndarray
    parity: int = 0
    inflow_left: float = 0.0
    inflow_right: float = 0.0
    #: Slopes of h that split resting cells back into the halves they were made of
    #: (NaN where a cell is not at rest; None: none at rest), see docs/rest.md.
    rest: np.ndarray | None = None


def threshold_friction(m_trial, limit):
    """Apply Coulomb friction as a threshold: stop if |m| <= limit, else reduce |m|.

    Friction never reverses the momentum of a step (docs/rest.md §1).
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


class Noc(Backend):
    """Staggered NOC scheme with limited, central or central-WENO reconstructions.

    With a quadratic reconstruction (weno3, central3) the staggered averages are
    still exact integrals (the centred quadratic part has zero mean over each half
    cell), and the predictor and the quarter-point sources use the point values of
    R_j (docs/numerics.md, "Reconstructions").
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
        Key("order", "int", 2, "Order of the scheme: 2 (the schemes above), or 3 (central WENO "
            "quadratics, Cauchy-Kovalevskaya predictor, Simpson quadrature; reconstruction weno3, "
            "its default, or central3; docs/third_order.md).", minimum=2, maximum=3),
    )

    def __init__(self, problem, **options):
        if options.get("order") == 3 and "reconstruction" not in options:
            options = {**options, "reconstruction": "weno3"}
        super().__init__(problem, **options)
        p = problem
        o = self.options
        self.h_min = self._vacuum_threshold()
        self.margin_threshold = (
            o["margin_threshold"] if o["margin_threshold"] is not None else 1e-3 * p.h_scale
        )
        self.dx = p.dx
        self.physics = p.physics
        self.switching = p.physics.switching
        self._coef = [self._point_sets(parity) for parity in (0, 1)]
        h0, m0 = p.initial.cell_averages(p.edges)
        self._inflow = {"left": (h0[0], m0[0]), "right": (h0[-1], m0[-1])}
        self._mass_scale = float(np.sum(np.abs(h0))) * self.dx
        self._compile_options()

    def _vacuum(self):
        """How dry cells are treated: ``"cut-off"``, ``"thin-layer"`` (the option
        ``vacuum``) or ``"tracked"`` (a subclass that tracks the margins)."""
        return self.options["vacuum"]

    def _vacuum_threshold(self):
        """h_min: the option, or 1e-4 of the largest initial thickness."""
        h_min = self.options["h_min"]
        return h_min if h_min is not None else 1e-4 * self.problem.h_scale

    def _compile_options(self):
        """The options and coefficients in the form the kernels take (`kernels`)."""
        from . import kernels as k   # numba loads with the first backend, not at import

        self._k = k
        o, c0 = self.options, self._coef[0]["centre"]
        iopt = np.zeros(k.IOPT_SIZE, np.int64)
        iopt[k.IOPT_RECON] = k.RECON[o["reconstruction"]]
        iopt[k.IOPT_JACOBIAN_FREE] = o["predictor"] == "jacobian-free"
        iopt[k.IOPT_SWITCHING] = self.switching
        iopt[k.IOPT_REST_ACTIVE] = o["k_rest"] == "active"
        iopt[k.IOPT_RESIST] = c0.resist is not None
        iopt[k.IOPT_U2] = c0.resist_u2 is not None
        iopt[k.IOPT_LEFT] = k.SIDE[self.problem.left]
        iopt[k.IOPT_RIGHT] = k.SIDE[self.problem.right]
        vacuum = self._vacuum()
        iopt[k.IOPT_CUTOFF] = vacuum == "cut-off"
        iopt[k.IOPT_WET_DRY] = vacuum != "tracked"
        fopt = np.zeros(k.FOPT_SIZE)
        fopt[k.FOPT_DX], fopt[k.FOPT_H_DRY], fopt[k.FOPT_H_MIN] = self.dx, self.h_dry, self.h_min
        (fopt[k.FOPT_IN_LH], fopt[k.FOPT_IN_LM]), (fopt[k.FOPT_IN_RH], fopt[k.FOPT_IN_RM]) = (
            self._inflow["left"], self._inflow["right"])
        fopt[k.FOPT_WENO_EPS], fopt[k.FOPT_ROUNDING], fopt[k.FOPT_CFL_LIMIT] = WENO_EPS, _ROUNDING, CFL_LIMIT
        self._iopt, self._fopt = iopt, fopt
        fields = ("beta_act", "beta_pass", "dbeta_act", "dbeta_pass", "drive", "resist", "resist_u2")
        self._coef_array = []
        for sets in self._coef:
            arr = np.zeros((3, k.FIELDS, len(sets["centre"].x)))
            for i, name in enumerate(("centre", "right", "left")):
                c = sets[name]
                views = {}
                for j, field in enumerate(fields):
                    value = getattr(c, field)
                    if value is not None:
                        arr[i, j] = value
                        views[field] = arr[i, j]
                    else:
                        views[field] = None
                # The Coefficients share the kernel's memory (a run of 10^6 cells
                # would otherwise hold both), keeping which arrays are the same.
                if c.beta_pass is c.beta_act:
                    views["beta_pass"] = views["beta_act"]
                if c.dbeta_pass is c.dbeta_act:
                    views["dbeta_pass"] = views["dbeta_act"]
                sets[name] = replace(c, **views)
            self._coef_array.append(arr)
        self._no_rest = np.empty(1)
        self._k3 = self._order3() if o.get("order", 2) == 3 else None

    def _order3(self):
        """Option and coefficient arrays of the third-order step (`kernels3`), or refuse."""
        from . import kernels3

        o = self.options
        if o["reconstruction"] not in ("weno3", "central3"):
            raise OptionError("solver.reconstruction", f"{o['reconstruction']!r} is not available with "
                              "solver.order = 3 (use weno3 or central3: the third-order step needs "
                              "quadratics)")
        if o["predictor"] != "jacobian":
            raise OptionError("solver.predictor", "'jacobian-free' is not available with solver.order "
                              "= 3 (its predictor is a Cauchy-Kovalevskaya expansion)")
        self._iopt3, self._fopt3 = kernels3.options(self._iopt, self._fopt,
                                                    o["reconstruction"] == "central3")
        p, dx = self.problem, self.dx
        self._coef3 = [kernels3.coefficients(
            self.physics, p.x_min + (0.5 if parity == 0 else 0.0) * dx + (np.arange(p.cells + parity + 2)
                                                                           - 1) * dx, dx)
            for parity in (0, 1)]
        return kernels3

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
        if self._vacuum() == "thin-layer":
            h = np.maximum(h, self.h_min)
        else:
            h, m = self._cutoff(h.copy(), m.copy(), 0, len(h))
        return NocState(h, m, 0)

    def steps_per_call(self):
        return 2

    def compile_plan(self):
        from .plans import NOC, NOC3

        return NOC if self._k3 is None else NOC3

    def max_step(self, state):
        return 2.0 * self.problem.cfl * self.dx / max(self._max_speed(state), 1e-300)

    def step(self, state, dt):
        rest = state.rest
        if self._k3 is not None:
            status, h, m, rest, any_rest, left, right, speed = self._k3.step(
                state.h, state.m, self._no_rest if rest is None else rest, rest is not None,
                self._coef3[0], self._coef3[1], self._iopt3, self._fopt3, dt)
        else:
            status, h, m, rest, any_rest, left, right, speed = self._k.step(
                state.h, state.m, self._no_rest if rest is None else rest, rest is not None,
                self._coef_array[0], self._coef_array[1], self._iopt, self._fopt, dt)
        if status:
            raise self._rejected(0.5 * dt, speed)
        return NocState(h, m, 0, state.inflow_left + left, state.inflow_right + right,
                        rest if any_rest else None)

    def _rejected(self, half, speed):
        return StepRejected(
            2.0 * self.problem.cfl * self.dx / speed,
            f"Courant number {half * speed / self.dx:.3f} > {CFL_LIMIT} in the second half step",
        )

    def observe(self, state):
        assert state.parity == 0
        x = self.problem.centres
        tail, front = margins_by_threshold(x, state.h, self.margin_threshold, self.problem.x_min,
                                           self.problem.x_max)
        return Observation(state.h.copy(), state.m.copy(), front, tail,
                           state.inflow_left, state.inflow_right)

    def boundary_volumes(self, state):
        # Kept in the state: no Observation per step.
        return state.inflow_left, state.inflow_right

    def grid_state(self, state):
        # A full step leaves the state on the domain cells; a subclass that
        # observes differently is asked through its observation.
        if type(self).observe is not Noc.observe:
            return super().grid_state(state)
        return state.h, state.m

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
        self._check_crossings(state, t)

    def _check_crossings(self, state, t):
        """The boundary rule (docs/numerics.md): nothing crosses a wall, nothing enters an open end.

        The budget terms are exact to rounding, so anything above a rounding-level
        tolerance is a defect of the scheme, reported as a failure, never kept quietly.
        """
        p = self.problem
        scale = max(self._mass_scale, float(np.sum(np.abs(state.h))) * self.dx)
        for side, amount, x in (("left", state.inflow_left, p.x_min), ("right", state.inflow_right, p.x_max)):
            kind = getattr(p, side)
            if kind == "wall" and abs(amount) > _CROSSING * scale:
                what = "entered" if amount > 0 else "left"
                raise SimulationFailed(
                    f"mass {amount:+.3g} crossed the wall at x = {x:.6g} by t = {t:.6g} ({what}); a wall is "
                    f"impermeable", time=t, where=f"{side} boundary, x = {x:.6g}")
            if kind in ("free", "outflow") and amount > _CROSSING * scale:
                raise SimulationFailed(
                    f"mass {amount:.3g} entered through the {kind} end at x = {x:.6g} by t = {t:.6g}; an open "
                    f"end lets material leave, never enter", time=t, where=f"{side} boundary, x = {x:.6g}")

    # -- the scheme ----------------------------------------------------------------
    def _max_speed(self, state):
        return float(self._k.max_speed(state.h, state.m, self._coef_array[state.parity],
                                       self.switching, self.h_dry))

    def _substep(self, state, dt):
        """One staggered NT step of length dt (paper (42)-(47))."""
        rest = state.rest
        k, coef, iopt, fopt = ((self._k3, self._coef3, self._iopt3, self._fopt3) if self._k3 is not None
                               else (self._k, self._coef_array, self._iopt, self._fopt))
        h, m, rest, any_rest, left, right = k.substep(
            state.h, state.m, state.parity, self._no_rest if rest is None else rest, rest is not None,
            coef[state.parity], iopt, fopt, dt)
        return NocState(h, m, 1 - state.parity, state.inflow_left + left, state.inflow_right + right,
                        rest if any_rest else None)

    def _cutoff(self, h, m, lo, hi):
        """Empty cells with 0 < h < h_min into their deeper neighbour (mass and momentum kept)."""
        self._k.cutoff(h, m, lo, hi, self.h_min)
        return h, m

