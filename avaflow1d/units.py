"""The package's one unit registry.

Units live only at the edges: scene loading converts every dimensional value to a
bare magnitude in SI (or leaves a dimensionless scene's numbers as they are) and the
output writes UDUNITS/CF unit strings.  The registry is cf-xarray's, which parses and
formats CF strings such as ``"m s-1"``; it is built on first use (building it costs
about half a second, so dimensionless scenes never pay for it).
"""

from __future__ import annotations

import functools

__all__ = ["registry", "QUANTITY_KINDS", "QuantityKind"]


@functools.cache
def registry():
    """Return the package's pint registry (cf-xarray's CF-aware one).

    Returns
    -------
    pint.UnitRegistry
    """
    from cf_xarray.units import units

    return units


class QuantityKind:
    """A physical kind of scene value: its dimension, SI unit and wording.

    Parameters
    ----------
    name : str
        Short name used in the scene schema (``"length"``).
    dimensionality : dict
        pint dimensionality as a plain mapping, e.g. ``{"[length]": 1}``.
    si : str
        The unit the numerics use, as a CF string.
    phrase : str
        How an error message names it (``"a length"``).
    """

    __slots__ = ("name", "dimensionality", "si", "phrase", "example")

    def __init__(self, name, dimensionality, si, phrase, example):
        self.name = name
        self.dimensionality = dict(dimensionality)
        self.si = si
        self.phrase = phrase
        self.example = example

    def __repr__(self):
        return f"QuantityKind({self.name!r})"


QUANTITY_KINDS = {
    k.name: k
    for k in (
        QuantityKind("length", {"[length]": 1}, "m", "a length", '"3.2 m"'),
        QuantityKind("time", {"[time]": 1}, "s", "a time", '"10 s"'),
        QuantityKind("velocity", {"[length]": 1, "[time]": -1}, "m s-1", "a velocity", '"1.2 m/s"'),
        QuantityKind(
            "acceleration", {"[length]": 1, "[time]": -2}, "m s-2", "an acceleration", '"9.81 m/s^2"'
        ),
        QuantityKind("angle", {}, "radian", "an angle", '"40 deg"'),
        QuantityKind("curvature", {"[length]": -1}, "m-1", "an inverse length", '"0.01 1/m"'),
        QuantityKind(
            "diffusivity", {"[length]": 2, "[time]": -1}, "m2 s-1", "a diffusivity", '"0.5 m^2/s"'
        ),
    )
}

# Phrases for dimensionalities a user may write by mistake.
_PHRASES = {
    frozenset({("[length]", 1)}): "a length",
    frozenset({("[time]", 1)}): "a time",
    frozenset({("[length]", 1), ("[time]", -1)}): "a velocity",
    frozenset({("[length]", 1), ("[time]", -2)}): "an acceleration",
    frozenset({("[length]", -1)}): "an inverse length",
    frozenset({("[mass]", 1)}): "a mass",
    frozenset({("[length]", 2)}): "an area",
    frozenset({("[length]", 3)}): "a volume",
    frozenset({("[time]", -1)}): "a rate (1/time)",
    frozenset({("[length]", 2), ("[time]", -1)}): "a discharge per unit width",
    frozenset(): "dimensionless",
}


def describe_dimensionality(dimensionality) -> str:
    """Word a pint dimensionality for an error message (``"a time"``)."""
    key = frozenset((str(k), int(v)) for k, v in dict(dimensionality).items() if v)
    return _PHRASES.get(key, f"of dimension {dict(dimensionality)}")
