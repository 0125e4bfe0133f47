"""The validation report, regenerated from real runs by one command:

    python benchmarks/validation_report.py [-o docs/validation]

It writes ``report.md`` and its figures: Table I side by side with the paper
(noc-ft and the Lagrangian columns, from ``table1.py`` and ``table1_lagrangian.py``),
the travelling shock against the exact solution, problem 3 with its figures, the
work-precision plot (a quick ladder) and the results of the hard-case suite.  A few
minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
V = -0.50741585


def _script(name, *args):
    out = subprocess.run([sys.executable, os.path.join(HERE, name), *args], capture_output=True,
                         text=True, check=True, cwd=ROOT)
    return out.stdout.rstrip()


def shock_section(folder):
    import avaflow1d
    from avaflow1d.plot import plot_profiles

    rows = ["| N | reconstruction | shock at t = 6 - (24 + 6V), cells | cells in the rise 0.33-0.87 | min h - 0.3 | max h - 0.9 |",
            "|---|---|---|---|---|---|"]
    for cells in (90, 360):
        for recon in ("minmod", "mc", "weno2", "weno3"):
            ds = avaflow1d.run(os.path.join(ROOT, "configs", "shock.toml"),
                               overrides=[f"domain.cells={cells}", f"solver.reconstruction={recon}"])
            h, x = ds.h.sel(time=6.0).values, ds.x.values
            j = np.flatnonzero(h > 0.6)[0]
            pos = x[j - 1] + (0.6 - h[j - 1]) / (h[j] - h[j - 1]) * (x[1] - x[0])
            rows.append(f"| {cells} | {recon} | {(pos - 24 - 6 * V) / (x[1] - x[0]):+.3f} | "
                        f"{np.count_nonzero((h > 0.33) & (h < 0.87))} | {h.min() - 0.3:.1e} | {h.max() - 0.9:.1e} |")
            if cells == 360 and recon == "minmod":
                plot_profiles(ds, os.path.join(folder, "shock.png"))
    return "\n".join(rows) + "\n\n![shock, minmod, 360 cells](shock.png)\n"


def runout_section(folder):
    import avaflow1d
    from avaflow1d.plot import plot_profiles, plot_xt

    times = [0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0, 21.0, 24.0, 27.0, 30.0, 60.0]
    rows = ["| solver | front at t = 27 | max abs u at t = 30 | max abs u where zeta <= delta, t = 60 | "
            "max abs change of h where zeta <= delta, t = 30 to 60 | relative L1 change of h, 30 to 60 | mass |",
            "|---|---|---|---|---|---|---|"]
    for solver in ("noc", "noc-ft"):
        ds = avaflow1d.run(os.path.join(ROOT, "configs", "runout.toml"), solver=solver,
                           overrides=[f"output.times={times}"])
        rest = ds.zeta.values <= 30.0 + 1e-12
        a, b = ds.h.sel(time=30.0).values, ds.h.sel(time=60.0).values
        mass = ds.mass - ds.mass[0] - ds.mass_inflow_left - ds.mass_inflow_right
        rows.append(f"| {solver} | {float(ds.x_front.sel(time=27.0)):.3f} | "
                    f"{np.abs(ds.u.sel(time=30.0).values).max():.2e} | "
                    f"{np.abs(ds.u.sel(time=60.0).values[rest]).max():.2e} | {np.abs(b - a)[rest].max():.2e} | "
                    f"{np.abs(b - a).sum() / a.sum():.2e} | {float(abs(mass).max() / ds.mass[0]):.1e} |")
        plot_profiles(ds.sel(time=[t for t in times if t <= 27.0]), os.path.join(folder, f"runout_{solver}.png"))
        plot_xt(ds, os.path.join(folder, f"runout_{solver}_xt.png"))
    figs = "\n".join(f"![problem 3, {s}](runout_{s}.png)\n![x-t, {s}](runout_{s}_xt.png)" for s in ("noc", "noc-ft"))
    return "\n".join(rows) + "\n\n" + figs + "\n"


def work_precision_section(folder):
    from avaflow1d.bench import work_precision, write_table
    from avaflow1d.plot import plot_work_precision

    table = work_precision(("cap",), quick=True)
    write_table(table, folder)
    plot_work_precision(table, os.path.join(folder, "work_precision.png"))
    return ("Quick ladder (the full one: `avaflow1d bench`); table in `work_precision.csv`.\n\n"
            "![work-precision](work_precision.png)\n")


def hard_cases_section():
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "tests/test_hard_cases.py", "tests/test_runout.py", "-k", "not hundred", "-rA"],
                         capture_output=True, text=True, cwd=ROOT)
    lines = [l for l in out.stdout.splitlines() if l.startswith(("PASSED", "FAILED", "XFAIL", "SKIPPED", "ERROR"))]
    summary = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else "(no output)"
    return "```text\n" + "\n".join(lines) + f"\n{summary}\n```\n"


def main(argv=None):
    p = argparse.ArgumentParser(description="Regenerate the validation report.")
    p.add_argument("-o", "--output", default=os.path.join(ROOT, "docs", "validation"))
    args = p.parse_args(argv)
    folder = args.output
    os.makedirs(folder, exist_ok=True)
    start = time.perf_counter()
    import avaflow1d

    parts = [
        "# Validation report",
        "",
        f"Generated {dt.date.today().isoformat()} by `python benchmarks/validation_report.py` "
        f"(avaflow1d {avaflow1d.__version__}); every figure comes from a run made by that command.",
        "",
        "## Table I: the parabolic cap (problem 2, docs/theory.md), noc-ft",
        "", "```text", _script("table1.py"), "```", "",
        "## Table I: the Lagrangian columns",
        "", "```text", _script("table1_lagrangian.py"), "```", "",
        "## Travelling shock (problem 1), noc, CFL 0.45, against the exact shock", "", shock_section(folder),
        "## Problem 3: cap to run-out, 180 cells, CFL 0.4", "", runout_section(folder),
        "## Work and precision", "", work_precision_section(folder),
        "## Hard-case suite (the 10^5-step runs are in the test suite)", "", hard_cases_section(),
    ]
    parts.append(f"\n(regenerated in {time.perf_counter() - start:.0f} s)\n")
    from avaflow1d.output.io import write_text

    path = os.path.join(folder, "report.md")
    write_text(path, "\n".join(parts), suffix=".md")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
