"""What every backend provides, and the numeric problem it is given.

A backend is a class with a `name`, a one-line `description`, an `OPTIONS` table
(`avaflow1d.keys.Key` objects, so options are validated and documented
like scene keys) and the methods of `Backend`.  The time loop lives in
`avaflow1d.driver`; a backend only knows how to take one step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import OptionError
from ..keys import Setting, suggest
from ..physics import Physics
from ..release import initial_profile
from ..variables import RUN

__all__ = ["Backend", "Problem", "Observation", "DRY"]

#: Dry threshold relative to the largest initial thickness (`Backend.h_dry`).
DRY = 1e-12


@dataclass(frozen=True)
class Problem:
    """A scene reduced to what the numerics need.

    Attributes
    ----------
    scene : Scene
        The validated scene (for provenance and scene-level values).
    physics : Physics
    initial : InitialProfile
    domain : Domain
        The scene's grid (`avaflow1d.scene.model.Domain`); `x_min`, `x_max`,
        `cells`, `dx`, `edges` and `centres` read it.
    cfl : float
    left, right : str
        Boundary kinds.
    h_scale : float
        Largest initial thickness (sets default thresholds).
    """

    scene: object
    physics: Physics
    initial: object
    domain: object
    cfl: float
    left: str
    right: str
    h_scale: float

    @classmethod
    def from_scene(cls, scene):
        initial = initial_profile(scene.release)
        h0, _ = initial.cell_averages(scene.domain.edges)
        h_scale = float(np.max(h0)) if np.max(h0) > 0 else 1.0
        return cls(
            scene=scene,
            physics=Physics(scene),
            initial=initial,
            domain=scene.domain,
            cfl=scene.solver.cfl,
            left=scene.boundaries.left,
            right=scene.boundaries.right,
            h_scale=h_scale,
        )

    x_min = property(lambda self: self.domain.x_min, doc="Upslope end of the grid.")
    x_max = property(lambda self: self.domain.x_max, doc="Downslope end of the grid.")
    cells = property(lambda self: self.domain.cells, doc="Number of grid cells.")
    dx = property(lambda self: self.domain.dx, doc="Cell width.")
    edges = property(lambda self: self.domain.edges, doc="Cell edges (cells + 1).")
    centres = property(lambda self: self.domain.centres, doc="Cell centres.")

    def inflow_state(self, side):
        """The state an ``inflow`` end holds: the release's boundary cell.

        Returns
        -------
        h, u, c : float
            Thickness, velocity and wave speed sqrt(beta h) (the larger beta of
            the two earth pressure states) of the cell at `side` at t = 0.
        """
        h0, m0 = self.initial.cell_averages(self.edges)
        j = 0 if side == "left" else -1
        h, m = float(h0[j]), float(m0[j])
        u = m / h if h > 0.0 else 0.0
        x = self.x_min if side == "left" else self.x_max
        coef = self.physics.coefficients(np.array([x]))
        beta = max(float(coef.beta_act[0]), float(coef.beta_pass[0]))
        return h, u, float(np.sqrt(max(beta, 0.0) * h))


@dataclass
class Observation:
    """A backend's answer at an output time, on the domain grid.

    Attributes
    ----------
    h, m : ndarray
        Cell averages on the cells of ``[domain]``.
    x_front, x_tail : float
        Margin positions (NaN when there is no material).
    scalars : dict
        Per-time numbers of the backend's `OUTPUTS` (name -> float; a missing
        one is NaN).
    native : dict
        Per-time arrays of the backend's `OUTPUTS` on its own dimensions (name ->
        ndarray; the Lagrangian nodes and cells).
    """

    h: np.ndarray
    m: np.ndarray
    x_front: float
    x_tail: float
    mass_inflow_left: float = 0.0
    mass_inflow_right: float = 0.0
    scalars: dict = field(default_factory=dict)
    native: dict = field(default_factory=dict)


class Backend:
    """Base class of the solver backends.

    Parameters
    ----------
    problem : Problem
    **options
        Values for the keys of `OPTIONS` (bare magnitudes); unknown names raise
        `OptionError`.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    OPTIONS: ClassVar[tuple] = ()
    #: Names of the variables beyond the common ones that `observe` reports
    #: (`Observation.scalars`, `Observation.native`), each declared in
    #: `avaflow1d.variables.RUN`.
    OUTPUTS: ClassVar[tuple] = ()
    #: False for a scheme known to break down where shocks form (it must then stop
    #: with a clear `SimulationFailed`, never return corrupt data).
    handles_shocks: ClassVar[bool] = True
    #: Thickness at or below which a cell is dry: its velocity is 0 (set per problem).
    h_dry: float
    #: Thickness that defines the reported front and tail of a captured margin, or
    #: None for a backend that locates its margins otherwise.
    margin_threshold: float | None = None

    def __init__(self, problem: Problem, **options):
        self.problem = problem
        self.options = self.resolve_options(options)
        self.h_dry = DRY * problem.h_scale

    @classmethod
    def option_names(cls):
        return [k.name for k in cls.OPTIONS]

    @classmethod
    def output_variables(cls):
        """The declarations (`avaflow1d.variables.Variable`) of the backend's `OUTPUTS`."""
        return tuple(RUN[name] for name in cls.OUTPUTS)

    @classmethod
    def resolve_options(cls, options):
        """Fill defaults and reject unknown names; values are bare magnitudes."""
        known = {k.name: k for k in cls.OPTIONS}
        for name in options:
            if name not in known:
                raise OptionError(
                    f"solver.{name}",
                    f"is not an option of solver {cls.name!r} (options: {', '.join(known) or 'none'})"
                    + suggest(name, known),
                )
        out = {}
        for name, key in known.items():
            if name in options:
                out[name] = options[name]
            else:
                default = key.default_for(Setting(False))
                # Defaults are given dimensionless; dimensional ones are None
                # (resolved by the backend from the problem's scales).
                out[name] = None if default is None else key.convert(default, Setting(False), f"solver.{name}")
        return out

    # -- the step protocol ----------------------------------------------------
    def initial_state(self):
        """The state at t = 0."""
        raise NotImplementedError

    def max_step(self, state) -> float:
        """Largest stable duration of the next step."""
        raise NotImplementedError

    def step(self, state, dt):
        """Advance by exactly `dt`; raise `StepRejected` if it is unstable."""
        raise NotImplementedError

    def observe(self, state) -> Observation:
        """The state as output on the domain grid."""
        raise NotImplementedError

    def grid_state(self, state):
        """(h, m) cell averages on the domain grid, for accumulators called every step.

        The default is the observation's; a backend whose state is on the grid
        returns its arrays (read only) without copying.
        """
        obs = self.observe(state)
        return obs.h, obs.m

    def check(self, state, t):
        """Raise `SimulationFailed` if the state is broken (NaN, h < 0, ...)."""

    def run_attributes(self) -> dict:
        """Global Dataset attributes the backend adds about the run (name -> str)."""
        return {}

    def steps_per_call(self) -> int:
        """Elementary steps taken by one `step` (2 for the staggered scheme)."""
        return 1

    def compile_plan(self):
        """The `avaflow1d.compiling.Plan` of the kernels this backend compiles, or None."""
        return None

    # -- what the driver checks after every step -------------------------------------
    def boundary_volumes(self, state):
        """Net volumes (per unit width) that have entered through x_min and x_max since t = 0.

        The driver holds every backend to the boundary rule with these
        (`avaflow1d.budget`).  The default reads them from `observe`; a backend
        that keeps them in its state should answer without building an Observation.
        """
        obs = self.observe(state)
        return obs.mass_inflow_left, obs.mass_inflow_right

    def at_rest(self, state) -> bool:
        """True when every velocity of the state is exactly zero.

        The default looks at everything `observe` reports: the momentum of every
        cell and every output of kind ``"velocity"`` (a per-time number that is
        NaN counts as not reported).
        """
        obs = self.observe(state)
        if np.any(obs.m != 0.0):
            return False
        for var in self.output_variables():
            if var.kind != "velocity":
                continue
            if var.name in obs.native:
                if np.any(np.asarray(obs.native[var.name]) != 0.0):
                    return False
            else:
                value = obs.scalars.get(var.name, np.nan)
                if np.isfinite(value) and value != 0.0:
                    return False
        return True

    @classmethod
    def refuse(cls, scene, options):
        """Why this backend cannot run `scene` honestly, or None if it can.

        Called before a run (by `avaflow1d.run`, hence by every command): a
        combination of options and scene known to be unstable or not honoured
        (a boundary kind the scheme cannot keep to the boundary rule, say) is
        refused up front with this one-line reason instead of blowing up or
        writing a plausible file.  The base class refuses nothing; backends
        override it.

        Parameters
        ----------
        scene : Scene
            The validated scene.
        options : dict
            The options the backend would run with (`resolve_options`: defaults
            filled, bare magnitudes).

        Returns
        -------
        str or None
        """
        return None
