"""The scene reference, generated from the schema and the solver registry.

``python -m avaflow1d.scene.reference > docs/scene-reference.md`` regenerates it; a
test checks that the committed file is up to date, so it cannot drift.
"""

from __future__ import annotations

from ..units import QUANTITY_KINDS
from .schema import REQUIRED, SCHEMA

__all__ = ["scene_reference"]


def _kind(key):
    text = _plain_kind(key)
    if key.words:
        text += " or " + " \\| ".join(f'`"{w}"`' for w in key.words)
    return text


def _plain_kind(key):
    if key.kind in QUANTITY_KINDS:
        qk = QUANTITY_KINDS[key.kind]
        return f"{key.kind} ({qk.si} in physical scenes; plain number{' in degrees' if key.kind == 'angle' else ''} in dimensionless)"
    if key.kind == "choice":
        return " \\| ".join(f"`{c}`" for c in key.choices)
    if key.kind == "table":
        sets = [" ".join(c.split(":")[0] for c in cols) for cols in key.columns]
        return "table {" + "} or {".join(sets) + "}"
    if key.kind == "times":
        return "list of times"
    if key.kind == "map_points":
        return "table {easting northing} (numbers in the CRS's units)"
    return {"int": "integer", "number": "number", "str": "string", "path": "file name",
            "bool": "true \\| false"}.get(key.kind, key.kind)


def _default(key):
    if key.default is REQUIRED:
        return "required"
    if key.default is None:
        return "-"
    if key.default_dimensionless is not None:
        return f"`{key.default!r}` (dimensionless: `{key.default_dimensionless!r}`)".replace("'", '"')
    return f"`{key.default!r}`".replace("'", '"')


def _bounds(key):
    parts = []
    unit = " deg" if key.kind == "angle" else ""
    if key.minimum is not None:
        parts.append(f"{'>' if key.exclusive_minimum else '>='} {key.minimum:g}{unit}")
    if key.maximum is not None:
        parts.append(f"{'<' if key.exclusive_maximum else '<='} {key.maximum:g}{unit}")
    return ", ".join(parts)


def _table(keys, variant_label=True):
    rows = ["| key | kind | default | valid | meaning |", "|---|---|---|---|---|"]
    for key in keys:
        only = []
        if key.variants and variant_label:
            only.append("kind = " + " \\| ".join(f'"{v}"' for v in key.variants))
        if key.physical_only:
            only.append("physical scenes")
        if key.dimensionless_only:
            only.append("dimensionless scenes")
        doc = key.doc.replace("|", "\\|") + (f" *Only for {'; '.join(only)}.*" if only else "")
        rows.append(f"| `{key.name}` | {_kind(key)} | {_default(key)} | {_bounds(key)} | {doc} |")
    return "\n".join(rows)


def scene_reference() -> str:
    """Markdown reference of every scene section and key and every solver option."""
    from ..solvers import solvers

    out = [
        "# Scene reference",
        "",
        "Generated from the scene schema (`avaflow1d/scene/schema.py`) and the solver registry by",
        "`python -m avaflow1d.scene.reference`; do not edit by hand.",
        "",
        "A scene is a TOML file. In a physical scene (`[scene] units = \"physical\"`) every",
        "dimensional value is a string with units, e.g. `\"40 deg\"`, `\"3.2 m\"`, `\"9.81 m/s^2\"`;",
        "in a dimensionless scene (the paper's tests) values are plain numbers and angles are",
        "in degrees. Tables (profile points, basal topography, release points) are inline",
        "tables of columns; in physical scenes they carry `units`, one string for length",
        "columns or a table per column, e.g. `units = { x = \"m\", h = \"m\", u = \"m/s\" }`.",
        "Any key can be overridden on the command line with `--set section.key=value`.",
        "",
    ]
    for section in SCHEMA:
        out += [f"## [{section.name}]", "", section.doc, "", _table(section.keys), ""]
        if section.name == "solver":
            for name, backend in solvers.items():
                out += [f"### solver.name = \"{name}\"", "", backend.description + ".", ""]
                if backend.OPTIONS:
                    out += [_table(backend.OPTIONS, variant_label=False), ""]
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.stdout.write(scene_reference())
