"""One member of a sweep: its run, and its part (a Dataset with a `member` dimension of 1)."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import xarray as xr

from .. import driver
from ..errors import SceneError, SimulationFailed
from ..output.attrs import attributes
from ..scene import apply_overrides, load_scene_dict
from ..variables import SWEEP

__all__ = ["run_member", "member_part", "MEMBER_ATTRS"]

#: Global attributes of a run that the sweep keeps as member variables of its own
#: (other attributes that differ between members become member variables by name).
MEMBER_ATTRS = ("run_status", "run_message", "run_steps", "run_rejected_steps", "run_wall_time_s",
                "run_compile_time_s", "run_last_good_time", "scene_json", "scene_sha256", "solver_name",
                "history")


def run_member(index, document, overrides, times, source=None, base_dir=None, on_compile=None):
    """Run one member and return its part: a Dataset with a `member` dimension of 1.

    Runs on a worker: it needs only its arguments (plain JSON-able values and a
    module-level function), never the scene file.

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
    on_compile : callable, optional
        ``on_compile(estimated_seconds)`` when the member's run starts compiling
        kernels (`avaflow1d.run`).

    Returns
    -------
    xarray.Dataset
    """
    ds = scene = None
    status, message, failure_time = "success", "", math.nan
    doc = document
    try:
        doc = apply_overrides(document, overrides)
        scene = load_scene_dict(doc, source=source, base_dir=base_dir)
        # Through the module, so that a test (or a caller) that replaces driver.run is heard.
        ds = driver.run(scene, on_compile=on_compile)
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
    physical = document.get("scene", {}).get("units") == "physical"
    return member_part(index, ds, times, status, message, failure_time, scene_json, physical)


def _same_grid(ds, scene):
    centres = scene.domain.centres
    if "x" not in ds.coords or ds["x"].shape != centres.shape:
        return False
    # A backend may compute its centres with other rounding: the contract is closeness.
    scale = max(abs(scene.domain.x_min), abs(scene.domain.x_max))
    return bool(np.allclose(ds["x"].values, centres, rtol=0.0, atol=1e-9 * scale))


def member_part(index, ds, times, status, message, failure_time, scene_json, physical=False):
    """The part of member `index`: its run's Dataset `ds` (None if it did not run) on the sweep's times.

    Every variable of `ds` gains the `member` dimension, and every per-time one
    the sweep's output times (NaN where the run has none: after a failure); the
    run's global attributes stay global except `MEMBER_ATTRS`, which become the
    member variables of `avaflow1d.variables.SWEEP` with the member's status.
    """
    times = np.asarray(times, dtype=float)
    data, coords, attrs = {}, {"time": ("time", times)}, {}
    solver_name = json.loads(scene_json).get("solver", {}).get("name", "")
    steps = rejected = -1
    wall = compiling = math.nan
    if ds is not None:
        attrs = {k: v for k, v in ds.attrs.items() if k not in MEMBER_ATTRS}
        steps = int(ds.attrs.get("run_steps", -1))
        rejected = int(ds.attrs.get("run_rejected_steps", -1))
        wall = float(ds.attrs.get("run_wall_time_s", math.nan))
        compiling = float(ds.attrs.get("run_compile_time_s", math.nan))
        solver_name = ds.attrs.get("solver_name", solver_name)
        data.update(_on_times(ds, times))
        coords["time"] = ("time", times, dict(ds["time"].attrs))
        coords["x"] = ("x", ds["x"].values, dict(ds["x"].attrs))
    member = {
        "status": status,
        "message": message,
        "solver_name": solver_name,
        "run_steps": np.int64(steps),
        "run_rejected_steps": np.int64(rejected),
        "run_wall_time_s": float(wall),
        "run_compile_time_s": float(compiling),
        "failure_time": float(failure_time),
        "scene_json": scene_json,
        "scene_sha256": hashlib.sha256(scene_json.encode("ascii")).hexdigest(),
    }
    for name, value in member.items():
        arr = np.array([value], dtype=object if isinstance(value, str) else None)
        data[name] = (SWEEP[name].dims, arr, attributes(name, physical, SWEEP))
    coords["member"] = ("member", np.array([index], dtype=np.int64))
    return xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords=coords, attrs=attrs)


def _on_times(ds, times):
    """The data variables of `ds` with a leading `member` dimension, on the sweep's `times`.

    Exact matches: the driver lands on the scene's output times exactly; a failed
    run's extra last-good state (not an output time) is dropped.  ``x_bounds``
    stays as it is.
    """
    where = {t: i for i, t in enumerate(times)}
    rows = [(j, where[t]) for j, t in enumerate(ds["time"].values.tolist()) if t in where]
    src = np.array([j for j, _ in rows], dtype=int)
    dst = np.array([i for _, i in rows], dtype=int)
    data = {}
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
    return data
