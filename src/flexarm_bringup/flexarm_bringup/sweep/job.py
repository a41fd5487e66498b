"""One sweep row, run where it is sent (a Dask worker or this process).

:func:`run_row` takes plain data (the parsed model file, the row's settings)
so that a worker on another machine needs the installed project but not the
spec's files. Each worker process keeps what does not change between rows in
a cache keyed by the model variant (:class:`Context`): the mechanism built
once, its rigid variant, plan tables, gain schedules and static targets; a
row that repeats a model variant only runs its loop. The numba kernels come
from their on-disk cache (next to the sources); :func:`kernel_stats` counts
what the process loaded from the cache and what it had to compile, and every
row records it.

The loop is the study's (:class:`flexarm_bringup.study.Study`):
:func:`~flexarm_bringup.closed_loop.run_closed_loop` over the planner table,
the simulator core and the PD core, lock-step, ROS-free, and the figures of
merit of :func:`flexarm_bringup.report.run_metrics`.
"""
import os
import socket
import time
import traceback
import uuid
from collections import OrderedDict

import numpy as np

from .spec import SETTINGS, SIMULATE_SETTINGS, canonical, split_settings

#: Model variants kept per worker process (least recently used dropped first).
CACHE_SIZE = 8
_CACHE = OrderedDict()
#: Counts of this process (model builds: how often a mechanism was built from data).
STATS = {"model_builds": 0, "rows": 0}


def kernel_stats():
    """Numba kernels of this process: signatures loaded from the disk cache and compiled.

    Returns
    -------
    dict
        ``kernel_cache_hits`` (signatures loaded from the cache) and
        ``kernel_compiles`` (signatures compiled here: a cache miss).
    """
    from numba.core.registry import CPUDispatcher
    from flexarm_model import kernels
    hits = misses = 0
    for obj in vars(kernels).values():
        if isinstance(obj, CPUDispatcher):
            st = obj.stats
            hits += sum(st.cache_hits.values())
            misses += sum(st.cache_misses.values())
    return {"kernel_cache_hits": int(hits), "kernel_compiles": int(misses)}


class Context:
    """What rows of one model variant share in a worker process."""

    def __init__(self, model_data, model_overrides, source):
        from flexarm_model.modelfile import build
        from flexarm_model.overrides import apply_overrides
        self.data = apply_overrides(model_data, model_overrides, source)
        self.source = source
        self.mech = build(self.data, source)
        STATS["model_builds"] += 1
        self._rigid = None
        self._tables, self._schedules, self._y_s = {}, {}, {}

    def plant(self, kind):
        if kind == "flexible":
            return self.mech
        if self._rigid is None:
            from ..variants import rigid_data
            from flexarm_model.modelfile import build
            self._rigid = build(rigid_data(self.data), f"{self.source} (rigid variant)")
            STATS["model_builds"] += 1
        return self._rigid

    def table(self, task, rate_hz):
        from flexarm_model.plan_table import plan_table
        from flexarm_model.timebase import period_ns
        key = (canonical(task), rate_hz)
        if key not in self._tables:
            self._tables[key] = plan_table(self.mech, task, period_ns(rate_hz))
        return self._tables[key]

    def schedule(self, tkey, table, gains, n_points, beta, ratio):
        key = (tkey, gains, n_points, beta, ratio)
        if key not in self._schedules:
            if gains == "fixed":
                from ..variants import fixed_gains_at
                s = fixed_gains_at(self.mech, table, 0.0, beta, ratio)
            else:
                from flexarm_control.core import validate_settings
                from flexarm_model.schedule import gain_schedule
                validate_settings(n_points, beta)
                s = gain_schedule(self.mech, table, n_points=int(n_points),
                                  beta=float(beta), bandwidth_ratio=float(ratio))
            self._schedules[key] = s
        return self._schedules[key]

    def static_target(self, key, plant, mech, data):
        from ..metrics import static_target
        k = (key, plant)
        if k not in self._y_s:
            self._y_s[k] = static_target(mech, data.t, data.e0)
        return self._y_s[k]


def context(model_data, model_overrides, source):
    """The cached :class:`Context` of a model variant (built on first use in this process)."""
    key = canonical([model_data, model_overrides])
    ctx = _CACHE.get(key)
    if ctx is None:
        ctx = Context(model_data, model_overrides, source)
        _CACHE[key] = ctx
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return ctx


def resolve(settings, mech_task):
    """Full settings of a row: defaults of :data:`SETTINGS` under the row's, and its task."""
    from flexarm_model.overrides import set_path
    model_ov, task_ov, other = split_settings(settings)
    s = {path: default for path, (default, _) in SETTINGS.items()}
    s.update(other)
    task = {"task": dict(mech_task or {})}
    for path, v in task_ov.items():
        set_path(task, path, v)
    return model_ov, task["task"], s


def force_limits(value, mech):
    if value is None:
        return None
    if isinstance(value, dict):
        return [float(value.get(n, np.inf)) for n in mech.input_names]
    if isinstance(value, list):
        return [float(v) for v in value]
    return [float(value)] * mech.n_m


def closed_loop_metrics(model_data, settings, source="<model>", steps=None):
    """Run the closed loop of one row; its metrics (dict, as ``flexarm study``'s rows).

    ``steps``: stop after this many control periods and return None (a warm-up).
    """
    from flexarm_control.core import PDCore
    from flexarm_model.timebase import period_ns, to_ns
    from flexarm_sim.core import SimCore, initial_state
    from ..closed_loop import run_closed_loop
    from ..metrics import RunData, run_metrics
    from flexarm_model.plan_table import task_disturbance
    model_ov, _, _ = split_settings(settings)
    ctx = context(model_data, model_ov, source)
    _, task, s = resolve(settings, ctx.mech.task)
    t0 = time.monotonic()
    rate = float(s["loop.rate_hz"])
    table = ctx.table(task, rate)
    mech = ctx.plant(s["plant"])
    sched = ctx.schedule(canonical([task, rate]), table, s["controller.gains"],
                         s["controller.n_points"], float(s["controller.beta"]),
                         float(s["controller.bandwidth_ratio"]))
    state0, u_init = initial_state(mech, table.e[0], task_disturbance(mech, task))
    sim = SimCore(mech, period_ns(rate), state0, u_init,
                  force_limit=force_limits(s["loop.force_limit"], mech),
                  substeps=s["loop.substeps"], method=s["loop.integrator"])
    end_ns = table.end_ns + to_ns(float(s["loop.tail_s"]))
    if steps is not None:
        run_closed_loop(sim, PDCore(table, sched), table, min(end_ns, steps * period_ns(rate)),
                        feedforward=bool(s["controller.feedforward"]))
        return None
    hist = run_closed_loop(sim, PDCore(table, sched), table, end_ns,
                           feedforward=bool(s["controller.feedforward"]))
    data = RunData.from_history(hist, table)
    y_s = ctx.static_target(canonical([task, rate, s["loop.tail_s"]]), s["plant"], mech, data)
    m = run_metrics(data, mech, table.end_ns / 1e9, float(s["metrics.band_m"]),
                    float(s["metrics.window_s"]), y_s=y_s,
                    track_from_s=float(s["metrics.track_from_s"]))
    m["wall_s"] = time.monotonic() - t0
    m["substeps"] = sim.substeps
    return m


def simulate_metrics(model_data, settings, source="<model>", steps=None):
    """Simulate one row's model variant (``flexarm simulate``); its metrics (dict).

    The settings ``simulate.*`` (:data:`~flexarm_bringup.sweep.spec.SIMULATE_SETTINGS`)
    are the command's options; the model file's own ``drives`` (swept by path like any
    model field) drive the actuators. The metrics are the command's ``--json`` figures:
    ``max_tip_deflection``, ``extrema.<output>.<component>.{min, t_min, max, t_max,
    max_abs, t_max_abs}``, ``outputs_final``, ``q_final.<coordinate>``, ``t_final``,
    ``nfev`` and the solver statistics, ``wall_time_s`` and ``real_time_factor``.
    ``steps``: a warm-up (a short run that loads the kernels); returns None.
    """
    from flexarm_model.response import simulate_model
    model_ov, _, _ = split_settings(settings)
    ctx = context(model_data, model_ov, source)
    s = {path: default for path, (default, _) in SIMULATE_SETTINGS.items()}
    s.update({k: v for k, v in settings.items() if k in SIMULATE_SETTINGS})
    t_end = float(s["simulate.t_end"])
    run = simulate_model(ctx.mech, t_end * 1e-4 if steps is not None else t_end,
                         from_rigid=bool(s["simulate.from_rigid"]),
                         drive_mode=s["simulate.drive"], method=s["simulate.method"],
                         rtol=float(s["simulate.rtol"]), atol=float(s["simulate.atol"]),
                         rate_scale=float(s["simulate.rate_scale"]),
                         newton_tol=float(s["simulate.newton_tol"]),
                         samples=int(s["simulate.samples"]), warm_up=False)
    if steps is not None:
        return None
    m = {k: v for k, v in run.summary.items() if k in SIMULATE_METRICS}
    m.update(m.pop("solver_stats", {}))
    return m


#: The parts of :func:`flexarm_model.response.simulate_model`'s summary a row records.
SIMULATE_METRICS = ("integrator", "t_final", "q_final", "outputs_final", "tip_final",
                    "max_tip_deflection", "extrema", "nfev", "solver_stats", "wall_time_s",
                    "real_time_factor")

JOBS = {"closed_loop": closed_loop_metrics, "simulate": simulate_metrics}


def warm_up(job, model_data, settings, source="<model>"):
    """Load (or, with a cold cache, compile once) the kernels a row uses: a few steps of it.

    Run on one worker per host before the rows are sent, so that the workers of a host
    do not compile the same kernels side by side. Returns :func:`kernel_stats` and the
    host.
    """
    settings = dict(settings)
    settings["controller.n_points"] = 1          # the same kernels, one linearization
    try:
        JOBS[job](model_data, settings, source, steps=3)
    except Exception:       # noqa: BLE001 (the row itself will report it)
        pass
    return {"host": socket.gethostname(), **kernel_stats()}


def run_row(job, model_data, row, settings, source="<model>"):
    """Run one row and return its record (never raises for a row's own failure).

    Parameters
    ----------
    job : str
        ``closed_loop`` or ``simulate`` (:data:`JOBS`).
    model_data : dict
        The parsed model file.
    row : dict
        :meth:`flexarm_bringup.sweep.spec.Row.to_dict`.
    settings : dict
        The row's full settings (path -> value).

    Returns
    -------
    dict
        ``row`` (the input), ``status`` ('ok' or 'error'), ``error`` (one line,
        or None), ``metrics`` (dict or None), and where and how it ran:
        ``worker`` (host:pid), ``run_uid`` (unique per execution), ``cpu_s``,
        ``wall_s``, ``model_builds`` and the kernel counts of
        :func:`kernel_stats` in this process so far.
    """
    t0, c0 = time.monotonic(), time.process_time()
    status, error, metrics = "ok", None, None
    try:
        metrics = JOBS[job](model_data, settings, source)
    except Exception as exc:       # a failing row is recorded, the sweep goes on
        status = "error"
        error = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        tb = traceback.extract_tb(exc.__traceback__)
        if tb and not isinstance(exc, ValueError):
            error += f" (at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno})"
    STATS["rows"] += 1
    rec = {"row": row, "status": status, "error": error, "metrics": metrics,
           "worker": f"{socket.gethostname()}:{os.getpid()}", "run_uid": uuid.uuid4().hex,
           "cpu_s": time.process_time() - c0, "wall_s": time.monotonic() - t0,
           "model_builds": STATS["model_builds"], "worker_rows": STATS["rows"]}
    rec.update(kernel_stats())
    return rec
