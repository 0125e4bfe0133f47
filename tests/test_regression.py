"""Regression snapshots: short runs of every backend and one sweep agree with tests/data/ to 1e-12.

The snapshots change only with a numerical change; `tests/snapshots.py` says how
to regenerate them.
"""

import pytest

from avaflow1d.solvers import solvers
from snapshots import NAMES, RUNS, computed, differences, stored


@pytest.mark.parametrize("name", NAMES)
def test_snapshot_is_reproduced(name):
    assert differences(computed(name), stored(name)) == []


def test_every_backend_has_a_snapshot():
    assert {stored(name).attrs["solver_name"] for name in RUNS} == set(solvers)


def test_a_change_is_seen():
    """The comparison is not blind: a change of 1e-10 in one value is reported."""
    ds = stored("noc")
    changed = ds.copy(deep=True)
    changed["h"][2, 30] = changed["h"][2, 30] * (1.0 + 1e-10)
    found = differences(changed, ds)
    assert found and found[0].startswith("h: differs")
    assert differences(ds.drop_vars("u_max"), ds)[0].startswith("data variables differ")
