"""Atomic writing: netCDF files and text.

`write_netcdf` is the package's one netCDF writer.  It writes a Dataset with the
netCDF4 library directly, following the rules ``Dataset.to_netcdf(path,
engine="netcdf4", format="NETCDF4")`` applies to the kinds of data the package
writes (numbers, booleans, strings; fill values, dtypes, chunking and compression
from the encodings; the CF ``coordinates`` attribute), so the file is the one
``to_netcdf`` would write.  Going through ``to_netcdf`` costs a short run a
quarter of a second or more: it asks dask, when dask is installed, for its
scheduler, which imports dask.distributed.  Anything outside those kinds (dates,
times, packed or chunked data, character arrays, ...) is written by
``to_netcdf`` itself; `direct_writable` says which way a Dataset goes.
"""

from __future__ import annotations

import os
import secrets
from numbers import Number

__all__ = ["write_netcdf", "write_text", "to_netcdf4", "direct_writable", "atomic_path"]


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
    """Write `ds` to `path` as a netCDF-4 file, atomically.

    The file is the one ``ds.to_netcdf(path, engine="netcdf4", format="NETCDF4")``
    writes: every variable, attribute and encoding of `ds` (see the module
    docstring).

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
    """Write `ds` to `path` (overwritten) as ``ds.to_netcdf(path, engine="netcdf4")`` would.

    Raises the errors ``to_netcdf`` raises for names and attributes it cannot
    write, before the file is opened.

    Parameters
    ----------
    ds : xarray.Dataset
    path : str or os.PathLike
    """
    _validate(ds)
    layout = _layout(ds)
    if layout is None:
        ds.to_netcdf(path, engine="netcdf4", format="NETCDF4")
    else:
        _write(layout, os.fspath(path))


def direct_writable(ds):
    """True if `write_netcdf` writes `ds` with netCDF4 itself, False if through ``to_netcdf``."""
    return _layout(ds) is not None


# -- checks ``to_netcdf`` makes before it opens the file -----------------------------

def _validate(ds):
    import numpy as np

    valid = (str, Number, np.ndarray, np.number, list, tuple, bytes)
    for name in ds.variables:
        if isinstance(name, str):
            if not name:
                raise ValueError(f"Invalid name {name!r} for a netCDF variable: the empty string")
        elif name is not None:
            raise TypeError(f"Invalid name {name!r} for a netCDF variable: must be a string")
    for attrs in [ds.attrs] + [v.attrs for v in ds.variables.values()]:
        for key, value in attrs.items():
            if not isinstance(key, str):
                raise TypeError(f"Invalid name for attr: {key!r} must be a string")
            if not key:
                raise ValueError("Invalid name for attr '': the empty string")
            if not isinstance(value, valid):
                raise TypeError(
                    f"Invalid value for attr {key!r}: {value!r}; a netCDF attribute is a number, "
                    "a string, bytes, an ndarray or a list or tuple of numbers or strings")


# -- the layout: what goes into the file --------------------------------------------

#: Encodings that tie a variable to others; xarray writes them as attributes.
_RELATED = ("bounds", "grid_mapping", "climatology", "geometry", "node_coordinates", "node_count",
            "part_node_count", "interior_ring", "cell_measures", "formula_terms")
#: Attributes a bounds variable does not repeat from its parent (CF 7.1).
_BOUNDS_DROP = ("units", "standard_name", "axis", "positive", "calendar", "long_name", "leap_month",
                "leap_year", "month_lengths")
#: Storage encodings netCDF4 takes, with the defaults xarray passes.
_STORAGE = dict(zlib=False, complevel=4, shuffle=True, fletcher32=False, contiguous=False,
                chunksizes=None, endian="native", least_significant_digit=None)
_STORAGE_KEYS = set(_STORAGE) | {"compression", "significant_digits", "quantize_mode", "blosc_shuffle",
                                 "szip_coding", "szip_pixels_per_block"}
_COMPRESSORS = ("zlib", "szip", "bzip2", "blosc", "zstd")
#: Encodings that need xarray's coders (packing, masks other than _FillValue, ...).
_CODED = ("scale_factor", "add_offset", "missing_value", "_Unsigned", "_Encoding", "char_dim_name")


class _Var:
    __slots__ = ("name", "dims", "data", "datatype", "attrs", "fill", "storage")


def _layout(ds):
    """Dimensions, attributes and variables of the file, or None if `ds` needs ``to_netcdf``.

    Follows ``to_netcdf``: the CF ``coordinates`` attributes of the non-dimension
    coordinates, then per variable the fill value (NaN for floating-point data
    unless the encoding says otherwise), the dtype of the encoding, booleans as
    int8 with ``dtype = "bool"``, strings as variable-length strings, and the
    storage encodings netCDF4 understands.
    """
    import numpy as np

    unlimited = ds.encoding.get("unlimited_dims")
    if unlimited is None:
        unlimited = set()
    elif isinstance(unlimited, str) or not hasattr(unlimited, "__iter__"):
        unlimited = {unlimited}
    else:
        unlimited = set(unlimited)
    if not unlimited <= set(ds.dims):
        return None  # xarray warns and creates the dimension
    names = list(ds.variables)
    variables = {k: ds.variables[k] for k in names}
    for k, v in variables.items():
        if "/" in k or any("/" in str(d) for d in v.dims):
            return None  # to_netcdf says why it cannot
        if v.chunks is not None or not isinstance(v.attrs, dict):
            return None
        if any(key in v.encoding for key in _CODED):
            return None

    # The CF "coordinates" attributes (xarray's rules for non-dimension coordinates).
    coord_names = set(ds.coords) - set(ds.dims)
    if any(" " in str(c) for c in coord_names):
        return None
    attrs = {k: dict(v.attrs) for k, v in variables.items()}
    encodings = {k: dict(v.encoding) for k, v in variables.items()}
    global_coords = set(coord_names)
    of_variable = {k: set() for k in names}
    not_coords = set()
    for c in coord_names:
        target = set(variables[c].dims)
        for k, v in variables.items():
            if k not in coord_names and k not in v.dims and target <= set(v.dims):
                of_variable[k].add(c)
            if any(c in v.encoding.get(a, ()) for a in _RELATED):
                not_coords.add(c)
                global_coords.discard(c)
    written = set()
    for k in names:
        a, e = attrs[k], encodings[k]
        if "coordinates" in a and "coordinates" in e:
            return None  # to_netcdf refuses
        if a.get("coordinates", "") is None or ("coordinates" in e and e["coordinates"] is None):
            a.pop("coordinates", None)
            continue
        if "coordinates" in e:
            a["coordinates"] = e.pop("coordinates")
        text = a.get("coordinates")
        if not text and of_variable[k]:
            text = " ".join(str(c) for c in sorted(of_variable[k]) if c not in not_coords)
            if text:
                a["coordinates"] = text
        if "coordinates" in a:
            written.update(str(a["coordinates"]).split())
    global_attrs = dict(ds.attrs)
    global_coords -= written
    if global_coords:
        if "coordinates" in global_attrs:
            return None  # xarray warns and drops them
        global_attrs["coordinates"] = " ".join(sorted(map(str, global_coords)))

    out = []
    for k in names:
        var = _encode(k, variables[k], attrs[k], encodings[k], unlimited, np)
        if var is None:
            return None
        out.append(var)
    by_name = {v.name: v for v in out}
    for v in out:
        bounds = v.attrs.get("bounds")
        if bounds and bounds in by_name:
            parent, child = v.attrs, by_name[bounds].attrs
            for a in _BOUNDS_DROP:
                if a in child and a in parent and _equal(child[a], parent[a], np):
                    child.pop(a)
    dims = dict.fromkeys(unlimited)
    for k in names:
        dims.update(zip(variables[k].dims, variables[k].shape))
    return global_attrs, dims, unlimited, out


def _equal(a, b, np):
    try:
        return bool(np.all(np.asarray(a) == np.asarray(b)))
    except Exception:  # noqa: BLE001 - incomparable values are not equal
        return False


def _encode(name, variable, attrs, encoding, unlimited, np):
    """One variable as it goes into the file, or None if it needs xarray's coders."""
    data = np.asarray(variable.values)
    kind = data.dtype.kind
    if not data.dtype.isnative and kind not in "OUSb":
        return None
    if kind == "O":
        flat = data.ravel()
        if flat.size == 0 or not all(type(s) is str for s in flat):
            return None  # missing values, bytes or other objects: xarray's rules
        kind = "U"
    elif kind not in "iufbU":
        return None  # dates, times, complex, bytes, ...
    target = encoding.pop("dtype", None)
    if encoding.get("endian", "native") != "native":
        return None  # xarray refuses non-native byte orders
    v = _Var()
    v.name, v.dims = name, tuple(variable.dims)
    fill_enc = encoding.get("_FillValue")
    if "_FillValue" in attrs and "_FillValue" in encoding:
        return None  # to_netcdf refuses
    if kind == "U":
        if target is not None and target is not str and np.dtype(target) == data.dtype:
            target = None  # what a file read back holds: no cast
        if target not in (None, str) or fill_enc is not None or "_FillValue" in attrs:
            return None  # character arrays or string fill values: xarray's rules
        v.datatype = str
        fill = None
    else:
        dtype = np.dtype(target) if target is not None else data.dtype
        if target is not None and (dtype.kind not in "iufb" or dtype.metadata
                                   or (dtype.kind == "b") != (kind == "b")):
            return None
        fill = None
        if fill_enc is not None:
            fill = dtype.type(fill_enc)
            if not np.isnan(fill) and kind == "f":
                data = np.where(np.isnan(data), fill, data)
        elif "_FillValue" in attrs:
            fill = attrs["_FillValue"]
        if dtype != data.dtype:
            if dtype.kind in "iu" and kind == "f":
                if fill is None and v.dims != (name,):
                    return None  # xarray warns: no fill value for NaN in integers
                data = np.round(data)
            data = data.astype(dtype)
        if (fill is None and "_FillValue" not in encoding and "_FillValue" not in attrs
                and data.dtype.kind == "f"):
            fill = data.dtype.type(np.nan)
        if data.dtype.kind == "b":
            if "dtype" in attrs:
                return None
            attrs["dtype"] = "bool"
            data = data.astype("i1")
        v.datatype = data.dtype
    for a in _RELATED:
        if a in encoding:
            if a in attrs:
                return None  # to_netcdf refuses
            attrs[a] = encoding.pop(a)
    attrs.pop("_FillValue", None)
    v.fill = fill
    v.storage = _storage(variable, encoding, unlimited)
    v.attrs = attrs
    v.data = data
    return v


def _storage(variable, encoding, unlimited):
    """createVariable's storage arguments from the encoding (xarray's defaults and rules)."""
    enc = dict(encoding)
    chunks = enc.get("chunksizes")
    if chunks is not None:
        too_big = any(c > n and d not in unlimited
                      for c, n, d in zip(chunks, variable.shape, variable.dims))
        changed = "original_shape" in enc and enc["original_shape"] != variable.shape
        if too_big or changed:
            del enc["chunksizes"]
    if any(d in unlimited for d in variable.dims):
        enc.pop("contiguous", None)
    compression = None
    for name in _COMPRESSORS:
        if enc.pop(name, False):
            compression = name
    if compression is not None and enc.get("compression") is None:
        enc["compression"] = compression
    out = dict(_STORAGE)
    out.update({k: v for k, v in enc.items() if k in _STORAGE_KEYS})
    return out


def _write(layout, path):
    import netCDF4

    global_attrs, dims, unlimited, variables = layout
    nc = netCDF4.Dataset(path, mode="w", clobber=True, diskless=False, persist=False, format="NETCDF4")
    try:
        for key, value in global_attrs.items():
            if _strings(value):
                nc.setncattr_string(key, value)
            else:
                nc.setncattr(key, value)
        for dim, size in dims.items():
            nc.createDimension(dim, None if dim in unlimited else size)
        for v in variables:
            var = nc.createVariable(v.name, v.datatype, v.dims, fill_value=v.fill, **v.storage)
            var.setncatts(v.attrs)
            var.set_auto_maskandscale(False)
            if v.datatype is str:
                var.set_auto_chartostring(False)
            var[...] = v.data
    finally:
        nc.close()


def _strings(value):
    """A list of strings (more than one): written as NC_STRING, as xarray does."""
    import numpy as np

    arr = np.asarray(value)
    return arr.dtype.kind in "US" and arr.size > 1
