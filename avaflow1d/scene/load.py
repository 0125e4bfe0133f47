"""Reading scenes: TOML file -> overrides -> validated `Scene`.

Every error is a `SceneError` naming the key, the value and what was expected.
"""

from __future__ import annotations

import copy
import csv
import io
import math
import os
import tomllib
from types import MappingProxyType

from ..errors import SceneError
from .model import (
    Boundaries,
    CapRelease,
    Domain,
    Material,
    OutputSpec,
    RiemannRelease,
    Scene,
    SolverSpec,
    TableRelease,
    Topography,
)
from ..keys import REQUIRED, Setting, fmt, suggest
from .schema import SECTIONS

__all__ = ["load_scene", "load_scene_dict", "parse_override", "apply_overrides"]


def load_scene(path, overrides=()):
    """Read, override and validate a scene file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.
    overrides : iterable of str
        ``"section.key=value"`` items; the value is read as a TOML value where
        it parses as one, else as a string.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        On any invalid input; the message names the file, key and value.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise SceneError(None, f"cannot read scene file: {exc.strerror}", path) from None
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError(None, "is not UTF-8 text", path) from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(None, f"is not valid TOML: {exc}", path) from None
    try:
        doc = apply_overrides(doc, overrides)
        return load_scene_dict(doc, source=path, base_dir=os.path.dirname(os.path.abspath(path)))
    except SceneError as exc:
        raise exc.with_source(path) from None


def parse_override(item):
    """Split ``"a.b=value"`` into (``["a", "b"]``, value)."""
    if "=" not in item:
        raise SceneError(None, f"--set {item!r}: expected section.key=value")
    key, text = item.split("=", 1)
    parts = [p.strip() for p in key.strip().split(".")]
    if len(parts) < 2 or not all(parts):
        raise SceneError(None, f"--set {item!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return parts, value


#: Keys that replace others when overridden (a new ``times`` replaces every/until).
_REPLACES = {
    ("output", "times"): ("every", "until"),
    ("output", "every"): ("times",),
    ("output", "until"): ("times",),
    ("topography", "file"): ("points",),
    ("topography", "points"): ("file",),
    ("topography", "dem"): ("dem_sha256",),
    ("topography", "path"): ("path_points", "path_sha256", "path_layer"),
    ("topography", "path_points"): ("path", "path_sha256", "path_layer"),
}


def apply_overrides(doc, overrides):
    """Return a copy of `doc` with ``--set`` items applied."""
    doc = copy.deepcopy(doc)
    for item in overrides:
        parts, value = parse_override(item)
        replaced = _REPLACES.get(tuple(parts), ())
        if tuple(parts) == ("output", "until") and value == "rest":
            # Running until rest keeps the output times (up to the safety end time).
            replaced = ()
        for other in replaced:
            doc.get(parts[0], {}).pop(other, None)
        node = doc
        for i, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise SceneError(".".join(parts[: i + 1]), f"is {fmt(child)}, not a table")
            node = child
        node[parts[-1]] = value
    return doc


def load_scene_dict(doc, source=None, base_dir=None):
    """Validate a scene document (the parsed TOML) into a `Scene`.

    Parameters
    ----------
    doc : dict
        The document.
    source : str, optional
        Where it came from, for messages and provenance.
    base_dir : str, optional
        Directory that relative data files are resolved against.
    """
    doc = copy.deepcopy(dict(doc))
    for name in doc:
        if name not in SECTIONS:
            raise SceneError(name, "is not a scene section" + suggest(name, SECTIONS))
        if not isinstance(doc[name], dict):
            raise SceneError(name, f"is {fmt(doc[name])}, expected a [{name}] table")
    scene_sec = doc.get("scene", {})
    units_key = SECTIONS["scene"].key("units")
    if "units" not in scene_sec:
        raise SceneError("scene.units", 'is missing: expected "dimensionless" or "physical"')
    units = units_key.convert(scene_sec["units"], Setting(False), "scene.units")
    setting = Setting(units == "physical")

    _resolve_files(doc, base_dir)
    _resolve_dem(doc, base_dir, setting)

    resolved, values = {}, {}
    for name, section in SECTIONS.items():
        given = dict(doc.get(name, {}))
        if section.open:
            fixed = {k: v for k, v in given.items() if section.key(k)}
            extra = {k: v for k, v in given.items() if not section.key(k)}
        else:
            fixed, extra = given, {}
        resolved[name], values[name] = _section(section, fixed, setting)
        resolved[name].update(extra)
        values[name].update({"_extra": extra})

    scene = _build(values, setting, resolved)
    return _with_document(scene, resolved, source)


def _with_document(scene, resolved, source):
    return Scene(**{**scene, "document": _freeze(resolved), "source": source})


def _freeze(obj):
    if isinstance(obj, dict):
        return MappingProxyType({k: _freeze(v) for k, v in obj.items()})
    if isinstance(obj, list):
        return tuple(_freeze(v) for v in obj)
    return obj


def _section(section, given, setting):
    """Convert one section; return (resolved raw values, magnitudes)."""
    variant = None
    if section.discriminator:
        key = section.key(section.discriminator)
        where = f"{section.name}.{key.name}"
        if key.name not in given:
            raise SceneError(where, f"is missing: expected one of {', '.join(map(fmt, key.choices))}")
        variant = key.convert(given[key.name], setting, where)
    applicable = [k for k in section.keys if k.applies(setting, variant)]
    names = {k.name for k in applicable}
    for name in given:
        if name not in names:
            everywhere = {k.name for k in section.keys}
            if name in everywhere:
                key = section.key(name)
                if key.physical_only or key.dimensionless_only:
                    why = f"only exists in {'physical' if key.physical_only else 'dimensionless'} scenes"
                else:
                    why = f"is not a key of a {fmt(variant)} {section.name}"
                raise SceneError(f"{section.name}.{name}", why)
            raise SceneError(
                f"{section.name}.{name}",
                f"is not a key of [{section.name}]" + suggest(name, names),
            )
    raw, out = {}, {}
    for key in applicable:
        where = f"{section.name}.{key.name}"
        if key.name in given:
            value = given[key.name]
        else:
            value = key.default_for(setting)
            if value is REQUIRED:
                raise SceneError(where, "is missing" + _expectation(key))
            if value is None:
                out[key.name] = None
                continue
        raw[key.name] = value
        out[key.name] = key.convert(value, setting, where)
    return raw, out


def _expectation(key):
    from ..units import QUANTITY_KINDS

    if key.kind in QUANTITY_KINDS:
        return f": expected {QUANTITY_KINDS[key.kind].phrase}"
    if key.kind == "choice":
        return f": expected one of {', '.join(map(fmt, key.choices))}"
    return f": expected {'an integer' if key.kind == 'int' else 'a ' + key.kind}"


def _resolve_files(doc, base_dir):
    """Replace ``topography.file`` by inline ``points`` read from the CSV."""
    topo = doc.get("topography")
    if not isinstance(topo, dict) or "file" not in topo:
        return
    name = topo["file"]
    if not isinstance(name, str):
        raise SceneError("topography.file", f"{fmt(name)} is not a file name")
    if "points" in topo:
        raise SceneError("topography.file", "give either file or points, not both")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            text = fh.read()
    except OSError as exc:
        raise SceneError("topography.file", f"{fmt(name)}: cannot read: {exc.strerror}") from None
    topo["points"] = _read_csv(text, name)
    units = topo.pop("units", None)
    if units is not None:
        topo["points"]["units"] = units
    topo["source_file"] = name
    del topo["file"]


def _resolve_dem(doc, base_dir, setting):
    """Make a DEM track's file names absolute and record (or check) their sha256.

    The resolved document then names the files wherever it is read again (a
    rerun), and a file whose sha256 differs from a recorded one is refused.
    """
    topo = doc.get("topography")
    if not isinstance(topo, dict) or topo.get("kind") != "dem":
        return
    if not setting.physical:
        raise SceneError("topography.kind", '"dem" needs units = "physical" (a DEM is in metres)')
    from .. import gis

    gis.require("topography.kind", 'topography.kind = "dem"')
    if "path" in topo and "path_points" in topo:
        raise SceneError("topography.path", "give either path or path_points, not both")
    if "path" not in topo and "path_points" not in topo:
        raise SceneError("topography.path", 'is missing: a DEM track needs path = "FILE" or '
                                            "path_points = {easting = [...], northing = [...]}")
    for key in ("dem", "path"):
        if key not in topo:
            continue
        name = topo[key]
        if not isinstance(name, str):
            raise SceneError(f"topography.{key}", f"{fmt(name)} is not a file name")
        path = gis.resolve(name, base_dir)
        try:
            digest = gis.file_sha256(path)
        except OSError as exc:
            raise SceneError(f"topography.{key}", f"{fmt(name)}: cannot read: {exc.strerror}") from None
        recorded = topo.get(f"{key}_sha256")
        if recorded is not None and recorded != digest:
            raise SceneError(f"topography.{key}", f"{fmt(path)} has changed: its sha256 is {digest}, the "
                                                  f"scene records {recorded} (topography.{key}_sha256)")
        topo[key] = path
        topo[f"{key}_sha256"] = digest


def _dem_track(t, domain):
    """Read a DEM track's files and extract its profile (avaflow1d.gis)."""
    from .. import gis

    dem_crs, cell = gis.dem_crs(t["dem"])
    if t.get("crs") is not None and not gis.parse_crs(t["crs"], "topography.crs").equals(
            dem_crs, ignore_axis_order=True):
        raise SceneError("topography.crs", f"{fmt(t['crs'])} is not the DEM's CRS ({dem_crs.name})")
    given = None if t.get("path_crs") is None else gis.parse_crs(t["path_crs"], "topography.path_crs")
    if t.get("path") is not None:
        key = "topography.path"
        east, north, source = gis.read_path(t["path"], layer=t.get("path_layer"))
        if source is None and given is None:
            raise SceneError(key, f"{fmt(t['path'])} has no CRS: give topography.path_crs")
        if source is not None and given is not None and not source.equals(given, ignore_axis_order=True):
            raise SceneError("topography.path_crs", f"{fmt(t['path_crs'])} is not the CRS of the path "
                                                    f"file ({source.name})")
        source = source or given
    else:
        key = "topography.path_points"
        east, north = t["path_points"]["easting"], t["path_points"]["northing"]
        source = given or dem_crs
    try:
        east, north = gis.path_in_crs(east, north, source, dem_crs, 0.5 * cell)
    except ValueError as exc:
        raise SceneError(key, str(exc)) from None
    dem = gis.read_dem(t["dem"], around=(east, north))
    spacing = t.get("spacing") or 2.0 * cell
    profile = gis.dem_profile(dem, east, north, spacing, key)
    return dict(
        points=MappingProxyType({"x": tuple(map(float, profile["x"])), "z": tuple(map(float, profile["z"]))}),
        path_line=MappingProxyType({"easting": tuple(map(float, profile["easting"])),
                                    "northing": tuple(map(float, profile["northing"]))}),
        crs=gis.crs_name(dem_crs),
    )


def _read_csv(text, name):
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise SceneError("topography.file", f"{fmt(name)} is empty")
    header = [h.strip().lower() for h in rows[0]]
    columns = {h: [] for h in header}
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise SceneError("topography.file", f"{fmt(name)} row {lineno}: {len(row)} fields, expected {len(header)}")
        for h, v in zip(header, row):
            try:
                columns[h].append(float(v))
            except ValueError:
                raise SceneError("topography.file", f"{fmt(name)} row {lineno}: {v!r} is not a number") from None
    return columns


# -- building the objects ------------------------------------------------------

def _build(v, setting, resolved):
    sc, dom, topo, mat, rel = v["scene"], v["domain"], v["topography"], v["material"], v["release"]
    domain = Domain(dom["x_min"], dom["x_max"], dom["cells"])
    if not domain.x_max > domain.x_min:
        raise SceneError(
            "domain.x_max",
            f"{fmt(resolved['domain']['x_max'])} is not beyond x_min {fmt(resolved['domain']['x_min'])}",
        )
    topography = _topography(topo, resolved["topography"], domain)
    material = Material(mat["basal_friction"], mat["internal_friction"], mat["earth_pressure"])
    if material.basal_friction > material.internal_friction:
        raise SceneError(
            "material.basal_friction",
            f"{fmt(resolved['material']['basal_friction'])} exceeds internal_friction "
            f"{fmt(resolved['material']['internal_friction'])}: Savage-Hutter needs delta <= phi",
        )
    release = _release(rel, resolved["release"], domain)
    boundaries = Boundaries(v["boundaries"]["left"], v["boundaries"]["right"])
    solver = _solver(v["solver"], resolved["solver"], setting)
    output = _output(v["output"], resolved["output"])
    return dict(
        title=sc["title"],
        units="physical" if setting.physical else "dimensionless",
        gravity=sc["gravity"] if setting.physical else 1.0,
        eps=1.0 if setting.physical else sc["eps"],
        lam=1.0 if setting.physical else sc["lambda"],
        domain=domain,
        topography=topography,
        material=material,
        release=release,
        boundaries=boundaries,
        solver=solver,
        output=output,
    )


def _topography(t, raw, domain):
    kind = t["kind"]
    basal = t.get("basal")
    if basal is not None:
        x = basal["x"]
        if len(x) < 2:
            raise SceneError("topography.basal", f"has {len(x)} point(s), expected at least 2")
        if any(b <= a for a, b in zip(x, x[1:])):
            raise SceneError("topography.basal.x", "is not strictly increasing")
        basal = MappingProxyType(dict(basal))
    if kind == "runout":
        if not t["transition_end"] > t["transition_start"]:
            raise SceneError(
                "topography.transition_end",
                f"{fmt(raw['transition_end'])} is not beyond transition_start {fmt(raw['transition_start'])}",
            )
    points = None
    if kind == "profile":
        points = t.get("points")
        if points is None:
            raise SceneError("topography.points", "is missing: a profile needs points = {x, z} or a file")
        n = len(points["z"])
        if n < 3:
            raise SceneError("topography.points", f"has {n} point(s), expected at least 3")
        if "x" in points:
            steps = [b - a for a, b in zip(points["x"], points["x"][1:])]
            if any(s <= 0 for s in steps):
                raise SceneError("topography.points.x", "is not strictly increasing: arc length must increase")
        else:
            e, nn = points["easting"], points["northing"]
            if any(math.hypot(e[i + 1] - e[i], nn[i + 1] - nn[i]) <= 0 for i in range(n - 1)):
                raise SceneError(
                    "topography.points", "has repeated map points: arc length must increase strictly"
                )
        points = MappingProxyType(dict(points))
    extracted = {}
    if kind == "dem":
        extracted = _dem_track(t, domain)
        points = extracted["points"]
    topography = Topography(
        kind=kind,
        inclination=t.get("inclination"),
        transition_start=t.get("transition_start"),
        transition_end=t.get("transition_end"),
        points=points,
        smoothing=t.get("smoothing") or 0.0,
        crs=extracted.get("crs", t.get("crs")),
        basal=basal,
        dem=t.get("dem"),
        path=t.get("path"),
        path_layer=t.get("path_layer"),
        path_points=None if t.get("path_points") is None else MappingProxyType(dict(t["path_points"])),
        path_crs=t.get("path_crs"),
        spacing=t.get("spacing"),
        dem_sha256=t.get("dem_sha256"),
        path_sha256=t.get("path_sha256"),
        path_line=extracted.get("path_line"),
    )
    if kind in ("profile", "dem"):
        from ..topography import track_extent

        start, end = track_extent(topography)
        if domain.x_min < start - 1e-9 * abs(end) or domain.x_max > end + 1e-9 * abs(end):
            raise SceneError(
                "domain.x_max" if domain.x_max > end else "domain.x_min",
                f"the domain [{domain.x_min:g}, {domain.x_max:g}] leaves the "
                f"{'profile' if kind == 'profile' else 'track along the path'}, "
                f"whose arc length runs over [{start:.6g}, {end:.6g}]",
            )
    return topography


def _release(r, raw, domain):
    kind = r["kind"]
    lo_hi = None
    if kind == "cap":
        release = CapRelease(r["centre"], r["half_length"], r["height"], r["velocity"], r["spread_rate"])
        lo_hi = release.support
        key = "release.centre"
    elif kind == "riemann":
        release = RiemannRelease(r["position"], r["left_h"], r["left_u"], r["right_h"], r["right_u"])
        if not domain.x_min < release.position < domain.x_max:
            raise SceneError(
                "release.position",
                f"{fmt(raw['position'])} lies outside the domain [{domain.x_min:g}, {domain.x_max:g}]",
            )
        _has_material(release, raw)
        return release
    else:
        pts = r["points"]
        x, h = pts["x"], pts["h"]
        u = pts.get("u", (0.0,) * len(x))
        if len(x) < 2:
            raise SceneError("release.points", f"has {len(x)} point(s), expected at least 2")
        if any(b <= a for a, b in zip(x, x[1:])):
            raise SceneError("release.points.x", "is not strictly increasing")
        for hv in h:
            if hv < 0:
                raise SceneError("release.points.h", f"{hv:g} is a negative thickness, expected >= 0")
        release = TableRelease(tuple(x), tuple(h), tuple(u))
        lo_hi = release.support
        key = "release.points.x"
    lo, hi = lo_hi
    _has_material(release, raw)
    if lo < domain.x_min or hi > domain.x_max:
        raise SceneError(
            key,
            f"the release spans [{lo:g}, {hi:g}], outside the domain [{domain.x_min:g}, {domain.x_max:g}]",
        )
    return release


def _has_material(release, raw):
    """Refuse a release without material: a run of nothing has no front, tail or deposit."""
    if release.kind == "riemann" and release.left_h == 0.0 and release.right_h == 0.0:
        raise SceneError("release", "has left_h = right_h = 0: it releases no material")
    if release.kind == "table" and not any(h > 0.0 for h in release.h):
        raise SceneError("release.points.h", "is 0 everywhere: the release has no material")


def _solver(s, raw, setting):
    from ..solvers import registry as solver_registry

    options = solver_registry.validate_options(s["name"], s["_extra"], setting)
    return SolverSpec(name=s["name"], cfl=s["cfl"], options=MappingProxyType(options))


def _output(o, raw):
    times = o.get("times")
    every, until = o.get("every"), o.get("until")
    if until == "rest":
        return _output_until_rest(o, raw)
    for name in ("rest_span", "t_max"):
        if o.get(name) is not None:
            raise SceneError(f"output.{name}", 'is only used with until = "rest"')
    if times is not None and (every is not None or until is not None):
        raise SceneError("output.times", "give either times or every + until, not both")
    if times is None:
        if every is None or until is None:
            missing = "output.until" if every is not None else "output.every"
            if every is None and until is None:
                raise SceneError("output.times", "is missing: give times = [...] or every and until")
            raise SceneError(missing, "is missing: every and until go together")
        times = _every(every, until)
    return OutputSpec(times=tuple(times), path=o.get("path"))


def _every(every, until):
    """0, every, 2 every, ... and `until` last (a remainder shorter than 1e-9 until is merged)."""
    n = int(math.floor(until / every * (1 + 1e-12)))
    times = tuple(i * every for i in range(n + 1))
    if until - times[-1] > 1e-9 * until:
        return times + (until,)
    return times[:-1] + (until,)


def _output_until_rest(o, raw):
    """``until = "rest"``: the output times up to the safety end time t_max, and the rest span."""
    times, every, rest_span, t_max = o.get("times"), o.get("every"), o.get("rest_span"), o.get("t_max")
    if rest_span is None:
        raise SceneError("output.rest_span", 'is missing: until = "rest" stops once every velocity has '
                         'been exactly 0 for this long (e.g. rest_span = "2 s")')
    if times is not None and every is not None:
        raise SceneError("output.times", "give either times or every, not both")
    if t_max is None:
        if times is None:
            raise SceneError("output.t_max", 'is missing: until = "rest" needs a safety end time '
                             '(t_max, or the last of times)')
        t_max = times[-1]
    if times is not None:
        if times[-1] > t_max:
            raise SceneError("output.times", f"{fmt(raw['times'])} runs beyond t_max {fmt(raw['t_max'])}")
        times = tuple(times) if times[-1] == t_max else tuple(times) + (t_max,)
    elif every is not None:
        times = _every(every, t_max)
    else:
        times = (0.0, t_max)
    return OutputSpec(times=times, path=o.get("path"), rest_span=rest_span)
