"""The contract every registered backend meets (one test, parametrised over the registry)."""

import json

import numpy as np
import pytest

import avaflow1d
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import solvers
from scenes import CAP, scene_doc

TIMES = [0.0, 0.5, 1.25, 3.0]
COMMON = ["h", "m", "u", "x_front", "x_tail", "mass", "mass_inflow_left", "mass_inflow_right",
          "zeta", "kappa", "z_b"]


@pytest.fixture(scope="module", params=sorted(solvers), ids=sorted(solvers))
def run(request):
    doc = scene_doc(CAP, output__times=TIMES, solver__name=request.param,
                    solver__reconstruction=None)
    scene = load_scene_dict(doc)
    return request.param, scene, avaflow1d.run(scene)


def test_mass_is_conserved(run):
    name, scene, ds = run
    budget = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
    assert np.all(np.abs(budget.values) <= 1e-12 * float(ds.mass[0])), budget.values
    assert float(ds.mass[0]) == pytest.approx(4.0 * 3.2 / 3.0, rel=1e-12)


def test_thickness_is_non_negative_and_finite(run):
    _, _, ds = run
    assert np.all(np.isfinite(ds.h.values)) and np.all(np.isfinite(ds.m.values))
    assert float(ds.h.min()) >= 0.0


def test_variables_and_cf_attributes(run):
    name, scene, ds = run
    for var in COMMON:
        assert var in ds, var
    assert ds.h.dims == ("time", "x") and ds.sizes["x"] == scene.domain.cells
    np.testing.assert_allclose(ds.x.values, scene.domain.centres)
    assert ds.attrs["Conventions"] == "CF-1.11"
    for var_name, var in ds.variables.items():
        if var_name != "x_bounds":
            assert var.attrs.get("long_name") and "units" in var.attrs, var_name


def test_output_times_are_hit_exactly(run):
    _, _, ds = run
    assert list(ds.time.values) == TIMES


def test_provenance(run):
    name, scene, ds = run
    assert ds.attrs["solver_name"] == name
    assert load_scene_dict(json.loads(ds.attrs["scene_json"])).sha256 == ds.attrs["scene_sha256"]
    assert ds.attrs["scene_sha256"] == scene.sha256
    json.loads(ds.attrs["solver_options"])
    assert ds.attrs["active_effects"] == "slope_driving basal_friction"


def test_margins_are_ordered_around_the_mass(run):
    """Margins enclose the exact centre; their accuracy is tested per backend."""
    _, scene, ds = run
    cap = avaflow1d.exact_solution(scene)
    assert np.all(np.isfinite(ds.x_tail.values)) and np.all(np.isfinite(ds.x_front.values))
    for t in TIMES:
        assert ds.x_tail.sel(time=t) < cap.centre(t) < ds.x_front.sel(time=t)
    assert abs(float(ds.x_front.sel(time=TIMES[-1])) - cap.front(TIMES[-1])) < 4 * scene.domain.dx


def test_registry_accepts_names_and_classes():
    from avaflow1d.errors import OptionError
    from avaflow1d.solvers import get_solver
    from avaflow1d.solvers.noc import Noc

    assert get_solver("noc") is Noc and get_solver(Noc) is Noc
    with pytest.raises(OptionError, match=r"'nope' is not a solver \(valid: "):
        get_solver("nope")
    scene = load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.2]))
    assert avaflow1d.run(scene, solver=Noc).attrs["solver_name"] == "noc"
    with pytest.raises(OptionError, match="solver.reconstrution is not an option of solver 'noc'"):
        avaflow1d.run(scene, reconstrution="mc")


def test_solver_argument_keeps_that_solvers_options(write_scene):
    """run(path, solver=...) validates the file's options for that solver."""
    path = write_scene(scene_doc(CAP, output__times=[0.0, 0.2], solver__viscosity=0.02,
                                 solver__reconstruction=None))
    ds = avaflow1d.run(path, solver="lagrangian")
    assert json.loads(ds.attrs["solver_options"])["viscosity"] == 0.02
