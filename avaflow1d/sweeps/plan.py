"""A sweep's definition: the varied keys, their values and every member's overrides."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..keys import suggest
from ..scene import apply_overrides, load_scene, load_scene_dict
from ..scene.schema import SECTIONS
from ..solvers import solvers

__all__ = ["SweepPlan", "plan_sweep", "parse_vary", "expand_values", "schema_key"]

_FORMAT = "avaflow1d-sweep-1"

#: Keys a sweep may not vary, and why.
_FIXED_SECTIONS = {
    "domain": "members must share one grid so that they align on x; "
              "run one sweep per resolution or domain",
    "output": "members are recorded at the scene's output times so that they align on time",
}

_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")


def expand_values(spec, key="--vary"):
    """The override texts of one ``--vary`` value specification.

    Parameters
    ----------
    spec : str
        ``a:b:n`` (n values from a to b inclusive, units kept: ``25deg:35deg:3``
        gives ``"25.0 deg", "30.0 deg", "35.0 deg"``) or a comma list of values
        (``noc,noc-ft``); list items may themselves be ranges.  Commas inside
        brackets, braces or quotes do not split.
    key : str
        The varied key, for messages.

    Returns
    -------
    list of str

    Raises
    ------
    SceneError
        On an empty item or a malformed range.
    """
    out = []
    for item in _split_list(spec):
        if not item:
            raise SceneError(key, f"{spec!r} has an empty value")
        out.extend(_range(item, key) or [item])
    return out


def _split_list(text):
    items, depth, quote, start = [], 0, None, 0
    for i, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            items.append(text[start:i].strip())
            start = i + 1
    items.append(text[start:].strip())
    return items


def _range(item, key):
    """The values of ``a:b:n``, or None when `item` is not a range."""
    ends = item.split(":")
    if len(ends) != 3:
        return None
    ma, mb = _NUMBER.match(ends[0]), _NUMBER.match(ends[1])
    if not (ma and mb and re.fullmatch(r"\s*[+-]?\d+\s*", ends[2])):
        return None
    n = int(ends[2])
    (a, ua), (b, ub) = ma.groups(), mb.groups()
    unit = ua or ub
    if (ua and ub and ua != ub) or n < 1 or (n == 1 and float(a) != float(b)):
        why = f"the units differ ({ua!r}, {ub!r})" if ua and ub and ua != ub else \
            "n must be >= 1 (and a == b when n == 1)"
        raise SceneError(key, f"{item!r} is not a range a:b:n: {why}")
    integral = not unit and all(re.fullmatch(r"[+-]?\d+", s) for s in (a, b)) and (
        n == 1 or (int(b) - int(a)) % (n - 1) == 0)
    if integral:
        step = 0 if n == 1 else (int(b) - int(a)) // (n - 1)
        return [str(int(a) + i * step) for i in range(n)]
    # 15 significant digits: linspace's last-bit noise would otherwise show (0.30000000000000004).
    values = [repr(float(f"{float(v):.15g}")) for v in np.linspace(float(a), float(b), n)]
    return [f"{v} {unit}" if unit else v for v in values]


def parse_vary(item):
    """Split a ``"section.key=spec"`` item into (key, override texts)."""
    if "=" not in item:
        raise SceneError(None, f"--vary {item!r}: expected section.key=values")
    key, spec = item.split("=", 1)
    key = key.strip()
    return key, expand_values(spec, key)


def _axes(vary):
    """Normalise `vary` to a list of (key, [override text, ...])."""
    if isinstance(vary, str):
        vary = [vary]
    items = []
    if isinstance(vary, Mapping):
        for key, values in vary.items():
            if isinstance(values, str):
                items.append((key, expand_values(values, key)))
            else:
                items.append((key, [_text(v) for v in values]))
    else:
        items = [parse_vary(v) for v in vary]
    if not items:
        raise SceneError(None, "a sweep needs at least one --vary key=values")
    seen = set()
    for key, values in items:
        if key in seen:
            raise SceneError(key, "is varied twice: give all its values in one --vary")
        seen.add(key)
        if not values:
            raise SceneError(key, "has no values to vary over")
    return items


def _text(value):
    """An override text for a Python value (numbers exact, strings as given)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    raise TypeError(f"cannot vary over {value!r}: give numbers or strings")


def _check_key(key):
    """Refuse keys that cannot be varied or do not exist."""
    parts = [p.strip() for p in key.split(".")]
    if len(parts) < 2 or not all(parts):
        raise SceneError(None, f"--vary {key!r}: expected section.key=values")
    section, name = parts[0], parts[1]
    if section in _FIXED_SECTIONS:
        raise SceneError(key, f"cannot be varied: {_FIXED_SECTIONS[section]}")
    if key == "scene.units":
        raise SceneError(key, "cannot be varied: the values of a sweep share one unit system")
    if section not in SECTIONS:
        raise SceneError(key, "is not a scene key" + suggest(section, SECTIONS))
    known = set(SECTIONS[section].names)
    if section == "solver":
        known |= {k.name for k in _option_keys()}
    if name not in known:
        raise SceneError(key, f"is not a key of [{section}]" + suggest(name, known))


def _option_keys():
    return [k for b in solvers.values() for k in b.OPTIONS]


def schema_key(key):
    """The `Key` of a dotted scene key or solver option, or None."""
    section, _, name = key.partition(".")
    found = SECTIONS[section].key(name) if section in SECTIONS and "." not in name else None
    if found is None and section == "solver":
        found = next((k for k in _option_keys() if k.name == name), None)
    return found


@dataclass(frozen=True)
class SweepPlan:
    """A resolved sweep: the base scene, the axes and every member's overrides.

    Attributes
    ----------
    scene : Scene
        The base scene (its `document` is what the workers receive).
    axes : tuple of (str, tuple of str)
        The varied keys and their override texts.
    zipped : bool
        True for a zip of the axes, False for their Cartesian product.
    members : tuple of tuple of str
        The override items (``"key=value"``) of each member.
    definition : str
        Canonical JSON of the sweep; its hash decides whether a store resumes.
    sha256 : str
    """

    scene: object
    axes: tuple
    zipped: bool
    members: tuple
    definition: str
    sha256: str

    @property
    def base_dir(self):
        """Directory that data files of varied keys resolve against."""
        src = self.scene.source
        return os.path.dirname(os.path.abspath(src)) if src else None


def plan_sweep(scene, vary, zipped=False, overrides=(), **deprecated):
    """Resolve a sweep definition without running it.

    Parameters
    ----------
    scene : Scene or str or os.PathLike
        The base scene, or its file.
    vary : mapping or iterable of str
        ``{"material.basal_friction": "25deg:35deg:11"}`` (a spec string or a
        list of values per key) or ``["material.basal_friction=25deg:35deg:11"]``.
    zipped : bool
        Zip the axes (equal lengths required) instead of taking their product.
        (``zip=`` is the deprecated name of this keyword.)
    overrides : iterable of str
        ``"section.key=value"`` items applied to the base scene first.

    Returns
    -------
    SweepPlan

    Raises
    ------
    SceneError
        On a bad scene, an unknown or fixed key, or unequal lengths with `zipped`.
    """
    zipped = zipped_keyword(zipped, deprecated, "plan_sweep")
    if isinstance(scene, (str, os.PathLike)):
        scene = load_scene(scene, overrides)
    elif overrides:
        base_dir = os.path.dirname(os.path.abspath(scene.source)) if scene.source else None
        scene = load_scene_dict(apply_overrides(json.loads(scene.to_json()), overrides),
                                source=scene.source, base_dir=base_dir)
    if scene.output.until_rest:
        # Members stop at different times, and a sweep file holds one set of output times.
        raise SceneError("output.until", '"rest" cannot be swept: members share one set of output times; '
                         "sweep with output times up to t_max (the deposit is the last state)")
    axes = _axes(vary)
    for key, _ in axes:
        _check_key(key)
    lengths = [len(v) for _, v in axes]
    if zipped:
        if len(set(lengths)) > 1:
            given = ", ".join(f"{k}: {len(v)} values" for k, v in axes)
            raise SceneError(None, f"--zip needs equally long --vary lists; got {given}")
        combos = list(zip(*[v for _, v in axes]))
    else:
        combos = list(itertools.product(*[v for _, v in axes]))
    members = tuple(tuple(f"{k}={v}" for (k, _), v in zip(axes, combo)) for combo in combos)
    definition = json.dumps(
        {"format": _FORMAT, "scene_sha256": scene.sha256, "vary": [[k, list(v)] for k, v in axes],
         "zip": bool(zipped)},
        sort_keys=True, ensure_ascii=True, separators=(",", ":"))
    return SweepPlan(scene, tuple((k, tuple(v)) for k, v in axes), bool(zipped), members, definition,
                     hashlib.sha256(definition.encode("ascii")).hexdigest())


def zipped_keyword(zipped, deprecated, function):
    """`zipped`, or the value of the deprecated keyword ``zip`` (with a DeprecationWarning).

    Any other keyword in `deprecated` is a TypeError, as for any function.
    """
    unknown = set(deprecated) - {"zip"}
    if unknown:
        raise TypeError(f"{function}() got an unexpected keyword argument {sorted(unknown)[0]!r}")
    if "zip" in deprecated:
        warnings.warn(f"{function}(zip=...) is deprecated and will be removed in the next release; "
                      "use zipped=...", DeprecationWarning, stacklevel=3)
        return deprecated["zip"]
    return zipped
