"""Scene loading: units, defaults, overrides and every kind of bad input."""

import math
import subprocess
import sys

import pytest

from avaflow1d.cli import main
from avaflow1d.errors import SceneError
from avaflow1d.scene import load_scene, load_scene_dict
from scenes import CAP, CONFIGS, SHOCK, scene_doc

PHYSICAL = {
    "scene": {"title": "physical cap", "units": "physical", "gravity": "9.81 m/s^2"},
    "domain": {"x_min": "0 m", "x_max": "3.5 km", "cells": 100},
    "topography": {"kind": "plane", "inclination": "40 deg"},
    "material": {"basal_friction": "30 deg", "internal_friction": "0.6 rad"},
    "release": {"kind": "cap", "centre": "400 m", "half_length": "320 m", "height": "10 m",
                "velocity": "12 m/s"},
    "solver": {"name": "noc", "cfl": 0.3},
    "output": {"every": "10 s", "until": "60 s"},
}


def test_shipped_configs_load():
    for path in sorted(CONFIGS.glob("*.toml")):
        scene = load_scene(path)
        assert scene.domain.cells >= 2, path


def test_dimensionless_values_and_defaults():
    scene = load_scene_dict(CAP)
    assert scene.units == "dimensionless" and scene.gravity == 1.0 and scene.eps == 1.0
    assert scene.material.basal_friction == pytest.approx(math.radians(30))
    assert scene.release.spread_rate == 0.0
    assert scene.boundaries.left == "free"
    assert scene.solver.options["reconstruction"] == "central"
    assert scene.output.times == (0.0, 4.0, 8.0)


def test_physical_values_are_converted_to_si():
    scene = load_scene_dict(PHYSICAL)
    assert scene.domain.x_max == pytest.approx(3500.0)
    assert scene.material.internal_friction == pytest.approx(0.6)
    assert scene.release.velocity == 12.0
    assert scene.output.times == (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
    assert scene.gravity == pytest.approx(9.81)


def test_every_until_includes_until():
    scene = load_scene_dict(scene_doc(CAP, output__times=None, output__every=3.0, output__until=8.0))
    assert scene.output.times == (0.0, 3.0, 6.0, 8.0)


def test_resolved_document_round_trips():
    scene = load_scene_dict(CAP)
    import json

    again = load_scene_dict(json.loads(scene.to_json()))
    assert again == scene and again.sha256 == scene.sha256
    assert scene.to_json().isascii()
    assert json.loads(scene.to_json())["material"]["earth_pressure"] == "savage-hutter"


def test_overrides_parse_toml_values(write_scene):
    path = write_scene(PHYSICAL)
    scene = load_scene(path, ["material.basal_friction=25deg", "output.times=[\"0 s\", \"5 s\"]",
                              "domain.cells=50", "solver.reconstruction=mc"])
    assert scene.material.basal_friction == pytest.approx(math.radians(25))
    assert scene.output.times == (0.0, 5.0)
    assert scene.domain.cells == 50
    assert scene.solver.options["reconstruction"] == "mc"
    plain = load_scene(write_scene(CAP, "cap.toml"), ["output.times=[0,3,6]"])
    assert plain.output.times == (0.0, 3.0, 6.0)


def test_profile_from_csv_is_inlined(write_scene, tmp_path):
    (tmp_path / "track.csv").write_text("x,z\n0,100\n50,70\n100,45\n150,30\n200,25\n")
    doc = scene_doc(PHYSICAL, topography__kind="profile", topography__inclination=None,
                    topography__file="track.csv", topography__units="m",
                    domain__x_max="200 m", release__centre="60 m", release__half_length="30 m")
    scene = load_scene(write_scene(doc))
    assert scene.topography.points["z"][0] == 100.0
    assert scene.document["topography"]["source_file"] == "track.csv"
    assert "file" not in scene.document["topography"]


# -- bad input: one line, naming the key, the value and what was expected -------

BAD = [
    ("wrong dimension", dict(domain__x_max="5 s"), PHYSICAL,
     'domain.x_max: "5 s" is a time, expected a length'),
    ("missing units", dict(release__height=10.0), PHYSICAL,
     "release.height: 10.0 has no units, expected a length"),
    ("units in dimensionless scene", dict(release__height="1 m"), CAP,
     'release.height: "1 m" has units, but the scene is dimensionless'),
    ("unknown key", dict(material__basal_fricton=30.0), CAP,
     'material.basal_fricton is not a key of [material] (did you mean "basal_friction"?)'),
    ("unknown section", dict(materials__x=1.0), CAP, 'materials is not a scene section (did you mean "material"?)'),
    ("delta > phi", dict(material__basal_friction=35.0), CAP,
     "material.basal_friction: 35.0 exceeds internal_friction 30.0: Savage-Hutter needs delta <= phi"),
    ("cells < 2", dict(domain__cells=1), CAP, "domain.cells: 1 is too small, expected >= 2"),
    ("CFL >= 1/2", dict(solver__cfl=0.5), CAP, "solver.cfl: 0.5 is too large, expected < 0.5"),
    ("negative thickness", dict(release__height=-1.0), CAP, "release.height: -1.0 is too small, expected > 0"),
    ("negative thickness (riemann)", dict(release__left_h=-0.3), SHOCK,
     "release.left_h: -0.3 is too small, expected >= 0"),
    ("release outside", dict(release__centre=34.0), CAP,
     "release.centre: the release spans [30.8, 37.2], outside the domain [0, 35.5556]"),
    ("jump outside", dict(release__position=40.0), SHOCK,
     "release.position: 40.0 lies outside the domain [0, 36]"),
    ("profile < 3 points", dict(topography__kind="profile", topography__inclination=None,
                                topography__points={"x": [0.0, 40.0], "z": [10.0, 0.0]}), CAP,
     "topography.points has 2 point(s), expected at least 3"),
    ("profile arc length", dict(topography__kind="profile", topography__inclination=None,
                                topography__points={"x": [0.0, 20.0, 20.0, 40.0], "z": [20.0, 10.0, 5.0, 0.0]}), CAP,
     "topography.points.x is not strictly increasing: arc length must increase"),
    ("missing profile file", dict(topography__kind="profile", topography__inclination=None,
                                  topography__file="nowhere.csv"), CAP,
     'topography.file: "nowhere.csv": cannot read: No such file or directory'),
    ("unknown solver", dict(solver__name="nco"), CAP, "solver.name: 'nco' is not a solver (valid: noc"),
    ("unknown solver option", dict(solver__reconstrution="mc"), CAP,
     'solver.reconstrution is not an option of any solver (did you mean "reconstruction"?)'),
    ("bad choice", dict(solver__reconstruction="minmood"), CAP,
     'solver.reconstruction: "minmood" is not one of'),
    ("bad angle", dict(topography__inclination="40 m"), PHYSICAL,
     'topography.inclination: "40 m" is a length, expected an angle such as "40 deg"'),
    ("missing key", dict(release__half_length=None), CAP, "release.half_length is missing: expected a length"),
    ("key of another variant", dict(release__position=3.0), CAP,
     'release.position is not a key of a "cap" release'),
    ("times not increasing", dict(output__times=[0.0, 2.0, 1.0]), CAP,
     "output.times: [0.0, 2.0, 1.0] is not strictly increasing"),
    ("zero-height cap", dict(release__height=0.0), CAP, "release.height: 0.0 is too small, expected > 0"),
    ("dry dam break", dict(release__left_h=0.0, release__right_h=0.0), SHOCK,
     "release has left_h = right_h = 0: it releases no material"),
    ("dry table", dict(release__kind="table", release__position=None, release__left_h=None,
                       release__left_u=None, release__right_h=None, release__right_u=None,
                       release__points={"x": [2.0, 5.0], "h": [0.0, 0.0]}), SHOCK,
     "release.points.h is 0 everywhere: the release has no material"),
    ("ratio for an angle", dict(material__basal_friction="20 percent"), PHYSICAL,
     'material.basal_friction: "20 percent" is a ratio (percent), expected an angle such as "40 deg"'),
    ("until rest without span", dict(output__until="rest"), CAP,
     'output.rest_span is missing: until = "rest" stops once every velocity has been exactly 0'),
    ("until rest without end", dict(output__times=None, output__until="rest", output__rest_span=1.0), CAP,
     'output.t_max is missing: until = "rest" needs a safety end time'),
    ("times beyond t_max", dict(output__until="rest", output__rest_span=1.0, output__t_max=5.0), CAP,
     "output.times: [0.0, 4.0, 8.0] runs beyond t_max 5.0"),
    ("rest span without until rest", dict(output__rest_span=1.0), CAP,
     'output.rest_span is only used with until = "rest"'),
    ("until neither time nor rest", dict(output__times=None, output__every=1.0, output__until="still"), CAP,
     'output.until: "still" has units, but the scene is dimensionless: expected a plain number, or "rest"'),
]


@pytest.mark.parametrize("changes, base, expected", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_cli(changes, base, expected, write_scene, capsys):
    path = write_scene(scene_doc(base, **changes))
    status = main(["run", str(path), "-q", "-o", str(path.with_suffix(".nc"))])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1, err  # one line, no traceback
    assert err.startswith(f"avaflow1d: error: {path}: ")
    assert expected in err, err
    assert not path.with_suffix(".nc").exists()


def test_unreadable_scene_file(tmp_path, capsys):
    status = main(["run", str(tmp_path / "missing.toml")])
    err = capsys.readouterr().err
    assert status == 2 and "cannot read scene file: No such file or directory" in err


def test_invalid_toml(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[scene\nunits = 1\n")
    assert main(["run", str(path)]) == 2
    assert "is not valid TOML" in capsys.readouterr().err


def test_bad_override_is_validated(write_scene, capsys):
    path = write_scene(CAP)
    assert main(["run", str(path), "--set", "material.internal_friction=20"]) == 2
    assert "exceeds internal_friction 20" in capsys.readouterr().err
    assert main(["run", str(path), "--set", "domaincells"]) == 2
    assert "expected section.key=value" in capsys.readouterr().err


def test_bad_input_real_process(write_scene):
    """The installed command exits 2 with one line and no traceback."""
    path = write_scene(scene_doc(PHYSICAL, domain__x_max="5 s"))
    proc = subprocess.run([sys.executable, "-m", "avaflow1d", "run", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith('domain.x_max: "5 s" is a time, expected a length')
    assert "Traceback" not in proc.stderr


def test_scene_error_attributes():
    with pytest.raises(SceneError) as info:
        load_scene_dict(scene_doc(CAP, domain__cells=1))
    assert info.value.key == "domain.cells"


@pytest.mark.parametrize("text, degrees", [("20 degrees", 20.0), ("500 mrad", math.degrees(0.5)),
                                           ("20 deg", 20.0), ("0.1 turn", 36.0), ("1200 arcmin", 20.0),
                                           ("20 grad", 18.0)])
def test_angles_in_any_unit_of_angle(text, degrees):
    scene = load_scene_dict(scene_doc(PHYSICAL, topography__inclination=text))
    assert math.degrees(scene.topography.inclination) == pytest.approx(degrees, rel=1e-12)


def test_until_rest_output_times():
    def output(**keys):
        return load_scene_dict({**CAP, "output": keys}).output

    spec = output(until="rest", rest_span=0.5, every=3.0, t_max=10.0)
    assert spec.times == (0.0, 3.0, 6.0, 9.0, 10.0) and spec.rest_span == 0.5 and spec.until_rest
    assert output(until="rest", rest_span=0.5, times=[0.0, 4.0]).times == (0.0, 4.0)
    assert output(until="rest", rest_span=0.5, times=[0.0, 4.0], t_max=6.0).times == (0.0, 4.0, 6.0)
    assert output(until="rest", rest_span=0.5, t_max=6.0).times == (0.0, 6.0)
    plain = output(every=2.0, until=4.0)
    assert plain.times == (0.0, 2.0, 4.0) and plain.rest_span is None and not plain.until_rest


def test_until_rest_override_keeps_the_output_times(write_scene):
    path = write_scene(CAP)
    scene = load_scene(path, ["output.until=rest", "output.rest_span=0.5"])
    assert scene.output.times == (0.0, 4.0, 8.0) and scene.output.rest_span == 0.5
    assert scene.document["output"]["until"] == "rest"
    # A time still replaces the times, as before.
    assert load_scene(path, ["output.every=2.0", "output.until=4.0"]).output.times == (0.0, 2.0, 4.0)
