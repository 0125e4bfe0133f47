"""The Lagrangian chain on the fixed grid: exact remaps of its cells onto the grid cells,
the conservative reconstruction of h on the material cells, and the chain cut at an
open end (docs/lagrangian.md, "Output").  Pure functions of numpy arrays.
"""

from __future__ import annotations

import math

import numpy as np

from .chain import ZERO_GRADIENT, Ends, node_thickness

__all__ = ["remap", "reconstruct", "remap_hermite", "profile", "momentum_on_grid", "cut_at_open_ends"]


def remap(b, density, edges):
    """Exact integrals over the grid cells of a piecewise-constant density on the material cells.

    Parameters
    ----------
    b : ndarray, shape (N + 1,)
        Increasing material cell boundaries.
    density : ndarray, shape (N,)
        Value in each material cell (h_j, or h_j times a velocity).
    edges : ndarray, shape (K + 1,)
        Grid cell edges.

    Returns
    -------
    inside : ndarray, shape (K,)
        Integral of the density over each grid cell.
    below, above : float
        Integral left of edges[0] and right of edges[-1].

    Notes
    -----
    The running integral F(x) is piecewise linear with the values cumsum(density w)
    at the b_j, so the overlap integrals are differences of np.interp.
    """
    cum = np.concatenate([[0.0], np.cumsum(density * np.diff(b))])
    total = cum[-1]
    F = np.interp(edges, b, cum, left=0.0, right=total)
    return np.diff(F), float(F[0]), float(total - F[-1])


def reconstruct(b, h, ends):
    """Node values of the conservative reconstruction of h on the material cells.

    The reconstruction is the derivative of the cubic Hermite interpolant of the
    cumulative volume F (exact at the nodes) with slopes F'(b_n) = h_n from
    `node_thickness`, limited to h_n <= 3 min(h_{n-1}, h_n) (the cells on both sides)
    so that F is monotone on every cell (Fritsch-Carlson): h >= 0 everywhere, every
    cell keeps its volume, and quadratic h is reproduced exactly.

    Returns
    -------
    ndarray, shape (N + 1,)
    """
    hn = node_thickness(b, h, ends)
    cap = np.full(len(b), np.inf)
    cap[:-1] = 3.0 * h
    cap[1:] = np.minimum(cap[1:], 3.0 * h)
    return np.minimum(hn, cap)


def remap_hermite(b, cell_integral, slopes, edges):
    """Integrals over the grid cells of the density whose primitive is a cubic Hermite on b.

    Parameters
    ----------
    b : ndarray, shape (N + 1,)
    cell_integral : ndarray, shape (N,)
        Integral of the density over each material cell.
    slopes : ndarray, shape (N + 1,)
        The density at the nodes (the primitive's slopes).
    edges : ndarray, shape (K + 1,)

    Returns
    -------
    inside : ndarray, shape (K,)
    below, above : float
        Integral left of edges[0] and right of edges[-1].
    """
    cum = np.concatenate([[0.0], np.cumsum(cell_integral)])
    total = cum[-1]
    x = np.asarray(edges, dtype=float)
    j = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 2)
    w = b[j + 1] - b[j]
    t = np.clip((x - b[j]) / w, 0.0, 1.0)
    t2, t3 = t * t, t * t * t
    F = ((2 * t3 - 3 * t2 + 1) * cum[j] + (t3 - 2 * t2 + t) * w * slopes[j]
         + (-2 * t3 + 3 * t2) * cum[j + 1] + (t3 - t2) * w * slopes[j + 1])
    F = np.where(x <= b[0], 0.0, np.where(x >= b[-1], total, F))
    return np.diff(F), float(F[0]), float(total - F[-1])


def profile(b, volume, slopes, x):
    """The reconstructed density at points x (the derivative of the Hermite primitive).

    On material cell j, with t = (x - b_j)/w_j and s the node values,
    h = 6 t (1 - t) V_j/w_j + (3t^2 - 4t + 1) s_j + (3t^2 - 2t) s_{j+1}; 0 outside.
    """
    x = np.asarray(x, dtype=float)
    j = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 2)
    w = b[j + 1] - b[j]
    t = (x - b[j]) / w
    h = 6.0 * t * (1.0 - t) * volume[j] / w + (3 * t * t - 4 * t + 1) * slopes[j] + (3 * t * t - 2 * t) * slopes[j + 1]
    return np.where((x < b[0]) | (x > b[-1]), 0.0, h)


def momentum_on_grid(b, volume, slopes, u, edges):
    """Integrals over the grid cells of h u: the reconstructed h times u linear between nodes.

    Exact (two-point Gauss rule on every piece between consecutive nodes and edges:
    the product is a cubic).
    """
    edges = np.asarray(edges, dtype=float)
    inner = edges[(edges > b[0]) & (edges < b[-1])]
    knots = np.union1d(b, inner)
    a, c = knots[:-1], knots[1:]
    mid, half = 0.5 * (a + c), 0.5 * (c - a)
    total = np.zeros(len(a))
    for g in (-1.0 / math.sqrt(3.0), 1.0 / math.sqrt(3.0)):
        x = mid + g * half
        j = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 2)
        t = (x - b[j]) / (b[j + 1] - b[j])
        total += half * profile(b, volume, slopes, x) * ((1.0 - t) * u[j] + t * u[j + 1])
    owner = np.searchsorted(edges, mid, side="right") - 1
    keep = (owner >= 0) & (owner < len(edges) - 1)
    return np.bincount(owner[keep], total[keep], minlength=len(edges) - 1)


def cut_at_open_ends(b, u, volume, ends, x_min, x_max, open_left, open_right):
    """The chain as the grid sees it at an open end: material that has left is gone.

    A cell beyond an open end has left the domain; of the cell across it, the part
    beyond the boundary has (its material spread evenly, as the nodes carry it:
    the velocity is linear between them).  `_kick` keeps the velocity at the
    boundary pointing out, so what has left only grows.  Inflow ends keep the whole
    chain (the inflow material is outside until it crosses).

    Parameters
    ----------
    b, u : ndarray, shape (N + 1,)
        Nodes and their velocities.
    volume : ndarray, shape (N,)
    ends : Ends
    x_min, x_max : float
        The domain.
    open_left, open_right : bool
        Whether each end is open (material may leave, nothing enters).

    Returns
    -------
    b, u, volume, ends, gone
        The chain for the output (cut at the open boundaries) and the volume gone
        through each end.
    """
    gone = {"left": 0.0, "right": 0.0}
    n = len(volume)
    lo, hi = 0, n
    cut_left = open_left and b[0] < x_min
    cut_right = open_right and b[-1] > x_max
    if not (cut_left or cut_right):
        return b, u, volume, ends, gone
    vol = volume.copy()
    bb, uu = b.copy(), u.copy()
    left, right = ends.left, ends.right
    if cut_left:
        j = int(np.searchsorted(b, x_min, side="right")) - 1      # the cell across x_min
        if j >= n:
            gone["left"] = float(volume.sum())
            return b[:1], u[:1], volume[:0], ends, gone
        t = (x_min - b[j]) / (b[j + 1] - b[j])
        gone["left"] = float(volume[:j].sum() + t * volume[j])
        vol[j] = (1.0 - t) * volume[j]
        uu[j] = (1.0 - t) * u[j] + t * u[j + 1]
        bb[j] = x_min
        lo, left = j, ZERO_GRADIENT
    if cut_right:
        j = int(np.searchsorted(b, x_max, side="left")) - 1       # the cell across x_max
        if j < 0:
            gone["right"] = float(volume.sum())
            return b[:1], u[:1], volume[:0], ends, gone
        t = (x_max - b[j]) / (b[j + 1] - b[j])
        gone["right"] = float(volume[j + 1:].sum() + (1.0 - t) * volume[j])
        vol[j] -= (1.0 - t) * volume[j]
        uu[j + 1] = (1.0 - t) * u[j] + t * u[j + 1]
        bb[j + 1] = x_max
        hi, right = j + 1, ZERO_GRADIENT
    return bb[lo:hi + 1], uu[lo:hi + 1], vol[lo:hi], Ends(left, right), gone

