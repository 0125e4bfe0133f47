"""Pieces shared by the command modules: reading files by kind, output paths, tolerances."""

from __future__ import annotations

import math
import os

__all__ = ["read_dataset", "file_kind", "read_kind", "KINDS", "PROVENANCE", "prepare_output",
           "prepare_folder", "tolerance", "require_provenance"]

#: How a refusal names each kind of file, and the command that writes it.
KINDS = {
    "run": "a run file (written by avaflow1d run)",
    "sweep": "a sweep file (written by avaflow1d sweep)",
    "diff": "a diff file (written by avaflow1d diff)",
    "exact-diff": "a diff file against an exact solution (written by avaflow1d diff --exact)",
    "table": "a benchmark table (written by avaflow1d bench)",
    "other": "not a file written by avaflow1d",
}

#: What each kind needs to be what it says (so a damaged or foreign file is "other").
_RUN_VARIABLES = ("h", "m", "x_front", "x_tail", "mass", "zeta", "z_b", "x_bounds")
#: The provenance of a run file, which rerun and diff --exact need.
PROVENANCE = ("scene_json", "solver_name", "solver_options")
_TABLE_VARIABLES = ("solver", "reconstruction", "cells", "error", "wall_time")


def read_dataset(path):
    """Load a netCDF file; an unreadable one is bad input (exit 2).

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


def file_kind(ds):
    """Which of the package's files `ds` is: a key of `KINDS`.

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    str
        ``"run"``, ``"sweep"``, ``"diff"``, ``"exact-diff"``, ``"table"`` or ``"other"``.
    """
    if "member" in ds.dims and "status" in ds and "h" in ds:
        return "sweep"
    if "run_a" in ds.attrs and "h_diff" in ds:
        return "exact-diff" if int(ds.attrs.get("exact", 0)) else "diff"
    if "run" in ds.dims and all(v in ds for v in _TABLE_VARIABLES):
        return "table"
    if all(v in ds for v in _RUN_VARIABLES) and ds["h"].dims == ("time", "x"):
        return "run"
    return "other"


def read_kind(path, accepted, command, hints=None):
    """Read `path` and refuse it (one line, exit 2) unless its kind is in `accepted`.

    Parameters
    ----------
    path : str
    accepted : tuple of str
        Keys of `KINDS`.
    command : str
        The command line, for the message (``"avaflow1d plot"``).
    hints : dict, optional
        Kind -> what to do instead, appended to the refusal.

    Returns
    -------
    xarray.Dataset
        The file's Dataset, loaded.

    Raises
    ------
    SceneError
        If the file cannot be read or is of a kind `command` does not take.
    """
    from ..errors import SceneError

    ds = read_dataset(path)
    kind = file_kind(ds)
    if kind not in accepted:
        wanted = " or ".join(KINDS[k].split(" (")[0] for k in accepted)
        hint = (hints or {}).get(kind)
        raise SceneError(None, f"{path} is {KINDS[kind]}; {command} takes {wanted}"
                         + (f" ({hint})" if hint else ""))
    return ds


def require_provenance(ds, path, why):
    """Refuse a run file without its provenance attributes (one line, exit 2)."""
    from ..errors import SceneError

    missing = [k for k in PROVENANCE if k not in ds.attrs]
    if missing:
        raise SceneError(None, f"{path} has no provenance ({', '.join(missing)} missing), which {why}")


def prepare_folder(folder, what="output folder"):
    """Create `folder` (and its parents) if missing; refuse, as bad input, one that cannot be written.

    Every command follows this one rule for where it writes, before any work starts.

    Returns
    -------
    str
        `folder`.

    Raises
    ------
    SceneError
    """
    from ..errors import SceneError

    folder = os.fspath(folder) or "."
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise SceneError(None, f"{what} {folder} is a file, not a folder")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise SceneError(None, f"cannot create the {what} {folder}: {exc.strerror}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SceneError(None, f"cannot write to the {what} {folder}: permission denied")
    return folder


def prepare_output(path, what="output file"):
    """Check that `path` can be written: its folder is created if missing (`prepare_folder`).

    Returns
    -------
    str
        `path`.

    Raises
    ------
    SceneError
        If the folder cannot be created or written, or `path` is a folder.
    """
    from ..errors import SceneError

    path = os.fspath(path)
    if os.path.isdir(path):
        raise SceneError(None, f"{what} {path} is a folder, expected a file name")
    prepare_folder(os.path.dirname(path) or ".", what=f"folder of the {what}")
    return path


def tolerance(text):
    """argparse type of a tolerance: a finite number >= 0."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a finite number >= 0")
    return value
