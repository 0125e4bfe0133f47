"""The resume store of a sweep: one netCDF part per finished member beside the output file.

With an output path ``sweep.nc`` each finished member is written atomically to
``sweep.nc.parts/member-NNNNN.nc`` next to ``definition.json`` (the sweep
definition), as soon as it finishes.  A rerun with the same definition runs only
the members without a part; the final file is assembled from the parts, written
atomically, and the parts folder is removed.

One small file per member keeps each write O(1) (rewriting the whole file after
every member is O(N^2) and serialises the client on I/O), and a kill at any
moment leaves complete parts plus at most a hidden temporary file, which the next
run deletes.  A zarr store written by region would need every variable declared
at its final shape before the first member runs, but the members' variables and
the sizes of their own dimensions (a Lagrangian member's nodes) are known only
once each has run; and it would add a dependency for what plain files do.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil

import xarray as xr

from ..errors import SceneError
from ..output.io import atomic_path, write_netcdf

__all__ = ["Store", "local_io", "encoded", "read_complete"]

_PART = re.compile(r"member-(\d{5})\.nc")


class Store:
    """The parts folder of an output file.

    Parameters
    ----------
    output : str or os.PathLike
        The sweep's netCDF file.
    plan : SweepPlan
    restart : bool
        Discard a store of a different sweep instead of refusing.
    """

    def __init__(self, output, plan, restart):
        self.output = os.fspath(output)
        self.folder = self.output + ".parts"
        self.plan = plan
        self.restart = restart

    def _part_path(self, index):
        return os.path.join(self.folder, f"member-{index:05d}.nc")

    def open(self):
        """Prepare the store; return the indices already done, or None if the output is complete."""
        definition = os.path.join(self.folder, "definition.json")
        self._remove_killed_final()
        if self.restart and os.path.isdir(self.folder):
            shutil.rmtree(self.folder)
        if os.path.isdir(self.folder):
            names = os.listdir(self.folder)
            for name in names:
                if name.startswith("."):  # the temporary file of a killed write
                    os.unlink(os.path.join(self.folder, name))
            done = {int(m.group(1)) for m in map(_PART.fullmatch, names) if m}
            stored = _read_json(definition)
            if done:  # else there is nothing to keep (a start that was killed or failed)
                if stored is None or stored.get("sha256") != self.plan.sha256:
                    raise SceneError(None, f"{self.folder} holds the parts of a different sweep; "
                                           f"use --restart (restart=True) to discard them")
                return done
        if os.path.exists(self.output) and not self.restart:
            if self._final_sha() != self.plan.sha256:
                raise SceneError(None, f"{self.output} exists and holds a different sweep (or is not a "
                                       f"sweep file); use --restart (restart=True) to replace it")
            return None
        os.makedirs(self.folder, exist_ok=True)
        with atomic_path(definition) as tmp:
            with open(tmp, "w", encoding="ascii") as fh:
                json.dump({"sha256": self.plan.sha256, "definition": json.loads(self.plan.definition)}, fh)
        return set()

    def _remove_killed_final(self):
        """Delete the temporary file of a final write that was killed (see `atomic_path`)."""
        folder, base = os.path.split(os.path.abspath(self.output))
        pattern = re.compile(rf"\.{re.escape(base)}\.[0-9a-f]{{12}}\.tmp")
        for name in os.listdir(folder) if os.path.isdir(folder) else ():
            if pattern.fullmatch(name):
                os.unlink(os.path.join(folder, name))

    def _final_sha(self):
        try:
            with local_io(), xr.open_dataset(self.output, engine="netcdf4") as ds:
                return ds.attrs.get("sweep_sha256")
        except Exception:  # not a netCDF file at all: refuse like a different sweep
            return None

    def write(self, index, part):
        """Store the part of member `index` (atomically)."""
        with local_io():
            write_netcdf(encoded(part), self._part_path(index))

    def read(self, index):
        """The stored part of member `index`."""
        with local_io(), xr.open_dataset(self._part_path(index), engine="netcdf4") as ds:
            return ds.load()

    def finish(self, ds, complete):
        """Write the assembled sweep `ds` to the output; remove the parts once it holds every member."""
        with local_io():
            write_netcdf(ds, self.output)
        if complete:
            shutil.rmtree(self.folder, ignore_errors=True)


def read_complete(output):
    """The sweep file `output`, which holds the whole sweep."""
    with local_io():
        return xr.load_dataset(output, engine="netcdf4")


def local_io():
    """A context in which xarray guards netCDF files with thread locks.

    While a dask.distributed Client exists xarray takes a distributed lock (a
    round trip to the scheduler) for every file access, about 0.25 s of client
    time per part; the files here are only ever touched by this process.
    """
    try:
        import dask   # optional (avaflow1d[distributed])
    except ImportError:
        return contextlib.nullcontext()
    return dask.config.set(scheduler="synchronous")


def _read_json(path):
    try:
        with open(path, encoding="ascii") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def encoded(ds):
    """`ds` with CF encodings: no fill value on coordinates, NaN on float data."""
    ds = ds.copy()
    if "time" in ds.dims:
        ds.encoding["unlimited_dims"] = {"time"}
    for name, var in ds.variables.items():
        if name in ds.coords or name == "x_bounds":
            var.encoding = {"_FillValue": None}
        elif var.dtype.kind == "f":
            var.encoding = {"_FillValue": float("nan")}
        else:
            var.encoding = {}
    return ds
