"""docs/performance.md and its figure, regenerated from real runs by one command:

    python benchmarks/performance_report.py [-o docs] [--quick]

It runs the work-precision ladder of every backend and reconstruction on the cap
and the shock (`avaflow1d.bench.work_precision`, the table `avaflow1d bench`
writes), draws error against wall time, then runs the speed suite
(`benchmarks/speed.py`: the kernel against the C reference, per-step overheads,
whole processes, cost against N, peak memory) and writes the page.  About ten
minutes on 2 cores; ``--quick`` is a smoke version.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)


def _machine():
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numba
    import numpy
    import xarray

    return (f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"numba {numba.__version__}, xarray {xarray.__version__}")


def _pivot(table, problem):
    """Markdown table: one row per case, one column per resolution with 'E (s)'."""
    sel = [i for i in range(table.sizes["run"]) if str(table.problem.values[i]) == problem]
    cells = sorted({int(table.cells.values[i]) for i in sel})
    cases = list(dict.fromkeys((str(table.solver.values[i]), str(table.reconstruction.values[i])) for i in sel))
    head = "| solver | reconstruction | " + " | ".join(f"N = {n}" for n in cells) + " |"
    rows = [head, "|---|---|" + "---|" * len(cells)]
    for solver, recon in cases:
        out = []
        for n in cells:
            hit = [i for i in sel if (str(table.solver.values[i]), str(table.reconstruction.values[i]),
                                      int(table.cells.values[i])) == (solver, recon, n)]
            if not hit:
                out.append("")
                continue
            i = hit[0]
            status = str(table.status.values[i])
            mark = "" if status == "success" else f" ({status})"
            out.append(f"{float(table.error.values[i]):.2e} ({float(table.wall_time.values[i]):.3f} s){mark}")
        # What N counts for this backend (grid cells, or its own material cells).
        counts = {str(table.resolution.values[i]) for i in sel if str(table.solver.values[i]) == solver} \
            if "resolution" in table else set()
        label = f"{solver} (N {counts.pop()})" if counts and counts != {"grid cells"} else solver
        rows.append(f"| {label} | {recon or '-'} | " + " | ".join(out) + " |")
    return "\n".join(rows)


def _equal_error(table, problem, fast, slow, recon, points=4):
    """Wall time of `fast` over `slow` at equal error (log-log interpolation along each
    ladder), at `points` errors spread over the range both reach: [(E, ratio)]."""
    def ladder(solver):
        rows = [(float(table.error.values[i]), float(table.wall_time.values[i]))
                for i in range(table.sizes["run"])
                if (str(table.problem.values[i]), str(table.solver.values[i]), str(table.reconstruction.values[i]),
                    str(table.status.values[i])) == (problem, solver, recon, "success")]
        rows.sort()
        return np.log([e for e, _ in rows]), np.log([w for _, w in rows])

    (ef, wf), (es, ws) = ladder(fast), ladder(slow)
    if len(ef) < 2 or len(es) < 2 or max(ef[0], es[0]) >= min(ef[-1], es[-1]):
        return []
    errors = np.linspace(max(ef[0], es[0]), min(ef[-1], es[-1]), points)
    return [(float(np.exp(e)), float(np.exp(np.interp(e, ef, wf) - np.interp(e, es, ws)))) for e in errors]


def _met(value, ok):
    return f"{value} — {'met' if ok else '**not met**'}"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--output", default=os.path.join(ROOT, "docs"), help="folder of performance.md")
    p.add_argument("--quick", action="store_true", help="coarse ladder and small sizes (a smoke test)")
    args = p.parse_args(argv)

    import speed
    from avaflow1d.bench import work_precision, write_table
    from avaflow1d.plot import plot_work_precision

    folder = os.path.join(args.output, "performance")
    table = work_precision(("cap", "shock"), quick=args.quick, progress=lambda line: print(line, flush=True))
    write_table(table, folder)
    plot_work_precision(table, os.path.join(folder, "work_precision.png"))
    lines = []
    figures = speed.suite(args.quick, say=lambda text="": (print(text, flush=True), lines.append(text)))

    interior = figures["interior"]
    ratios = [t_py / t_c for _, t_py, t_c in interior]
    ft_overhead = figures["overhead"].get("noc-ft", (np.nan, np.nan))[0]
    startup = figures["startup"]
    wall, cpu = startup["processes"], startup["processes_cpu"]
    t_run, t_bare, t_help, t_pass = wall["run"], wall["bare_imports"], wall["help"], wall["python_pass"]
    c_run, c_bare = cpu["run"], cpu["bare_imports"]
    cold = startup.get("cold", {})
    cold_noc = cold.get("noc (README: run ... --plot)")
    cold_ft = cold.get("noc-ft (after noc)")
    scaling = figures["scaling"]
    sizes, times, steps, slope, step_slope = scaling["shock"]
    c_sizes, c_times, c_steps, c_slope, c_step_slope = scaling["cap"]
    rss = figures["rss"]

    md = [
        "# Performance: what accuracy costs in time",
        "",
        "Generated by one command, `python benchmarks/performance_report.py`"
        + (" (**--quick: a smoke run, not the figures of record**)" if args.quick else "")
        + f", on {dt.date.today().isoformat()}:",
        f"{_machine()}.",
        "Timings of whole runs are wall-clock seconds measured in one process, to be read",
        "as ratios; the speed figures are CPU times (see below).  The table behind the",
        "figure: [work_precision.csv](performance/work_precision.csv) and",
        "[work_precision.nc](performance/work_precision.nc) (the format `avaflow1d bench`",
        "writes; `avaflow1d bench -o DIR` makes the same table and plot on its own).",
        "",
        "## Work-precision",
        "",
        "Error E (84) at the final time (the cap at t = 8, the shock at t = 6) against",
        "the wall time of the whole run, every backend and every reconstruction it",
        "offers, over a ladder of resolutions.",
        "",
        "![work-precision](performance/work_precision.png)",
        "",
        "### Parabolic cap (problem 2), E (s)",
        "",
        _pivot(table, "cap"),
        "",
        "### Travelling shock (problem 1), E (s)",
        "",
        _pivot(table, "shock"),
        "",
        "How to read it: at a given error, a point further left is cheaper.  On the cap",
        "noc-ft with central slopes (or central3) reaches errors the captured schemes",
        "do not reach at any resolution of the ladder (their captured margins are first",
        "order), at a higher cost per step.  noc-ft's wall time over noc's at equal",
        "error on the cap (log-log interpolation along each ladder, over the errors both",
        "reach; the target is at most 1/3):",
        "",
        "| reconstruction | E: noc-ft time / noc time |",
        "|---|---|",
        *[f"| {recon} | " + ", ".join(f"{e:.1e}: {r:.2f}" for e, r in wp) + " |"
          for recon in ("central", "mc", "central3") if (wp := _equal_error(table, "cap", "noc-ft", "noc", recon))],
        "",
        "The fine end meets it and the coarse end does not: there both runs take a few",
        "milliseconds, and noc-ft's set-up of the margins and its few microseconds per",
        "step are a large part of that.  The shock has no vacuum margins:",
        "noc-ft runs it as plain noc, and all reconstructions are within a factor of",
        "two of each other.  At each N every backend updates N cells: the Lagrangian",
        "backend N material cells over the release (the same N-cell grid for the",
        "output), the others the N cells of the grid.  Its gradients and margins are exact",
        "for the cap's quadratic h and linear u, so there its error is that of the",
        "leapfrog, O(dt^2) (docs/lagrangian.md).  Its compression viscosity puts the",
        "shock near the exact one, but not on it (the velocity form does not conserve",
        "momentum; docs/lagrangian.md), so its shock error stops falling.  A status",
        "other than success in a cell marks a run that stopped.",
        "",
        "## Speed against the practical limit",
        "",
        "`python benchmarks/speed.py` (`--quick` for a smoke run; `avaflow1d bench --speed`",
        "runs it after the table).  In-process figures are CPU times (`time.process_time`),",
        "which other load on the two cores disturbs far less than wall-clock times; the",
        "whole processes are wall-clock medians of alternating pairs.",
        "",
        "| target | measured |",
        "|---|---|",
        "| interior NOC step within 3x of the C reference per cell update (N >= 4096) | "
        + _met(", ".join(f"N = {n}: {r:.2f}x" for (n, _, _), r in zip(interior, ratios)),
               all(r <= 3 for r in ratios)) + " |",
        "| fixed per-step overhead of noc-ft at N <= 400 at most 20 us | "
        + _met(f"{ft_overhead * 1e6:.0f} us", ft_overhead <= 20e-6) + " |",
        "| `avaflow1d run configs/parabolic_cap.toml` within 0.6 s of bare imports | "
        + _met(f"{t_run:.3f} s against {t_bare:.3f} s: +{t_run - t_bare:.3f} s (CPU time "
               f"{c_run:.3f} s against {c_bare:.3f} s: +{c_run - c_bare:.3f} s)", t_run - t_bare <= 0.6) + " |",
        "| `avaflow1d --help` within 0.2 s of `python -c pass` | "
        + _met(f"{t_help:.3f} s against {t_pass:.3f} s: +{t_help - t_pass:.3f} s", t_help - t_pass <= 0.2) + " |",
        "| first run of the README command (empty kernel cache) compiles in at most 10 s, and says so | "
        + (_met(f"{cold_noc['cold']['run_compile_time_s']:.1f} s ({cold_noc['cold']['compile_cpu_s']:.1f} s "
                f"of CPU), {cold_noc['cold']['run_compile_time_s'] / cold_noc['warm']['process_s']:.1f} "
                f"times a warm run's whole process", cold_noc["cold"]["run_compile_time_s"] <= 10
                and cold_noc["cold"]["said_compiling"])
           if cold_noc else "not measured (--quick)") + " |",
        "| a noc-ft run after it compiles in at most 10 s more | "
        + (_met(f"{cold_ft['cold']['run_compile_time_s']:.1f} s", cold_ft["cold"]["run_compile_time_s"] <= 10)
           if cold_ft else "not measured (--quick)") + " |",
        "| cost against N at fixed CFL: slope 2.0 +- 0.15 | "
        + _met(f"shock: {slope:.2f} over N = {sizes[0]}..{sizes[-1]} (steps {step_slope:.2f})",
               abs(slope - 2.0) <= 0.15)
        + f"; cap: {c_slope:.2f} over N = {c_sizes[0]}..{c_sizes[-1]} (steps {c_step_slope:.2f}) |",
        "| memory as N; peak RSS at 10^6 cells reported | "
        + ", ".join(f"{n:,} cells: {r:.0f} MiB" for n, r in rss) + " |",
        "",
        "Per-step overheads (intercept and slope of CPU time per step against N <= 400):",
        "",
        "| backend | us per step | ns per cell |",
        "|---|---|---|",
    ]
    for solver, (a, b) in figures["overhead"].items():
        md.append(f"| {solver} | {a * 1e6:.1f} | {b * 1e9:.1f} |")
    md += [
        "",
        "### Start-up",
        "",
        "Each phase of `avaflow1d run configs/parabolic_cap.toml` in fresh processes",
        f"(`benchmarks/startup.py`, medians; load average {startup['load'][0]:.1f} on "
        f"{os.cpu_count()} cores): wall-clock time, and CPU time, which other load",
        "disturbs far less.",
        "",
        "| phase | wall s | CPU s | wall s, default collector | CPU s, default collector |",
        "|---|---|---|---|---|",
        *[f"| {k} | {v:.3f} | {startup['phases_cpu'][k]:.3f} | {startup['phases_default_gc'][k]:.3f} | "
          f"{startup['phases_default_gc_cpu'][k]:.3f} |" for k, v in startup["phases"].items()],
        f"| sum | {sum(startup['phases'].values()):.3f} | {sum(startup['phases_cpu'].values()):.3f} | "
        f"{sum(startup['phases_default_gc'].values()):.3f} | {sum(startup['phases_default_gc_cpu'].values()):.3f} |",
        "",
        "The program raises the garbage collector's thresholds (the imports of a run",
        "would have it walk the growing heap hundreds of times) and freezes it before",
        "the interpreter exits (whose collections would walk every object of the",
        "process to free memory the system reclaims anyway); shutdown is otherwise the",
        "normal one.  What a warm run adds to the bare imports is numba: its import,",
        "and the set-up on the first call of a cached kernel (its typing and target",
        "registries, and a BLAS check that imports scipy.linalg); the scene, the time",
        "loop, the Dataset and the file take the rest.  A dimensionless run does not",
        "import pint; scipy.optimize, dask.distributed and matplotlib are not imported",
        "(`tests/test_startup.py`).  With dask installed, xarray imports dask.array to",
        "build any Dataset of in-memory arrays: that is most of the Dataset phase then.",
        "`python benchmarks/startup.py --python VENV/bin/python` measures another",
        "environment (a README install without dask, say).",
        "",
    ]
    if cold:
        md += [
            "### The first run",
            "",
            "First runs with an empty kernel cache (a fresh `NUMBA_CACHE_DIR`) against warm ones",
            "(the compile CPU time counts both processes: the run's and its compile worker's):",
            "",
            "| run | compile s (`run_compile_time_s`) | compile CPU s | said so | warm process s | cold process s |",
            "|---|---|---|---|---|---|",
            *[f"| {label} | {e['cold']['run_compile_time_s']:.2f} | {e['cold']['compile_cpu_s']:.2f} | "
              f"{'yes' if e['cold']['said_compiling'] else 'no'} | {e['warm']['process_s']:.2f} | "
              f"{e['cold']['process_s']:.2f} |" for label, e in cold.items()],
            "",
            "What makes the first run take this long, and what keeps it short:",
            "",
            "- numba's compiler is Python and runs deep in the interpreter's frame stack.",
            "  CPython up to 3.12 keeps frames in 16 KiB chunks and frees a chunk as soon as",
            "  the frame at its start returns (CPython issue gh-142183, fixed in 3.13 and",
            "  3.14 by keeping a spare chunk); a compiler loop whose callee sits on a chunk",
            "  boundary then maps and unmaps memory on every call.  The README's first run",
            "  made about a million `mmap`/`munmap` pairs and page faults, 3 to 4 s of system",
            "  time.  The run is called from a frame large enough to be given a 512 KiB chunk",
            "  of its own (`avaflow1d.compiling.with_stack_room`): about 70,000 page faults",
            "  and 0.2-0.3 s of system time remain, those of any compile.",
            "- numba links a copy of every callee into each caller's code and optimises and",
            "  translates it again, so each level of calls between compiled functions costs",
            "  the whole tree below it once more.  One compiled function holds the loop over",
            "  the two substeps of a step and the substep itself (`kernels.advance`,",
            "  `ft_kernels.ft_advance`); `step` and `substep` are Python calls of it.",
            "- numba compiles one function at a time, but the step's largest pieces are",
            "  independent: with the cache cold, a second process compiles the corrector (and",
            "  noc-ft's margin update) into the on-disk cache while the run's process",
            "  compiles the rest (`avaflow1d.compiling.prebuild`, the plans in",
            "  `avaflow1d/solvers/plans.py`); the step then only links them.  With one core,",
            "  or `AVAFLOW1D_COMPILE_WORKER=0`, a run compiles everything itself.",
            "- Each kernel compiles once: no literal arguments (each would be a",
            "  specialisation of its own), no generic array code (slice assignment,",
            "  `np.where`) in the kernels.",
            "",
        ]
    md += [
        "### Cost against N",
        "",
        "CPU time of whole `noc` runs at fixed CFL (`speed.scaling`):",
        "",
        "| problem | N | steps | CPU s |",
        "|---|---|---|---|",
        *[f"| {p} | {n} | {k} | {t:.3f} |" for p, (ns, ts, ks, _, _) in scaling.items()
          for n, t, k in zip(ns, ts, ks)],
        "",
        "The steps grow as N on both problems (no thin cell at the captured dry front",
        "moves faster than the flow: the velocity bound of `docs/numerics.md`), so the",
        "cost grows as N^2 once the cost per step is that of the cells; on the cap's",
        "smaller grids the fixed cost per step is still a visible part of it, hence a",
        "slope below 2 there.",
        "",
        "### The kernel",
        "",
        "The staggered step is one compiled source, `avaflow1d/solvers/kernels/`",
        "(numba, compiled code cached on disk beside the module; the first run in an",
        "environment compiles what it uses, each function once, and says so).  `noc`",
        "calls it once per step (both substeps and the CFL check between them);",
        "`noc-ft` calls its pieces, with the margin update between them, in a compiled",
        "step of its own (`avaflow1d/solvers/ft_kernels/`).  The C reference",
        "(`benchmarks/c_reference/nt_step.c`, built with `cc -O3 -march=native` at",
        "benchmark time, and checked against `noc` to 1e-12 by",
        "`tests/test_bench.py`) computes the interior step only: minmod, Jacobian",
        "predictor, friction; the kernel's time includes the draining limiter, the",
        "velocity bound, the resting split and the boundary budget.  Two rules made",
        "the compiled loops 2-5 times faster: keep each loop to one concern with the",
        "options tested outside it, and index views so that indices are provably",
        "non-negative (a signed offset costs a wrap-around test that stops",
        "vectorisation).",
        "",
        "### What limits noc-ft",
        "",
        "The margin update of front tracking (velocity fits, wedges, cases I-IV of the",
        "crossing faces, the rest rules, the tidy-up) is compiled into noc-ft's step",
        "(`avaflow1d/solvers/ft_kernels/`, docs/front_tracking.md); what Python does per",
        "step is the driver's bookkeeping and a check whether a margin nears a boundary,",
        "a wall or another body.  The margins work on a handful of cells each, so",
        "noc-ft's cost over noc's is a fixed time per step (the table above) and a",
        "fixed set-up per run, which dominate only on the coarsest grids.",
        "",
        "## Raw output of the speed suite",
        "",
        "```text",
        *lines,
        "```",
        "",
    ]
    path = os.path.join(args.output, "performance.md")
    from avaflow1d.output.io import write_text

    write_text(path, "\n".join(md), suffix=".md")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
