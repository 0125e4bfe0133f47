"""Atomic netCDF writing."""

from __future__ import annotations

import os
import secrets

__all__ = ["write_netcdf", "atomic_path"]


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


def write_netcdf(ds, path):
    """Write `ds` to `path` with the netCDF4 engine, atomically."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
    return os.fspath(path)
