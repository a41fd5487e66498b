"""``flexarm study``: comparisons of the paper's task, run in-process (ROS-free).

Each case runs the closed loop of the same three cores that the ROS nodes
wrap (:mod:`flexarm_bringup.closed_loop`: planner table, simulator core,
PD core), lock-step in one Python loop, which is bit-for-bit what
``flexarm run`` does through ROS (test/bringup/test_closed_loop.py checks that) but without the
message overhead, so the whole study takes a couple of minutes.

Cases (one table row each; the baseline is the paper's set-up: flexible
plant, gains scheduled at 13 linearizations, feed-forward u0, beta = 0.8):

* plant: flexible (baseline) versus rigid -- the same model with every
  flexible deformation made rigid, driven by the same controller (gains
  designed on the flexible model);
* gains: scheduled (baseline) versus fixed -- gains of one linearization at
  the start configuration A (at rest) held for the whole motion;
* feed-forward u0 (INVDYN) on (baseline) versus off (u = du only);
* 1, 5, 13 (baseline) and 25 linearizations;
* beta 0.7, 0.8 (baseline) and 0.9;
* controller: the PD (baseline), LQR and LQG with the default weights of
  :mod:`flexarm_control.designs` (the LQG row with seeded sensor noise of the
  standard deviations its filter assumes, :data:`LQG_NOISE`), and the PD in servo drives (eq. 19 evaluated
  inside the integration, :mod:`flexarm_model.servo`) on the model's pure force
  sources (plant ``pure``: every ``drive_inertia`` removed; its own plan u0 and
  gain schedule, since both depend on the drive inertias).

Every case starts from the task's initial disturbance. The figures of merit
are those of :func:`flexarm_bringup.report.run_metrics`.
"""
import json
import time
from pathlib import Path


from flexarm_control.core import PDCore, build_controller, build_schedule
from flexarm_control.designs import (DEFAULT_POS_NOISE, DEFAULT_RATE_NOISE, DEFAULT_TIP_NOISE,
                                     settings_for)
from flexarm_model.defaults import BETA, N_POINTS, RATE_HZ, TAIL_S
from flexarm_model.timebase import period_ns, to_ns
from flexarm_model.plan_table import plan_table, task_disturbance  # noqa: F401 (re-exported)
from flexarm_sim.core import SensorNoise, SimCore, initial_state

from .closed_loop import run_closed_loop
from .variants import (FixedGains, fixed_gains_at, model_data, pure_variant,  # noqa: F401
                       rigid_data, rigid_variant)
from .metrics import RunData, run_metrics, static_target
from .outputs import jsonable


class Case:
    """One variant of the task: label, group and the settings that differ from the baseline."""

    def __init__(self, key, group, label, plant="flexible", gains="scheduled",
                 feedforward=True, n_points=N_POINTS, beta=BETA, controller="pd", noise=None):
        self.key, self.group, self.label = key, group, label
        self.plant, self.gains, self.feedforward = plant, gains, feedforward
        self.n_points, self.beta, self.controller = n_points, beta, controller
        self.noise = None if noise is None else tuple(float(v) for v in noise)

    def settings(self):
        return {"plant": self.plant, "gains": self.gains, "feedforward": self.feedforward,
                "n_points": self.n_points, "beta": self.beta, "controller": self.controller,
                "sensor_noise_std": self.noise, "noise_seed": NOISE_SEED}


#: Sensor noise of the LQG row (std of positions, velocities, tip): what its filter assumes
#: (flexarm_control.designs' default R_N), seeded with NOISE_SEED.
LQG_NOISE = (DEFAULT_POS_NOISE, DEFAULT_RATE_NOISE, DEFAULT_TIP_NOISE)
NOISE_SEED = 0

BASELINE = Case("baseline", "baseline", "flexible, scheduled (13), u0, beta 0.8")

#: (group, [cases]) in table order; "baseline" rows reuse the baseline run.
CASES = [
    ("plant", [Case("plant_flexible", "plant", "flexible (baseline)"),
               Case("plant_rigid", "plant", "rigid", plant="rigid")]),
    ("gains", [Case("gains_scheduled", "gains", "scheduled, 13 points (baseline)"),
               Case("gains_fixed", "gains", "fixed, designed at A", gains="fixed")]),
    ("feed-forward", [Case("ff_on", "feed-forward", "with u0 (baseline)"),
                      Case("ff_off", "feed-forward", "without u0", feedforward=False)]),
    ("linearizations", [Case("n1", "linearizations", "1", n_points=1),
                        Case("n5", "linearizations", "5", n_points=5),
                        Case("n13", "linearizations", "13 (baseline)"),
                        Case("n25", "linearizations", "25", n_points=25)]),
    ("beta", [Case("beta07", "beta", "0.7", beta=0.7),
              Case("beta08", "beta", "0.8 (baseline)"),
              Case("beta09", "beta", "0.9", beta=0.9)]),
    ("controller", [Case("ctrl_pd", "controller", "PD (baseline)"),
                    Case("ctrl_lqr", "controller", "LQR", controller="lqr"),
                    Case("ctrl_lqg", "controller", "LQG (actuator positions and rates, "
                         "sensor noise)", controller="lqg", noise=LQG_NOISE),
                    Case("ctrl_servo", "controller", "servo-mode PD on pure force sources",
                         plant="pure", controller="servo")]),
]


def all_cases():
    return [c for _, cases in CASES for c in cases]


class Study:
    """The comparison runs of one model and task.

    Parameters
    ----------
    model : str
        Built-in model name or YAML path (default: the paper's manipulator).
    rate_hz, tail_s : float
        Control rate (Hz) and settling tail after the motion (s).
    task : dict, optional
        Overrides of the model's task (``duration``, ``t_acc``, ...).
    band_m, window_s, track_from_s : float
        Metric settings (:func:`~flexarm_bringup.report.run_metrics`).
    """

    def __init__(self, model="paper_manipulator", rate_hz=RATE_HZ, tail_s=TAIL_S, task=None,
                 band_m=1e-3, window_s=0.5, track_from_s=0.5):
        from flexarm_model.models import load_model
        self.model = model
        self.mech = load_model(model)
        self.task = dict(self.mech.task or {})
        self.task.update(task or {})
        self.rate_hz, self.tail_s = float(rate_hz), float(tail_s)
        self.band_m, self.window_s, self.track_from_s = band_m, window_s, track_from_s
        self.dt_ns = period_ns(rate_hz)
        self.table = plan_table(self.mech, self.task, self.dt_ns)
        self.end_ns = self.table.end_ns + to_ns(tail_s)
        self.disturbance = task_disturbance(self.mech)
        self._rigid = self._pure = None
        self._pure_table = None
        self._y_s = {}
        self._schedules = {}

    def plant(self, kind):
        if kind == "flexible":
            return self.mech
        if kind == "rigid":
            if self._rigid is None:
                self._rigid = rigid_variant(self.model)
            return self._rigid
        if kind == "pure":
            if self._pure is None:
                self._pure = pure_variant(self.model)
            return self._pure
        raise ValueError(f"unknown plant {kind!r}; valid: flexible, rigid, pure")

    def design_model(self, case):
        """(mechanism, plan table) the controller is designed on: the flexible model, or
        for the pure plant the model without drive inertias and its own plan (u0)."""
        if case.plant != "pure":
            return self.mech, self.table
        if self._pure_table is None:
            self._pure_table = plan_table(self.plant("pure"), self.task, self.dt_ns)
        return self.plant("pure"), self._pure_table

    def schedule(self, case):
        mech, table = self.design_model(case)
        if case.gains == "fixed":
            return fixed_gains_at(mech, table, 0.0, case.beta)
        if case.gains != "scheduled":
            raise ValueError(f"unknown gains {case.gains!r}; valid: scheduled, fixed")
        key = (case.n_points, case.beta, case.plant == "pure")
        if key not in self._schedules:
            self._schedules[key] = build_schedule(mech, table, case.n_points, case.beta)
        return self._schedules[key]

    def run_case(self, case):
        """Run one case; returns (metrics dict, RunData)."""
        t0 = time.monotonic()
        mech = self.plant(case.plant)
        schedule = self.schedule(case)
        design_mech, table = self.design_model(case)
        state0, u_init = initial_state(mech, table.e[0], self.disturbance)
        noise = None if case.noise is None else SensorNoise(case.noise, NOISE_SEED)
        sim = SimCore(mech, self.dt_ns, state0, u_init, sensor_noise=noise)
        if case.controller == "pd":
            ctrl, radius = PDCore(table, schedule), None
        else:
            built = build_controller(design_mech, table,
                                     settings_for(design_mech, case.controller),
                                     schedule=schedule)
            ctrl, radius = built.core, built.radius
        hist = run_closed_loop(sim, ctrl, table, self.end_ns,
                               feedforward=case.feedforward)
        data = RunData.from_history(hist, table, true=True)    # the arm, not its sensors
        if case.plant not in self._y_s:
            self._y_s[case.plant] = static_target(mech, data.t, data.e0)
        m = run_metrics(data, mech, self.table.end_ns / 1e9, self.band_m, self.window_s,
                        y_s=self._y_s[case.plant], track_from_s=self.track_from_s)
        if radius is not None:
            m["loop_spectral_radius"] = [float(radius.min()), float(radius.max())]
        m["wall_s"] = time.monotonic() - t0
        m["substeps"] = sim.substeps
        return m, data

    def run(self, cases=None, progress=print):
        """Run the cases (default all); baseline-equal cases reuse one run.

        Returns
        -------
        dict
            ``rows`` (list of dicts: group, label, key, settings, metrics), settings.
        """
        say = progress or (lambda s: None)
        cases = all_cases() if cases is None else list(cases)
        t0 = time.monotonic()
        done = {}
        rows = []
        for c in cases:
            sig = tuple(sorted(c.settings().items()))
            if sig not in done:
                say(f"  {c.group}: {c.label} ...")
                done[sig], _ = self.run_case(c)
                m = done[sig]
                say(f"    max tip error {m['max_tip_error_m']:.4g} m, tracking "
                    f"{_fmt(m['max_tracking_error_m'])} m, residual vibration "
                    f"{_fmt(m['residual_vibration_m'])} m ({m['wall_s']:.1f} s)")
            rows.append({"group": c.group, "label": c.label, "key": c.key,
                         "settings": c.settings(), "metrics": done[sig]})
        return {"model": str(self.model), "rate_hz": self.rate_hz, "tail_s": self.tail_s,
                "task": {k: self.task[k] for k in ("A", "B", "duration", "t_acc")
                         if k in self.task},
                "disturbance": self.disturbance.tolist(), "band_m": self.band_m,
                "window_s": self.window_s, "track_from_s": self.track_from_s,
                "loop": "in-process (flexarm_bringup.closed_loop), lock-step, ROS-free",
                "rows": rows, "wall_s": time.monotonic() - t0}


def _fmt(v, fmt="{:.3g}"):
    return "-" if v is None else fmt.format(v)


def markdown_table(result):
    """The study as a markdown table (one row per case)."""
    w, tf = result["window_s"], result["track_from_s"]
    head = (f"| comparison | variant | max tip error (m) | tip tracking error, t >= {tf:g} s (m) "
            "| from actuators (m) | from deflection (m) | settling time (s) | vibration at B, "
            f"first {w:g} s (m) | residual vibration at B, last {w:g} s (m) | final tip error "
            "vs STATIC (m) | final actuator error (m, rad) | peak force (N) |")
    lines = [head, "|" + "---|" * 12]
    for r in result["rows"]:
        m = r["metrics"]
        peak = max(m["peak_force"].values())
        cells = [r["group"], r["label"]] + [_fmt(m.get(k)) for k in (
            "max_tip_error_m", "max_tracking_error_m", "tip_error_from_actuators_m",
            "tip_error_from_deflection_m", "settling_time_s", "vibration_tail_start_m",
            "residual_vibration_m", "final_static_tip_error_m", "final_actuator_error")]
        lines.append("| " + " | ".join(cells) + f" | {peak:.3g} |")
    return "\n".join(lines) + "\n"


def write_study(result, out_dir):
    """study.json and study.md into out_dir; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pj, pm = out / "study.json", out / "study.md"
    pj.write_text(json.dumps(jsonable(result), indent=2) + "\n")
    pm.write_text(f"# flexarm study: {result['model']}\n\n"
                  f"In-process lock-step closed loop at {result['rate_hz']:g} Hz, "
                  f"tail {result['tail_s']:g} s, initial disturbance "
                  f"{result['disturbance']}; settling band {result['band_m'] * 1e3:g} mm; "
                  f"residual vibration: RMS of |p - p_rest| over the last "
                  f"{result['window_s']:g} s.\n\n" + markdown_table(result))
    return pj, pm


def study_spec(model, cases=None, rate_hz=RATE_HZ, tail_s=TAIL_S, task=None):
    """The study as a sweep spec (:mod:`flexarm_bringup.sweep.spec`): one case per
    distinct setting of ``cases`` (default all; baseline-equal cases share one row).

    Returns
    -------
    (dict, dict)
        The spec mapping and {case key: sweep case key}.
    """
    cases = all_cases() if cases is None else list(cases)
    base = {"loop.rate_hz": float(rate_hz), "loop.tail_s": float(tail_s)}
    for k, v in (task or {}).items():
        base[f"task.{k}"] = v
    rows, key_of = {}, {}
    for c in cases:
        sig = tuple(sorted(c.settings().items()))
        if sig not in rows:
            rows[sig] = {"key": c.key, "group": c.group, "label": c.label,
                         "set": {"plant": c.plant, "controller.gains": c.gains,
                                 "controller.feedforward": c.feedforward,
                                 "controller.n_points": c.n_points, "controller.beta": c.beta}}
        key_of[c.key] = rows[sig]["key"]
    return ({"name": "study", "model": str(model), "base": base,
             "cases": list(rows.values())}, key_of)


def sweepable(case):
    """A case that the sweep spec can express (the PD on the flexible or rigid plant)."""
    return case.controller == "pd" and case.noise is None and case.plant in ("flexible", "rigid")


def run_as_sweep(study, cases=None, out_dir=None, workers=None, scheduler=None, say=print):
    """Run the study's cases as one sweep on Dask; the result of :meth:`Study.run`."""
    import shutil
    import tempfile
    from .sweep import load_spec, run_sweep
    cases = all_cases() if cases is None else list(cases)
    # the sweep spec knows the PD on the flexible and rigid plants; the controller rows
    # (LQR, LQG with sensor noise, servo drives on the pure plant) run in this process
    swept = [c for c in cases if sweepable(c)]
    task = {k: study.task[k] for k in ("duration", "t_acc") if k in study.task
            and study.task[k] != (study.mech.task or {}).get(k)}
    data, key_of = study_spec(study.model, swept, study.rate_hz, study.tail_s, task)
    data["base"].update({"metrics.band_m": study.band_m, "metrics.window_s": study.window_s,
                         "metrics.track_from_s": study.track_from_s})
    spec = load_spec(data, source="flexarm study")
    tmp = None
    if out_dir is None:
        tmp = out_dir = tempfile.mkdtemp(prefix="flexarm-study-")
    out = Path(out_dir)
    if (out / "sweep.json").exists():      # our own earlier study output: replaced
        shutil.rmtree(out)
    records = {}

    def keep(rec, flat, client):
        records[rec["row"]["key"]] = rec
        if say:
            m = rec["metrics"]
            if m is None:
                say(f"  {rec['row']['group']}: {rec['row']['label']}: {rec['error']}")
            else:
                say(f"  {rec['row']['group']}: {rec['row']['label']}: max tip error "
                    f"{m['max_tip_error_m']:.4g} m, tracking {_fmt(m['max_tracking_error_m'])}"
                    f" m, residual vibration {_fmt(m['residual_vibration_m'])} m "
                    f"({m['wall_s']:.1f} s)")
    t0 = time.monotonic()
    try:
        res = run_sweep(spec, out, workers=workers, scheduler=scheduler, progress=False,
                        dashboard=":0", on_record=keep, say=say)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    bad = [r for r in records.values() if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"study row {bad[0]['row']['key']!r} failed: {bad[0]['error']}")
    direct = {}
    for c in cases:
        if not sweepable(c):
            direct[c.key] = study.run_case(c)[0]
            if say:
                say(f"  {c.group}: {c.label}: in-process")
    rows = [{"group": c.group, "label": c.label, "key": c.key, "settings": c.settings(),
             "metrics": (records[key_of[c.key]]["metrics"] if sweepable(c)
                         else direct[c.key])} for c in cases]
    return {"model": str(study.model), "rate_hz": study.rate_hz, "tail_s": study.tail_s,
            "task": {k: study.task[k] for k in ("A", "B", "duration", "t_acc")
                     if k in study.task},
            "disturbance": study.disturbance.tolist(), "band_m": study.band_m,
            "window_s": study.window_s, "track_from_s": study.track_from_s,
            "loop": "in-process (flexarm_bringup.closed_loop), lock-step, ROS-free; "
                    f"one sweep on Dask ({res['ran']} distinct rows)",
            "rows": rows, "wall_s": time.monotonic() - t0}


def main_from_args(args):
    """Handler of ``flexarm study`` (arguments parsed by :mod:`flexarm_bringup.cli_study`)."""
    import datetime
    out = args.out or str(Path("results") / ("study-" + datetime.datetime.now().strftime(
        "%Y%m%d-%H%M%S")))
    task = {}
    if args.duration is not None:
        task["duration"] = args.duration
    if args.t_acc is not None:
        task["t_acc"] = args.t_acc
    say = None if args.quiet else print
    keys = None
    if args.cases:
        valid = {c.key: c for c in all_cases()}
        bad = [k for k in args.cases if k not in valid]
        if bad:
            raise ValueError(f"unknown case(s) {', '.join(bad)}; valid: {', '.join(valid)}")
        keys = [valid[k] for k in args.cases]
    study = Study(args.model, rate_hz=args.rate, tail_s=args.tail, task=task)
    if say:
        say(f"flexarm study: {args.model}, in-process closed loop (ROS-free, the same cores "
            f"as the nodes), {len(keys or all_cases())} rows")
    result = run_as_sweep(study, keys, Path(out) / "sweep", workers=args.workers,
                          scheduler=args.scheduler, say=say)
    pj, pm = write_study(result, out)
    print(markdown_table(result))
    print(f"study: {pj} and {pm} ({result['wall_s']:.0f} s)")
    return 0
