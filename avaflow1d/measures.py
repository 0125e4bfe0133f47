"""Measures of runs: a conservative remap between grids, a shock's position, a run's cell edges,
a deposit's extent."""

from __future__ import annotations

import numpy as np

__all__ = ["remap", "shock_position", "run_edges", "extent"]


def remap(values, edges_from, edges_to):
    """Conservative remap of cell averages to other cells.

    Parameters
    ----------
    values : ndarray, shape (..., n)
        Cell averages on the cells ``[edges_from[j], edges_from[j+1]]``.
    edges_from : ndarray, shape (n + 1,)
    edges_to : ndarray, shape (k + 1,)
        Increasing edges of the target cells.

    Returns
    -------
    ndarray, shape (..., k)
        Averages of the piecewise-constant source over the target cells; the
        source is 0 outside its cells, so the integral over target cells that
        cover the source equals the source's.
    """
    values = np.asarray(values, dtype=float)
    e_from = np.asarray(edges_from, dtype=float)
    e_to = np.asarray(edges_to, dtype=float)
    # The running integral of a piecewise-constant function is piecewise linear
    # between source edges, so linear interpolation of it is exact.
    cumulative = np.concatenate(
        [np.zeros(values.shape[:-1] + (1,)), np.cumsum(values * np.diff(e_from), axis=-1)], axis=-1
    )
    at = np.clip(e_to, e_from[0], e_from[-1])
    flat = cumulative.reshape(-1, cumulative.shape[-1])
    integral = np.stack([np.interp(at, e_from, row) for row in flat]).reshape(values.shape[:-1] + (len(e_to),))
    return np.diff(integral, axis=-1) / np.diff(e_to)


def shock_position(x, h, sharpness=0.3, window=3):
    """Position of the steepest jump of `h` between two wet states, or NaN.

    Parameters
    ----------
    x : ndarray
        Cell centres.
    h : ndarray
        Thickness at the centres.
    sharpness : float
        A jump counts as a shock when one interface carries at least this
        fraction of the change between the states `window` cells either side
        of it, that change is over a tenth of max h, and the profile beyond
        those states is at least three times flatter than the jump.
    window : int
        Half width (cells) of the smeared jump.

    Returns
    -------
    float
        Where h crosses the mean of those two states (linear between centres);
        NaN where there is no shock (a smooth profile, or a margin to vacuum).
    """
    h = np.asarray(h, dtype=float)
    x = np.asarray(x, dtype=float)
    n = h.size
    top = float(np.max(h)) if n else 0.0
    if n < 2 * window + 2 or not top > 0:
        return float("nan")
    jump = np.diff(h)
    # Only interfaces between wet cells: a margin to vacuum is not a shock.
    wet = (h[:-1] > 0.05 * top) & (h[1:] > 0.05 * top)
    if not wet.any():
        return float("nan")
    j = int(np.argmax(np.where(wet, np.abs(jump), -1.0)))
    lo, hi = j - window, j + 1 + window
    if lo < 0 or hi > n - 1:
        return float("nan")
    left, right = h[lo], h[hi]
    change = right - left
    # Wet states on both sides (a margin to vacuum is no shock), a large change
    # carried mostly by one interface, and flat beyond the smeared jump (a
    # steep but smooth slope, e.g. near a cap's margin, is no shock either).
    outside = max(abs(jump[lo - 1]) if lo >= 1 else 0.0, abs(jump[hi]) if hi <= n - 2 else 0.0)
    if (min(left, right) <= 0.05 * top or abs(change) < 0.1 * top or jump[j] * change <= 0
            or abs(jump[j]) < sharpness * abs(change) or abs(jump[j]) < 3.0 * outside):
        return float("nan")
    level = 0.5 * (left + right)
    seg_h, seg_x = h[lo:hi + 1], x[lo:hi + 1]
    # The crossing nearest the steepest interface.
    s = np.sign(seg_h - level)
    k = np.flatnonzero(s[:-1] * s[1:] <= 0)
    if k.size == 0:
        return float(0.5 * (x[j] + x[j + 1]))
    k = k[np.argmin(np.abs(k + lo - j))]
    h0, h1 = seg_h[k], seg_h[k + 1]
    frac = 0.5 if h1 == h0 else (level - h0) / (h1 - h0)
    return float(seg_x[k] + frac * (seg_x[k + 1] - seg_x[k]))


def run_edges(ds):
    """The cell edges of a run's Dataset (from ``x_bounds``, else midway between the centres)."""
    if "x_bounds" in ds:
        b = ds["x_bounds"].values
        return np.concatenate([b[:, 0], b[-1:, 1]])
    x = ds["x"].values
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def extent(x, h, threshold):
    """Outermost positions where h exceeds threshold: (tail, front), NaN where it nowhere does.

    The same definition for every backend (a captured run, a tracked one, the
    Lagrangian one on its output grid): noc's `margins_by_threshold`, h linear
    between the centres x, at each time of a Dataset's h; an extent that reaches
    the outermost centre ends there.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Uniform, increasing cell centres.
    h : ndarray, shape (..., n)
        Thickness; leading axes (time) are kept.
    threshold : float
        Thickness that counts as material (a run-out's 1e-3 of the release height).

    Returns
    -------
    tail, front : ndarray, shape (...)
    """
    from .solvers.noc import margins_by_threshold

    x = np.asarray(x, dtype=float)
    h = np.asarray(h, dtype=float)
    pairs = [margins_by_threshold(x, row, threshold, x[0], x[-1]) for row in h.reshape(-1, h.shape[-1])]
    tail, front = (np.array(v, dtype=float).reshape(h.shape[:-1]) for v in zip(*pairs))
    return tail, front
