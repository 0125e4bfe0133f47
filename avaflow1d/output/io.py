"""Atomic netCDF writing."""

from __future__ import annotations

import os
import secrets

__all__ = ["write_netcdf", "write_text", "to_netcdf4", "atomic_path"]


class atomic_path:
    """Context manager yielding a temporary path beside `path`, renamed onto it on success.

    A failure removes the temporary file, so `path` is either the old file or a
    complete new one, never a half-written one.
    """

    def __init__(self, path, suffix=".tmp"):
        self.path = os.fspath(path)
        self.suffix = suffix

    def __enter__(self):
        folder = os.path.dirname(os.path.abspath(self.path))
        # Not pre-created, so the writer gives the file the usual permissions.
        name = f".{os.path.basename(self.path)}.{secrets.token_hex(6)}{self.suffix}"
        self.tmp = os.path.join(folder, name)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            os.replace(self.tmp, self.path)
        else:
            try:
                os.unlink(self.tmp)
            except FileNotFoundError:
                pass
        return False


def write_text(path, text, suffix=".tmp"):
    """Write `text` (UTF-8) to `path`, atomically; returns `path`."""
    with atomic_path(path, suffix=suffix) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    return os.fspath(path)


def write_netcdf(ds, path):
    """Write `ds` to `path` with the netCDF4 engine, atomically.

    Parameters
    ----------
    ds : xarray.Dataset
    path : str or os.PathLike

    Returns
    -------
    str
        `path`.
    """
    with atomic_path(path) as tmp:
        to_netcdf4(ds, tmp)
    return os.fspath(path)


def to_netcdf4(ds, path):
    """``ds.to_netcdf(path, engine="netcdf4", format="NETCDF4")``, without asking dask.

    ``Dataset.to_netcdf`` asks dask for its current scheduler (to choose a write
    lock and whether to close the file between writes), which imports
    dask.distributed whenever dask is installed: about 0.25 s of a short run's
    start-up.  A Dataset of in-memory arrays needs neither, so its
    store is opened here with the lock xarray itself would take under the
    threaded scheduler (the netCDF-C/HDF5 lock; a per-file lock adds nothing for
    a file no one else has open) and the Dataset is dumped into it.  The
    validation, encoding and writing are xarray's own, so the file is the same.

    Chunked (dask) data, or an xarray whose writer internals are laid out
    differently, takes ``to_netcdf`` itself.

    Parameters
    ----------
    ds : xarray.Dataset
    path : str or os.PathLike
        Overwritten if it exists.
    """
    try:
        from xarray.backends.netCDF4_ import NETCDF4_PYTHON_LOCK, NetCDF4DataStore
        from xarray.backends.writers import (
            ArrayWriter,
            _sanitize_unlimited_dims,
            _validate_attrs,
            _validate_dataset_names,
        )
    except ImportError:  # pragma: no cover - another xarray layout
        direct = False
    else:
        direct = all(v.chunks is None for v in ds.variables.values())
    if not direct:
        ds.to_netcdf(path, engine="netcdf4", format="NETCDF4")
        return
    # The checks to_netcdf makes before it opens the file, so bad input fails alike.
    _validate_dataset_names(ds)
    _validate_attrs(ds, "netcdf4")
    unlimited_dims = _sanitize_unlimited_dims(ds, None)
    store = NetCDF4DataStore.open(os.fspath(path), mode="w", format="NETCDF4",
                                  lock=NETCDF4_PYTHON_LOCK)
    try:
        writer = ArrayWriter()
        ds.dump_to_store(store, writer=writer, unlimited_dims=unlimited_dims)
        # In-memory arrays are written by dump_to_store; sync is a no-op kept
        # so that nothing queued could be dropped.
        writer.sync()
    finally:
        store.close()
