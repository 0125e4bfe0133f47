"""Runs against their exact solutions: the exact solution of a run's scene as a run-like
Dataset, whether an exact solution describes a scene, and E (84) on material cells."""

from __future__ import annotations

import json

import numpy as np

from .measures import run_edges

__all__ = ["exact_dataset", "described_solution", "material_cell_errors"]


def _scene(ds):
    from .scene import load_scene_dict

    return load_scene_dict(json.loads(ds.attrs["scene_json"]))


def exact_dataset(ds):
    """The exact solution of a run's scene as a run-like Dataset on the run's grid.

    Parameters
    ----------
    ds : xarray.Dataset
        A run's Dataset (its ``scene_json`` provenance is used).

    Returns
    -------
    xarray.Dataset
        h and m (exact cell averages), mass, x_front, x_tail and x_shock at the
        run's output times.

    Raises
    ------
    ValueError
        If the scene has no exact solution.
    """
    import xarray as xr

    from .exact import SimilarityCap

    times = ds["time"].values
    solution, reason = described_solution(_scene(ds), float(np.max(times, initial=0.0)))
    if solution is None:
        raise ValueError(f"no exact solution describes the scene of this run: {reason}")
    edges = run_edges(ds)
    h, m = zip(*(solution.cell_averages(edges, t) for t in times)) if len(times) else ((), ())
    h, m = np.asarray(h).reshape(len(times), -1), np.asarray(m).reshape(len(times), -1)
    cap = isinstance(solution, SimilarityCap)
    nan = np.full(len(times), np.nan)
    out = xr.Dataset(
        {
            "h": (("time", "x"), h),
            "m": (("time", "x"), m),
            "mass": (("time",), (h * np.diff(edges)).sum(axis=1)),
            "x_front": (("time",), np.asarray(solution.front(times), float) if cap else nan),
            "x_tail": (("time",), np.asarray(solution.tail(times), float) if cap else nan),
            "x_shock": (("time",), nan if cap else np.asarray(solution.position(times), float)),
            "x_bounds": (("x", "nv"), np.stack([edges[:-1], edges[1:]], axis=1)),
        },
        coords={"x": ds["x"].values, "time": times},
    )
    out.attrs = {"title": f"exact solution ({'cap' if cap else 'shock'})",
                 "solver_name": "exact", "scene_units": ds.attrs.get("scene_units", "dimensionless")}
    return out


def described_solution(scene, t_end, samples=256):
    """The exact solution of `scene` if it describes the run up to `t_end`, and why not.

    `avaflow1d.exact.exact_solution` gives the similarity cap of any cap on a plane
    and the travelling shock of any Riemann release that satisfies the jump
    condition.  Both take Coulomb friction as a constant deceleration against
    downslope motion, which is the Savage-Hutter friction only where the material
    moves downslope: where u < 0 the friction turns round (and where u = 0 it is a
    threshold).  With a friction angle above 0 the solution therefore describes
    the scene only while u >= 0 throughout the material; a cap released at rest
    whose tail moves upslope is not described.

    Parameters
    ----------
    scene : Scene
    t_end : float
        The last time the comparison needs.
    samples : int
        Times in [0, t_end] at which the tail velocity of a cap is checked (on
        top of t_end itself).

    Returns
    -------
    solution : SimilarityCap or TravellingShock or None
    reason : str
        Why there is none ("" when there is one).
    """
    import math

    from .exact import SimilarityCap, exact_solution

    solution = exact_solution(scene)
    if solution is None:
        return None, ("only a cap on a plane (phi = delta or isotropic K, no basal topography) "
                      "or a travelling shock that satisfies the jump condition has one")
    if math.tan(scene.material.basal_friction) == 0.0:
        return solution, ""
    if isinstance(solution, SimilarityCap):
        times = np.linspace(0.0, t_end, samples + 1)
        tail = solution.centre_velocity(times) - np.asarray(solution.spread_rate(times))
        scale = max(float(np.max(np.abs(solution.centre_velocity(times)))),
                    float(np.max(np.abs(solution.spread_rate(times)))), 1e-300)
        bad = np.flatnonzero(tail < -1e-9 * scale)
        if bad.size:
            t = times[bad[0]]
            return None, (f"the cap's tail moves upslope (u = {tail[bad[0]]:.3g} at t = {t:.4g}), "
                          f"where friction acts the other way than the similarity solution assumes")
        return solution, ""
    rel = scene.release
    if min(rel.left_u, rel.right_u) < 0.0:
        return None, (f"material moves upslope (left_u = {rel.left_u:g}, right_u = {rel.right_u:g}), "
                      f"where friction acts the other way than the travelling shock assumes")
    return solution, ""


def material_cell_errors(ds, exact):
    """E (84) on a Lagrangian run's own material cells, per output time.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``lagrangian`` run (native ``node_x`` and ``cell_h``).
    exact : SimilarityCap
        The exact solution.

    Returns
    -------
    average, centre : ndarray
        Against the exact averages over the material cells, and against the exact
        values at their centres (the measure that reproduces the paper's columns).
    """
    average, centre = [], []
    for t in ds.time.values:
        b = ds.node_x.sel(time=t).values
        h = ds.cell_h.sel(time=t).values
        hbar, _ = exact.cell_averages(b, t)
        hc = exact.h(0.5 * (b[1:] + b[:-1]), t)
        average.append(np.abs(h - hbar).sum() / hbar.sum())
        centre.append(np.abs(h - hc).sum() / hc.sum())
    return np.array(average), np.array(centre)
