"""Reading scenes: TOML file -> overrides -> validated `Scene`.

Every error is a `SceneError` naming the key, the value and what was expected.
The sections are converted here (`avaflow1d.scene.schema`); data files are read
by `avaflow1d.scene.files`, the frozen objects made by `avaflow1d.scene.build`.
"""

from __future__ import annotations

import copy
import os
import tomllib
from types import MappingProxyType

from ..errors import SceneError
from ..keys import REQUIRED, Setting, fmt, suggest
from ..units import QUANTITY_KINDS
from .build import build
from .files import resolve_dem, resolve_files
from .model import Scene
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

    resolve_files(doc, base_dir)
    resolve_dem(doc, base_dir, setting)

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

    scene = build(values, setting, resolved)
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
    if key.kind in QUANTITY_KINDS:
        return f": expected {QUANTITY_KINDS[key.kind].phrase}"
    if key.kind == "choice":
        return f": expected one of {', '.join(map(fmt, key.choices))}"
    return f": expected {'an integer' if key.kind == 'int' else 'a ' + key.kind}"
