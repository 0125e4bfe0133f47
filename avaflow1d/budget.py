"""The mass budget of a run and the boundary rule every backend is held to.

The rule (docs/boundaries.md) is the same for every backend:

* ``wall``: nothing crosses, in either direction;
* ``outflow`` and ``free``: material may leave; nothing ever enters;
* ``inflow``: the scene's prescribed state enters.  A dry prescribed state
  (h = 0) prescribes nothing, so nothing may enter through it; a prescribed state
  that flows into the domain faster than its waves (supercritical) fixes the
  flux through the end, so nothing may leave through it.

The driver hands `Budget` the volumes that have crossed each end after every
step (`Backend.boundary_volumes`); a crossing the rule forbids stops the run with
`SimulationFailed`.  The tolerance is at round-off: ``64 eps`` times the mass
scale per step (the largest volume the run has held or taken in), and that times
the square root of the steps for the running totals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import SimulationFailed

__all__ = ["Budget", "RULES", "boundary_summary", "budget_attributes"]

#: What each boundary kind lets through, as the messages word it.
RULES = {
    "wall": "nothing crosses a wall",
    "outflow": "material may leave through an outflow end, never enter",
    "free": "material may leave through a free end, never enter",
    "inflow": "only the scene's prescribed state enters through an inflow end",
}

#: Round-off tolerance of one step, relative to the mass scale.
STEP_TOLERANCE = 64.0 * np.finfo(float).eps

_SIDES = ("left", "right")
_WHERE = {"left": "upslope", "right": "downslope"}


@dataclass
class Budget:
    """The running mass budget of a run, checked against the boundary rule.

    Parameters
    ----------
    kinds : dict
        Boundary kind of each side (``{"left": "wall", "right": "free"}``).
    initial : float
        Volume (per unit width) at t = 0.
    ends : dict
        Position of each end (for messages).
    inflow_state : dict, optional
        Per side, ``(h, u, c)``: the prescribed thickness, velocity and wave speed
        of an ``inflow`` end.

    Attributes
    ----------
    entered, exited : dict
        Gross volume that has entered and left through each side.
    net : dict
        Net volume entered through each side (the backend's running total).
    """

    kinds: dict
    initial: float
    ends: dict = field(default_factory=lambda: {"left": math.nan, "right": math.nan})
    inflow_state: dict = field(default_factory=dict)
    entered: dict = field(default_factory=lambda: {"left": 0.0, "right": 0.0})
    exited: dict = field(default_factory=lambda: {"left": 0.0, "right": 0.0})
    net: dict = field(default_factory=lambda: {"left": 0.0, "right": 0.0})
    steps: int = 0

    @classmethod
    def of(cls, backend, state):
        """The budget of `backend`'s run from its initial `state`."""
        p = backend.problem
        obs = backend.observe(state)
        initial = float(np.sum(obs.h) * p.dx)
        inflow = {}
        for side in _SIDES:
            if getattr(p, side) == "inflow":
                inflow[side] = p.inflow_state(side)
        budget = cls({"left": p.left, "right": p.right}, initial, {"left": p.x_min, "right": p.x_max},
                     inflow)
        left, right = backend.boundary_volumes(state)
        budget.net = {"left": float(left), "right": float(right)}
        return budget

    @property
    def scale(self):
        """The mass scale of the tolerance: the most the run has held or taken in."""
        return max(self.initial, self.entered["left"] + self.entered["right"] + self.initial,
                   self.exited["left"] + self.exited["right"], 1e-300)

    def update(self, left, right, t):
        """Take the running totals after a step; raise `SimulationFailed` on a forbidden crossing.

        Nothing is recorded from a step that fails the check, so the budget stays
        that of the last good state.
        """
        totals = {"left": float(left), "right": float(right)}
        before = (dict(self.net), dict(self.entered), dict(self.exited), self.steps)
        self.steps += 1
        try:
            for side in _SIDES:
                delta = totals[side] - self.net[side]
                self.net[side] = totals[side]
                if delta > 0.0:
                    self.entered[side] += delta
                else:
                    self.exited[side] -= delta
                self._check(side, delta, t)
        except SimulationFailed:
            self.net, self.entered, self.exited, self.steps = before
            raise

    @property
    def tolerance(self):
        """Round-off allowance of one step."""
        return STEP_TOLERANCE * self.scale

    @property
    def total_tolerance(self):
        """Round-off allowance of a running total (rounding errors add like a random walk)."""
        return self.tolerance * math.sqrt(max(self.steps, 1))

    def _check(self, side, delta, t):
        kind = self.kinds[side]
        tol = self.tolerance
        if kind == "wall":
            # Per step, and the net total (a slow systematic leak).
            entering = delta > tol or self.net[side] > self.total_tolerance
            leaving = -delta > tol or -self.net[side] > self.total_tolerance
        elif kind in ("free", "outflow"):
            entering, leaving = delta > tol, False
        else:
            h, u, c = self.inflow_state[side]
            inward = u if side == "left" else -u
            if h <= 0.0:
                entering, leaving = delta > tol, False
            elif inward > c:
                entering, leaving = False, -delta > tol
            else:
                return
        if not (entering or leaving):
            return
        what = "entered" if entering else "left"
        amount = self.entered[side] if entering else self.exited[side]
        why = RULES[kind]
        if kind == "inflow":
            why = ("the inflow end prescribes no material (h = 0), so nothing enters" if entering else
                   "the inflow end prescribes a supercritical inflow, so nothing leaves")
        raise SimulationFailed(
            f"material {what} through the {_WHERE[side]} {kind} boundary (x = {self.ends[side]:.6g}) "
            f"at t = {t:.6g}: {amount:.3g} so far, {abs(delta):.3g} in the last step "
            f"(mass at t = 0: {self.initial:.6g}); {why}",
            time=t, where=f"{side} boundary")


def budget_attributes(budget, final_mass):
    """Global Dataset attributes of a run's budget (volumes per unit width)."""
    attrs = {}
    for side in _SIDES:
        attrs[f"boundary_{side}"] = budget.kinds[side]
        attrs[f"mass_entered_{side}"] = float(budget.entered[side])
        attrs[f"mass_exited_{side}"] = float(budget.exited[side])
    attrs["mass_initial"] = float(budget.initial)
    attrs["mass_final"] = float(final_mass)
    residual = final_mass - budget.initial - budget.net["left"] - budget.net["right"]
    attrs["mass_balance_residual"] = float(residual / budget.scale)
    attrs["mass_crossing_tolerance"] = float(budget.total_tolerance)
    return attrs


def boundary_summary(attrs, unit=""):
    """The budget as the summary line of ``avaflow1d run`` words it.

    Parameters
    ----------
    attrs : mapping
        A run's global attributes (`budget_attributes`).
    unit : str
        Unit of a volume per unit width ("m2"), or "" for a dimensionless run.

    Returns
    -------
    str
        E.g. ``"mass 4.267 -> 4.1 m2; upslope (wall): nothing crossed; downslope
        (outflow): 0.167 m2 out; balance 2.1e-16"``.
    """
    u = f" {unit}" if unit else ""
    parts = [f"mass {attrs['mass_initial']:.4g} -> {attrs['mass_final']:.4g}{u}"]
    for side in _SIDES:
        entered, exited = attrs[f"mass_entered_{side}"], attrs[f"mass_exited_{side}"]
        words = []
        tol = attrs.get("mass_crossing_tolerance", 0.0)
        if entered > tol:
            words.append(f"{entered:.4g}{u} in")
        if exited > tol:
            words.append(f"{exited:.4g}{u} out")
        parts.append(f"{_WHERE[side]} ({attrs[f'boundary_{side}']}): {', '.join(words) or 'nothing crossed'}")
    parts.append(f"balance {attrs['mass_balance_residual']:.1e}")
    return "; ".join(parts)
