"""Pieces shared by the command modules."""

from __future__ import annotations

__all__ = ["read_dataset"]


def read_dataset(path):
    """Load a netCDF file the project wrote; an unreadable one is bad input (exit 2).

    Raises
    ------
    SceneError
        With the message ``cannot read PATH: ...``.
    """
    import xarray as xr

    from ..errors import SceneError

    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError) as exc:
        raise SceneError(None, f"cannot read {path}: {exc}") from None
