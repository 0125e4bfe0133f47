"""The layers of docs/architecture.md are the real import graph.

The picture in docs/architecture.md names every part of the package and its layer;
this test reads it and the package's imports (every ``import`` and ``from ...
import`` statement, at module level or inside functions), and fails when a part
is missing from the picture, the picture names a part that does not exist, or an
import runs from a lower layer to a higher one.
"""

import ast
import re

from scenes import ROOT

PACKAGE = ROOT / "avaflow1d"
#: A row of the picture: ``│ layer │ part · part · ... │``.
ROW = re.compile(r"^│\s*(\w+)\s*│(.*)│\s*$")


def layers():
    """Layer names from top to bottom, and part -> layer index (0 = top)."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    order, where = [], {}
    for line in text.splitlines():
        match = ROW.match(line)
        if not match or match.group(1) == "layer":
            continue
        name, parts = match.group(1), match.group(2)
        order.append(name)
        for part in re.findall(r"[\w.]+", re.sub(r"\(.*?\)", "", parts)):
            assert part not in where, f"{part} is in two layers of the picture"
            where[part] = len(order) - 1
    return order, where


def modules():
    """Dotted name -> path of every module of the package."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports(name, path, known):
    """The package's modules that module `name` imports."""
    is_package = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "avaflow1d")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "avaflow1d":
                continue
            for alias in node.names:
                child = f"{target}.{alias.name}"
                out.add(child if child in known else target)
    return out - {name}


def part(module):
    """The part of the picture a module belongs to: avaflow1d.solvers.noc -> solvers."""
    pieces = module.split(".")
    return pieces[1] if len(pieces) > 1 else "avaflow1d"


def test_the_picture_names_every_part_once():
    _, where = layers()
    parts = {part(m) for m in modules()}
    assert parts - set(where) == set(), "parts missing from docs/architecture.md"
    assert set(where) - parts == set(), "parts in docs/architecture.md that do not exist"


def test_no_import_runs_upwards():
    order, where = layers()
    known = modules()
    upward = []
    for name, path in known.items():
        for target in imports(name, path, known):
            if where[part(target)] < where[part(name)]:
                upward.append(f"{name} ({order[where[part(name)]]}) imports {target} "
                              f"({order[where[part(target)]]})")
    assert upward == []


def test_parts_of_one_layer_do_not_import_each_other_both_ways():
    known = modules()
    edges = {(part(n), part(t)) for n, p in known.items() for t in imports(n, p, known)}
    both = sorted((a, b) for a, b in edges if a < b and (b, a) in edges)
    assert both == []


def test_the_graph_is_read():
    """The reader sees imports inside functions and relative ones (the test is not blind)."""
    known = modules()
    noc = imports("avaflow1d.solvers.noc", known["avaflow1d.solvers.noc"], known)
    assert {"avaflow1d.keys", "avaflow1d.solvers.base", "avaflow1d.solvers.kernels3"} <= noc
    driver = imports("avaflow1d.driver", known["avaflow1d.driver"], known)
    assert "avaflow1d.output.dataset" in driver     # imported inside `run`


def test_names_that_moved_down_or_up_still_answer_for_one_release():
    """What moved to keep the layers (GIS layers out of gis.py, the attribute tables into
    variables.py) is still found where it was, with a DeprecationWarning."""
    import pytest

    from avaflow1d import gis, layers
    from avaflow1d.output import attrs

    with pytest.warns(DeprecationWarning, match="use avaflow1d.layers.run_layers"):
        assert gis.run_layers is layers.run_layers
    with pytest.warns(DeprecationWarning, match="avaflow1d.variables"):
        table = attrs.VARIABLES
    assert table["zeta"] == {"kind": "angle", "long_name": "inclination of the track",
                             "standard_name": "ground_slope_angle"}
    with pytest.raises(AttributeError):
        gis.no_such_name
