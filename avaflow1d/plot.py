"""Figures drawn from a run's Dataset only (matplotlib, no global pyplot state).

Every image is written through `avaflow1d.output.io.atomic_path`.
"""

from __future__ import annotations

import json
import math
import os
import shutil

import numpy as np

from .output.io import atomic_path

__all__ = [
    "plot_profiles",
    "plot_xt",
    "plot_margins",
    "plot_work_precision",
    "animate",
    "plot_all",
]


def _figure(width=9.0, height=4.5, **kwargs):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained", **kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path, dpi=120):
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path


def _scene(ds):
    from .scene import load_scene_dict

    return load_scene_dict(json.loads(ds.attrs["scene_json"]))


def _exact(ds):
    """The exact solution of the scene stored in the Dataset, or None.

    None too where the solution does not describe the run
    (`avaflow1d.exact_runs.described_solution`): a figure must not draw a curve
    that is not the scene's solution.
    """
    try:
        from .exact_runs import described_solution

        t_end = float(np.max(ds["time"].values, initial=0.0))
        return described_solution(_scene(ds), t_end)[0]
    except Exception:  # a plot must not fail because provenance is missing
        return None


def _units(ds, name):
    """Units of a variable for an axis label (time: its unit, not the CF reference)."""
    if name == "time":
        return "s" if ds.attrs.get("scene_units") == "physical" else "1"
    return ds[name].attrs.get("units", "1")


def _label(ds):
    return f"solver {ds.attrs.get('solver_name', '?')}, {ds.sizes['x']} cells"


def _pick_times(n, most=9):
    """Indices of at most `most` output times, evenly spread, first and last kept."""
    if n <= most:
        return list(range(n))
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, most)})


def _colours(n):
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    return [cmap(0.9 * i / max(n - 1, 1)) for i in range(n)]


def _surface_geometry(ds):
    """Horizontal distance and elevation of the bed, and the unit normal, along the track.

    Returns
    -------
    l, z, nx, nz, scale : ndarray, ndarray, ndarray, ndarray, float
        `scale` turns a thickness into the length unit of x (eps in a
        dimensionless run, whose h is scaled by H and x by L).
    """
    zeta = np.radians(ds["zeta"].values)
    edges = np.concatenate([ds["x_bounds"].values[:, 0], ds["x_bounds"].values[-1:, 1]])
    # l(x) = int cos(zeta) dx, cell by cell, then at the centres.
    l_edges = np.concatenate([[edges[0]], edges[0] + np.cumsum(np.cos(zeta) * np.diff(edges))])
    l = 0.5 * (l_edges[:-1] + l_edges[1:])
    z = ds["z_b"].values
    scale = 1.0
    if ds.attrs.get("scene_units") != "physical":
        try:
            scale = float(json.loads(ds.attrs["scene_json"])["scene"].get("eps", 1.0))
        except (KeyError, ValueError, TypeError):
            scale = 1.0
    # The track descends with x for zeta > 0: the outward normal leans downslope.
    return l, z, np.sin(zeta), np.cos(zeta), scale


def _exaggeration(extent, thickness):
    """A round vertical exaggeration (1, 2, 5, 10, ...) that makes the thickest layer
    about a tenth of the figure's extent, or 1 if it is already visible."""
    if not thickness > 0:
        return 1.0
    target = 0.1 * extent / thickness
    if target < 2.0:
        return 1.0
    decade = 10.0 ** math.floor(math.log10(target))
    return max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= target)


def plot_profiles(ds, path, exact=True):
    """Thickness profiles at the output times, over the bed and against x.

    The upper panel draws the avalanche on its slope (bed elevation z_b against
    horizontal distance, the thickness laid off normal to the bed and
    exaggerated so that it can be seen); the lower one draws h(x), with the
    exact solution if there is one.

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
    fig = _figure(9.0, 7.0)
    top, ax = fig.subplots(2, 1, height_ratios=[1.0, 1.0])
    solution = _exact(ds) if exact else None
    times = ds["time"].values
    pick = _pick_times(len(times))
    colours = _colours(len(pick))
    xu = _units(ds, "x")

    l, z, nx, nz, scale = _surface_geometry(ds)
    h_all = ds["h"].values
    extent = max(np.ptp(l), np.ptp(z), 1e-300)
    hmax = float(np.nanmax(h_all)) * scale if h_all.size else 0.0
    exaggeration = _exaggeration(extent, hmax)
    top.fill_between(l, z, np.min(z) - 0.05 * extent, color="0.85", lw=0)
    top.plot(l, z, color="0.3", lw=1.0, label="bed z_b")
    for c, i in zip(colours, pick):
        d = h_all[i] * scale * exaggeration
        wet = h_all[i] > 0
        sx, sz = l + d * nx, z + d * nz
        top.plot(np.where(wet, sx, np.nan), np.where(wet, sz, np.nan), color=c, lw=1.2)
    top.set_aspect("equal", adjustable="box")
    top.set_xlabel(f"horizontal distance along the track [{xu}]")
    top.set_ylabel(f"elevation [{ds['z_b'].attrs.get('units', '1')}]")
    note = f"thickness x {exaggeration:g}" if exaggeration > 1 else "true scale"
    top.set_title(f"{ds.attrs.get('title', '')}  ({note})", fontsize=10)

    for c, i in zip(colours, pick):
        ax.plot(x, h_all[i], color=c, lw=1.4, label=f"t = {times[i]:g}")
        if solution is not None:
            ax.plot(x, solution.h(x, times[i]), color="k", lw=0.7, ls="--")
    ax.set_xlabel(f"x, arc length along the track [{xu}]")
    ax.set_ylabel(f"h [{ds['h'].attrs.get('units', '1')}]")
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(bottom=0.0)
    if solution is not None:
        ax.plot([], [], color="k", lw=0.7, ls="--", label="exact")
    ax.legend(fontsize=7, ncols=2, loc="best")
    ax.text(0.01, 0.97, _label(ds), transform=ax.transAxes, va="top", fontsize=8)
    return _save(fig, path)


def _shock_track(ds):
    from .measures import shock_position

    x = ds["x"].values
    return np.array([shock_position(x, h) for h in ds["h"].values])


def plot_xt(ds, path):
    """Draw the x-t diagram of a run's h, with its front, tail and shock tracks.

    `ds` is a run's Dataset; `path`, the PNG file written (atomically), is returned.
    """
    x_edges = np.concatenate([ds["x_bounds"].values[:, 0], ds["x_bounds"].values[-1:, 1]])
    t = ds["time"].values
    if t.size > 1:
        mid = 0.5 * (t[1:] + t[:-1])
        # The first and last rows span half an interval: nothing before release.
        t_edges = np.concatenate([[t[0]], mid, [t[-1]]])
    else:
        t_edges = np.array([t[0] - 0.5, t[0] + 0.5]) if t.size else np.array([0.0, 1.0])
    fig = _figure(8.0, 5.0)
    ax = fig.add_subplot()
    h = ds["h"].values
    mesh = ax.pcolormesh(x_edges, t_edges, h, cmap="magma_r", shading="flat", vmin=0.0)
    fig.colorbar(mesh, ax=ax, label=f"h [{ds['h'].attrs.get('units', '1')}]")
    ax.plot(ds["x_front"].values, t, color="tab:blue", lw=1.5, marker=".", label="front")
    ax.plot(ds["x_tail"].values, t, color="tab:green", lw=1.5, marker=".", label="tail")
    shock = _shock_track(ds)
    if np.isfinite(shock).any():
        ax.plot(shock, t, color="tab:red", lw=1.5, marker="x", label="shock (steepest jump)")
    ax.set_xlim(x_edges[0], x_edges[-1])
    ax.set_ylim(t_edges[0], t_edges[-1])
    ax.set_xlabel(f"x [{_units(ds, 'x')}]")
    ax.set_ylabel(f"t [{_units(ds, 'time')}]")
    ax.set_title(f"{ds.attrs.get('title', '')}: h(x, t)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax.text(0.99, 0.02, _label(ds), transform=ax.transAxes, ha="right", fontsize=8)
    return _save(fig, path)


def plot_margins(ds, path):
    """Draw a run's front, tail (and shock) against time, with the exact tracks where the scene has them.

    `ds` is a run's Dataset; `path`, the PNG file written (atomically), is returned.
    """
    from .exact import SimilarityCap, TravellingShock

    t = ds["time"].values
    solution = _exact(ds)
    fig = _figure(8.0, 5.0)
    ax = fig.add_subplot()
    ax.plot(t, ds["x_front"].values, "o", color="tab:blue", label="front (run)")
    ax.plot(t, ds["x_tail"].values, "s", color="tab:green", label="tail (run)")
    shock = _shock_track(ds)
    if np.isfinite(shock).any():
        ax.plot(t, shock, "x", color="tab:red", ms=8, label="shock (run)")
    fine = np.linspace(t[0], t[-1], 200) if t.size else np.array([])
    if isinstance(solution, SimilarityCap):
        ax.plot(fine, solution.front(fine), color="tab:blue", lw=1.0, label="front (exact)")
        ax.plot(fine, solution.tail(fine), color="tab:green", lw=1.0, label="tail (exact)")
    elif isinstance(solution, TravellingShock):
        ax.plot(fine, solution.position(fine), color="tab:red", lw=1.0, label="shock (exact)")
    ax.set_xlabel(f"t [{_units(ds, 'time')}]")
    ax.set_ylabel(f"position x [{_units(ds, 'x')}]")
    what = "against the exact solution" if solution is not None else "(no exact solution)"
    ax.set_title(f"{ds.attrs.get('title', '')}: margins {what}", fontsize=10)
    ax.legend(fontsize=8)
    ax.text(0.99, 0.02, _label(ds), transform=ax.transAxes, ha="right", fontsize=8)
    return _save(fig, path)


def plot_work_precision(table, path):
    """Work-precision plot: error E (84) against wall time, log-log, one line per solver/reconstruction.

    Parameters
    ----------
    table : xarray.Dataset
        A benchmark table: dimension ``run`` and variables ``solver``,
        ``reconstruction``, ``cells``, ``error``, ``wall_time`` (optionally
        ``problem``, one panel each).
    path : str
        PNG file to write (atomically).

    Returns
    -------
    str
    """
    solver = [str(s) for s in table["solver"].values]
    recon = [str(r) for r in table["reconstruction"].values]
    problem = [str(p) for p in table["problem"].values] if "problem" in table else [""] * len(solver)
    cells = table["cells"].values
    error = table["error"].values.astype(float)
    wall = table["wall_time"].values.astype(float)
    problems = list(dict.fromkeys(problem))
    fig = _figure(5.0 * len(problems) + 1.0, 4.5)
    axes = np.atleast_1d(fig.subplots(1, len(problems), squeeze=False)[0])
    cases = list(dict.fromkeys(zip(solver, recon)))
    import matplotlib

    colours = matplotlib.colormaps["tab10"]
    markers = "osD^v<>ph*"
    for ax, prob in zip(axes, problems):
        for k, (s, r) in enumerate(cases):
            rows = [i for i in range(len(solver)) if solver[i] == s and recon[i] == r and problem[i] == prob
                    and error[i] > 0 and wall[i] > 0 and np.isfinite(error[i])]
            if not rows:
                continue
            rows.sort(key=lambda i: cells[i])
            ax.loglog(wall[rows], error[rows], marker=markers[k % len(markers)], color=colours(k % 10),
                      lw=1.2, label=f"{s} {r}".strip())
            ax.annotate(f"{int(cells[rows[-1]])}", (wall[rows[-1]], error[rows[-1]]), fontsize=6,
                        textcoords="offset points", xytext=(3, 3))
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("E (84), relative L1 error of h")
        ax.set_title(prob or "work-precision", fontsize=10)
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        ax.legend(fontsize=7)
    return _save(fig, path)


def _render(fig):
    """RGB pixels of a drawn figure."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def animate(ds, path, fps=4, mp4=None, dpi=80):
    """An animation of h over the bed, one frame per output time.

    Parameters
    ----------
    ds : xarray.Dataset
    path : str
        GIF file to write (atomically, with pillow).
    fps : float
        Frames per second.
    mp4 : bool or None
        Also write ``path`` with ``.mp4`` (ffmpeg); None does so when ffmpeg is
        on the PATH.
    dpi : float
        Resolution of the frames (8 x 6 inches each).

    Returns
    -------
    list of str
        The files written.
    """
    from PIL import Image

    x = ds["x"].values
    h = ds["h"].values
    t = ds["time"].values
    l, z, nx, nz, scale = _surface_geometry(ds)
    extent = max(np.ptp(l), np.ptp(z), 1e-300)
    hmax = float(np.nanmax(h)) if h.size else 0.0
    exaggeration = _exaggeration(extent, hmax * scale)
    solution = _exact(ds)
    fig = _figure(8.0, 6.0, dpi=dpi)
    top, ax = fig.subplots(2, 1)
    frames = []
    for i in range(len(t)):
        top.clear()
        ax.clear()
        top.fill_between(l, z, np.min(z) - 0.05 * extent, color="0.85", lw=0)
        top.plot(l, z, color="0.3", lw=1.0)
        d = h[i] * scale * exaggeration
        wet = h[i] > 0
        top.fill_between(l, z, z + d * nz, where=wet, color="tab:orange", alpha=0.8, lw=0)
        top.set_aspect("equal", adjustable="box")
        top.set_title(f"{ds.attrs.get('title', '')}   t = {t[i]:.3g}"
                      + (f"   (thickness x {exaggeration:g})" if exaggeration > 1 else ""), fontsize=9)
        ax.plot(x, h[i], color="tab:orange", lw=1.5, label="run")
        if solution is not None:
            ax.plot(x, solution.h(x, t[i]), color="k", lw=0.7, ls="--", label="exact")
        ax.set_xlim(x[0], x[-1])
        ax.set_ylim(0.0, 1.1 * hmax if hmax > 0 else 1.0)
        ax.set_xlabel(f"x [{_units(ds, 'x')}]")
        ax.set_ylabel(f"h [{ds['h'].attrs.get('units', '1')}]")
        ax.legend(fontsize=8, loc="upper right")
        frames.append(_render(fig))
    written = []
    images = [Image.fromarray(f) for f in frames]
    with atomic_path(path, suffix=".gif") as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(1000 / fps), loop=0)
    written.append(os.fspath(path))
    if mp4 is None:
        mp4 = shutil.which("ffmpeg") is not None
    if mp4:
        written.append(_write_mp4(frames, os.path.splitext(os.fspath(path))[0] + ".mp4", fps))
    return written


def _write_mp4(frames, path, fps):
    """Pipe RGB frames to ffmpeg (H.264, even frame size)."""
    import subprocess

    exe = shutil.which("ffmpeg")
    if exe is None:
        raise FileNotFoundError("ffmpeg is not on the PATH")
    height, width = frames[0].shape[:2]
    h2, w2 = height - height % 2, width - width % 2
    with atomic_path(path, suffix=".mp4") as tmp:
        cmd = [exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w2}x{h2}", "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p",
               "-vcodec", "libx264", "-f", "mp4", tmp]
        data = b"".join(np.ascontiguousarray(f[:h2, :w2]).tobytes() for f in frames)
        subprocess.run(cmd, input=data, check=True)
    return path


def plot_all(ds, stem, gif=True):
    """Every figure of a run: STEM_profiles.png, STEM_xt.png, STEM_margins.png, STEM.gif.

    Returns
    -------
    list of str
        The files written.
    """
    written = [
        plot_profiles(ds, f"{stem}_profiles.png"),
        plot_xt(ds, f"{stem}_xt.png"),
        plot_margins(ds, f"{stem}_margins.png"),
    ]
    if gif:
        written += animate(ds, f"{stem}.gif")
    return [os.fspath(p) for p in written]
