"""Parameter sweeps and ensembles: many members of one scene, gathered in one Dataset.

A sweep varies scene keys over a Cartesian product (or a zip) of values, runs
every member on dask.distributed (serially when dask is not installed) and
gathers the members on a ``member`` dimension with the varied keys as
coordinates.  Members share the scene's grid and output times, so they align.

Resume store
------------
With an output path ``sweep.nc`` each finished member is written atomically to
``sweep.nc.parts/member-NNNNN.nc`` next to ``definition.json`` (the sweep
definition), as soon as it finishes.  A rerun with the same definition runs only
the members without a part; the final file is assembled from the parts, written
atomically, and the parts folder is removed.  One small file per member keeps
each write O(1) (rewriting the whole file after every member is O(N^2) and
serialises the client on I/O); a kill at any moment leaves complete parts plus
at most a hidden temporary file, which the next run deletes.

Member status
-------------
``success``; ``failed`` (the run blew up: the outputs reached before the failure
are kept, later times are NaN); ``invalid`` (the member's scene is rejected, e.g.
basal_friction > internal_friction: all NaN); ``error`` (an unexpected exception
or a lost worker).  ``error`` members are not stored, so a rerun retries them.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import sys
import time as _time
from dataclasses import dataclass

__all__ = ["sweep", "plan_sweep", "SweepPlan", "run_member", "parse_vary", "expand_values"]

#: Statuses that are final: stored in the parts folder and never rerun.
STORED_STATUSES = ("success", "failed", "invalid")

_FORMAT = "avaflow1d-sweep-1"

#: Keys a sweep may not vary, and why.
_FIXED_SECTIONS = {
    "domain": "members must share one grid so that they align on x; "
              "run one sweep per resolution or domain",
    "output": "members are recorded at the scene's output times so that they align on time",
}

#: Global attributes of a run that the sweep keeps as member variables of its own
#: (other attributes that differ between members become member variables by name).
_MEMBER_ATTRS = ("run_status", "run_message", "run_steps", "run_rejected_steps", "run_wall_time_s",
                 "run_last_good_time", "scene_json", "scene_sha256", "solver_name", "history")

_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")


# -- the definition -----------------------------------------------------------

def expand_values(spec, key="--vary"):
    """The override texts of one ``--vary`` value specification.

    Parameters
    ----------
    spec : str
        ``a:b:n`` (n values from a to b inclusive, units kept: ``25deg:35deg:3``
        gives ``"25.0 deg", "30.0 deg", "35.0 deg"``) or a comma list of values
        (``noc,noc-ft``); list items may themselves be ranges.  Commas inside
        brackets, braces or quotes do not split.
    key : str
        The varied key, for messages.

    Returns
    -------
    list of str

    Raises
    ------
    SceneError
        On an empty item or a malformed range.
    """
    from .errors import SceneError

    out = []
    for item in _split_list(spec):
        if not item:
            raise SceneError(key, f"{spec!r} has an empty value")
        out.extend(_range(item, key) or [item])
    return out


def _split_list(text):
    items, depth, quote, start = [], 0, None, 0
    for i, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            items.append(text[start:i].strip())
            start = i + 1
    items.append(text[start:].strip())
    return items


def _range(item, key):
    """The values of ``a:b:n``, or None when `item` is not a range."""
    from .errors import SceneError

    ends = item.split(":")
    if len(ends) != 3:
        return None
    ma, mb = _NUMBER.match(ends[0]), _NUMBER.match(ends[1])
    if not (ma and mb and re.fullmatch(r"\s*[+-]?\d+\s*", ends[2])):
        return None
    n = int(ends[2])
    (a, ua), (b, ub) = ma.groups(), mb.groups()
    unit = ua or ub
    if (ua and ub and ua != ub) or n < 1 or (n == 1 and float(a) != float(b)):
        why = f"the units differ ({ua!r}, {ub!r})" if ua and ub and ua != ub else \
            "n must be >= 1 (and a == b when n == 1)"
        raise SceneError(key, f"{item!r} is not a range a:b:n: {why}")
    import numpy as np

    integral = not unit and all(re.fullmatch(r"[+-]?\d+", s) for s in (a, b)) and (
        n == 1 or (int(b) - int(a)) % (n - 1) == 0)
    if integral:
        step = 0 if n == 1 else (int(b) - int(a)) // (n - 1)
        return [str(int(a) + i * step) for i in range(n)]
    # 15 significant digits: linspace's last-bit noise would otherwise show (0.30000000000000004).
    values = [repr(float(f"{float(v):.15g}")) for v in np.linspace(float(a), float(b), n)]
    return [f"{v} {unit}" if unit else v for v in values]


def parse_vary(item):
    """Split a ``"section.key=spec"`` item into (key, override texts)."""
    from .errors import SceneError

    if "=" not in item:
        raise SceneError(None, f"--vary {item!r}: expected section.key=values")
    key, spec = item.split("=", 1)
    key = key.strip()
    return key, expand_values(spec, key)


def _axes(vary):
    """Normalise `vary` to a list of (key, [override text, ...])."""
    from collections.abc import Mapping

    from .errors import SceneError

    if isinstance(vary, str):
        vary = [vary]
    items = []
    if isinstance(vary, Mapping):
        for key, values in vary.items():
            if isinstance(values, str):
                items.append((key, expand_values(values, key)))
            else:
                items.append((key, [_text(v) for v in values]))
    else:
        items = [parse_vary(v) for v in vary]
    if not items:
        raise SceneError(None, "a sweep needs at least one --vary key=values")
    seen = set()
    for key, values in items:
        if key in seen:
            raise SceneError(key, "is varied twice: give all its values in one --vary")
        seen.add(key)
        if not values:
            raise SceneError(key, "has no values to vary over")
    return items


def _text(value):
    """An override text for a Python value (numbers exact, strings as given)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    raise TypeError(f"cannot vary over {value!r}: give numbers or strings")


def _check_key(key):
    """Refuse keys that cannot be varied or do not exist."""
    from .errors import SceneError
    from .scene.schema import SECTIONS, suggest

    parts = [p.strip() for p in key.split(".")]
    if len(parts) < 2 or not all(parts):
        raise SceneError(None, f"--vary {key!r}: expected section.key=values")
    section, name = parts[0], parts[1]
    if section in _FIXED_SECTIONS:
        raise SceneError(key, f"cannot be varied: {_FIXED_SECTIONS[section]}")
    if key == "scene.units":
        raise SceneError(key, "cannot be varied: the values of a sweep share one unit system")
    if section not in SECTIONS:
        raise SceneError(key, "is not a scene key" + suggest(section, SECTIONS))
    known = set(SECTIONS[section].names)
    if section == "solver":
        known |= {k.name for k in _option_keys()}
    if name not in known:
        raise SceneError(key, f"is not a key of [{section}]" + suggest(name, known))


def _option_keys():
    from .solvers import solvers

    return [k for b in solvers.values() for k in b.OPTIONS]


def _schema_key(key):
    from .scene.schema import SECTIONS

    section, _, name = key.partition(".")
    found = SECTIONS[section].key(name) if section in SECTIONS and "." not in name else None
    if found is None and section == "solver":
        found = next((k for k in _option_keys() if k.name == name), None)
    return found


@dataclass(frozen=True)
class SweepPlan:
    """A resolved sweep: the base scene, the axes and every member's overrides.

    Attributes
    ----------
    scene : Scene
        The base scene (its `document` is what the workers receive).
    axes : tuple of (str, tuple of str)
        The varied keys and their override texts.
    zipped : bool
        True for a zip of the axes, False for their Cartesian product.
    members : tuple of tuple of str
        The override items (``"key=value"``) of each member.
    definition : str
        Canonical JSON of the sweep; its hash decides whether a store resumes.
    sha256 : str
    """

    scene: object
    axes: tuple
    zipped: bool
    members: tuple
    definition: str
    sha256: str

    @property
    def base_dir(self):
        """Directory that data files of varied keys resolve against."""
        src = self.scene.source
        return os.path.dirname(os.path.abspath(src)) if src else None


def plan_sweep(scene, vary, zip=False, overrides=()):
    """Resolve a sweep definition without running it.

    Parameters
    ----------
    scene : Scene or str or os.PathLike
        The base scene, or its file.
    vary : mapping or iterable of str
        ``{"material.basal_friction": "25deg:35deg:11"}`` (a spec string or a
        list of values per key) or ``["material.basal_friction=25deg:35deg:11"]``.
    zip : bool
        Zip the axes (equal lengths required) instead of taking their product.
    overrides : iterable of str
        ``"section.key=value"`` items applied to the base scene first.

    Returns
    -------
    SweepPlan

    Raises
    ------
    SceneError
        On a bad scene, an unknown or fixed key, or unequal lengths with `zip`.
    """
    import builtins
    import hashlib
    import itertools

    from .errors import SceneError
    from .scene import apply_overrides, load_scene, load_scene_dict

    if isinstance(scene, (str, os.PathLike)):
        scene = load_scene(scene, overrides)
    elif overrides:
        base_dir = os.path.dirname(os.path.abspath(scene.source)) if scene.source else None
        scene = load_scene_dict(apply_overrides(json.loads(scene.to_json()), overrides),
                                source=scene.source, base_dir=base_dir)
    if scene.output.until_rest:
        # Members stop at different times, and a sweep file holds one set of output times.
        raise SceneError("output.until", '"rest" cannot be swept: members share one set of output times; '
                         "sweep with output times up to t_max (the deposit is the last state)")
    axes = _axes(vary)
    for key, _ in axes:
        _check_key(key)
    lengths = [len(v) for _, v in axes]
    if zip:
        if len(set(lengths)) > 1:
            given = ", ".join(f"{k}: {len(v)} values" for k, v in axes)
            raise SceneError(None, f"--zip needs equally long --vary lists; got {given}")
        combos = list(builtins.zip(*[v for _, v in axes]))
    else:
        combos = list(itertools.product(*[v for _, v in axes]))
    members = tuple(tuple(f"{k}={v}" for (k, _), v in builtins.zip(axes, combo)) for combo in combos)
    definition = json.dumps(
        {"format": _FORMAT, "scene_sha256": scene.sha256, "vary": [[k, list(v)] for k, v in axes],
         "zip": bool(zip)},
        sort_keys=True, ensure_ascii=True, separators=(",", ":"))
    return SweepPlan(scene, tuple((k, tuple(v)) for k, v in axes), bool(zip), members, definition,
                     hashlib.sha256(definition.encode("ascii")).hexdigest())


# -- one member ------------------------------------------------------------------

def run_member(index, document, overrides, times, source=None, base_dir=None):
    """Run one member and return its part: a Dataset with a `member` dimension of 1.

    Runs on a worker: it needs only its arguments (plain JSON-able values), never
    the scene file.

    Parameters
    ----------
    index : int
        The member number.
    document : dict
        The resolved base scene document (``json.loads(scene.to_json())``).
    overrides : sequence of str
        The member's ``"key=value"`` items.
    times : sequence of float
        The sweep's output times.
    source, base_dir : str, optional
        Provenance of the base scene, and where its data files live.

    Returns
    -------
    xarray.Dataset
    """
    from .driver import run
    from .errors import SceneError, SimulationFailed
    from .scene import apply_overrides, load_scene_dict

    ds = scene = None
    status, message, failure_time = "success", "", math.nan
    doc = document
    try:
        doc = apply_overrides(document, overrides)
        scene = load_scene_dict(doc, source=source, base_dir=base_dir)
        ds = run(scene)
    except SceneError as exc:
        status, message = "invalid", str(exc.with_source(source) if source else exc)
    except SimulationFailed as exc:
        status, message, ds = "failed", str(exc), exc.dataset
        failure_time = math.nan if exc.time is None else float(exc.time)
    except Exception as exc:  # a bug in one member must not cost the others
        status, message = "error", f"{type(exc).__name__}: {exc}"
    if ds is not None and not _same_grid(ds, scene):
        status, message, ds = "error", "the solver's grid differs from the scene's domain", None
    scene_json = scene.to_json() if scene is not None else json.dumps(
        doc, sort_keys=True, ensure_ascii=True, separators=(",", ":"), default=str)
    return _part(index, ds, times, status, message, failure_time, scene_json)


def _same_grid(ds, scene):
    import numpy as np

    centres = scene.domain.centres
    if "x" not in ds.coords or ds["x"].shape != centres.shape:
        return False
    # A backend may compute its centres with other rounding: the contract is closeness.
    scale = max(abs(scene.domain.x_min), abs(scene.domain.x_max))
    return bool(np.allclose(ds["x"].values, centres, rtol=0.0, atol=1e-9 * scale))


def _part(index, ds, times, status, message, failure_time, scene_json):
    import hashlib

    import numpy as np
    import xarray as xr

    times = np.asarray(times, dtype=float)
    data, coords, attrs = {}, {"time": ("time", times)}, {}
    solver_name = json.loads(scene_json).get("solver", {}).get("name", "")
    steps = rejected = -1
    wall = math.nan
    if ds is not None:
        attrs = {k: v for k, v in ds.attrs.items() if k not in _MEMBER_ATTRS}
        steps = int(ds.attrs.get("run_steps", -1))
        rejected = int(ds.attrs.get("run_rejected_steps", -1))
        wall = float(ds.attrs.get("run_wall_time_s", math.nan))
        solver_name = ds.attrs.get("solver_name", solver_name)
        # Exact matches: the driver lands on the scene's output times exactly; a
        # failed run's extra last-good state (not an output time) is dropped.
        where = {t: i for i, t in enumerate(times)}
        rows = [(j, where[t]) for j, t in enumerate(ds["time"].values.tolist()) if t in where]
        src = np.array([j for j, _ in rows], dtype=int)
        dst = np.array([i for _, i in rows], dtype=int)
        for name, var in ds.data_vars.items():
            if name == "x_bounds":
                data[name] = (var.dims, var.values, dict(var.attrs))
                continue
            values = var.values
            if "time" in var.dims:
                axis = var.dims.index("time")
                shape = list(values.shape)
                shape[axis] = len(times)
                full = np.full(shape, np.nan, dtype=np.result_type(values.dtype, np.float64))
                idx = [slice(None)] * values.ndim
                sel = list(idx)
                idx[axis], sel[axis] = dst, src
                full[tuple(idx)] = values[tuple(sel)]
                values = full
            data[name] = (("member",) + var.dims, values[None], dict(var.attrs))
        coords["time"] = ("time", times, dict(ds["time"].attrs))
        coords["x"] = ("x", ds["x"].values, dict(ds["x"].attrs))
    member = {
        "status": (status, "member status: success, failed, invalid or error"),
        "message": (message, "why the member failed (empty on success)"),
        "solver_name": (solver_name, "solver of the member"),
        "run_steps": (np.int64(steps), "elementary steps taken (-1: did not run)"),
        "run_rejected_steps": (np.int64(rejected), "steps retried with a smaller dt (-1: did not run)"),
        "run_wall_time_s": (float(wall), "seconds spent in the time loop"),
        "failure_time": (float(failure_time), "time of the last good state of a failed member"),
        "scene_json": (scene_json, "the member's resolved scene"),
        "scene_sha256": (hashlib.sha256(scene_json.encode("ascii")).hexdigest(), "hash of scene_json"),
    }
    for name, (value, long_name) in member.items():
        arr = np.array([value], dtype=object if isinstance(value, str) else None)
        extra = {"units": "s"} if name in ("run_wall_time_s",) else {}
        data[name] = (("member",), arr, {"long_name": long_name, **extra})
    coords["member"] = ("member", np.array([index], dtype=np.int64))
    part = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords=coords, attrs=attrs)
    return part


# -- the store -------------------------------------------------------------------

class _Store:
    """The parts folder of an output file (see the module docstring)."""

    def __init__(self, output, plan, restart):
        self.output = os.fspath(output)
        self.folder = self.output + ".parts"
        self.plan = plan
        self.restart = restart

    def _part_path(self, index):
        return os.path.join(self.folder, f"member-{index:05d}.nc")

    def open(self):
        """Prepare the store; return the indices already done, or None if the output is complete."""
        from .errors import SceneError
        from .output.io import atomic_path

        definition = os.path.join(self.folder, "definition.json")
        self._remove_killed_final()
        if self.restart and os.path.isdir(self.folder):
            shutil.rmtree(self.folder)
        if os.path.isdir(self.folder):
            names = os.listdir(self.folder)
            for name in names:
                if name.startswith("."):  # the temporary file of a killed write
                    os.unlink(os.path.join(self.folder, name))
            done = {int(m.group(1)) for m in map(re.compile(r"member-(\d{5})\.nc").fullmatch, names) if m}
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
        import xarray as xr

        try:
            with _local_io(), xr.open_dataset(self.output, engine="netcdf4") as ds:
                return ds.attrs.get("sweep_sha256")
        except Exception:  # not a netCDF file at all: refuse like a different sweep
            return None

    def write(self, index, part):
        from .output.io import write_netcdf

        with _local_io():
            write_netcdf(_encoded(part), self._part_path(index))

    def read(self, index):
        import xarray as xr

        with _local_io(), xr.open_dataset(self._part_path(index), engine="netcdf4") as ds:
            return ds.load()

    def finish(self, complete):
        """Remove the parts once the final file holds every member."""
        if complete:
            shutil.rmtree(self.folder, ignore_errors=True)


def _local_io():
    """A context in which xarray guards netCDF files with thread locks.

    While a dask.distributed Client exists xarray takes a distributed lock (a
    round trip to the scheduler) for every file access, about 0.25 s of client
    time per part; the files here are only ever touched by this process.
    """
    try:
        import dask
    except ImportError:
        return contextlib.nullcontext()
    return dask.config.set(scheduler="synchronous")


def _read_json(path):
    try:
        with open(path, encoding="ascii") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def _encoded(ds):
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


# -- assembly ------------------------------------------------------------------------

def _assemble(plan, parts):
    """Gather the parts (index -> Dataset, every member present) on a `member` dimension.

    Variables a member lacks are NaN for it; dims other than time and x (a
    backend's own outputs) are padded with NaN to the largest member's size.
    """
    import datetime as dt

    import numpy as np
    import xarray as xr

    from ._version import __version__

    scene = plan.scene
    n = len(plan.members)
    times = np.asarray(scene.output.times, dtype=float)
    order = [parts[i] for i in range(n)]
    ran = [p for p in order if "x" in p.coords]
    first = ran[0] if ran else None
    fixed = {"time": len(times), "x": scene.domain.cells}

    names = []
    for p in order:
        names += [k for k in p.data_vars if k not in names and k != "x_bounds"]
    data = {}
    for name in names:
        having = [(i, p[name]) for i, p in enumerate(order) if name in p.data_vars]
        dims = having[0][1].dims
        shape = [n] + [fixed.get(d) or max(v.sizes[d] for _, v in having) for d in dims[1:]]
        kinds = {v.dtype.kind for _, v in having}
        if kinds & set("OUS"):
            arr = np.full(shape, "", dtype=object)
        else:
            dtype = np.result_type(*[v.dtype for _, v in having])
            padded = len(having) < n or any(v.shape[1:] != tuple(shape[1:]) for _, v in having)
            if padded and dtype.kind != "f":
                dtype = np.float64
            arr = np.full(shape, np.nan, dtype=dtype) if dtype.kind == "f" else np.zeros(shape, dtype)
        for i, v in having:
            values = v.values[0]
            if arr.dtype == object:  # plain str: netCDF reads give numpy strings, memory gives str
                values = np.asarray(values, dtype=object)
                strings = [str(s) for s in values.ravel()]
                values = strings[0] if values.ndim == 0 else np.array(strings, dtype=object).reshape(values.shape)
            arr[(i,) + tuple(slice(0, s) for s in v.shape[1:])] = values
        data[name] = (dims, arr, dict(having[0][1].attrs))

    coords = {
        "member": ("member", np.arange(n, dtype=np.int64),
                   {"long_name": "sweep member", "standard_name": "realization", "units": "1"}),
        "time": ("time", times, dict(first["time"].attrs) if first is not None else {"long_name": "time"}),
        "x": ("x", scene.domain.centres, dict(first["x"].attrs) if first is not None else {"long_name": "x"}),
    }
    for key, values in plan.axes:
        column = [dict(m.split("=", 1) for m in member)[key] for member in plan.members]
        coords[coordinate_name(key)] = _coordinate(key, column, scene)
    if first is not None and "x_bounds" in first:
        data["x_bounds"] = (first["x_bounds"].dims, first["x_bounds"].values, {})
    else:
        edges = scene.domain.edges
        data["x_bounds"] = (("x", "nv"), np.stack([edges[:-1], edges[1:]], axis=1), {})

    data["overrides"] = (("member",), np.array([json.dumps(list(m)) for m in plan.members], dtype=object),
                         {"long_name": "the member's overrides of the base scene (JSON list)"})
    attrs = _common_attrs(ran, data, order)
    statuses = [str(p["status"].values[0]) for p in order]
    counts = ", ".join(f"{s} {statuses.count(s)}" for s in ("success", "failed", "invalid", "error")
                       if s in statuses)
    now = dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat()
    attrs.update({
        "title": scene.title or f"avaflow1d sweep of {scene.source or 'a scene'}",
        "source": f"avaflow1d {__version__} sweep",
        "history": f"{now}: avaflow1d {__version__} sweep of {scene.source or '<scene>'}, {n} members",
        "scene_json": scene.to_json(),
        "scene_sha256": scene.sha256,
        "sweep_definition": plan.definition,
        "sweep_sha256": plan.sha256,
        "sweep_members": n,
        "sweep_status": counts,
    })
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords=coords, attrs=attrs)
    return _encoded(ds)


def _common_attrs(ran, data, order):
    """Global attributes shared by every member that ran; the others go into `data` per member."""
    import numpy as np

    from .output.attrs import CONVENTIONS

    if not ran:
        return {"Conventions": CONVENTIONS}
    attrs, differing = {}, []
    for name, value in ran[0].attrs.items():
        if all(name in p.attrs and np.array_equal(p.attrs[name], value) for p in ran):
            attrs[name] = value
        elif name not in data:
            differing.append(name)
    for name in differing:
        values = [p.attrs.get(name) for p in order]
        if all(isinstance(v, (int, float, np.number)) or v is None for v in values):
            arr = np.array([np.nan if v is None else float(v) for v in values])
        else:
            arr = np.array(["" if v is None else str(v) for v in values], dtype=object)
        data[name] = (("member",), arr, {"long_name": f"run attribute {name} of each member"})
    return attrs


def coordinate_name(key):
    """The member coordinate of a varied key: ``material.basal_friction`` ->
    ``material__basal_friction`` (CF names take letters, digits and underscores;
    the double underscore keeps it apart from per-member variables such as
    ``solver_name``); the key itself is its ``scene_key`` attribute."""
    return key.replace(".", "__")


def _coordinate(key, texts, scene):
    """The coordinate of a varied key: magnitudes (with units) where numeric, else the texts."""
    import numpy as np

    from .output.attrs import units_for
    from .scene.load import parse_override
    from .scene.schema import Setting, quantity
    from .units import QUANTITY_KINDS

    attrs = {"long_name": f"swept scene key {key}", "scene_key": key, "sweep_values": json.dumps(list(texts))}
    schema_key = _schema_key(key)
    values = [parse_override(f"{key}={t}")[1] for t in texts]
    kind = schema_key.kind if schema_key is not None else None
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


# -- running -----------------------------------------------------------------------------

class _Serial:
    """Runs members in this process, one after the other."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, tasks):
        for index, args in tasks:
            yield index, run_member(index, *args), None


class _Dask:
    """Runs members on dask.distributed; yields them as they finish."""

    #: Seconds to wait for a scheduler given by address.
    connect_timeout = 20

    def __init__(self, scheduler, workers):
        self.scheduler = scheduler
        self.workers = workers
        self.client = self.cluster = None
        self.futures = []

    def __enter__(self):
        import logging

        from dask.distributed import Client, LocalCluster
        from dask.system import CPU_COUNT

        if isinstance(self.scheduler, Client):
            self.client, self.own = self.scheduler, False
            return self
        self.own = True
        if self.scheduler is not None:
            from .errors import SceneError

            try:
                self.client = Client(self.scheduler, timeout=self.connect_timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SceneError(None, f"cannot reach the dask scheduler at {self.scheduler!r}: {exc}") from None
        else:
            # One thread per worker process: the solvers hold the GIL for much of a step.
            self.cluster = LocalCluster(n_workers=self.workers or CPU_COUNT, threads_per_worker=1,
                                        processes=True, dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        return self

    def __exit__(self, *exc):
        if self.futures:
            self.client.cancel(self.futures)
        self.futures = []
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        return False

    def map(self, tasks):
        import secrets

        from dask.distributed import as_completed

        token = secrets.token_hex(4)
        index_of = {}
        for index, args in tasks:
            fut = self.client.submit(run_member, index, *args, key=f"avaflow1d-member-{index}-{token}",
                                     pure=False)
            index_of[fut.key] = index
            self.futures.append(fut)
        for fut in as_completed(self.futures):
            index = index_of[fut.key]
            try:
                part, problem = fut.result(), None
            except Exception as exc:  # a lost worker or a transport error: retried on resume
                part, problem = None, f"{type(exc).__name__}: {exc}"
            fut.release()
            yield index, part, problem
        self.futures = []


def _runner(scheduler, workers, stream):
    from .errors import SceneError

    if workers == 0 and scheduler is None:
        return _Serial()
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        if scheduler is not None:
            raise SceneError(None, "--scheduler needs dask.distributed: pip install 'avaflow1d[distributed]'") \
                from None
        print("avaflow1d: dask.distributed is not installed; running the sweep serially "
              "(pip install 'avaflow1d[distributed]' to run in parallel)", file=stream)
        return _Serial()
    return _Dask(scheduler, workers)


class _Bar:
    """A one-line progress bar over members on a terminal."""

    def __init__(self, stream):
        self.failed = 0
        self.stream = stream
        self.start = self.last = _time.perf_counter()
        self.on = stream.isatty()
        self.shown = False

    def __call__(self, done, total, status):
        self.failed += status != "success"
        now = _time.perf_counter()
        if not self.on or (now - self.last < 0.1 and done < total):
            return
        self.last = now
        bar = "#" * int(30 * done / max(total, 1))
        failed = f", {self.failed} not successful" if self.failed else ""
        self.stream.write(f"\r  sweep [{bar:<30}] {done}/{total} members{failed}  {now - self.start:5.1f} s")
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def sweep(scene, vary, zip=False, scheduler=None, workers=None, output=None, progress=True,
          restart=False, overrides=()):
    """Run a parameter sweep and return its Dataset.

    Parameters
    ----------
    scene : Scene or str or os.PathLike
        The base scene, or its file.
    vary : mapping or iterable of str
        The varied keys: ``["material.basal_friction=25deg:35deg:11",
        "solver.name=noc,noc-ft"]`` or ``{"material.basal_friction": "25deg:35deg:11",
        "solver.name": ["noc", "noc-ft"]}``; see `expand_values`.  ``domain.*``,
        ``output.*`` and ``scene.units`` cannot be varied (members share one grid
        and one set of output times).
    zip : bool
        Zip the value lists (equal lengths) instead of taking their Cartesian product.
    scheduler : str or dask.distributed.Client, optional
        Address of a running dask scheduler (``"tcp://host:8786"``) or a client.
    workers : int, optional
        Workers of the LocalCluster started when no scheduler is given (default:
        one per core); 0 runs the members serially in this process.
    output : str or os.PathLike, optional
        netCDF file to write; members are stored as they finish, so a rerun
        resumes (see the module docstring).  Without it nothing is written.
    progress : bool or callable
        True draws a bar over members on a terminal (stderr); a callable is called
        as ``progress(done, total, status)`` after each member is stored.
    restart : bool
        Discard a stored sweep with a different definition instead of refusing.
    overrides : iterable of str
        ``"section.key=value"`` items applied to the base scene first.

    Returns
    -------
    xarray.Dataset
        Dims ``member``, ``time``, ``x``; the varied keys are coordinates on
        ``member`` (numeric magnitudes in the scene's unit system, angles in
        degrees, with ``units``; strings otherwise); ``status`` and ``message``
        give each member's outcome.

    Raises
    ------
    SceneError
        On a bad definition, or a stored sweep of a different definition.
    """
    import xarray as xr

    from .errors import SceneError
    from .output.io import write_netcdf

    if scheduler is not None and workers is not None:
        raise SceneError(None, "give either a scheduler address or a number of workers, not both")
    plan = plan_sweep(scene, vary, zip=zip, overrides=overrides)
    store = _Store(output, plan, restart) if output is not None else None
    done = store.open() if store is not None else set()
    if done is None:  # the output already holds this whole sweep
        with _local_io():
            return xr.load_dataset(output, engine="netcdf4")
    n = len(plan.members)
    report = progress if callable(progress) else _Bar(sys.stderr) if progress else None
    document = json.loads(plan.scene.to_json())
    times = list(plan.scene.output.times)
    base_dir = plan.base_dir
    tasks = [(i, (document, list(plan.members[i]), times, plan.scene.source, base_dir))
             for i in range(n) if i not in done]
    parts = {}
    count = len(done)
    try:
        with (_runner(scheduler, workers, sys.stderr) if tasks else _Serial()) as runner:
            for index, part, problem in runner.map(tasks):
                if part is None:
                    part = _part(index, None, times, "error", problem, math.nan, "{}")
                status = str(part["status"].values[0])
                if store is not None and status in STORED_STATUSES:
                    store.write(index, part)
                parts[index] = part
                count += 1
                if report is not None:
                    report(count, n, status)
    finally:
        if report is not None and not callable(progress):
            report.close()
    for index in done:
        parts[index] = store.read(index)
    ds = _assemble(plan, parts)
    if store is not None:
        with _local_io():
            write_netcdf(ds, output)
        complete = all(str(s) in STORED_STATUSES for s in ds["status"].values)
        store.finish(complete)
    return ds
