"""Pointwise pieces of the NT kernels: velocity, minmod, the friction threshold, the rest test."""

from __future__ import annotations

from numba import njit



@njit(cache=True, error_model="numpy", inline="always")
def _velocity(h, m, h_dry):
    return m / h if h > h_dry else 0.0

@njit(cache=True, error_model="numpy", inline="always")
def _minmod2(a, b):
    if a * b > 0.0:
        return a if abs(a) < abs(b) else b
    return 0.0

@njit(cache=True, error_model="numpy", inline="always")
def _friction(m, limit):
    """Coulomb friction as a threshold: never reverses m (docs/rest.md §1)."""
    r = abs(m) - limit
    if r > 0.0:
        return r if m > 0.0 else (-r if m < 0.0 else 0.0)
    return 0.0

@njit(cache=True, error_model="numpy", inline="always")
def _held(a, b, limit):
    """True if some trial between a and b lies within [-limit, limit]."""
    return min(a, b) <= limit and max(a, b) >= -limit
