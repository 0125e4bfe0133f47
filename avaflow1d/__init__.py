"""avaflow1d: one-dimensional Savage-Hutter granular avalanche models.

The package imports lazily: ``import avaflow1d`` loads nothing heavy, the names
below load their modules on first use.

>>> import avaflow1d
>>> "noc" in avaflow1d.solvers
True
"""

from ._version import __version__

__all__ = [
    "__version__",
    "run",
    "load_scene",
    "load_scene_dict",
    "solvers",
    "exact_solution",
    "SceneError",
    "SimulationFailed",
    "write_netcdf",
    "sweep",
    "compare",
]

_LAZY = {
    "run": ("avaflow1d.driver", "run"),
    "load_scene": ("avaflow1d.scene", "load_scene"),
    "load_scene_dict": ("avaflow1d.scene", "load_scene_dict"),
    "solvers": ("avaflow1d.solvers", "solvers"),
    "exact_solution": ("avaflow1d.exact", "exact_solution"),
    "SceneError": ("avaflow1d.errors", "SceneError"),
    "SimulationFailed": ("avaflow1d.errors", "SimulationFailed"),
    "write_netcdf": ("avaflow1d.output.io", "write_netcdf"),
    # Modules are named "sweeps" and "comparison": a submodule named like the
    # function would shadow it once imported.
    "sweep": ("avaflow1d.sweeps", "sweep"),
    "compare": ("avaflow1d.comparison", "compare"),
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'avaflow1d' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_LAZY))
