"""The Lagrangian backend at the end of a flow (issue 24, item 6; docs/lagrangian.md):
bodies that leave through an open end, separate bodies."""

import pathlib

import numpy as np
import pytest

import avaflow1d
from avaflow1d.errors import SceneError
from avaflow1d.scene import load_scene, load_scene_dict
from scenes import scene_doc

SCENES = pathlib.Path(__file__).parent / "data" / "lagrangian_end"

@pytest.mark.parametrize("name", ["cap_out_outflow", "cap_out_free"])
def test_a_cap_leaving_through_an_open_end_runs_to_its_end(name):
    """Before: IndexError in chain._extended once one material cell was left inside."""
    ds = avaflow1d.run(load_scene(SCENES / f"{name}.toml"))
    assert ds.attrs["run_status"] == "success", ds.attrs["run_message"]
    assert float(ds.time[-1]) == 30.0
    released = float(ds.mass[0])
    assert released == pytest.approx(4.0, rel=1e-12)
    # All of it left by t = 30, and the budget books it to rounding.
    assert float(ds.mass[-1]) == 0.0
    assert float(ds.mass_inflow_right[-1]) == pytest.approx(-released, rel=1e-12)
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * released)
    # No margin reported where no material is.
    assert np.isnan(ds.x_front.values[-1]) and np.isnan(ds.x_tail.values[-1])
    inside = ~np.isnan(ds.x_front.values)
    assert np.all(ds.x_front.values[inside] <= 30.0)


def test_separate_bodies_are_refused_up_front():
    """Before: 'the time step collapsed' at t = 0.53 (the empty cells between them closed)."""
    with pytest.raises(SceneError, match=r"^release: holds separate bodies .*use noc or noc-ft$"):
        avaflow1d.run(load_scene(SCENES / "two_blocks.toml"))


def test_empty_cells_at_the_ends_of_a_table_are_not_material_cells():
    doc = scene_doc(tomllib_load(SCENES / "cap_out_outflow.toml"), release__kind="table",
                    release__centre=None, release__half_length=None, release__height=None,
                    release__velocity=None)
    doc["release"] = {"kind": "table", "points": {"x": [2.0, 6.0, 8.0, 10.0, 14.0], "h": [0.0, 0.0, 1.0, 1.0, 0.0]}}
    doc["output"] = {"times": [0.0, 1.0]}
    ds = avaflow1d.run(load_scene_dict(doc))
    assert ds.attrs["run_status"] == "success"
    assert float(ds.node_x.isel(time=0)[0]) == pytest.approx(6.0)
    assert np.all(ds.cell_h.isel(time=0).values > 0.0)


def tomllib_load(path):
    import tomllib

    return tomllib.loads(path.read_text(encoding="utf-8"))
