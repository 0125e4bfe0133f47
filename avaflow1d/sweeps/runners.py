"""Running a sweep: its members in this process or on dask.distributed, stored as they finish."""

from __future__ import annotations

import json
import logging
import math
import secrets
import sys

from ..errors import SceneError
from ..progress import ProgressBar
from .assemble import assemble
from .member import member_part, run_member
from .plan import plan_sweep, zipped_keyword
from .store import Store, read_complete

__all__ = ["sweep", "STORED_STATUSES", "MemberProgress"]

#: Statuses that are final: stored in the parts folder and never rerun.
STORED_STATUSES = ("success", "failed", "invalid")


class Serial:
    """Runs members in this process, one after the other."""

    def __init__(self, on_compile=None):
        self.on_compile = on_compile

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, tasks):
        """Yield (index, part, problem) for each task as it finishes (problem: None)."""
        for index, args in tasks:
            yield index, run_member(index, *args, on_compile=self.on_compile), None


class Dask:
    """Runs members on dask.distributed; yields them as they finish.

    Parameters
    ----------
    scheduler : str or dask.distributed.Client or None
        A scheduler's address, a client, or None for a LocalCluster.
    workers : int or None
        Workers of the LocalCluster (default: one per core).
    on_compile : callable, optional
        Handed to every member (a worker that compiles says so on its stderr).
    """

    #: Seconds to wait for a scheduler given by address.
    connect_timeout = 20

    def __init__(self, scheduler, workers, on_compile=None):
        self.scheduler = scheduler
        self.workers = workers
        self.on_compile = on_compile
        self.client = self.cluster = None
        self.futures = []

    def __enter__(self):
        from dask.distributed import Client, LocalCluster   # optional (avaflow1d[distributed])
        from dask.system import CPU_COUNT

        if isinstance(self.scheduler, Client):
            self.client, self.own = self.scheduler, False
            return self
        self.own = True
        if self.scheduler is not None:
            try:
                self.client = Client(self.scheduler, timeout=self.connect_timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SceneError(None, f"cannot reach the dask scheduler at {self.scheduler!r}: {exc}") from None
        else:
            # One thread per worker process: the solvers hold the GIL for much of a step.
            self.cluster = LocalCluster(n_workers=self.workers or CPU_COUNT, threads_per_worker=1,
                                        processes=True, dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        return self

    def __exit__(self, *exc):
        if self.futures:
            self.client.cancel(self.futures)
        self.futures = []
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        return False

    def map(self, tasks):
        """Yield (index, part, problem) as members finish; a lost one has part None and a problem."""
        from dask.distributed import as_completed

        token = secrets.token_hex(4)
        index_of = {}
        for index, args in tasks:
            fut = self.client.submit(run_member, index, *args, on_compile=self.on_compile,
                                     key=f"avaflow1d-member-{index}-{token}", pure=False)
            index_of[fut.key] = index
            self.futures.append(fut)
        for fut in as_completed(self.futures):
            index = index_of[fut.key]
            try:
                part, problem = fut.result(), None
            except Exception as exc:  # a lost worker or a transport error: retried on resume
                part, problem = None, f"{type(exc).__name__}: {exc}"
            fut.release()
            yield index, part, problem
        self.futures = []


def runner(scheduler, workers, stream, on_compile=None):
    """The runner for a scheduler address or client, a number of workers (0: serial), or neither."""
    if workers == 0 and scheduler is None:
        return Serial(on_compile)
    try:
        import dask.distributed  # noqa: F401  (optional: the serial runner does without)
    except ImportError:
        if scheduler is not None:
            raise SceneError(None, "--scheduler needs dask.distributed: pip install 'avaflow1d[distributed]'") \
                from None
        print("avaflow1d: dask.distributed is not installed; running the sweep serially "
              "(pip install 'avaflow1d[distributed]' to run in parallel)", file=stream)
        return Serial(on_compile)
    return Dask(scheduler, workers, on_compile)


class MemberProgress:
    """The sweep's progress bar over members (on a terminal), counting those not successful."""

    def __init__(self, stream):
        self.failed = 0
        self.bar = ProgressBar("sweep ", stream)

    def __call__(self, done, total, status):
        self.failed += status != "success"
        failed = f", {self.failed} not successful" if self.failed else ""
        self.bar.update(done / max(total, 1), lambda: f"{done}/{total} members{failed}", final=done >= total)

    def close(self):
        self.bar.close()


def sweep(scene, vary, zipped=False, scheduler=None, workers=None, output=None, progress=True,
          restart=False, overrides=(), on_compile=None, **deprecated):
    """Run a parameter sweep and return its Dataset.

    Parameters
    ----------
    scene : Scene or str or os.PathLike
        The base scene, or its file.
    vary : mapping or iterable of str
        The varied keys: ``["material.basal_friction=25deg:35deg:11",
        "solver.name=noc,noc-ft"]`` or ``{"material.basal_friction": "25deg:35deg:11",
        "solver.name": ["noc", "noc-ft"]}``; see `expand_values`.  ``domain.*``,
        ``output.*`` and ``scene.units`` cannot be varied (members share one grid
        and one set of output times).
    zipped : bool
        Zip the value lists (equal lengths) instead of taking their Cartesian
        product.  (``zip=`` is the deprecated name of this keyword.)
    scheduler : str or dask.distributed.Client, optional
        Address of a running dask scheduler (``"tcp://host:8786"``) or a client.
    workers : int, optional
        Workers of the LocalCluster started when no scheduler is given (default:
        one per core); 0 runs the members serially in this process.
    output : str or os.PathLike, optional
        netCDF file to write; members are stored as they finish, so a rerun
        resumes (`avaflow1d.sweeps.store`).  Without it nothing is written.
    progress : bool or callable
        True draws a bar over members on a terminal (stderr); a callable is called
        as ``progress(done, total, status)`` after each member is stored.
    restart : bool
        Discard a stored sweep with a different definition instead of refusing.
    overrides : iterable of str
        ``"section.key=value"`` items applied to the base scene first.
    on_compile : callable, optional
        ``on_compile(estimated_seconds)`` when a member's run starts compiling
        kernels (as for `avaflow1d.run`); each member's compile time is its
        ``run_compile_time_s``.

    Returns
    -------
    xarray.Dataset
        Dims ``member``, ``time``, ``x``; the varied keys are coordinates on
        ``member`` (numeric magnitudes in the scene's unit system, angles in
        degrees, with ``units``; strings otherwise); ``status`` and ``message``
        give each member's outcome.

    Raises
    ------
    SceneError
        On a bad definition, or a stored sweep of a different definition.
    """
    zipped = zipped_keyword(zipped, deprecated, "sweep")
    if scheduler is not None and workers is not None:
        raise SceneError(None, "give either a scheduler address or a number of workers, not both")
    plan = plan_sweep(scene, vary, zipped=zipped, overrides=overrides)
    store = Store(output, plan, restart) if output is not None else None
    done = store.open() if store is not None else set()
    if done is None:  # the output already holds this whole sweep
        return read_complete(output)
    n = len(plan.members)
    report = progress if callable(progress) else MemberProgress(sys.stderr) if progress else None
    document = json.loads(plan.scene.to_json())
    times = list(plan.scene.output.times)
    base_dir = plan.base_dir
    tasks = [(i, (document, list(plan.members[i]), times, plan.scene.source, base_dir))
             for i in range(n) if i not in done]
    parts = {}
    count = len(done)
    try:
        with (runner(scheduler, workers, sys.stderr, on_compile) if tasks else Serial()) as members:
            for index, part, problem in members.map(tasks):
                if part is None:
                    part = member_part(index, None, times, "error", problem, math.nan, "{}",
                                       plan.scene.physical)
                status = str(part["status"].values[0])
                if store is not None and status in STORED_STATUSES:
                    store.write(index, part)
                parts[index] = part
                count += 1
                if report is not None:
                    report(count, n, status)
    finally:
        if report is not None and not callable(progress):
            report.close()
    for index in done:
        parts[index] = store.read(index)
    ds = assemble(plan, parts)
    if store is not None:
        store.finish(ds, all(str(s) in STORED_STATUSES for s in ds["status"].values))
    return ds
