"""The one time loop: output times, step control, failure handling."""

from __future__ import annotations

import math
import os
import time as _time
from dataclasses import dataclass, field

from .errors import SimulationFailed, StepRejected

__all__ = ["run", "integrate", "RunRecord"]

#: A stable step below this fraction of the run's duration means the run is stuck.
_COLLAPSE = 1e-10


@dataclass
class RunRecord:
    """What a run produced.

    Attributes
    ----------
    times : list of float
    observations : list of Observation
    status : {"success", "failed"}
    message : str
    steps, rejected : int
        Elementary steps taken, and steps retried with a smaller dt.
    wall_time : float
        Seconds spent in the time loop, less any spent compiling kernels.
    compile_time : float
        Seconds spent compiling kernels (the first run in an environment).
    last_good : bool
        True when the final entry is the last good state of a failed run rather
        than a requested output time.
    budget : Budget or None
        The mass budget of the boundaries (None when it was not kept).
    stop_reason : {"end", "rest", "t_max", "failed"}
        Why the run stopped: its last output time, at rest (``until = "rest"``),
        at the safety end time without coming to rest, or a failure.
    rest_time : float
        With ``until = "rest"``: since when every velocity has been exactly zero
        (NaN if the run did not come to rest).
    rest_span : float or None
        The span rest had to last (``output.rest_span``), None without ``until = "rest"``.
    """

    times: list = field(default_factory=list)
    observations: list = field(default_factory=list)
    status: str = "success"
    message: str = ""
    steps: int = 0
    rejected: int = 0
    wall_time: float = 0.0
    compile_time: float = 0.0
    last_good: bool = False
    budget: object = None
    stop_reason: str = "end"
    rest_time: float = math.nan
    rest_span: float | None = None

    def attributes(self, final_mass):
        """Global Dataset attributes of the budget and of why the run stopped."""
        from .budget import budget_attributes

        attrs = {"run_stop_reason": self.stop_reason}
        if self.rest_span is not None:
            attrs["run_rest_span"] = float(self.rest_span)
            attrs["run_rest_time"] = float(self.rest_time)
        if self.budget is not None:
            attrs.update(budget_attributes(self.budget, final_mass))
        return attrs


def integrate(backend, times, progress=None, *, budget=True, rest_span=None, on_step=None,
              on_compile=None):
    """Advance `backend` through the output `times`, landing on each exactly.

    Parameters
    ----------
    backend : Backend
    times : sequence of float
        Increasing output times (>= 0).  With `rest_span` the last one is the
        safety end time.
    progress : callable, optional
        Called as ``progress(t, t_end)`` after every step.
    budget : bool
        Keep the mass budget of the boundaries after every step and stop the run
        on a crossing the boundary rule forbids (`avaflow1d.budget`).
    rest_span : float, optional
        Stop once every velocity has been exactly zero (`Backend.at_rest`) for
        this long, and record the state there (the deposit).
    on_step : callable, optional
        Called as ``on_step(state, t)`` with the initial state and after every
        accepted step (per-step accumulators, `avaflow1d.output.peaks.Peaks`).
    on_compile : callable, optional
        Called as ``on_compile(estimated_seconds)`` when the run starts compiling
        kernels (`avaflow1d.compiling`).

    Returns
    -------
    RunRecord
        On failure its status is ``"failed"`` and it holds every output reached
        plus the last good state.
    """
    from .compiling import CompileClock, prebuild, with_stack_room

    def compile_and_integrate(clock):
        # A backend-like object without kernels need not define compile_plan.
        plan = getattr(backend, "compile_plan", None)
        prebuild(plan() if plan is not None else None, clock)
        return _integrate(backend, times, progress, clock, budget, rest_span, on_step)

    with CompileClock(on_compile) as clock:
        record = with_stack_room(compile_and_integrate, clock)
    record.compile_time = clock.seconds
    return record


def _integrate(backend, times, progress, clock, budget, rest_span, on_step):
    from .budget import Budget

    record = RunRecord(rest_span=rest_span)
    state = backend.initial_state()
    t = 0.0
    start = _time.perf_counter()
    compiled = clock.seconds
    t_end = times[-1]
    resting = rest_span is not None
    rest_since = None
    stopped = False
    try:
        backend.check(state, t)
        if budget:
            record.budget = Budget.of(backend, state)
        if resting and backend.at_rest(state):
            rest_since = 0.0
        if on_step is not None:
            on_step(state, t)
        for t_out in times:
            while t < t_out:
                goal = t_out if rest_since is None else min(t_out, rest_since + rest_span)
                remaining = goal - t
                dt_max = backend.max_step(state)
                if not dt_max > _COLLAPSE * t_end:
                    raise SimulationFailed(
                        f"the time step collapsed to {dt_max:.3g} at t = {t:.6g} "
                        f"(a cell closing up or a runaway speed)", time=t
                    )
                while True:
                    # Equal steps to the output time, never longer than the stable one.
                    n = max(1, math.ceil(remaining / dt_max * (1.0 - 1e-12)))
                    dt = remaining / n
                    try:
                        new = backend.step(state, dt)
                        break
                    except StepRejected as rej:
                        record.rejected += 1
                        if not rej.dt_max < dt or record.rejected > 1000:
                            raise SimulationFailed(
                                f"step control failed at t = {t:.6g}: {rej.reason}", time=t
                            ) from None
                        dt_max = rej.dt_max
                t_new = goal if n == 1 else t + dt
                backend.check(new, t_new)
                if record.budget is not None:
                    record.budget.update(*backend.boundary_volumes(new), t_new)
                state, t = new, t_new
                if on_step is not None:
                    on_step(state, t)
                record.steps += backend.steps_per_call()
                if progress is not None:
                    progress(t, t_end)
                if resting:
                    if not backend.at_rest(state):
                        rest_since = None
                    elif rest_since is None:
                        rest_since = t
                    if rest_since is not None and t >= rest_since + rest_span:
                        stopped = True
                        break
            if stopped and t < t_out:
                break
            record.times.append(t_out)
            record.observations.append(backend.observe(state))
            if stopped:
                break
        if stopped:
            if record.times[-1] != t:
                record.times.append(t)
                record.observations.append(backend.observe(state))
            record.stop_reason, record.rest_time = "rest", rest_since
            record.message = (f"at rest (every velocity exactly 0) since t = {rest_since:.6g}; "
                              f"stopped after a rest span of {rest_span:.6g}")
        elif resting:
            record.stop_reason = "t_max"
            record.message = (f"not at rest by the safety end time t = {t_end:.6g}"
                              + ("" if rest_since is None else
                                 f" (every velocity 0 since t = {rest_since:.6g}, less than the "
                                 f"rest span {rest_span:.6g})"))
    except SimulationFailed as exc:
        record.status = "failed"
        record.stop_reason = "failed"
        record.message = str(exc)
        if not record.times or record.times[-1] != t:
            record.times.append(t)
            record.observations.append(backend.observe(state))
            record.last_good = True
    record.wall_time = _time.perf_counter() - start - (clock.seconds - compiled)
    return record


def run(scene, solver=None, *, overrides=(), progress=None, on_compile=None, raise_on_failure=True,
        **options):
    """Run a scene and return its CF-annotated Dataset.

    Parameters
    ----------
    scene : Scene or str or os.PathLike
        A validated scene, or the path of a scene file.
    solver : str or Backend subclass, optional
        Overrides ``[solver] name``.  With a scene file the name is applied as an
        override, so the file's options are validated for that solver; with a
        `Scene`, options the new backend does not take are dropped.
    overrides : iterable of str
        ``"section.key=value"`` items applied when `scene` is a path.
    progress : callable, optional
        ``progress(t, t_end)`` after every step.
    on_compile : callable, optional
        ``on_compile(estimated_seconds)`` when the run starts compiling kernels
        (the first run in an environment); the time spent compiling is
        ``attrs["run_compile_time_s"]``, not part of ``run_wall_time_s``.
    raise_on_failure : bool
        If True (default) a blown-up run raises `SimulationFailed`, whose
        `dataset` holds everything computed before the failure; if False the
        Dataset is returned with ``attrs["run_status"] == "failed"``.
    **options
        Backend options as bare magnitudes; they override the scene's.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    SceneError
        If the backend refuses the scene (`Backend.refuse`).
    SimulationFailed
        See `raise_on_failure`.
    """
    from .errors import SceneError
    from .output.dataset import build_dataset
    from .output.peaks import Peaks
    from .scene import load_scene
    from .solvers import Problem, get_solver

    if isinstance(scene, (str, os.PathLike)):
        overrides = list(overrides)
        if isinstance(solver, str):
            # As an override, so that the file's solver options are validated
            # for this solver (and its own options are kept).
            overrides.append(f"solver.name={solver}")
        scene = load_scene(scene, overrides)
    backend_cls = get_solver(solver if solver is not None else scene.solver.name)
    scene_options = dict(scene.solver.options)
    if backend_cls.name != scene.solver.name:
        scene_options = {k: v for k, v in scene_options.items() if k in backend_cls.option_names()}
    options = {**scene_options, **options}
    reason = backend_cls.refuse(scene, backend_cls.resolve_options(options))
    if reason:
        raise SceneError("solver.name", f"{backend_cls.name!r} refuses this scene: {reason}")
    backend = backend_cls(Problem.from_scene(scene), **options)
    peaks = Peaks(backend)
    record = integrate(backend, scene.output.times, progress, rest_span=scene.output.rest_span,
                       on_step=peaks, on_compile=on_compile)
    ds = build_dataset(scene, backend, record, peaks=peaks)
    if record.status != "success" and raise_on_failure:
        raise SimulationFailed(record.message, time=record.times[-1], dataset=ds)
    return ds
