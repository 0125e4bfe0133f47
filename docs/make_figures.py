"""Make the figures of the paper problems and docs/plots.md, with one command.

    python docs/make_figures.py

Every scene in configs/ is run (with dense output times) by
``avaflow1d plot --paper docs/figures``; a scene added to configs/ is picked up
the next time this is run.  docs/plots.md is then written from the figures.
"""

from __future__ import annotations

import os
import sys
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
FIGURES = os.path.join(HERE, "figures")
CONFIGS = os.path.join(ROOT, "configs")

FIGURE_CAPTIONS = (
    ("_profiles.png", "Thickness over the bed (above; the thickness is laid off normal to the bed "
                      "and exaggerated as noted) and h(x) at the output times (below; dashed: exact "
                      "solution where there is one)."),
    ("_xt.png", "x-t diagram of h with the front and tail (thickness threshold of the solver) and "
                "the shock (steepest jump between wet cells, where there is one)."),
    ("_margins.png", "Front, tail and shock positions against time; lines: the exact solution "
                     "where the scene has one."),
    (".gif", "Animation, one frame per output time."),
)


def _describe(path):
    """Title and leading comment of a scene file."""
    with open(path, "rb") as fh:
        title = tomllib.load(fh).get("scene", {}).get("title", os.path.basename(path))
    comment = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            comment.append(line.lstrip("#").strip())
    return title, " ".join(c for c in comment if c)


def write_markdown(names):
    """Write docs/plots.md for the scenes `names` (figures already in docs/figures)."""
    lines = [
        "# Figures of the paper problems",
        "",
        "Made by one command, `python docs/make_figures.py`, which runs every scene in",
        "`configs/` with `avaflow1d plot --paper docs/figures` (each scene as configured, with",
        "25 evenly spaced output times) and writes this page. The same figures of any run:",
        "`avaflow1d plot OUT.nc`; the work-precision plot of a benchmark table:",
        "`avaflow1d plot --table TABLE.nc`.",
        "",
    ]
    for name in names:
        title, comment = _describe(os.path.join(CONFIGS, name + ".toml"))
        lines += [f"## {title}", "", f"`configs/{name}.toml`" + (f": {comment}" if comment else ""), ""]
        for suffix, caption in FIGURE_CAPTIONS:
            file = f"figures/{name}{suffix}"
            if os.path.exists(os.path.join(HERE, file)):
                lines += [f"![{name}{suffix}]({file})", "", f"*{caption}*", ""]
    text = "\n".join(lines).rstrip() + "\n"
    sys.path.insert(0, ROOT)
    from avaflow1d.output.io import write_text

    return write_text(os.path.join(HERE, "plots.md"), text, suffix=".md")


def main():
    sys.path.insert(0, ROOT)
    from avaflow1d.cli import main as cli

    status = cli(["plot", "--paper", FIGURES, "--configs", CONFIGS])
    if status:
        return status
    names = sorted(os.path.splitext(f)[0] for f in os.listdir(CONFIGS) if f.endswith(".toml"))
    print(write_markdown(names))
    return 0


if __name__ == "__main__":
    sys.exit(main())
