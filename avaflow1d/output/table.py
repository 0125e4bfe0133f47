"""CF attributes of tables (a ``run`` dimension, one row per run: benchmarks, sweeps)."""

from __future__ import annotations

import datetime as _dt

import numpy as np

from .._version import __version__
from ..variables import TABLE
from .attrs import CONVENTIONS, REFERENCES, attributes

__all__ = ["annotate_table"]


def annotate_table(table, title="avaflow1d table", comment="", physical=False, variables=None):
    """A copy of a table Dataset with the CF attributes its files need.

    Parameters
    ----------
    table : xarray.Dataset
        Dimension ``run``; numeric and string variables.
    title, comment : str
        Global attributes.
    physical : bool
        Units of lengths in a physical table (m) or a dimensionless one ("1").
    variables : Mapping of str to Variable, optional
        Declarations (`avaflow1d.variables.Variable`) of variables not in
        `avaflow1d.variables.TABLE`, or in place of its.

    Returns
    -------
    xarray.Dataset
        Known variables get long_name and units (none on strings); string
        variables are stored as netCDF strings; ``run`` becomes a coordinate
        if it was only a dimension.  Attributes a variable already has that
        the table does not set are kept.
    """
    table = table.copy()
    known = {**TABLE, **(variables or {})}
    if "run" not in table.coords and "run" in table.dims:
        table = table.assign_coords(run=np.arange(table.sizes["run"]))
    for name in list(table.variables):
        var = table[name]
        if var.dtype.kind in "US":
            table[name] = var.astype(object)
            var = table[name]
        if name in known:
            attrs = attributes(name, physical, known)
            if var.dtype.kind == "O":
                attrs.pop("units", None)
            var.attrs = {**var.attrs, **attrs}
        elif "long_name" not in var.attrs:
            var.attrs["long_name"] = name.replace("_", " ")
        if var.dtype.kind == "O":
            var.attrs.pop("units", None)
        if var.dtype.kind == "f":
            var.encoding["_FillValue"] = np.nan
        elif name == "run" or var.dtype.kind in "iuO":
            var.encoding["_FillValue"] = None
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    table.attrs = {
        **table.attrs,
        "Conventions": CONVENTIONS,
        "title": table.attrs.get("title", title),
        "institution": "avaflow1d",
        "source": f"avaflow1d {__version__}",
        "history": table.attrs.get("history", f"{now}: written by avaflow1d {__version__}"),
        "references": REFERENCES,
        "comment": table.attrs.get("comment", comment) or "one row per run",
    }
    return table
