"""Speed benchmarks of avaflow1d, as ratios measured in one run.

    python benchmarks/speed.py [--quick] [-o benchmarks/results/speed.txt]

1. Interior NOC step against a C implementation of the same step
   (``c_reference/nt_step.c``, compiled here with the system compiler): time per
   cell update at N = 4096, 16384 and 65536.
2. Fixed per-step overhead at N <= 400 (intercept of time per step against N) for
   every registered backend.
3. Start-up (``benchmarks/startup.py``): whole processes as alternating pairs,
   ``avaflow1d run configs/parabolic_cap.toml`` against a bare
   ``python -c "import numpy, xarray, netCDF4, pint"`` and ``avaflow1d --help``
   against ``python -c pass``; the run by phase; the first run's compile.
4. Cost against N at fixed CFL (slope on log-log, expected 2) and peak RSS at
   N = 1e5 and 1e6 cells.

In-process figures are CPU times (``time.process_time``): another process on the
two cores then slows them far less than it slows wall-clock times.  Whole
processes are wall-clock times, run as alternating pairs.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def build_reference(folder):
    """Compile the C reference; returns the ctypes function or None without a compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    lib = os.path.join(folder, "nt_step.so")
    src = os.path.join(HERE, "c_reference", "nt_step.c")
    subprocess.run([cc, "-O3", "-march=native", "-shared", "-fPIC", src, "-o", lib, "-lm"], check=True)
    f = ctypes.CDLL(lib).nt_step
    d = ctypes.c_double
    p = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    f.argtypes = [ctypes.c_size_t, p, p, p, p, p, p, p, p, d, d, d, d, d]
    f.restype = None
    return f


def _timeit(fn, repeat=7, number=None):
    """Median seconds per call."""
    if number is None:
        start = time.process_time()
        fn()
        once = time.process_time() - start
        number = max(1, int(0.05 / max(once, 1e-9)))
    samples = []
    for _ in range(repeat):
        start = time.process_time()
        for _ in range(number):
            fn()
        samples.append((time.process_time() - start) / number)
    return statistics.median(samples)


def _cap_backend(cells, solver="noc", extra=()):
    from avaflow1d.scene import load_scene
    from avaflow1d.solvers import Problem, get_solver

    scene = load_scene(os.path.join(ROOT, "configs", "parabolic_cap.toml"),
                       [f"domain.cells={cells}", f"solver.name={solver}", *extra])
    backend = get_solver(solver)(Problem.from_scene(scene), **scene.solver.options)
    return backend, backend.initial_state()


def interior_against_c(reference, sizes=(4096, 16384)):
    """Seconds per cell update of Noc's elementary step and of the C reference."""
    rows = []
    for n in sizes:
        backend, state = _cap_backend(n, extra=["solver.reconstruction=minmod"])
        # Advance into a developed flow so every branch is exercised.
        for _ in range(20):
            state = backend.step(state, backend.max_step(state))
        dt = 0.5 * backend.max_step(state)
        t_py = _timeit(lambda: backend._substep(state, dt)) / n
        t_c = np.nan
        if reference is not None:
            h = np.ascontiguousarray(np.concatenate([[0.0], state.h, [0.0]]))
            m = np.ascontiguousarray(np.concatenate([[0.0], state.m, [0.0]]))
            out_h, out_m = np.empty(n + 1), np.empty(n + 1)
            work = [np.empty(n + 2) for _ in range(4)]
            c = backend._coef[0]["centre"]
            beta, drive, resist = float(c.beta_act[2]), float(c.drive[2]), float(c.resist[2])
            t_c = _timeit(lambda: reference(n, h, m, out_h, out_m, *work, dt, backend.dx,
                                            beta, drive, resist)) / n
        rows.append((n, t_py, t_c))
    return rows


def step_overhead(solvers, sizes=(50, 100, 200, 400)):
    """Intercept and slope of seconds per step against N, per backend."""
    out = {}
    for solver in solvers:
        times = []
        for n in sizes:
            backend, state = _cap_backend(n, solver)
            dt = backend.max_step(state)
            state = backend.step(state, dt)
            times.append(_timeit(lambda: backend.step(state, 0.5 * dt)) / backend.steps_per_call())
        slope, intercept = np.polyfit(np.asarray(sizes, float), np.asarray(times), 1)
        out[solver] = (intercept, slope, times)
    return out


#: Problems of the cost-against-N measurement: scene, its end time, resolutions.
SCALING = {
    "shock": ("shock.toml", 6.0, (4000, 8000, 16000, 32000)),
    "cap": ("parabolic_cap.toml", 8.0, (1000, 2000, 4000, 8000)),
}


def scaling(problem, sizes=None):
    """CPU time of whole `noc` runs at fixed CFL against N; slopes on log-log.

    Each step costs a fixed part plus a part per cell, so with steps growing as N
    the cost's slope tends to 2 once the per-cell part dominates.  The shock has
    no vacuum: its largest wave speed, and so its steps, are set by the flow.

    Returns
    -------
    sizes, times, steps, slope of time, slope of steps
    """
    import avaflow1d
    from avaflow1d.scene import load_scene

    config, t_end, ladder = SCALING[problem]
    sizes = sizes or ladder
    times, steps = [], []
    for i, n in enumerate((sizes[0],) + tuple(sizes)):
        scene = load_scene(os.path.join(ROOT, "configs", config),
                           [f"domain.cells={n}", f"output.times=[0,{t_end}]", "solver.name=noc"])
        start = time.process_time()
        ds = avaflow1d.run(scene)
        if i:  # the first run only warms caches
            times.append(time.process_time() - start)
            steps.append(int(ds.attrs["run_steps"]))
    logn = np.log(sizes)
    return (sizes, times, steps, np.polyfit(logn, np.log(times), 1)[0],
            np.polyfit(logn, np.log(steps), 1)[0])


def peak_rss(cells):
    """Peak resident set (MiB) of a process that builds a noc run with `cells` cells and steps it."""
    code = (
        "import resource, sys; sys.path.insert(0, %r)\n"
        "from speed import _cap_backend\n"
        "b, s = _cap_backend(%d)\n"
        "for _ in range(4): s = b.step(s, b.max_step(s))\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    ) % (HERE, cells)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return float(out.stdout.strip())


def suite(quick=False, say=print):
    """Run every measurement; report lines through `say` and return the figures.

    Returns
    -------
    dict
        ``interior``: rows (N, s per cell update of noc, of C); ``overhead``:
        solver -> (s per step, s per cell per step); ``startup``: the figures
        of `startup.measure`; ``scaling``: problem ->
        (sizes, CPU times, steps, slope of time, slope of steps); ``rss``: rows
        (cells, MiB).
    """
    from avaflow1d.solvers import solvers

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        reference = build_reference(tmp)
        sizes = (1024,) if quick else (4096, 16384, 65536)
        say("1. interior NOC step against the C reference (CPU time per cell update)")
        out["interior"] = interior_against_c(reference, sizes)
        for n, t_py, t_c in out["interior"]:
            say(f"   N = {n:6d}: noc {t_py * 1e9:8.2f} ns, C {t_c * 1e9:8.2f} ns, ratio {t_py / t_c:6.2f}"
                " (target <= 3)")
    say("2. fixed per-step overhead (intercept of CPU time per step against N <= 400)")
    out["overhead"] = {}
    for solver, (a, b, times) in step_overhead(list(solvers), (50, 100) if quick else (50, 100, 200, 400)).items():
        out["overhead"][solver] = (a, b)
        say(f"   {solver:10s}: {a * 1e6:8.1f} us per step + {b * 1e9:6.1f} ns per cell"
            + ("  (target for noc-ft: <= 20 us)" if solver == "noc-ft" else ""))
    # Start-up is benchmarks/startup.py's (whole processes, by phase, cold runs).
    if HERE not in sys.path:
        sys.path.insert(0, HERE)
    import startup

    say("3. start-up (benchmarks/startup.py)")
    out["startup"] = startup.measure(pairs=3 if quick else 15, repeat=3 if quick else 7, cold_runs=not quick,
                                     say=lambda line: say("   " + line))
    say("4. cost against N at fixed CFL (noc, CPU time of the whole run)")
    out["scaling"] = {}
    for problem in SCALING:
        sizes = ((200, 400) if quick else None)
        sizes, times, steps, slope, step_slope = scaling(problem, sizes)
        out["scaling"][problem] = (sizes, times, steps, slope, step_slope)
        say(f"   {problem}: " + ", ".join(f"N={n}: {t:.3f} s ({k} steps)" for n, t, k in zip(sizes, times, steps))
            + f"; slope {slope:.2f} (target 2.0 +- 0.15), steps {step_slope:.2f}")
    cells = (10_000, 100_000) if quick else (100_000, 1_000_000)
    out["rss"] = [(n, peak_rss(n)) for n in cells]
    say("   peak RSS: " + ", ".join(f"{n} cells {r:.0f} MiB" for n, r in out["rss"]))
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="small sizes, few repetitions (a smoke test)")
    p.add_argument("-o", "--output", help="also write the report to this file")
    args = p.parse_args(argv)
    lines = []

    def say(text=""):
        print(text, flush=True)
        lines.append(text)

    suite(args.quick, say)
    if args.output:
        os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
