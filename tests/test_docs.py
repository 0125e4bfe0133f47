"""Documentation that cannot drift: the generated scene reference, and every Python
example and ``avaflow1d`` command in README.md and docs/*.md runs as written."""

import os
import re
import shlex

import pytest

from avaflow1d.cli import main
from avaflow1d.scene.reference import scene_reference
from scenes import ROOT

DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks(kind):
    for path in DOCS:
        for lang, body in FENCE.findall(path.read_text(encoding="utf-8")):
            if lang == kind:
                yield path.name, body


def test_scene_reference_is_up_to_date():
    committed = (ROOT / "docs" / "scene-reference.md").read_text(encoding="utf-8")
    assert committed == scene_reference(), "regenerate: python -m avaflow1d.scene.reference > docs/scene-reference.md"


PYTHON = list(blocks("python"))


@pytest.mark.parametrize("name, code", PYTHON, ids=[f"{n}-{i}" for i, (n, _) in enumerate(PYTHON)])
def test_python_examples_run(name, code, tmp_path, monkeypatch):
    # In a fresh folder that sees the configs, so examples that write files leave
    # the repository alone.
    monkeypatch.chdir(tmp_path)
    os.symlink(ROOT / "configs", tmp_path / "configs")
    exec(compile(code, f"<{name}>", "exec"), {"__name__": "__doc_example__", "TMP": str(tmp_path)})


def _lines(body):
    """Shell lines with backslash continuations joined."""
    return body.replace("\\\n", " ").splitlines()


COMMANDS = [(n, line.strip()) for n, body in blocks("sh") for line in _lines(body)
            if line.strip().startswith("avaflow1d ")]


@pytest.mark.parametrize("name, line", COMMANDS, ids=[f"{n}-{i}" for i, (n, _) in enumerate(COMMANDS)])
def test_commands_run(name, line, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.symlink(ROOT / "configs", tmp_path / "configs")
    assert main(shlex.split(line)[1:]) == 0
