"""Start-up of avaflow1d: whole processes, by phase, and the first run's compile.

    python benchmarks/startup.py [--python PY] [--pairs N] [--cold] [--json FILE]

1. Whole processes as alternating pairs (wall-clock medians; the order of the two
   commands alternates, so a change in machine load hits both alike):
   ``avaflow1d run configs/parabolic_cap.toml`` against the bare imports of its
   stack, ``python -c "import numpy, xarray, netCDF4, pint"`` (target: within
   0.6 s), and ``avaflow1d --help`` against ``python -c pass`` (within 0.2 s).
2. The same run by phase, in fresh processes (medians): interpreter start, the
   imports, numba's set-up on the first call of a cached kernel, scene, time
   loop, Dataset, file, and the interpreter's exit; with the garbage collector
   set up as the program sets it up, and with Python's default.
3. ``--cold``: the README's main command (``... --plot``) with an empty kernel
   cache (a fresh ``NUMBA_CACHE_DIR``), then warm; then a noc-ft run on top of
   the noc cache, then warm.  Reports ``run_compile_time_s`` and the process
   times, and their ratios to the warm runs.

``--python`` selects the interpreter of another environment (say a venv made
by the README's ``pip install .``); its ``avaflow1d`` script is used when it has
one.  Run it from the repository root or anywhere: paths are absolute.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CAP = os.path.join(ROOT, "configs", "parabolic_cap.toml")
BARE = "import numpy, xarray, netCDF4, pint"


def command(python, module=False):
    """The ``avaflow1d`` command of the environment of `python` (``python -m avaflow1d`` if `module`)."""
    script = os.path.join(os.path.dirname(python), "avaflow1d")
    return [script] if os.path.exists(script) and not module else [python, "-m", "avaflow1d"]


def _cpu():
    """User plus system CPU seconds of the waited-for children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(cmd, **kwargs):
    """Run `cmd`; its wall-clock and CPU seconds, and the completed process."""
    start, cpu = time.perf_counter(), _cpu()
    out = subprocess.run(cmd, check=True, **kwargs)
    return time.perf_counter() - start, _cpu() - cpu, out


def paired(cmd_a, cmd_b, pairs=15, cwd=None, env=None):
    """Medians of two commands run as alternating pairs: (wall a, wall b, CPU a, CPU b) in s.

    Wall-clock time is what a user waits; the CPU time (user + system) of each
    process is far less disturbed by other load on the machine.
    """
    a, b = [], []
    for i in range(pairs):
        order = ((cmd_a, a), (cmd_b, b)) if i % 2 == 0 else ((cmd_b, b), (cmd_a, a))
        for cmd, store in order:
            wall, cpu, _ = timed(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=cwd, env=env)
            store.append((wall, cpu))
    med = [statistics.median(col) for col in zip(*a)] + [statistics.median(col) for col in zip(*b)]
    return med[0], med[2], med[1], med[3]


# The phases of `avaflow1d run` in one process: what avaflow1d.cli.main does,
# step by step.  Wall-clock stamps are time.time(), so that the parent can place
# the interpreter's start and exit around them; CPU stamps time.process_time().
_PHASES = r"""
import time
T, C = [time.time()], [time.process_time()]
def stamp():
    T.append(time.time())
    C.append(time.process_time())
import sys, os, gc
program = sys.argv[3] == "program"
if program:   # the collector as the avaflow1d program sets it up (if this version does)
    from avaflow1d import cli
    gc.set_threshold(*getattr(cli, "GC_THRESHOLDS", gc.get_threshold()))
import numpy, xarray, netCDF4
stamp()
import numba
stamp()
from avaflow1d.solvers import kernels
stamp()
# The first call of any cached kernel sets numba up (its typing and target
# registries, a BLAS check that imports scipy.linalg) and loads its code.
kernels.max_speed(numpy.zeros(1), numpy.zeros(1), numpy.zeros((3, kernels.FIELDS, 3)), False, 0.0)
stamp()
from avaflow1d.driver import integrate
from avaflow1d.output.dataset import build_dataset
from avaflow1d.output.io import write_netcdf
from avaflow1d.scene import load_scene
from avaflow1d.solvers import Problem, get_solver
scene = load_scene(sys.argv[1])
stamp()
backend = get_solver(scene.solver.name)(Problem.from_scene(scene), **scene.solver.options)
record = integrate(backend, scene.output.times)
stamp()
ds = build_dataset(scene, backend, record)
stamp()
write_netcdf(ds, sys.argv[2])
stamp()
if program and hasattr(cli, "program"):
    gc.freeze()
print(" ".join(repr(t) for t in T))
print(" ".join(repr(c) for c in C), flush=True)
"""

PHASES = ("interpreter start", "import numpy, xarray, netCDF4", "import numba",
          "import avaflow1d.solvers (and the kernels' dispatchers)", "first kernel call (numba set-up, cache load)",
          "avaflow1d imports and scene", "backend and time loop", "Dataset", "write netCDF",
          "interpreter exit")


def phases(python, repeat=7, program=True, env=None):
    """Medians of each phase of a cap run in fresh processes (see `PHASES`).

    With `program`, the garbage collector is set up as the ``avaflow1d`` program
    sets it up (thresholds, `gc.freeze` before exit); else it is Python's default.

    Returns
    -------
    wall, cpu : dict
        Phase -> wall-clock seconds, and CPU seconds.
    """
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            start, cpu0 = time.time(), _cpu()
            out = subprocess.run([python, "-c", _PHASES, CAP, os.path.join(tmp, "cap.nc"),
                                  "program" if program else "default"],
                                 check=True, capture_output=True, text=True, env=env, cwd=tmp)
            end, cpu = time.time(), _cpu() - cpu0
            wall_stamps, cpu_stamps = ([float(v) for v in line.split()] for line in out.stdout.splitlines())
            walls.append([wall_stamps[0] - start] + [b - a for a, b in zip(wall_stamps, wall_stamps[1:])]
                         + [end - wall_stamps[-1]])
            cpus.append([cpu_stamps[0]] + [b - a for a, b in zip(cpu_stamps, cpu_stamps[1:])]
                        + [cpu - cpu_stamps[-1]])
    return tuple(dict(zip(PHASES, (statistics.median(col) for col in zip(*rows)))) for rows in (walls, cpus))




def _attrs(python, path, env):
    code = ("import json, sys, netCDF4\n"
            "with netCDF4.Dataset(sys.argv[1]) as nc:\n"
            "    print(json.dumps({k: float(nc.getncattr(k)) if k in nc.ncattrs() else float('nan') "
            "for k in ('run_compile_time_s', 'run_wall_time_s')}))\n")
    out = subprocess.run([python, "-c", code, path], check=True, capture_output=True, text=True, env=env,
                         cwd=os.path.dirname(path))
    return json.loads(out.stdout)


def cold(python, exe):
    """First runs with an empty kernel cache against warm ones (README command, then noc-ft)."""
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba-cache"))
        for label, extra in (("noc (README: run ... --plot)", ["--plot"]),
                             ("noc-ft (after noc)", ["--solver", "noc-ft"])):
            entry = {}
            for state in ("cold", "warm"):
                out = os.path.join(tmp, f"{state}.nc")
                wall, cpu, done = timed(exe + ["run", CAP, "-o", out] + extra, capture_output=True,
                                        text=True, cwd=tmp, env=env)
                entry[state] = dict(process_s=wall, process_cpu_s=cpu,
                                    said_compiling="compiling the numerical kernels" in done.stderr,
                                    **_attrs(python, out, env))
            rows[label] = entry
    return rows


def measure(python=sys.executable, module=False, pairs=15, repeat=7, cold_runs=False, say=print):
    """Every measurement of this script; lines go to `say`.

    Returns
    -------
    dict
        ``processes`` and ``processes_cpu``: medians (run, bare_imports, help,
        python_pass) in s, wall clock and CPU; ``phases`` and ``phases_cpu``:
        phase -> s; ``exit_without_freeze`` (and ``_cpu``); with `cold_runs`,
        ``cold``: label -> {"cold": ..., "warm": ...} (see `cold`); ``load``:
        the machine's load average before and after.
    """
    python = os.path.abspath(python) if os.sep in python else shutil.which(python)
    exe = command(python, module)
    # Every child runs in a scratch folder: python -c puts the current folder
    # first on sys.path, and a source checkout there would shadow the install.
    probe = subprocess.run([python, "-c", "import importlib.util as u, avaflow1d; "
                            "print(u.find_spec('dask') is not None, avaflow1d.__file__)"],
                           check=True, capture_output=True, text=True, cwd=tempfile.gettempdir())
    has_dask, package = probe.stdout.split()
    figures = {"python": python, "command": exe, "dask": has_dask == "True", "package": package,
               "load": [os.getloadavg()[0]]}
    say(f"environment: {python} (dask installed: {figures['dask']}; avaflow1d from {package}); "
        f"command: {' '.join(exe)}; load average {figures['load'][0]:.1f} on {os.cpu_count()} cores")
    if exe[0] != python:
        with open(exe[0], encoding="utf-8", errors="replace") as fh:
            if "import main" in fh.read():
                say("   note: this avaflow1d script calls avaflow1d.cli:main, not :program (an install "
                    "older than pyproject.toml's entry point: reinstall to measure the program)")

    with tempfile.TemporaryDirectory() as tmp:
        run = exe + ["run", CAP]
        subprocess.run(run, check=True, capture_output=True, cwd=tmp)   # warm caches
        t_run, t_bare, c_run, c_bare = paired(run, [python, "-c", BARE], pairs, cwd=tmp)
        t_help, t_pass, c_help, c_pass = paired(exe + ["--help"], [python, "-c", "pass"], pairs, cwd=tmp)
    figures["processes"] = dict(run=t_run, bare_imports=t_bare, help=t_help, python_pass=t_pass)
    figures["processes_cpu"] = dict(run=c_run, bare_imports=c_bare, help=c_help, python_pass=c_pass)
    say(f"1. whole processes, medians of {pairs} alternating pairs (wall clock; CPU time)")
    say(f"   avaflow1d run parabolic_cap.toml {t_run:.3f} s, bare imports {t_bare:.3f} s: "
        f"+{t_run - t_bare:.3f} s, ratio {t_run / t_bare:.2f} (target <= +0.6 s); "
        f"CPU {c_run:.3f} s against {c_bare:.3f} s: +{c_run - c_bare:.3f} s")
    say(f"   avaflow1d --help {t_help:.3f} s, python -c pass {t_pass:.3f} s: "
        f"+{t_help - t_pass:.3f} s (target <= +0.2 s); CPU {c_help:.3f} s against {c_pass:.3f} s")

    figures["phases"], figures["phases_cpu"] = phases(python, repeat, program=True)
    unfrozen = phases(python, repeat, program=False)
    figures["exit_without_freeze"] = unfrozen[0]["interpreter exit"]
    figures["exit_without_freeze_cpu"] = unfrozen[1]["interpreter exit"]
    say(f"2. the run by phase (medians of {repeat} fresh processes; wall clock, CPU time)")
    for name, value in figures["phases"].items():
        say(f"   {name:56s} {value:6.3f} s {figures['phases_cpu'][name]:6.3f} s")
    say(f"   {'(interpreter exit, default collector, no gc.freeze)':56s} {figures['exit_without_freeze']:6.3f} s "
        f"{figures['exit_without_freeze_cpu']:6.3f} s")
    say(f"   {'(sum with the default collector)':56s} {sum(unfrozen[0].values()):6.3f} s "
        f"{sum(unfrozen[1].values()):6.3f} s")
    figures["phases_default_gc"], figures["phases_default_gc_cpu"] = unfrozen
    say(f"   {'sum':56s} {sum(figures['phases'].values()):6.3f} s {sum(figures['phases_cpu'].values()):6.3f} s")

    if cold_runs:
        figures["cold"] = cold(python, exe)
        say("3. first runs, empty kernel cache, against warm runs")
        for label, entry in figures["cold"].items():
            c, w = entry["cold"], entry["warm"]
            c["compile_cpu_s"] = c["process_cpu_s"] - w["process_cpu_s"]
            say(f"   {label}: run_compile_time_s {c['run_compile_time_s']:.2f} s (CPU time of the cold "
                f"process less the warm one: {c['compile_cpu_s']:.2f} s), printed the compiling line: "
                f"{c['said_compiling']}; warm: run_compile_time_s {w['run_compile_time_s']:.2f} s, printed: "
                f"{w['said_compiling']}; run_wall_time_s {c['run_wall_time_s']:.3f} s cold, "
                f"{w['run_wall_time_s']:.3f} s warm; process {c['process_s']:.2f} s cold against "
                f"{w['process_s']:.2f} s warm (ratio {c['process_s'] / w['process_s']:.1f})")
    figures["load"].append(os.getloadavg()[0])
    say(f"load average {figures['load'][0]:.1f} before, {figures['load'][1]:.1f} after")
    return figures


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--python", default=sys.executable, help="interpreter of the environment to measure")
    p.add_argument("--module", action="store_true",
                   help="run `python -m avaflow1d` rather than the environment's avaflow1d script")
    p.add_argument("--pairs", type=int, default=15, help="alternating pairs per comparison [15]")
    p.add_argument("--repeat", type=int, default=7, help="fresh processes per phase measurement [7]")
    p.add_argument("--cold", action="store_true", help="also measure first runs with an empty kernel cache")
    p.add_argument("--json", help="also write the figures to this file")
    args = p.parse_args(argv)
    figures = measure(args.python, args.module, args.pairs, args.repeat, args.cold)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(figures, fh, indent=1)
    return figures


if __name__ == "__main__":
    main()
