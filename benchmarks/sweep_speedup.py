"""Sweep speedup: 64 parabolic-cap members (200 cells, t = 8) on 2 local workers against serial.

Prints the wall times and the speedups over the serial sweep (``workers=0``):

* ``warm``: the members run on an already running LocalCluster whose workers
  have imported avaflow1d (``--scheduler``, a cluster serving several sweeps);
* ``cold``: `avaflow1d.sweep` starts and stops its own LocalCluster, so worker
  start-up and imports are included (a few seconds on this size of sweep).

Every sweep writes its output file and parts store, as a real one does.  Serial
and warm runs alternate ``--repeat`` times and the minimum of each is kept, so
that other processes on the machine skew the figure less; the load average is
printed too.  Run::

    python benchmarks/sweep_speedup.py [--members 64] [--cells 200] [--workers 2] [--repeat 2]

The target is a warm speedup of at least 1.6 on 2 otherwise idle cores.  Mind
that Linux with ``sched_autogroup_enabled = 1`` shares the CPU fairly between
sessions, not processes: while a process of another session keeps one core
busy, this whole session (serial or both workers) gets about one core, and the
speedup is about 1 whatever the sweep does.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import pathlib
import tempfile
import time

import avaflow1d

CAP = pathlib.Path(__file__).resolve().parents[1] / "configs" / "parabolic_cap.toml"


def _vary(members):
    # Two axes whose product is `members`: friction angles x cap heights.
    a = 2 ** math.ceil(math.log2(members) / 2)
    b = max(1, members // a)
    return [f"material.basal_friction=20deg:30deg:{a}", f"release.height=0.8:1.2:{b}"]


def _timed(label, client=None, **kwargs):
    """Wall time of one sweep, and the CPU seconds of this process and of each worker."""
    before = client.run(time.process_time) if client is not None else {}
    with tempfile.TemporaryDirectory() as tmp:
        start, cpu = time.perf_counter(), time.process_time()
        ds = avaflow1d.sweep(CAP, output=os.path.join(tmp, "sweep.nc"), progress=False, scheduler=client,
                             **kwargs)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    workers = [t - before[k] for k, t in client.run(time.process_time).items()] if client is not None else []
    bad = int((ds["status"] != "success").sum())
    print(f"  {label:<36} {wall:7.2f} s  ({ds.sizes['member']} members, {bad} not successful; "
          f"load {os.getloadavg()[0]:.2f}; CPU s: this process {cpu:.1f}"
          + "".join(f", worker {w:.1f}" for w in workers) + ")", flush=True)
    return wall, cpu, workers


def _warm_up():
    # What a worker that has served a sweep already holds: the modules and the unit registry.
    import avaflow1d.sweeps  # noqa: F401
    from avaflow1d.units import registry

    avaflow1d.run(CAP, overrides=["domain.cells=50", "output.until=0.5"])
    registry()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=int, default=64)
    p.add_argument("--cells", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repeat", type=int, default=2)
    args = p.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    common = dict(vary=_vary(args.members), overrides=[f"domain.cells={args.cells}"])
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores")
    _warm_up()
    serial, warm = [], []
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        client.run(_warm_up)
        for _ in range(args.repeat):
            serial.append(_timed("serial (workers=0)", workers=0, **common))
            warm.append(_timed(f"running cluster, {args.workers} workers", client=client, **common))
    cold, _, _ = _timed(f"own LocalCluster, {args.workers} workers", workers=args.workers, **common)
    print(f"load average after:  {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    s, w = min(t for t, _, _ in serial), min(t for t, _, _ in warm)
    print(f"serial {s:.2f} s, warm {w:.2f} s, cold {cold:.2f} s")
    print(f"speedup warm: {s / w:.2f}   speedup cold: {s / cold:.2f}   (target >= 1.6)")
    # Load-independent bound: the serial CPU time over the busiest worker's (plus the
    # client's share); what the warm speedup would be on idle cores.
    s_cpu = min(c for _, c, _ in serial)
    bound = min(s_cpu / (max(ws) + c / args.workers) for _, c, ws in warm)
    print(f"CPU-time bound on the warm speedup (idle cores): {bound:.2f}")


if __name__ == "__main__":
    main()
