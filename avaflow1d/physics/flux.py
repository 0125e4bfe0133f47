"""Flux, Jacobian and wave speeds of w = (h, m), f = (m, m^2/h + beta h^2/2)."""

from __future__ import annotations

import numpy as np

__all__ = ["velocity", "flux", "wave_speed", "jacobian_times"]


def velocity(h, m, h_dry):
    """u = m/h where h > h_dry, else 0."""
    wet = h > h_dry
    return np.where(wet, m / np.where(wet, h, 1.0), 0.0)


def flux(h, m, u, beta):
    """The physical flux (m, m u + beta h^2/2) given u = m/h."""
    return m, m * u + 0.5 * beta * h * h


def wave_speed(h, u, beta):
    """Largest characteristic speed |u| + sqrt(beta h) (paper (7), (8))."""
    return np.abs(u) + np.sqrt(beta * np.maximum(h, 0.0))


def jacobian_times(h, u, beta, dh, dm):
    """A(w) (dh, dm) with A = [[0, 1], [beta h - u^2, 2u]] (paper (47))."""
    return dm, (beta * h - u * u) * dh + 2.0 * u * dm
