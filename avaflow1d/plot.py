"""Figures drawn from a run's Dataset only (matplotlib, no global pyplot state)."""

from __future__ import annotations

import json

import numpy as np

from .output.io import atomic_path

__all__ = ["plot_profiles"]


def _figure(width=9.0, height=4.5):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path, dpi=120):
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path


def _exact(ds):
    """The exact solution of the scene stored in the Dataset, or None."""
    try:
        from .exact import exact_solution
        from .scene import load_scene_dict

        return exact_solution(load_scene_dict(json.loads(ds.attrs["scene_json"])))
    except Exception:  # a plot must not fail because provenance is missing
        return None


def plot_profiles(ds, path, exact=True):
    """Thickness profiles at the output times, with the exact solution if there is one.

    Parameters
    ----------
    ds : xarray.Dataset
        A run's Dataset.
    path : str
        PNG file to write (atomically).
    exact : bool
        Overlay the exact solution where the scene has one.

    Returns
    -------
    str
        `path`.
    """
    x = ds["x"].values
    fig = _figure()
    ax = fig.add_subplot()
    solution = _exact(ds) if exact else None
    cmap = __import__("matplotlib").colormaps["viridis"]
    times = ds["time"].values
    for i, t in enumerate(times):
        colour = cmap(i / max(len(times) - 1, 1))
        ax.plot(x, ds["h"].values[i], color=colour, lw=1.4, label=f"t = {t:g}")
        if solution is not None:
            ax.plot(x, solution.h(x, t), color="k", lw=0.7, ls="--")
    units = ds["x"].attrs.get("units", "1")
    ax.set_xlabel(f"x, arc length along the track [{units}]")
    ax.set_ylabel(f"h [{ds['h'].attrs.get('units', '1')}]")
    ax.set_title(ds.attrs.get("title", ""), fontsize=10)
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(bottom=0.0)
    if solution is not None:
        ax.plot([], [], color="k", lw=0.7, ls="--", label="exact")
    ax.legend(fontsize=7, ncols=2, loc="upper right")
    ax.text(0.01, 0.97, f"solver {ds.attrs.get('solver_name', '?')}, {ds.sizes['x']} cells",
            transform=ax.transAxes, va="top", fontsize=8)
    return _save(fig, path)
