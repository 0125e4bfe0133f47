"""Keeping material at rest exactly under the staggered scheme (SPEC section 6.4).

With m = 0 everywhere the NT step still re-averages h onto the staggered grid; with
limited slopes (and at any kink or margin with any slope) two such steps do not give
back the same h, so a deposit held by friction creeps.  The remedy: when a new cell
forms without any flux (both parents' predicted momentum and its own new momentum
are exactly 0) its two halves came from two known parents; store the slope that splits
it back into exactly those halves, and use that slope instead of the limiter in the
next step.  A resting region then repeats itself every two steps (to rounding),
keeps its mass, and its half contents stay >= 0.
"""

from __future__ import annotations

import numpy as np

__all__ = ["resting_slopes", "apply_rest_slopes"]


def resting_slopes(h, dh, ms, m_new, a, b):
    """Slopes that split resting new cells back into the halves they were made of.

    Parameters
    ----------
    h, dh : ndarray
        Old cell averages and their (undivided) slopes.
    ms : ndarray
        Predicted momenta of the old cells.
    m_new : ndarray
        Momenta of the new cells (between old cells a and b = a + 1).
    a, b : ndarray of int
        Old-cell indices of each new cell's parents.

    Returns
    -------
    ndarray
        The undivided slope for each new cell, NaN where the cell is not at rest.
        With p_L the content of a's right half and p_R that of b's left half (as
        fractions of a cell average), the new average is p_L + p_R and the slope
        4 (p_R - p_L) splits it back into p_L and p_R.
    """
    at_rest = (ms[a] == 0.0) & (ms[b] == 0.0) & (m_new == 0.0)
    p_left = 0.5 * h[a] + 0.125 * dh[a]
    p_right = 0.5 * h[b] - 0.125 * dh[b]
    return np.where(at_rest, 4.0 * (p_right - p_left), np.nan)


def apply_rest_slopes(dh, stored):
    """Use the stored resting slope where there is one (not NaN)."""
    if stored is None:
        return dh
    return np.where(np.isnan(stored), dh, stored)
