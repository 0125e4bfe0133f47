"""Assembling a sweep: the members' parts gathered on a `member` dimension (`xarray.concat`)."""

from __future__ import annotations

import datetime as dt
import json
import math

import numpy as np
import xarray as xr

from .._version import __version__
from ..keys import Setting, quantity
from ..output.attrs import CONVENTIONS, attributes, units_for
from ..scene.load import parse_override
from ..units import QUANTITY_KINDS
from ..variables import SWEEP
from .plan import schema_key
from .store import encoded

__all__ = ["assemble", "coordinate_name"]

#: Dimensions every member shares (the sweep's grid and output times).
_SHARED_DIMS = ("member", "time", "x")


def assemble(plan, parts):
    """Gather the parts (index -> Dataset, every member present) on a `member` dimension.

    The parts are concatenated by ``xarray.concat(..., "member", join="outer",
    fill_value=..., combine_attrs="drop_conflicts")``: a variable a member lacks
    is NaN for it (an empty string for strings), a backend's own dimensions (the
    Lagrangian nodes) are padded with NaN to the largest member's size, and a
    variable attribute that differs between members is dropped.  Global
    attributes that every member that ran shares stay global; any other that a
    member carries (one that differs, or that only some backends write, such as
    noc-ft's ``front_tracking``) becomes a member variable ``run attribute NAME
    of each member``, empty or NaN for the members without it.
    """
    scene = plan.scene
    order = [parts[i] for i in range(len(plan.members))]
    ran = [p for p in order if "x" in p.coords]
    common, differing = _split_attrs(ran, order)
    centres = scene.domain.centres
    prepared = [_prepared(p, i, common, differing, centres) for i, p in enumerate(order)]
    names = {name for p in prepared for name in p.data_vars}
    fill = {name: "" if any(p[name].dtype.kind == "O" for p in prepared if name in p) else np.nan
            for name in names}
    ds = xr.concat(prepared, "member", data_vars="all", coords="minimal", compat="override",
                   join="outer", fill_value=fill, combine_attrs="drop_conflicts")
    padded = [d for d in ds.dims if d not in _SHARED_DIMS]
    ds = ds.drop_vars([d for d in padded if d in ds.coords])
    return encoded(_finished(ds, plan, ran, common))


def _split_attrs(ran, order):
    """The global attributes all members that ran share, and member variables of all others."""
    if not ran:
        return {"Conventions": CONVENTIONS}, {}
    data = {name for p in order for name in p.data_vars} | {"x_bounds", "overrides"}
    common, differing = {}, {}
    for name in dict.fromkeys(name for p in ran for name in p.attrs):
        value = ran[0].attrs.get(name)
        if all(name in p.attrs and np.array_equal(p.attrs[name], value) for p in ran):
            common[name] = value
        elif name not in data:
            values = [p.attrs.get(name) for p in order]
            if all(isinstance(v, (int, float, np.number)) or v is None for v in values):
                differing[name] = np.array([np.nan if v is None else float(v) for v in values])
            else:
                differing[name] = np.array(["" if v is None else str(v) for v in values], dtype=object)
    return common, differing


def _prepared(part, index, common, differing, centres):
    """A part ready to be concatenated: shared attributes only, the scene's x, indexes on its own dims."""
    part = part.drop_vars("x_bounds", errors="ignore")
    part.attrs = dict(common) if "x" in part.coords else {}
    if "x" in part.coords:
        # The members' grids agree to rounding (`member._same_grid`): one x for all.
        part = part.assign_coords(x=("x", centres, part["x"].attrs))
    for name, values in differing.items():
        part[name] = ("member", values[index:index + 1], {"long_name": f"run attribute {name} of each member"})
    own = {d: np.arange(part.sizes[d]) for d in part.dims if d not in _SHARED_DIMS}
    return part.assign_coords(own)


def _finished(ds, plan, ran, common):
    """The sweep's coordinates, bounds, overrides and global attributes on the concatenated parts."""
    scene = plan.scene
    n = len(plan.members)
    first = ran[0] if ran else None
    physical = scene.physical
    ds = ds.assign_coords(
        member=("member", np.arange(n, dtype=np.int64), attributes("member", physical, SWEEP)),
        time=("time", np.asarray(scene.output.times, dtype=float),
              dict(first["time"].attrs) if first is not None else {"long_name": "time"}),
        x=("x", scene.domain.centres, dict(first["x"].attrs) if first is not None else {"long_name": "x"}),
    )
    for key, values in plan.axes:
        column = [dict(m.split("=", 1) for m in member)[key] for member in plan.members]
        ds = ds.assign_coords({coordinate_name(key): _coordinate(key, column, scene)})
    if first is not None and "x_bounds" in first:
        ds["x_bounds"] = (first["x_bounds"].dims, first["x_bounds"].values, {})
    else:
        edges = scene.domain.edges
        ds["x_bounds"] = (("x", "nv"), np.stack([edges[:-1], edges[1:]], axis=1), {})
    ds["overrides"] = ("member", np.array([json.dumps(list(m)) for m in plan.members], dtype=object),
                       attributes("overrides", physical, SWEEP))
    for name in SWEEP:
        if name in ds.data_vars:
            ds[name].attrs = attributes(name, physical, SWEEP)
    statuses = [str(s) for s in ds["status"].values]
    counts = ", ".join(f"{s} {statuses.count(s)}" for s in ("success", "failed", "invalid", "error")
                       if s in statuses)
    now = dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat()
    ds.attrs = {**common,
                "title": scene.title or f"avaflow1d sweep of {scene.source or 'a scene'}",
                "source": f"avaflow1d {__version__} sweep",
                "history": f"{now}: avaflow1d {__version__} sweep of {scene.source or '<scene>'}, {n} members",
                "scene_json": scene.to_json(),
                "scene_sha256": scene.sha256,
                "sweep_definition": plan.definition,
                "sweep_sha256": plan.sha256,
                "sweep_members": n,
                "sweep_status": counts}
    return ds


def coordinate_name(key):
    """The member coordinate of a varied key: ``material.basal_friction`` ->
    ``material__basal_friction`` (CF names take letters, digits and underscores;
    the double underscore keeps it apart from per-member variables such as
    ``solver_name``); the key itself is its ``scene_key`` attribute."""
    return key.replace(".", "__")


def _coordinate(key, texts, scene):
    """The coordinate of a varied key: magnitudes (with units) where numeric, else the texts."""
    attrs = {"long_name": f"swept scene key {key}", "scene_key": key, "sweep_values": json.dumps(list(texts))}
    found = schema_key(key)
    values = [parse_override(f"{key}={t}")[1] for t in texts]
    kind = found.kind if found is not None else None
    try:
        if kind in QUANTITY_KINDS:
            mags = [quantity(v, kind, Setting(scene.physical), key) for v in values]
            if kind == "angle":
                mags = [math.degrees(m) for m in mags]
            return ("member", np.array(mags, dtype=float), {**attrs, "units": units_for(kind, scene.physical)})
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if kind in ("int", "number") and numeric:
            dtype = np.int64 if all(isinstance(v, int) for v in values) else float
            return ("member", np.array(values, dtype=dtype), {**attrs, "units": "1"})
    except Exception:  # a value that is not a quantity: keep the texts (the member is invalid)
        pass
    return ("member", np.array([t.strip() for t in texts], dtype=object), attrs)
