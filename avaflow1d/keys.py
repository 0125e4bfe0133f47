"""Keys: typed, unit-checked, documented settings (scene keys and solver options).

A `Key` converts a raw TOML value to a bare magnitude in a scene's unit system
(SI for ``units = "physical"``, plain numbers for ``"dimensionless"``; angles in
radians), or raises a `SceneError` naming the key, the value and what was
expected.  The scene schema (`avaflow1d.scene.schema`) is a table of keys, and
every backend declares its options as keys (`avaflow1d.solvers.base.Backend.OPTIONS`),
so both are validated and documented the same way.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any

from .errors import SceneError
from .units import QUANTITY_KINDS, describe_dimensionality, registry

__all__ = ["Key", "Setting", "REQUIRED", "quantity", "suggest", "fmt"]


class _Required:
    def __repr__(self):
        return "REQUIRED"


REQUIRED = _Required()


def _is_angle(ureg, units):
    """True for units that are a multiple of the radian ("deg", "degrees", "mrad", "turn", ...).

    pint counts angles as dimensionless, so a ratio ("percent", "m/m") has the same
    dimensionality; the root unit tells them apart.
    """
    _, root = ureg.get_root_units(units)
    return root == ureg.radian


@dataclass(frozen=True)
class Setting:
    """How to read values: the scene's unit system."""

    physical: bool


def fmt(value):
    """A value as a TOML user would write it (strings quoted)."""
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


@dataclass(frozen=True)
class Key:
    """One scene key.

    Parameters
    ----------
    name : str
        Key name inside its section.
    kind : str
        ``"str"``, ``"choice"``, ``"int"``, ``"number"``, ``"bool"``, ``"path"``,
        ``"times"`` (a list of times), ``"table"`` (columns of numbers),
        ``"map_points"`` (easting/northing columns in their CRS's units) or a
        quantity kind of `avaflow1d.units.QUANTITY_KINDS` (``"length"``, ...).
    default : object
        Default as a user would write it in a physical scene (`REQUIRED` if none);
        `default_dimensionless` overrides it for dimensionless scenes.
    doc : str
        One-line meaning, for the generated reference.
    choices : tuple of str
        Valid values of a ``"choice"`` key.
    variants : tuple of str
        Values of the section's ``kind`` for which the key exists (empty: all).
    columns : tuple of tuple of str
        For a ``"table"``: the accepted column sets, each ``(name, quantity kind)``
        pairs flattened as ``"name:kind"``.
    minimum, maximum : float
        Closed bounds on the magnitude (in the scene's unit system; angles in
        degrees); `exclusive_minimum`/`exclusive_maximum` make them open.
    physical_only, dimensionless_only : bool
        Keys that exist in one unit system only.
    words : tuple of str
        Strings accepted as they are in place of a value of `kind` (``"rest"``
        for ``output.until``).
    """

    name: str
    kind: str
    default: Any = REQUIRED
    doc: str = ""
    choices: tuple = ()
    variants: tuple = ()
    columns: tuple = ()
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    physical_only: bool = False
    dimensionless_only: bool = False
    default_dimensionless: Any = None
    words: tuple = ()

    def default_for(self, setting: Setting):
        if not setting.physical and self.default_dimensionless is not None:
            return self.default_dimensionless
        return self.default

    def applies(self, setting: Setting, variant: str | None) -> bool:
        if self.physical_only and not setting.physical:
            return False
        if self.dimensionless_only and setting.physical:
            return False
        return not self.variants or variant in self.variants

    # -- conversion -------------------------------------------------------
    def convert(self, value, setting: Setting, where: str):
        """Return the bare magnitude of `value` or raise `SceneError`."""
        if self.words and isinstance(value, str):
            if value in self.words:
                return value
            try:
                return self._convert(value, setting, where)
            except SceneError as exc:
                also = " or ".join(fmt(w) for w in self.words)
                raise SceneError(exc.key, f"{exc.problem}, or {also}") from None
        return self._convert(value, setting, where)

    def _convert(self, value, setting: Setting, where: str):
        kind = self.kind
        if kind == "str" or kind == "path":
            if not isinstance(value, str):
                raise SceneError(where, f"{fmt(value)} is not a string")
            return value
        if kind == "choice":
            if value not in self.choices:
                raise SceneError(
                    where,
                    f"{fmt(value)} is not one of {', '.join(map(fmt, self.choices))}"
                    + suggest(value, self.choices),
                )
            return value
        if kind == "bool":
            if not isinstance(value, bool):
                raise SceneError(where, f"{fmt(value)} is not true or false")
            return value
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise SceneError(where, f"{fmt(value)} is not an integer")
            self._check_bounds(value, value, where)
            return value
        if kind == "number":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SceneError(where, f"{fmt(value)} is not a number")
            value = float(value)
            self._check_finite(value, where)
            self._check_bounds(value, value, where)
            return value
        if kind == "times":
            if not isinstance(value, list) or not value:
                raise SceneError(where, f"{fmt(value)} is not a non-empty list of times")
            out = [quantity(v, "time", setting, f"{where}[{i}]") for i, v in enumerate(value)]
            for i, v in enumerate(out):
                if v < 0:
                    raise SceneError(f"{where}[{i}]", f"{fmt(value[i])} is negative, expected a time >= 0")
                if i and v <= out[i - 1]:
                    raise SceneError(where, f"{fmt(value)} is not strictly increasing")
            return tuple(out)
        if kind == "table":
            return self._convert_table(value, setting, where)
        if kind == "map_points":
            return _convert_map_points(value, where)
        if kind in QUANTITY_KINDS:
            magnitude = quantity(value, kind, setting, where)
            shown = math.degrees(magnitude) if kind == "angle" else magnitude
            self._check_bounds(shown, value, where)
            return magnitude
        raise AssertionError(f"schema kind {kind!r}")

    def _check_finite(self, value, where):
        if not math.isfinite(value):
            raise SceneError(where, f"{value!r} is not a finite number")

    def _check_bounds(self, magnitude, raw, where):
        unit = " deg" if self.kind == "angle" else ""
        lo, hi = self.minimum, self.maximum
        if lo is not None and (magnitude < lo or (self.exclusive_minimum and magnitude == lo)):
            rel = ">" if self.exclusive_minimum else ">="
            raise SceneError(where, f"{fmt(raw)} is too small, expected {rel} {lo:g}{unit}")
        if hi is not None and (magnitude > hi or (self.exclusive_maximum and magnitude == hi)):
            rel = "<" if self.exclusive_maximum else "<="
            raise SceneError(where, f"{fmt(raw)} is too large, expected {rel} {hi:g}{unit}")

    def _convert_table(self, value, setting, where):
        """A table: ``{col = [numbers], ..., units = "m" | {col = "m", ...}}``."""
        if not isinstance(value, dict):
            raise SceneError(where, f"{fmt(value)} is not an inline table of columns")
        value = dict(value)
        units = value.pop("units", None)
        if "file" in value:
            raise SceneError(f"{where}.file", "is resolved by the loader; internal error")
        sets = [dict(c.split(":") for c in cols) for cols in self.columns]
        names = set(value)
        match = None
        for colset in sets:
            required = {n for n in colset if not n.endswith("?")}
            optional = {n.rstrip("?") for n in colset if n.endswith("?")}
            if required <= names <= required | optional:
                match = {n.rstrip("?"): k for n, k in colset.items()}
                break
        if match is None:
            wanted = " or ".join("(" + ", ".join(s) + ")" for s in sets).replace("?", " (optional)")
            raise SceneError(where, f"has columns ({', '.join(sorted(names))}), expected {wanted}")
        columns = {}
        length = None
        for name in value:
            col = value[name]
            if not isinstance(col, list) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in col
            ):
                raise SceneError(f"{where}.{name}", "is not a list of numbers")
            if length is not None and len(col) != length:
                raise SceneError(where, f"columns have different lengths ({length} and {len(col)})")
            length = len(col)
            kind = match[name]
            factor = _table_unit_factor(units, name, kind, setting, where)
            columns[name] = tuple(float(v) * factor for v in col)
            for v in columns[name]:
                self._check_finite(v, f"{where}.{name}")
        return columns


def _convert_map_points(value, where):
    """Map vertices ``{easting = [...], northing = [...]}``: plain numbers in their CRS's units."""
    if not isinstance(value, dict):
        raise SceneError(where, f"{fmt(value)} is not an inline table {{easting = [...], northing = [...]}}")
    if "units" in value:
        raise SceneError(f"{where}.units", "map coordinates are in the units of their CRS (path_crs); "
                                          "give plain numbers")
    if set(value) != {"easting", "northing"}:
        raise SceneError(where, f"has columns ({', '.join(sorted(value))}), expected (easting, northing)")
    out = {}
    for name in ("easting", "northing"):
        col = value[name]
        if not isinstance(col, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in col
        ):
            raise SceneError(f"{where}.{name}", "is not a list of finite numbers")
        out[name] = tuple(float(v) for v in col)
    if len(out["easting"]) != len(out["northing"]):
        raise SceneError(where, f"columns have different lengths ({len(out['easting'])} and "
                                f"{len(out['northing'])})")
    if len(out["easting"]) < 2:
        raise SceneError(where, f"has {len(out['easting'])} vertex(es), expected at least 2")
    return out


def _table_unit_factor(units, column, kind, setting, where):
    """Factor converting a table column's numbers to the scene's unit system."""
    if not setting.physical:
        if units is not None:
            raise SceneError(f"{where}.units", "the scene is dimensionless; tables take plain numbers")
        return 1.0
    if units is None:
        raise SceneError(
            f"{where}.units",
            'is missing: a physical scene\'s table needs its units, e.g. units = "m"',
        )
    if isinstance(units, dict):
        unit = units.get(column)
        if unit is None:
            raise SceneError(f"{where}.units.{column}", "is missing")
        label = f"{where}.units.{column}"
    elif isinstance(units, str) and kind == "length":
        unit, label = units, f"{where}.units"
    else:
        raise SceneError(
            f"{where}.units",
            f"{fmt(units)} cannot give column {column} ({QUANTITY_KINDS[kind].phrase}) its units; "
            f"write units per column, e.g. units = {{ x = \"m\", h = \"m\", u = \"m/s\" }}",
        )
    if not isinstance(unit, str):
        raise SceneError(label, f"{fmt(unit)} is not a unit string")
    return quantity(f"1 {unit}", kind, setting, label)


def quantity(value, kind, setting: Setting, where):
    """Convert one quantity to its bare magnitude (SI, angles in radians).

    In a dimensionless scene plain numbers are taken as they are (angles in
    degrees); a physical scene requires a string with units.
    """
    qk = QUANTITY_KINDS[kind]
    if isinstance(value, bool):
        raise SceneError(where, f"{fmt(value)} is not {qk.phrase}")
    if isinstance(value, (int, float)):
        if setting.physical:
            raise SceneError(
                where, f"{fmt(value)} has no units, expected {qk.phrase} such as {qk.example}"
            )
        value = float(value)
        if not math.isfinite(value):
            raise SceneError(where, f"{value!r} is not a finite number")
        return math.radians(value) if kind == "angle" else value
    if not isinstance(value, str):
        raise SceneError(where, f"{fmt(value)} is not {qk.phrase}")
    if not setting.physical and kind != "angle":
        raise SceneError(
            where, f'{fmt(value)} has units, but the scene is dimensionless: expected a plain number'
        )
    ureg = registry()
    try:
        q = ureg.Quantity(value)
    except Exception:
        raise SceneError(where, f"{fmt(value)} is not a quantity with units such as {qk.example}") from None
    if not hasattr(q, "units"):
        q = ureg.Quantity(q)
    if kind == "angle":
        if q.unitless or not _is_angle(ureg, q.units):
            got = describe_dimensionality(q.dimensionality)
            if not q.dimensionality:
                got = "a plain number" if str(q.units) == "dimensionless" else f"a ratio ({q.units})"
            raise SceneError(where, f"{fmt(value)} is {got}, expected an angle such as \"40 deg\"")
        magnitude = float(q.to("radian").magnitude)
    else:
        if q.unitless:
            raise SceneError(
                where, f"{fmt(value)} has no units, expected {qk.phrase} such as {qk.example}"
            )
        if dict(q.dimensionality) != qk.dimensionality:
            raise SceneError(
                where, f"{fmt(value)} is {describe_dimensionality(q.dimensionality)}, expected {qk.phrase}"
            )
        magnitude = float(q.to(ureg.Unit(qk.si)).magnitude)
    if not math.isfinite(magnitude):
        raise SceneError(where, f"{fmt(value)} is not finite")
    return magnitude


def suggest(word, candidates):
    """A ``" (did you mean ...?)"`` suffix, or an empty string."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {fmt(close[0])}?)" if close else ""
