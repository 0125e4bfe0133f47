"""The layout of the third-order kernels' arguments, and their set-up (plain Python, once per backend).

The integer and float option arrays of `avaflow1d.solvers.kernels` extended by
the entries below (`options`); the coefficients as one array ``coef[set, field,
cell]`` with the sets `C`, `L`, `R` (values at the centre and the left and right
faces of each padded cell) and `C_X`, `C_XX` (first and second x-derivatives at
the centre), and the fields `BETA_ACT`, `BETA_PASS`, `DRIVE`, `RESIST`,
`RESIST_U2` (`coefficients`).  Set 0 and fields 0, 1 are laid out as in
`kernels`, so `kernels.max_speed` reads this array too.
"""

from __future__ import annotations

import numpy as np

from .. import kernels as k

__all__ = ["options", "coefficients", "EPS_REL", "SWITCH"]

# Integer options beyond those of `kernels`.
IOPT_LINEAR = k.IOPT_SIZE          # 1: linear (optimal) weights (central3); 0: CWENO3 with the switch
IOPT_SIZE = k.IOPT_SIZE + 1
# Float options beyond those of `kernels`.
FOPT_EPS = k.FOPT_SIZE             # regularisation of the nonlinear weights, relative to sum(IS)
FOPT_SWITCH = k.FOPT_SIZE + 1      # sigma_0 of the smoothness switch
FOPT_SIZE = k.FOPT_SIZE + 2

#: Default relative regularisation of the nonlinear weights.
EPS_REL = 1e-6
#: Default threshold sigma_0 of the smoothness switch.
SWITCH = 0.5

# Coefficient sets: values at the centre and the left and right faces; first and
# second x-derivatives at the centre.
C, L, R, C_X, C_XX = range(5)
SETS = 5
# Fields.
BETA_ACT, BETA_PASS, DRIVE, RESIST, RESIST_U2 = range(5)
FIELDS = 5
assert C == k.CENTRE and BETA_ACT == k.BETA_ACT and BETA_PASS == k.BETA_PASS

_WALL = k.SIDE["wall"]


def options(iopt, fopt, linear, eps_rel=None, switch=None):
    """The option arrays of `kernels` extended by the entries of this module."""
    eps_rel = EPS_REL if eps_rel is None else eps_rel
    switch = SWITCH if switch is None else switch
    i3 = np.zeros(IOPT_SIZE, np.int64)
    i3[:len(iopt)] = iopt
    i3[IOPT_LINEAR] = bool(linear)
    f3 = np.zeros(FOPT_SIZE)
    f3[:len(fopt)] = fopt
    f3[FOPT_EPS], f3[FOPT_SWITCH] = eps_rel, switch
    return i3, f3


def coefficients(physics, centres, dx):
    """``coef[set, field, cell]`` at the padded `centres` (see the module docstring).

    The x-derivatives are central differences over dx/4, second-order accurate:
    they enter the predictor multiplied by dt, and their smooth O(dt dx^2) error in
    the fluxes adds O(dx^4) to the local error of a step.  On a plane they are 0
    exactly.
    """
    centres = np.asarray(centres, float)
    q = dx / 4.0
    values = {}
    for i in (-2, -1, 0, 1, 2):
        c = physics.coefficients(centres + i * q)
        fields = (c.beta_act, c.beta_pass, c.drive, c.resist, c.resist_u2)
        values[i] = np.array([np.zeros_like(centres) if f is None else np.asarray(f, float)
                              for f in fields])
    coef = np.zeros((SETS, FIELDS, len(centres)))
    coef[C], coef[L], coef[R] = values[0], values[-2], values[2]
    coef[C_X] = (values[1] - values[-1]) / (2.0 * q)
    coef[C_XX] = (values[1] - 2.0 * values[0] + values[-1]) / (q * q)
    return coef
