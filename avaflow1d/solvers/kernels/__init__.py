"""Compiled kernels of the staggered NT scheme (paper (42)-(48); docs/numerics.md): the one source.

Every piece of an elementary NT step is one numba function on numpy arrays, in
one module per concern:

- `layout`: how options and coefficients are laid out (`IOPT_*`, `FOPT_*`,
  coefficient sets and fields, reconstruction and boundary codes);
- `pointwise`: velocity, minmod, the friction threshold, the rest test;
- `reconstruction`: limited, central and central-WENO slopes and curvatures
  (`reconstruct`, `reconstruct_pair`, `slopes`) and the wet/dry reconstruction;
- `boundaries`: ghost cells (`pad`), wall slopes and thickness, and the open end
  that lets nothing in (`no_entry`);
- `predictor`: the half-step predictor with the choice of K (`predict`);
- `corrector`: the NT averages of the new cells (`new_contents`) and the corrector
  with the draining limiter, the velocity bound, the resting split, the boundary
  budget and the cut-off (`correct`, `cutoff`);
- `stepping`: `advance` chains them over one or two substeps and closes the open
  ends after a pair; `step` (the pair of one `Noc` step) and `substep` are its
  Python-level calls; `max_speed`.

`Noc` calls `step` (one compiled call per step); `avaflow1d.solvers.ft_kernels` (noc-ft)
and `avaflow1d.solvers.kernels3` (order 3) call the pieces, and the numpy-level
functions of `avaflow1d.solvers.reconstruct` call `reconstruct`.  There is no second
copy.  `IOPT_WET_DRY` switches on the wet/dry treatment of a captured front
(docs/numerics.md, "Vacuum, positivity and the wet/dry front"): `noc` sets it,
tracked `noc-ft` runs do not.

This package imports numba, so it is imported only when a backend is built.
Compiled code is cached on disk (``cache=True``) next to these files.  Compiled
functions pass no literal constants to each other (a literal argument compiles a
specialisation of its own).
"""

from .boundaries import _ghosts, _mirror_slopes, _open_ghosts, _wall_value, no_entry, pad
from .corrector import correct, cutoff, cutoff_new_cells, new_contents
from .layout import (
    BETA_ACT, BETA_PASS, CENTRE, DBETA_ACT, DBETA_PASS, DRIVE, FIELDS, FOPT_CFL_LIMIT, FOPT_DX,
    FOPT_H_DRY, FOPT_H_MIN, FOPT_IN_LH, FOPT_IN_LM, FOPT_IN_RH, FOPT_IN_RM, FOPT_ROUNDING,
    FOPT_SIZE, FOPT_WENO_EPS, IOPT_CUTOFF, IOPT_JACOBIAN_FREE, IOPT_LEFT, IOPT_RECON, IOPT_RESIST,
    IOPT_REST_ACTIVE, IOPT_RIGHT, IOPT_SIZE, IOPT_SWITCHING, IOPT_U2, IOPT_WET_DRY, LEFT, RECON,
    RESIST, RESIST_U2, RIGHT, SIDE,
)
from .layout import _FREE, _INFLOW, _OUTFLOW, _WALL
from .pointwise import _friction, _held, _minmod2, _velocity
from .predictor import _choose_beta, predict
from .reconstruction import _positive, _weno3_weights, _wet_dry, reconstruct, reconstruct_pair, slopes
from .stepping import advance, max_speed, step, substep

__all__ = ["RECON", "SIDE", "pad", "reconstruct", "reconstruct_pair", "slopes", "predict",
           "new_contents", "correct", "substep", "advance", "no_entry", "step", "max_speed", "cutoff",
           "cutoff_new_cells"]
