"""Regression snapshots: short runs of every backend and one sweep, stored under tests/data/.

`tests/test_regression.py` compares today's runs with the stored files to 1e-12.
A snapshot changes only with a numerical change; regenerate them in the commit
that makes it, and say there which change moved them::

    python tests/snapshots.py            # rewrite every file under tests/data/
    python tests/snapshots.py noc sweep  # rewrite some

The stored files hold the data variables and coordinates of each Dataset; of the
attributes only the solver's name and options (what the run was) are kept.
"""

from __future__ import annotations

import pathlib
import sys
import warnings

import numpy as np
import xarray as xr

HERE = pathlib.Path(__file__).resolve().parent
if str(HERE) not in sys.path:   # run as a script: the shared scenes sit beside it
    sys.path.insert(0, str(HERE))

from scenes import CAP, CONFIGS, SHOCK, scene_doc  # noqa: E402

DATA = HERE / "data"

#: Run snapshots: name -> (scene file or document, overrides).  Short runs that
#: between them pass through every kernel: K switching, curvature, walls and the
#: resting split (the run-out), inflow and outflow ends with the WENO pair and the
#: Jacobian-free predictor (the shock), the third-order step, front tracking, and
#: the Lagrangian chain.
#: (A document carries its changes itself: its overrides are empty.)
RUNS = {
    "noc": (CONFIGS / "runout.toml", ["domain.cells=60", "output.times=[0.0, 3.0, 6.0, 9.0]"]),
    "noc-shock": (scene_doc(SHOCK, solver__reconstruction="weno2", solver__predictor="jacobian-free",
                            output__times=[0.0, 1.5, 3.0]), []),
    "noc-order3": (scene_doc(CAP, solver__order=3, solver__reconstruction=None,
                             output__times=[0.0, 1.0, 2.0]), []),
    "noc-ft": (scene_doc(CAP, solver__name="noc-ft", output__times=[0.0, 1.0, 2.0]), []),
    "lagrangian": (CONFIGS / "runout.toml", ["domain.cells=60", "solver.name=lagrangian",
                                             "output.times=[0.0, 3.0, 6.0]"]),
}

#: The sweep snapshot: three backends (each with its own variables and native
#: dimensions), an invalid member (basal friction above internal friction) and a
#: member that blows up (an overflowing release).
SWEEP = (scene_doc(CAP, domain__cells=40, output__times=[0.0, 0.5, 1.0]),
         ["solver.name=noc,noc-ft,lagrangian", "material.basal_friction=28deg,35deg",
          "release.height=1.0,1e300"])

#: Attributes a snapshot keeps.
_KEPT_ATTRS = ("solver_name", "solver_options")
#: Member variables that differ between two runs of the same sweep: timing only.
TIMING = ("run_wall_time_s", "run_compile_time_s")


def run(name):
    """The Dataset of run snapshot `name`, computed now."""
    import avaflow1d
    from avaflow1d.scene import load_scene, load_scene_dict

    source, overrides = RUNS[name]
    scene = load_scene_dict(source) if isinstance(source, dict) else load_scene(source, overrides)
    return avaflow1d.run(scene)


def sweep():
    """The sweep snapshot's Dataset, computed now (serially, in this process)."""
    import avaflow1d
    from avaflow1d.scene import load_scene_dict

    doc, vary = SWEEP
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # the overflowing member's
        return avaflow1d.sweep(load_scene_dict(doc), vary, workers=0, progress=False)


def computed(name):
    """Snapshot `name` ("sweep" or a key of `RUNS`) as it is stored.

    The package's version, which a sweep keeps per member where the members'
    ``source`` attributes differ, is written as ``VERSION``: a new version is not
    a numerical change.
    """
    from avaflow1d import __version__

    ds = sweep() if name == "sweep" else run(name)
    ds = ds.drop_vars([v for v in TIMING if v in ds.variables])
    ds.attrs = {k: ds.attrs[k] for k in _KEPT_ATTRS if k in ds.attrs}
    for var in ds.data_vars.values():
        if var.dtype.kind == "O":
            var.values = np.array([str(v).replace(f"avaflow1d {__version__}", "avaflow1d VERSION")
                                   for v in var.values.ravel()], dtype=object).reshape(var.shape)
    return ds


def path(name):
    return DATA / f"{name}.nc"


def stored(name):
    """The stored snapshot `name`."""
    with xr.open_dataset(path(name), engine="netcdf4") as ds:
        return ds.load()


def write(names=None):
    """Rewrite the snapshots `names` (default: all) under tests/data/."""
    from avaflow1d.output.io import write_netcdf

    DATA.mkdir(exist_ok=True)
    for name in names or NAMES:
        write_netcdf(computed(name), path(name))
        print(path(name).relative_to(HERE.parent))


def differences(actual, expected, rtol=1e-12):
    """What differs between two snapshots: a list of one-line descriptions (empty: none).

    Numbers agree to `rtol` relative to the largest magnitude of each variable
    (NaN where NaN); strings and integers exactly; names, dims, shapes and the
    kinds of the dtypes (float, integer, string) exactly.
    """
    out = []
    for kind, a, b in (("data variable", actual.data_vars, expected.data_vars),
                       ("coordinate", actual.coords, expected.coords)):
        if set(a) != set(b):
            out.append(f"{kind}s differ: only now {sorted(set(a) - set(b))}, only stored "
                       f"{sorted(set(b) - set(a))}")
        for name in sorted(set(a) & set(b)):
            va, vb = a[name], b[name]
            if va.dims != vb.dims or va.shape != vb.shape:
                out.append(f"{name}: dims {va.dims} {va.shape}, stored {vb.dims} {vb.shape}")
                continue
            x, y = va.values, vb.values
            kinds = [{"U": "O", "S": "O"}.get(v.dtype.kind, v.dtype.kind) for v in (x, y)]
            if kinds[0] != kinds[1]:
                out.append(f"{name}: dtype {x.dtype}, stored {y.dtype}")
                continue
            if x.dtype.kind in "fc" or y.dtype.kind in "fc":
                x, y = x.astype(float), y.astype(float)
                scale = float(np.nanmax(np.abs(y))) if np.isfinite(y).any() else 1.0
                same_nan = np.array_equal(np.isnan(x), np.isnan(y))
                close = np.allclose(x, y, rtol=0.0, atol=rtol * max(scale, 1e-300), equal_nan=True)
                if not (same_nan and close):
                    worst = float(np.nanmax(np.abs(x - y))) if same_nan else float("nan")
                    out.append(f"{name}: differs by {worst:.3g} (scale {scale:.3g}; NaNs "
                               f"{'alike' if same_nan else 'differ'})")
            elif x.tolist() != y.tolist():
                out.append(f"{name}: values differ")
    return out


NAMES = list(RUNS) + ["sweep"]


if __name__ == "__main__":
    write(sys.argv[1:] or None)
