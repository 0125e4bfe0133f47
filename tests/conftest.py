"""pytest hooks and fixtures; the shared scenes are in ``scenes.py``."""

from __future__ import annotations

import pytest

from scenes import CONFIGS, to_toml


def pytest_configure(config):
    """Compile the NT kernels once, before pytest-xdist starts its workers.

    numba caches compiled code on disk; without this every worker would compile
    the same kernels at the same time (about 30 s each on a fresh machine).
    """
    if hasattr(config, "workerinput"):   # an xdist worker: the controller has done it
        return
    import contextlib
    import io
    import tomllib

    import avaflow1d
    from avaflow1d.scene import load_scene_dict

    doc = tomllib.loads((CONFIGS / "parabolic_cap.toml").read_text(encoding="utf-8"))
    doc["domain"]["cells"] = 40
    doc["output"] = {"times": [0.0, 0.1]}
    for solver in ("noc", "noc-ft"):
        doc["solver"] = {"name": solver, "cfl": 0.3}
        # Compiling only: the outcome of the run and what it says do not matter here.
        with contextlib.redirect_stderr(io.StringIO()):
            avaflow1d.run(load_scene_dict(doc), raise_on_failure=False)


@pytest.fixture
def write_scene(tmp_path):
    """Write a scene document to a TOML file and return its path."""

    def write(doc, name="scene.toml"):
        path = tmp_path / name
        path.write_text(to_toml(doc), encoding="utf-8")
        return path

    return write


@pytest.fixture
def fail_noc_after(monkeypatch):
    """``fail_noc_after(t)``: every noc run breaks (a negative depth) at its first check after t."""
    from avaflow1d.solvers.noc import Noc

    def arm(t_fail):
        original = Noc.check

        def failing(self, state, t):
            if t > t_fail:
                state.h[3] = -1.0
            return original(self, state, t)

        monkeypatch.setattr(Noc, "check", failing)

    return arm
