"""The compiled noc-ft step: NT interior plus the tracking update of every margin.

One elementary staggered step of `noc-ft` (docs/front_tracking.md) is one pass of
`ft_advance`'s loop: the interior pieces of `avaflow1d.solvers.kernels` (ghosts,
reconstruction, predictor, NT contents, corrector) with the margin cells put in
place between them, then the tracking update (72)-(74) of the two new cells
around each margin, the vacuum beyond, the exact dry-bed Riemann solution near a
finite-depth margin while its rarefaction is narrow, and the reset of the margin
cells' momentum.  `ft_step` takes the pair of substeps of one driver step and
`ft_substep` one substep, both through `ft_advance`.

The margins travel as a table ``marg[k, field]`` (`MF_*` fields), sorted by
position, with ``nm`` rows in use; the tracking options as small integer and float
arrays (`FTI_*`, `FTF_*`), so every call has one type signature and compiles once.
Status codes: `OK`, `REJECT` (a margin or the second half step would break the
Courant limit; the returned speed gives the stable step), `SHORT` (a body spans
fewer than three cells: the caller advances it as a similarity cap) and `ESCAPE`
(a margin would leave the grid within the step).

The modules: `table` (the records and codes), `fits` (layout and fitted margins),
`slopes` (the reconstruction near margins), `update` (the update of one margin),
`finish` (every margin after the corrector), `step` (the substeps), `order3` (the
same around the third-order interior, ``solver.order = 3``).
"""

from __future__ import annotations

from .fits import margin_fits
from .step import ft_advance, ft_step, ft_substep
from .table import *  # noqa: F401,F403  (the table's fields and codes are part of the interface)
from .table import __all__ as _table

__all__ = [*_table, "ft_substep", "ft_step", "ft_advance", "margin_fits"]
