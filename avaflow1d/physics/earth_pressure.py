"""Earth pressure coefficients of Savage-Hutter theory (paper (5), (6))."""

from __future__ import annotations

import math

__all__ = ["earth_pressure_coefficients"]


def earth_pressure_coefficients(phi, delta, model="savage-hutter"):
    """Active and passive earth pressure coefficients.

    Parameters
    ----------
    phi, delta : float
        Internal and basal friction angles in radians, ``delta <= phi``.
    model : {"savage-hutter", "isotropic"}
        ``"isotropic"`` gives K = 1 for both.

    Returns
    -------
    k_act, k_pass : float
        ``2 sec^2(phi) (1 -/+ sqrt(1 - cos^2(phi)/cos^2(delta))) - 1``.

    Examples
    --------
    >>> import math
    >>> [round(k, 5) for k in earth_pressure_coefficients(math.radians(35), math.radians(30))]
    [1.01329, 2.94787]
    """
    if model == "isotropic":
        return 1.0, 1.0
    if model != "savage-hutter":
        raise ValueError(f"unknown earth pressure model {model!r}")
    if delta > phi:
        raise ValueError("Savage-Hutter earth pressure needs delta <= phi")
    sec2 = 1.0 / math.cos(phi) ** 2
    root = math.sqrt(max(0.0, 1.0 - math.cos(phi) ** 2 / math.cos(delta) ** 2))
    return 2.0 * sec2 * (1.0 - root) - 1.0, 2.0 * sec2 * (1.0 + root) - 1.0
