"""Exceptions of the package, and the exit statuses of the command line.

`SceneError` is bad input: the command line prints its message as one line and
exits with `EXIT_BAD_INPUT`.  `SimulationFailed` is a run that blew up; it carries
the Dataset of everything computed before the failure (the command writes it and
exits with `EXIT_FAILED_RUN`).
"""

from __future__ import annotations

__all__ = ["SceneError", "OptionError", "SimulationFailed", "StepRejected", "EXIT_DIFFERENT",
           "EXIT_BAD_INPUT", "EXIT_FAILED_RUN", "EXIT_INTERRUPTED"]

#: `avaflow1d diff` and `rerun`: the files differ beyond the tolerance.
EXIT_DIFFERENT = 1
#: Bad input: an invalid scene, option, file or command line.
EXIT_BAD_INPUT = 2
#: A run that blew up (what it computed is written), or a sweep member that could not be run.
EXIT_FAILED_RUN = 3
#: The shell's status for a run stopped by Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130


class SceneError(ValueError):
    """Invalid scene input.

    Parameters
    ----------
    key : str or None
        Dotted key (``"domain.x_max"``); None for a problem with the whole file.
    problem : str
        What is wrong and what was expected.
    source : str or None
        The file the value came from, if any.
    """

    def __init__(self, key, problem, source=None):
        self.key = key
        self.problem = problem
        self.source = source
        super().__init__(self._text())

    def _text(self):
        head = ": ".join(p for p in (self.source, self.key) if p)
        if not head:
            return self.problem
        # "x is missing" reads better than "x: is missing"; values keep the colon.
        joint = " " if self.key and self.problem.split(" ", 1)[0] in _VERBS else ": "
        return head + joint + self.problem

    def with_source(self, source):
        """Return the same error attributed to `source` (a file name)."""
        return SceneError(self.key, self.problem, source)


_VERBS = {"is", "has", "only"}


class OptionError(SceneError):
    """An unknown or invalid solver option."""


class StepRejected(Exception):
    """A step that would violate its stability bound; retry with `dt_max`."""

    def __init__(self, dt_max, reason):
        self.dt_max = float(dt_max)
        self.reason = reason
        super().__init__(reason)


class SimulationFailed(RuntimeError):
    """A run that stopped early (non-finite value, negative depth, ...).

    Attributes
    ----------
    time : float
        Simulation time of the last good state.
    where : str
        Where it happened (cell index and position).
    dataset : xarray.Dataset or None
        Everything computed so far, including the last good state.
    """

    def __init__(self, message, time=None, where=None, dataset=None):
        self.time = time
        self.where = where
        self.dataset = dataset
        super().__init__(message)
