"""Building a scene's frozen objects (`avaflow1d.scene.model`) from its converted sections.

The checks that involve more than one key (a domain that holds the release, a
profile that covers the domain, delta <= phi, the output times) are made here;
the solver's options are validated for the chosen backend
(`avaflow1d.solvers.registry.validate_options`).
"""

from __future__ import annotations

import math
from types import MappingProxyType

from ..errors import SceneError
from ..keys import fmt
from ..topography import track_extent
from .files import dem_track
from .model import (Boundaries, CapRelease, Domain, Material, OutputSpec, RiemannRelease, SolverSpec,
                    TableRelease, Topography)

__all__ = ["build"]


def build(v, setting, resolved):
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
    solver = _solver(v["solver"], setting)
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
        extracted = dem_track(t)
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
        _has_material(release)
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
    _has_material(release)
    if lo < domain.x_min or hi > domain.x_max:
        raise SceneError(
            key,
            f"the release spans [{lo:g}, {hi:g}], outside the domain [{domain.x_min:g}, {domain.x_max:g}]",
        )
    return release


def _has_material(release):
    """Refuse a release without material: a run of nothing has no front, tail or deposit."""
    if release.kind == "riemann" and release.left_h == 0.0 and release.right_h == 0.0:
        raise SceneError("release", "has left_h = right_h = 0: it releases no material")
    if release.kind == "table" and not any(h > 0.0 for h in release.h):
        raise SceneError("release.points.h", "is 0 everywhere: the release has no material")


def _solver(s, setting):
    # Imported when a scene is built, not with the scene package: it loads the backends.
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
