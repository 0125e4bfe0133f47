"""Parameter sweeps and ensembles: many members of one scene, gathered in one Dataset.

A sweep varies scene keys over a Cartesian product (or a zip) of values, runs
every member on dask.distributed (serially when dask is not installed) and
gathers the members on a ``member`` dimension with the varied keys as
coordinates.  Members share the scene's grid and output times, so they align.
With an output file, members are stored as they finish and a rerun resumes
(`avaflow1d.sweeps.store`).

One concern per module: `plan` (the definition and every member's overrides),
`member` (one member's run and its part), `store` (the resume store), `assemble`
(the parts on a member dimension) and `runners` (serial and dask.distributed
runners, and `sweep`, which drives them).

Member status
-------------
``success``; ``failed`` (the run blew up: the outputs reached before the failure
are kept, later times are NaN); ``invalid`` (the member's scene is rejected, e.g.
basal_friction > internal_friction: all NaN); ``error`` (an unexpected exception
or a lost worker).  ``error`` members are not stored, so a rerun retries them.
"""

from .assemble import coordinate_name
from .member import run_member
from .plan import SweepPlan, expand_values, parse_vary, plan_sweep
from .runners import STORED_STATUSES, sweep

__all__ = ["sweep", "plan_sweep", "SweepPlan", "run_member", "parse_vary", "expand_values",
           "coordinate_name", "STORED_STATUSES"]
