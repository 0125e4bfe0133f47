"""Smoke version of the benchmarks: the work-precision table and the C reference step."""

import csv
import os
import shutil
import sys

import numpy as np
import pytest

from avaflow1d.bench import work_precision, write_table

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "benchmarks"))


def test_work_precision_table(tmp_path):
    table = work_precision(("cap",), ["noc"], quick=True)
    assert table.sizes["run"] == 2 * len(set(table.reconstruction.values))
    for recon in set(table.reconstruction.values):
        rows = table.where(table.reconstruction == recon, drop=True)
        assert rows.error.values[1] < rows.error.values[0]  # refinement helps
        assert np.all(rows.wall_time.values > 0) and np.all(rows.steps.values > 0)
    nc, path = write_table(table, tmp_path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["problem", "solver", "reconstruction", "cells"]
    assert len(rows) == table.sizes["run"] + 1


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_c_reference_is_the_same_step(tmp_path):
    """The C reference computes what Noc computes in interior cells (minmod, Jacobian predictor)."""
    import speed

    reference = speed.build_reference(str(tmp_path))
    backend, state = speed._cap_backend(200, extra=["solver.reconstruction=minmod"])
    for _ in range(10):
        state = backend.step(state, backend.max_step(state))
    dt = 0.5 * backend.max_step(state)
    n = len(state.h)
    h = np.concatenate([[0.0], state.h, [0.0]])
    m = np.concatenate([[0.0], state.m, [0.0]])
    out_h, out_m = np.empty(n + 1), np.empty(n + 1)
    work = [np.empty(n + 2) for _ in range(4)]
    c = backend._coef[0]["centre"]
    reference(n, h, m, out_h, out_m, *work, dt, backend.dx, float(c.beta_act[2]), float(c.drive[2]),
              float(c.resist[2]))
    new = backend._substep(state, dt)
    # C new cell i-1 lies between cells i and i+1 of the domain: Noc's new cell i.
    inner = slice(5, n - 6)
    np.testing.assert_allclose(out_h[:n - 1][inner], new.h[1:n][inner], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out_m[:n - 1][inner], new.m[1:n][inner], rtol=1e-12, atol=1e-15)


def test_work_precision_compares_at_equal_degrees_of_freedom():
    """The Lagrangian backend runs with N material cells at resolution N (before:
    the cells the release covers on the N-cell grid, 18 at N = 100), and each row says
    what N counts."""
    import avaflow1d
    from avaflow1d.bench import PROBLEMS, _configs_dir, resolution
    from avaflow1d.scene import load_scene

    assert resolution("lagrangian") == "material cells"
    assert resolution("noc") == resolution("noc-ft") == "grid cells"
    table = work_precision(("cap",), ["noc", "lagrangian"], quick=True)
    rows = table.where(table.solver == "lagrangian", drop=True)
    assert set(rows.resolution.values) == {"material cells"}
    assert set(table.where(table.solver == "noc", drop=True).resolution.values) == {"grid cells"}
    assert "resolution" in table.cells.attrs["long_name"] and table.resolution.attrs["long_name"]
    # The row is the run with cells = N material cells on the N-cell grid.
    n = int(rows.cells.values[0])
    path = os.path.join(_configs_dir(), PROBLEMS["cap"]["config"])
    scene = load_scene(path, list(PROBLEMS["cap"]["overrides"])
                       + [f"domain.cells={n}", "solver.name=lagrangian", f"solver.cells={n}"])
    ds = avaflow1d.run(scene)
    assert ds.sizes["cell"] == n
    hbar, _ = avaflow1d.exact_solution(scene).cell_averages(scene.domain.edges, 8.0)
    err = float(np.abs(ds.h.values[-1] - hbar).sum() / hbar.sum())
    assert float(rows.error.values[0]) == pytest.approx(err, rel=1e-12)
    assert rows.error.values[1] < rows.error.values[0]
