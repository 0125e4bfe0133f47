"""The boundary rule and the mass budget: the same for every backend, held by the driver."""

import numpy as np
import pytest
import xarray as xr

import avaflow1d
from avaflow1d.budget import STEP_TOLERANCE, Budget, boundary_summary
from avaflow1d.cli import main
from avaflow1d.errors import SceneError, SimulationFailed
from avaflow1d.scene import load_scene_dict
from avaflow1d.solvers import solvers
from scenes import CAP, PHYSICAL, SHOCK, scene_doc

#: A cap sliding down 35 degrees into a downslope wall 100 m beyond it.
INTO_A_WALL = scene_doc(PHYSICAL, domain__x_max="300 m", domain__cells=60, release__centre="200 m",
                        boundaries__right="wall", output__times=["0 s", "20 s", "60 s"])


def _leaky(backend, side, amount, after=3):
    """`backend` reporting `amount` more through `side` from its `after`-th step on."""

    class Leaky(backend):
        calls = 0

        def boundary_volumes(self, state):
            left, right = super().boundary_volumes(state)
            type(self).calls += 1
            if type(self).calls > after:
                if side == "left":
                    left += amount
                else:
                    right += amount
            return left, right

    Leaky.name = backend.name
    return Leaky


# -- the rule, in the driver, for every backend ------------------------------------

@pytest.mark.parametrize("solver", list(solvers), ids=str)
@pytest.mark.parametrize("kind, side, sign, word", [
    ("wall", "right", -1.0, "left through the downslope wall boundary"),
    ("wall", "left", +1.0, "entered through the upslope wall boundary"),
    ("free", "left", +1.0, "entered through the upslope free boundary"),
    ("outflow", "right", +1.0, "entered through the downslope outflow boundary"),
])
def test_a_forbidden_crossing_stops_every_backend(solver, kind, side, sign, word):
    # The cap far from both ends: the only crossing is the one the wrapper reports.
    doc = scene_doc(CAP, output__times=[0.0, 0.5, 1.0], domain__x_min=-8.0, boundaries__left="wall",
                    boundaries__right="wall")
    doc["boundaries"][side] = kind
    scene = load_scene_dict(doc)
    leak = 1e-9 * 4.0 * 3.2 / 3.0
    with pytest.raises(SimulationFailed, match=word) as err:
        avaflow1d.run(scene, solver=_leaky(solvers[solver], side, sign * leak))
    assert f"{leak:.3g} in the last step" in str(err.value)
    ds = err.value.dataset
    assert ds.attrs["run_status"] == "failed" and ds.attrs["run_stop_reason"] == "failed"
    # The budget is that of the last good state: the leak is not booked.
    assert ds.attrs[f"mass_entered_{side}"] + ds.attrs[f"mass_exited_{side}"] <= ds.attrs["mass_crossing_tolerance"]


@pytest.mark.parametrize("solver", list(solvers), ids=str)
def test_round_off_through_a_wall_is_no_crossing(solver):
    scene = load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.5], domain__x_min=-8.0,
                                      boundaries__left="wall", boundaries__right="wall"))
    mass = 4.0 * 3.2 / 3.0
    ds = avaflow1d.run(scene, solver=_leaky(solvers[solver], "right", 2 * np.finfo(float).eps * mass, after=0),
                       raise_on_failure=False)
    assert "wall boundary" not in ds.attrs["run_message"]


@pytest.mark.parametrize("solver", list(solvers), ids=str)
def test_leaving_through_outflow_and_free_ends_is_allowed(solver):
    doc = scene_doc(CAP, output__times=[0.0, 0.5, 1.0], domain__x_min=-8.0, boundaries__left="outflow",
                    boundaries__right="free")
    ds = avaflow1d.run(load_scene_dict(doc), solver=_leaky(solvers[solver], "right", -0.01),
                       raise_on_failure=False)
    assert "right" not in ds.attrs["run_message"] and "downslope" not in ds.attrs["run_message"]
    assert ds.attrs["mass_exited_right"] >= 0.01 - 1e-15


def test_inflow_rules():
    """A dry inflow prescribes nothing; a supercritical inflow lets nothing out; subcritical: either way."""
    kinds = {"left": "inflow", "right": "inflow"}
    dry = Budget(kinds, 1.0, inflow_state={"left": (0.0, 0.0, 0.0), "right": (0.0, 0.0, 0.0)})
    dry.update(0.0, -0.1, 1.0)                        # leaving: fine
    with pytest.raises(SimulationFailed, match="prescribes no material"):
        dry.update(0.1, -0.1, 2.0)
    fast = Budget(kinds, 1.0, inflow_state={"left": (0.3, 2.0, 0.5), "right": (0.3, -2.0, 0.5)})
    fast.update(0.2, 0.3, 1.0)                        # entering at both ends
    with pytest.raises(SimulationFailed, match="downslope inflow .* supercritical inflow, so nothing leaves"):
        fast.update(0.4, 0.2, 2.0)
    slow = Budget(kinds, 1.0, inflow_state={"left": (0.3, 0.1, 0.5), "right": (0.3, 0.1, 0.5)})
    slow.update(0.2, -0.3, 1.0)
    slow.update(0.1, -0.2, 2.0)
    assert slow.entered == pytest.approx({"left": 0.2, "right": 0.1})
    assert slow.exited == pytest.approx({"left": 0.1, "right": 0.3})


def test_the_tolerance_is_round_off_of_the_mass_scale():
    budget = Budget({"left": "wall", "right": "wall"}, 2.0)
    assert budget.tolerance == pytest.approx(STEP_TOLERANCE * 2.0)
    budget.update(0.9 * budget.tolerance, 0.0, 1.0)
    budget.update(0.0, 0.0, 2.0)
    with pytest.raises(SimulationFailed, match="upslope wall"):
        budget.update(1.1 * budget.tolerance, 0.0, 3.0)
    # A slow leak, under the per-step allowance, shows in the running total.
    budget = Budget({"left": "wall", "right": "wall"}, 2.0)
    with pytest.raises(SimulationFailed, match="downslope wall"):
        for i in range(10000):
            budget.update(0.0, -0.5 * budget.tolerance * (i + 1), float(i))


# -- the boundary rule in every backend ------------------------------------------------

@pytest.mark.parametrize("solver", list(solvers), ids=str)
def test_a_cap_sliding_into_a_wall_never_passes_through_it(solver):
    """Before: lagrangian let all 120 m2 through the wall and called the budget closed."""
    doc = scene_doc(INTO_A_WALL, solver__name=solver)
    try:
        ds = avaflow1d.run(load_scene_dict(doc), raise_on_failure=False)
    except SceneError:  # refused up front
        return
    message = ds.attrs["run_message"]
    if ds.attrs["run_status"] == "failed" and "wall boundary" in message:
        assert message.startswith("material left through the downslope wall boundary (x = 300)")
    else:
        assert ds.attrs["mass_exited_right"] + ds.attrs["mass_entered_right"] <= ds.attrs["mass_crossing_tolerance"]
        assert float(ds.x_front.max()) <= 300.0


@pytest.mark.parametrize("solver", list(solvers), ids=str)
def test_a_free_end_creates_no_mass(solver):
    """Before: noc's free upslope end fed a thin film into the domain (+1.9 % in 20 s)."""
    doc = scene_doc(PHYSICAL, solver__name=solver, output__times=["0 s", "10 s"])
    if solver == "noc":
        doc["solver"]["vacuum"] = "thin-layer"
    ds = avaflow1d.run(load_scene_dict(doc), raise_on_failure=False)
    message = ds.attrs["run_message"]
    if "through the upslope free boundary" in message:
        assert message.startswith("material entered through the upslope free boundary (x = 0)")
        assert ds.attrs["run_status"] == "failed"
    else:
        assert ds.attrs["mass_entered_left"] <= ds.attrs["mass_crossing_tolerance"]


# -- what the run reports ------------------------------------------------------------

def test_summary_and_attributes_say_what_crossed_each_end(tmp_path, capsys, write_scene):
    out = tmp_path / "shock.nc"
    assert main(["run", str(write_scene(SHOCK)), "-o", str(out)]) == 0
    line = capsys.readouterr().out
    with xr.open_dataset(out) as ds:
        a = ds.attrs
        assert (a["boundary_left"], a["boundary_right"]) == ("inflow", "outflow")
        # Gross crossings, consistent with the net running totals of the variables.
        assert a["mass_entered_left"] - a["mass_exited_left"] == pytest.approx(
            float(ds.mass_inflow_left[-1]), rel=1e-12)
        assert a["mass_entered_right"] - a["mass_exited_right"] == pytest.approx(
            float(ds.mass_inflow_right[-1]), rel=1e-12)
        assert a["mass_entered_left"] > 1.0 and a["mass_exited_right"] > 0.1
        assert a["mass_initial"] == pytest.approx(float(ds.mass[0]), rel=1e-15)
        assert a["mass_final"] == pytest.approx(float(ds.mass[-1]), rel=1e-15)
        assert abs(a["mass_balance_residual"]) < 1e-14
    assert (f"mass {a['mass_initial']:.4g} -> {a['mass_final']:.4g}; "
            f"upslope (inflow): {a['mass_entered_left']:.4g} in; "
            f"downslope (outflow): {a['mass_exited_right']:.4g} out; balance") in line


def test_summary_of_a_physical_run_names_the_unit():
    ds = avaflow1d.run(load_scene_dict(scene_doc(INTO_A_WALL, solver__name="noc",
                                                 output__times=["0 s", "5 s"])))
    text = boundary_summary(ds.attrs, ds["mass"].attrs["units"])
    assert text.startswith("mass 53.33 -> 53.33 m2; upslope (free): nothing crossed; "
                           "downslope (wall): nothing crossed; balance ")


def test_every_run_carries_its_budget():
    ds = avaflow1d.run(load_scene_dict(scene_doc(CAP, output__times=[0.0, 0.5], domain__x_min=-8.0)))
    for name in ("boundary_left", "boundary_right", "mass_entered_left", "mass_exited_left",
                 "mass_entered_right", "mass_exited_right", "mass_initial", "mass_final",
                 "mass_balance_residual", "mass_crossing_tolerance", "run_stop_reason"):
        assert name in ds.attrs, name
    assert ds.attrs["run_stop_reason"] == "end"
    assert 0.0 < ds.attrs["mass_crossing_tolerance"] < 1e-11 * ds.attrs["mass_initial"]
    assert ds.attrs["mass_entered_left"] == ds.attrs["mass_exited_right"] == 0.0


# -- refusing up front -----------------------------------------------------------------

@pytest.mark.parametrize("solver", list(solvers), ids=str)
def test_a_backend_can_refuse_a_scene_before_the_run(solver, monkeypatch, write_scene, capsys):
    backend = solvers[solver]
    seen = {}

    def refuse(cls, scene, options):
        seen["options"] = options
        return "walls are not kept to the boundary rule yet" if "wall" in (
            scene.boundaries.left, scene.boundaries.right) else None

    monkeypatch.setattr(backend, "refuse", classmethod(refuse))
    scene = load_scene_dict(scene_doc(CAP, solver__name=solver, solver__reconstruction=None,
                                      boundaries__right="wall", output__times=[0.0, 0.5]))
    with pytest.raises(SceneError, match="refuses this scene: walls are not kept"):
        avaflow1d.run(scene)
    assert set(seen["options"]) == set(backend.option_names())  # resolved, defaults filled
    doc = scene_doc(CAP, solver__name=solver, solver__reconstruction=None, boundaries__right="wall")
    out = write_scene(doc).with_suffix(".nc")
    assert main(["run", str(write_scene(doc)), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"solver.name: '{solver}' refuses this scene" in err
    assert not out.exists()
