"""The solver registry: backend names -> classes."""

from __future__ import annotations

import sys
from collections.abc import Mapping

from ..errors import OptionError

__all__ = ["SolverRegistry", "validate_options"]


class SolverRegistry(Mapping):
    """Read-only mapping of solver names to backend classes.

    `get` accepts a name or a backend class; an unknown name raises an error
    listing the valid ones.
    """

    def __init__(self, backends):
        self._backends = {b.name: b for b in backends}

    def __getitem__(self, name):
        return self._backends[name]

    def __iter__(self):
        return iter(self._backends)

    def __len__(self):
        return len(self._backends)

    def get(self, solver, default=None):
        """The backend class for a name or class."""
        from .base import Backend

        if isinstance(solver, type) and issubclass(solver, Backend):
            return solver
        if solver in self._backends:
            return self._backends[solver]
        from ..keys import suggest

        raise OptionError(
            "solver.name",
            f"{solver!r} is not a solver (valid: {', '.join(self._backends)})"
            + suggest(solver, self._backends),
        )



def validate_options(name, raw, setting):
    """Convert a scene's ``[solver]`` option keys for the backend `name`.

    Keys unknown to every backend are errors (with a did-you-mean); keys that
    belong to another backend only are ignored with a warning, so one scene can
    be run with several solvers.
    """
    from . import solvers
    from ..keys import suggest

    backend = solvers.get(name)
    own = {k.name: k for k in backend.OPTIONS}
    others = {k.name for b in solvers.values() for k in b.OPTIONS}
    out = {}
    for key, value in raw.items():
        where = f"solver.{key}"
        if key in own:
            out[key] = own[key].convert(value, setting, where)
        elif key in others:
            print(f"avaflow1d: warning: {where} is not used by solver {name!r}; ignored", file=sys.stderr)
        else:
            everything = set(own) | others | {"name", "cfl"}
            raise OptionError(where, "is not an option of any solver" + suggest(key, everything))
    return out
