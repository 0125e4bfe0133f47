"""Solver backends and their registry.

``avaflow1d.solvers.solvers`` maps names to backend classes::

    >>> from avaflow1d.solvers import solvers
    >>> "noc" in solvers
    True
"""

from .base import Backend, Observation, Problem
from .lagrangian import Lagrangian
from .noc import Noc
from .noc_ft import NocFt
from .registry import SolverRegistry

__all__ = ["solvers", "Backend", "Problem", "Observation", "SolverRegistry", "get_solver"]

#: Every registered backend, by name.
solvers = SolverRegistry([Noc, NocFt, Lagrangian])


def get_solver(solver):
    """The backend class for a name or class (unknown names list the valid ones)."""
    return solvers.get(solver)
