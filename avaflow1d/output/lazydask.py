"""xarray without the up-front import of dask.array.

xarray asks "is this a dask array?" each time it wraps data in a Variable, and the
first time it asks it imports ``dask.array`` (and with it much of numpy's and
dask's optional machinery) just to obtain the class to test against: about half
a second on a run that never touches dask.  Yet no object can be a dask array
before the module that defines the class has been imported.  `import_xarray`
therefore gives xarray's cache of duck-array modules an entry for dask that
answers with the real class once ``dask.array.core`` is loaded (by anyone) and
with no class before, which is exactly the answer the eager import would give.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

__all__ = ["import_xarray", "defer_dask_array"]


def import_xarray():
    """Import xarray, with the dask.array import deferred (see `defer_dask_array`).

    Returns
    -------
    module
        ``xarray``.
    """
    import xarray

    defer_dask_array()
    return xarray


def defer_dask_array():
    """Let xarray test for dask arrays without importing dask.array first.

    Does nothing once xarray has looked dask up, once ``dask.array`` is imported,
    when dask is not installed, or when xarray's internals are not the ones this
    was written against (then xarray imports dask.array as usual: slower, never
    wrong).

    Returns
    -------
    bool
        True if the deferred entry is in place.
    """
    try:
        from xarray.namedarray import pycompat
    except ImportError:  # pragma: no cover - another xarray layout
        return False
    cache = getattr(pycompat, "_cached_duck_array_modules", None)
    base = getattr(pycompat, "DuckArrayModule", None)
    if not isinstance(cache, dict) or not isinstance(base, type):  # pragma: no cover
        return False
    if isinstance(cache.get("dask"), _deferred_class(base)):
        return True
    if "dask" in cache or "dask.array" in sys.modules:
        return False
    if "dask" not in sys.modules and importlib.util.find_spec("dask") is None:
        return False  # xarray's own lookup is cheap then (an ImportError)
    # setdefault: a thread that got there first keeps its entry.
    cache.setdefault("dask", _deferred_class(base)())
    return isinstance(cache["dask"], _deferred_class(base))


_DEFERRED = {}


def _deferred_class(base):
    """The subclass of xarray's ``DuckArrayModule`` that looks dask up lazily."""
    if base not in _DEFERRED:

        class DeferredDask(base):
            """xarray's record of dask, its array type read when asked for.

            ``type`` is ``(dask.array.core.Array,)`` once that module has defined
            the class and ``()`` before: an object that is not an instance of a
            class that does not yet exist is not a dask array.
            """

            def __init__(self):  # no import: that is the point
                pass

            @property
            def module(self):
                return importlib.import_module("dask")

            @property
            def version(self):
                from packaging.version import Version

                return Version(self.module.__version__)

            @property
            def type(self):
                core = sys.modules.get("dask.array.core")
                array = getattr(core, "Array", None)
                return (array,) if isinstance(array, type) else ()

            @property
            def available(self):
                return True

        _DEFERRED[base] = DeferredDask
    return _DEFERRED[base]
