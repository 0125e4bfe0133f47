"""Compiled kernels of the third-order staggered scheme (``solver.order = 3``).

The step is the staggered central scheme of `avaflow1d.solvers.kernels` with every
second-order ingredient replaced by a third-order one (docs/third_order.md):

- `reconstruct`: central WENO quadratics R_j(y) = c0 + c1 y + c2 y^2
  (y = (x - x_j)/dx) with the smoothness switch on the weights, the positivity
  scaling of h and the resting split;
- `predict`: point values at the cell centres at t, t + dt/2 and t + dt, by a
  Cauchy-Kovalevskaya expansion to second order in time, with Coulomb friction as
  a threshold;
- `new_contents`: the exact averages of the quadratics over the staggered cells;
- `correct`: the staggered update with Simpson's rule in time for the fluxes
  and in time and space for the sources, the draining limiter, the friction
  threshold on the whole momentum update, the velocity bound, the resting split,
  the boundary budget and the cut-off.

`advance` chains them over one or two substeps; `substep` and `step` (the pair of
one `Noc` step) are its Python calls.  Ghost
cells, the choice of K per cell, the cut-off and the largest wave speed are the
functions of `kernels` (`pad`, `cutoff_new_cells`, `max_speed`), called, not copied.

One module per piece: `setup` (the option and coefficient arrays, plain Python),
`reconstruction`, `predictor`, `corrector` and `stepping`.
"""

from .corrector import correct, new_contents
from .predictor import predict
from .reconstruction import cweno3, half_contents, point_value, quadratic_minimum, reconstruct
from .setup import (
    BETA_ACT, BETA_PASS, C, C_X, C_XX, DRIVE, EPS_REL, FIELDS, FOPT_EPS, FOPT_SIZE, FOPT_SWITCH,
    IOPT_LINEAR, IOPT_SIZE, L, R, RESIST, RESIST_U2, SETS, SWITCH, coefficients, options,
)
from .stepping import advance, step, substep

__all__ = ["options", "coefficients", "reconstruct", "cweno3", "predict", "new_contents",
           "correct", "substep", "step", "advance", "half_contents", "point_value", "quadratic_minimum"]
