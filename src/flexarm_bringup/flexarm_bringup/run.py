"""``flexarm run``: planner, simulator and controller in one process, recorded to a bag.

The three nodes and a :class:`~flexarm_bringup.recorder.BagRecorder` share
one rclpy Context and one single-threaded executor (rclpy's EventsExecutor by
default, or the SingleThreadedExecutor; no launch files). The run:

1. builds the nodes from :class:`RunOptions` (as ROS parameter overrides, so
   the nodes see exactly what ``--ros-args -p`` would give them);
2. spins until the plan is published, the controller has its gain schedule,
   and the recorder is matched to every topic;
3. starts the simulator and spins until it is done (or fails), printing
   progress;
4. spins until the bag holds every message that was published, closes it,
   reads it back and writes ``summary.json``.

:func:`run_task` does all that and returns a :class:`RunResult`; the command
line (``flexarm run``) is :func:`main_from_args`.
"""
import datetime
import json
import math
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexarm_control.designs import DesignError
from flexarm_control.node import ControllerNode
from flexarm_planner import messages as topics
from flexarm_planner.messages import QOS_LATCHED, QOS_STATUS, QOS_STREAM
from flexarm_planner.node import PlannerNode
from flexarm_planner.node_util import EXECUTORS, make_executor, matched  # noqa: F401
from flexarm_sim.messages import SERVO
from flexarm_sim.node import SimNode
from .bagio import read_bag
from .recorder import BagRecorder


def topic_list(namespace=topics.NAMESPACE, servo=False):
    """(absolute topic, message class, QoS) of every flexarm topic (``servo``: the servo
    commands instead of delta_u, controller servo)."""
    ns = "/" + namespace.strip("/")
    rel = [(topics.TRAJECTORY, JointTrajectory, QOS_LATCHED),
           (topics.SETPOINT, JointState, QOS_STREAM),
           (topics.NOMINAL_TIP, PointStamped, QOS_STREAM),
           (topics.JOINT_STATES, JointState, QOS_STREAM),
           (topics.TIP, PointStamped, QOS_STREAM),
           (SERVO if servo else topics.DELTA_U, JointState, QOS_STREAM),
           (topics.SIM_STATUS, DiagnosticArray, QOS_STATUS)]
    return [(f"{ns}/{name}", cls, qos) for name, cls, qos in rel] + [(topics.CLOCK, Clock,
                                                                      QOS_STREAM)]


class RunOptions:
    """Settings of a run; None means the node's default (the model's task, ...).

    Attributes
    ----------
    model : str
        Built-in model name or YAML path.
    out : str or None
        Output directory (default ``results/<model>-<date-time>``).
    mode : {'lockstep', 'realtime'}
    rate_hz : float
        Control rate (Hz).
    tail_s : float
        Settling time simulated after the end of the motion (s).
    duration, t_acc : float or None
        Motion and acceleration time (s).
    A, B : sequence of float or None
        Tip line end points (m).
    n_points : int
        Linearization points of the gain schedule.
    beta : float
        Relative damping of the servo loops.
    force_limit : sequence of float or None
        Actuator force limits (N, N m).
    disturbance : sequence of float or None
        Initial actuator disturbance (m, rad).
    feedforward : bool
        Apply u0.
    du_timeout_s : float
        Lock-step timeout (s).
    integrator : {'trbdf2', 'rk4'}
        Fixed-step method of the plant.
    sensor_noise_std : sequence of 3 float or None
        Sim sensor noise std (positions, velocities, tip); None: off.
    noise_seed : int
        Seed of the sensor noise.
    substeps : int
        Integrator substeps per period (0 automatic).
    start_timeout_s : float
        Longest wait for the nodes to be ready (s).
    lean : bool
        Lean nodes (:class:`flexarm_planner.node_util.FlexarmNode`): no parameter
        services, type description services or QoS-event handlers in this
        process, which roughly halves rclpy's cost per step (default True).
    executor : {'events', 'single'}
        ``events`` (default): rclpy's EventsExecutor (``rclpy.experimental``; C++,
        single-threaded: every callback runs in the spinning thread), several times
        less overhead per message than ``single``, rclpy's SingleThreadedExecutor
        (see bench/bench_ros.py and :func:`spin_until_finished`).
    """

    def __init__(self, **kw):
        self.model = "paper_manipulator"
        self.out = None
        self.mode = "lockstep"
        self.rate_hz = 500.0
        self.tail_s = 1.0
        self.duration = self.t_acc = self.A = self.B = None
        self.n_points = 13
        self.beta = 0.8
        self.controller = "pd"
        self.force_limit = None
        self.disturbance = None
        self.feedforward = True
        self.du_timeout_s = 5.0
        self.substeps = 0
        self.integrator = "trbdf2"
        self.sensor_noise_std = None
        self.noise_seed = 0
        self.start_timeout_s = 300.0
        self.executor = "events"
        self.lean = True
        for k, v in kw.items():
            if not hasattr(self, k):
                raise TypeError(f"unknown run option {k!r}")
            setattr(self, k, v)

    def overrides(self):
        """ROS parameter overrides of (planner, controller, sim)."""
        P = Parameter
        common = [P("model", value=str(self.model))]
        planner = common + [P("rate_hz", value=float(self.rate_hz))]
        for name in ("duration", "t_acc"):
            if getattr(self, name) is not None:
                planner.append(P(name, value=float(getattr(self, name))))
        for name in ("A", "B"):
            if getattr(self, name) is not None:
                planner.append(P(name, value=[float(v) for v in getattr(self, name)]))
        controller = common + [P("n_points", value=int(self.n_points)),
                               P("beta", value=float(self.beta)),
                               P("controller", value=str(self.controller))]
        sim = common + [P("mode", value=str(self.mode)), P("rate_hz", value=float(self.rate_hz)),
                        P("tail_s", value=float(self.tail_s)),
                        P("feedforward", value=bool(self.feedforward)),
                        P("du_timeout_s", value=float(self.du_timeout_s)),
                        P("substeps", value=int(self.substeps)),
                        P("integrator", value=str(self.integrator)),
                        P("drives", value="servo" if self.controller == "servo" else "force"),
                        P("autostart", value=False)]
        if self.force_limit is not None:
            sim.append(P("force_limit", value=[float(v) for v in self.force_limit]))
        if self.disturbance is not None:
            sim.append(P("initial_disturbance", value=[float(v) for v in self.disturbance]))
        if self.sensor_noise_std is not None:
            sim.append(P("sensor_noise_std", value=[float(v) for v in self.sensor_noise_std]))
            sim.append(P("noise_seed", value=int(self.noise_seed)))
        return planner, controller, sim


class RunResult:
    """Outcome of :func:`run_task`: ``summary`` (dict), ``out_dir``, ``bag_path``,
    ``exit_code``."""

    def __init__(self, summary, out_dir, bag_path, exit_code):
        self.summary, self.out_dir, self.bag_path, self.exit_code = (summary, out_dir, bag_path,
                                                                     exit_code)


def default_out_dir(model, base="results"):
    name = Path(str(model)).stem
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(base) / f"{name}-{stamp}"
    k = 1
    while out.exists():
        k += 1
        out = Path(base) / f"{name}-{stamp}-{k}"
    return out


def run_task(opts, progress=print, domain_id=None):
    """Run the closed loop through the three nodes; record; summarize.

    Parameters
    ----------
    opts : RunOptions
    progress : callable(str) or None
        Receives progress lines.
    domain_id : int, optional
        ROS domain (default: ROS_DOMAIN_ID or 0).

    Returns
    -------
    RunResult
    """
    say = progress or (lambda s: None)
    out_dir = Path(opts.out) if opts.out else default_out_dir(opts.model)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_path = out_dir / "bag"
    if bag_path.exists():
        raise FileExistsError(f"{bag_path} exists already; choose another --out directory")
    p_over, c_over, s_over = opts.overrides()
    ctx = rclpy.Context()
    init_kw = {} if domain_id is None else {"domain_id": int(domain_id)}
    rclpy.init(context=ctx, **init_kw)
    nodes, executor, recorder = [], None, None
    t_begin = time.monotonic()
    state = "error"
    reason = ""
    try:
        executor = make_executor(opts.executor, ctx)
        lean = bool(opts.lean)
        recorder = BagRecorder(str(bag_path), topic_list(servo=opts.controller == "servo"),
                               context=ctx, lean=lean)
        nodes.append(recorder)
        executor.add_node(recorder)
        say(f"planning the task of {opts.model!r} ...")
        planner = PlannerNode(context=ctx, parameter_overrides=p_over, lean=lean)
        nodes.append(planner)
        controller = ControllerNode(context=ctx, parameter_overrides=c_over, lean=lean)
        nodes.append(controller)
        sim = SimNode(context=ctx, parameter_overrides=s_over, lean=lean)
        nodes.append(sim)
        for n in (planner, controller, sim):
            executor.add_node(n)
        say(f"plan: {len(planner.table.t_ns)} samples over {planner.table.t[-1]:.4g} s; "
            f"computing the gain schedule ({opts.n_points} linearizations) ...")
        deadline = time.monotonic() + opts.start_timeout_s

        def ready():
            return (controller.ready and sim.core is not None and sim.controller_present()
                    and recorder.matched() and recorder.counts[_abs(topics.TRAJECTORY)] >= 1
                    and loop_matched(planner, controller, sim))
        while not ready():
            if controller.error:     # a refused design: before the run starts, with the reason
                raise DesignError(f"refused before the run ({opts.controller} on "
                                  f"{opts.model}): {controller.error}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the nodes were not ready within {opts.start_timeout_s} s "
                                   f"(schedule: {controller.ready}, sim: {sim.core is not None}, "
                                   f"recorder matched: {recorder.matched()})")
            executor.spin_once(timeout_sec=0.05)
        t_ready = time.monotonic()
        lo = getattr(controller.schedule, "lowest_constrained_hz", None)
        say(f"ready after {t_ready - t_begin:.1f} s; simulating {sim.end_ns / 1e9:.4g} s "
            f"({opts.mode}, {opts.rate_hz:g} Hz, {sim.core.substeps} {opts.integrator} "
            f"substep(s) per step)")
        def report_progress():
            s = sim.summary()
            if s["state"] == "running":
                say(f"  t = {s['t_s']:.3f} / {s['t_end_s']:.3f} s "
                    f"({100 * s['t_s'] / s['t_end_s']:.0f} %), real-time factor {s['rtf']:.3g}")
        progress_timer = recorder.create_timer(1.0, report_progress)
        sim.start()
        spin_until_finished(executor, sim)
        recorder.destroy_timer(progress_timer)
        state, reason = sim.state, sim.reason
        # Planner and controller still answer the last tick (unless the loop broke), then
        # everything published must be in the bag before it is closed.
        drain = time.monotonic() + 10.0
        def answered():
            return (planner.counts["setpoint"] >= sim.counts["clock"]
                    and (controller.answered >= sim.counts["joint_states"]
                         or state != "done"))
        while not answered() and time.monotonic() < drain:
            executor.spin_once(timeout_sec=0.05)
        published = _published(planner, controller, sim)
        while any(recorder.counts[t] < n for t, n in published.items()):
            if time.monotonic() > drain:
                break
            executor.spin_once(timeout_sec=0.05)
        recorded = dict(recorder.counts)
        sim_summary = sim.summary()
        sched = {"n_points": controller.n_points, "beta": controller.beta,
                 "lowest_constrained_hz": None if lo is None else [float(v) for v in lo]}
        sched.update(_stability(controller, sim.core.dt))
        table = planner.table
        out_of_order = dict(recorder.out_of_order)
        artifacts = (sim.core.mech, controller.schedule)
    except (KeyboardInterrupt, ExternalShutdownException):
        state, reason = "interrupted", "interrupted by the user"
        published = recorded = sim_summary = sched = table = out_of_order = artifacts = None
    finally:
        if recorder is not None:
            recorder.close()
        for n in nodes:
            if executor is not None:
                executor.remove_node(n)
            n.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=ctx)
    total_wall = time.monotonic() - t_begin
    summary = {"model": str(opts.model), "mode": opts.mode, "rate_hz": opts.rate_hz,
               "executor": opts.executor, "lean": bool(opts.lean),
               "state": state, "reason": reason, "out_dir": str(out_dir),
               "bag": str(bag_path), "total_wall_s": total_wall}
    if sim_summary is not None:
        summary.update(summarize(bag_path, table, sim_summary, published, recorded, sched,
                                 out_of_order))
    if sim_summary is not None and artifacts is not None:
        # metrics from the bag read back, linear_models.mat and the plots (report.py)
        from .report import write_run_outputs
        try:
            summary.update(write_run_outputs(out_dir, bag_path, artifacts[0], table,
                                             artifacts[1], opts.rate_hz, say=say))
        except Exception as exc:  # a partial bag of a failed run: keep the summary
            summary["outputs_error"] = f"{type(exc).__name__}: {exc}"
    (out_dir / "summary.json").write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    code = 0 if state == "done" else (130 if state == "interrupted" else 1)
    return RunResult(summary, out_dir, bag_path, code)


def loop_matched(planner, controller, sim):
    """Every control-rate publisher and subscription of the three nodes is matched to every
    counterpart the ROS graph knows (the recorder's included), so that the first messages
    of the run reach every listener (:func:`flexarm_planner.node_util.matched`)."""
    return (matched(sim, sim.pub_js, sim.pub_tip, sim.pub_clock, sim.sub_du)
            and matched(controller, controller.pub_du, controller.sub_js)
            and matched(planner, planner.pub_sp, planner.pub_tip, planner.sub_clock))


#: Longest single wait of an EventsExecutor spin (s); see :func:`spin_until_finished`.
EVENTS_SPIN_S = 0.5


def spin_until_finished(executor, sim):
    """Spin until the sim's run ends.

    SingleThreadedExecutor: spin_until_future_complete without a timeout (a
    timeout makes rclpy build a timer on every spin_once).

    EventsExecutor: spin_until_future_complete *with* a timeout, in a loop. The
    EventsExecutor of rclpy 7.1 (Jazzy) busy-waits when it spins without a
    deadline (``spin()``, or ``spin_until_future_complete``/``spin_once``
    without ``timeout_sec``): events posted from other threads (every timer, a
    message from another process, a stop request) then starve, so a real-time
    run never gets its first timer tick and the process livelocks at 100 % CPU.
    With a finite deadline it waits properly (test/ros/test_executors.py). Each
    call runs callbacks until the run ends or ``EVENTS_SPIN_S`` passes.
    """
    if isinstance(executor, SingleThreadedExecutor):
        executor.spin_until_future_complete(sim.finished_future)
    else:
        while not sim.finished:
            executor.spin_until_future_complete(sim.finished_future, timeout_sec=EVENTS_SPIN_S)


def _abs(name, namespace=topics.NAMESPACE):
    return name if name.startswith("/") else f"/{namespace}/{name}"


def _published(planner, controller, sim):
    out = {}
    for node in (planner, controller, sim):
        for name, n in node.counts.items():
            out[_abs(topics.CLOCK if name == "clock" else name)] = n
    return out


def _stability(controller, h):
    """Controller type, weights and the sampled closed-loop spectral radius at every point."""
    built = controller.built
    if built.radius is not None:
        radius = built.radius
    else:
        from .report import schedule_loop_radii
        radius = schedule_loop_radii(built.schedule, h)
    return {"controller": built.settings.controller, "weights": built.settings.describe(),
            "loop_spectral_radius": [float(r) for r in radius],
            "loop_spectral_radius_max": float(max(radius))}


def summarize(bag_path, table, sim_summary, published, recorded, schedule, out_of_order):
    """Headline figures of a run from its bag (read back) and the nodes' counters."""
    data = read_bag(bag_path)
    js = data.joint.get(_abs(topics.JOINT_STATES))
    sp = data.joint.get(_abs(topics.SETPOINT))
    tip = data.point.get(_abs(topics.TIP))
    y0 = data.point.get(_abs(topics.NOMINAL_TIP))
    s = {"n_linearizations": schedule["n_points"], "beta": schedule["beta"],
         "lowest_constrained_hz": schedule["lowest_constrained_hz"]}
    for k in ("controller", "loop_spectral_radius", "loop_spectral_radius_max", "weights"):
        if k in schedule:
            s[k] = schedule[k]
    if schedule["lowest_constrained_hz"]:
        s["lowest_constrained_hz_range"] = [min(schedule["lowest_constrained_hz"]),
                                            max(schedule["lowest_constrained_hz"])]
    if tip is not None and y0 is not None and len(tip.t_ns) and len(y0.t_ns):
        common, i_tip, i_y0 = np.intersect1d(tip.t_ns, y0.t_ns, return_indices=True)
        err = np.linalg.norm(tip.p[i_tip] - y0.p[i_y0], axis=1)
        if err.size:
            s["max_tip_error_m"] = float(err.max())
            s["final_tip_error_m"] = float(err[-1])
            s["t_max_tip_error_s"] = float(common[int(err.argmax())] / 1e9)
            s["final_tip_m"] = tip.p[i_tip[-1]].tolist()
            s["final_nominal_tip_m"] = y0.p[i_y0[-1]].tolist()
    if js is not None and sp is not None and len(js.t_ns) and len(sp.t_ns):
        names = list(table.names)
        idx = [js.names.index(n) for n in names]
        common, i_js, i_sp = np.intersect1d(js.t_ns, sp.t_ns, return_indices=True)
        if common.size:
            de = js.position[i_js][:, idx] - sp.position[i_sp]
            s["final_actuator_error"] = float(np.abs(de[-1]).max())
            s["final_actuator_errors"] = dict(zip(names, de[-1].tolist()))
            s["max_actuator_error"] = float(np.abs(de).max())
        force = js.effort[:, idx]
        s["peak_force"] = dict(zip(names, np.abs(force).max(axis=0).tolist()))
    s["wall_s"] = sim_summary["wall_s"]
    s["real_time_factor"] = sim_summary["rtf"]
    s["simulated_s"] = sim_summary["t_s"]
    s["steps"] = sim_summary["steps"]
    for k in ("missed", "late", "stale", "dropped", "du_received", "saturated_steps",
              "overruns"):
        s[k] = sim_summary[k]
    s["messages"] = {t: {"published": published.get(t), "recorded": recorded.get(t),
                         "in_bag": data.counts.get(t, 0)} for t in sorted(recorded)}
    s["bag_complete"] = all(published.get(t) == data.counts.get(t, 0) for t in published)
    s["bag_out_of_order"] = out_of_order
    s["bag_storage"] = data.storage
    s["bag_version"] = data.version
    return s


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# ---------------------------------------------------------------------- command line
def format_summary(s):
    """The summary table printed at the end of a run."""
    rows = [("state", s.get("state")), ("model", s.get("model")),
            ("mode", f"{s.get('mode')} at {s.get('rate_hz'):g} Hz")]

    def num(key, label, unit="", fmt="{:.4g}"):
        if s.get(key) is not None:
            rows.append((label, fmt.format(s[key]) + (f" {unit}" if unit else "")))
    num("simulated_s", "simulated time", "s")
    num("steps", "steps", fmt="{:d}")
    num("n_linearizations", "linearizations", fmt="{:d}")
    if s.get("lowest_constrained_hz_range"):
        lo, hi = s["lowest_constrained_hz_range"]
        rows.append(("lowest constrained freq.", f"{lo:.4g} ... {hi:.4g} Hz"))
    num("max_tip_error_m", "max tip error", "m")
    num("final_tip_error_m", "final tip error", "m")
    num("final_actuator_error", "final actuator error", "m or rad")
    if s.get("peak_force"):
        rows.append(("peak actuator forces", ", ".join(f"{k} {v:.4g}"
                                                       for k, v in s["peak_force"].items())))
    from .report import summary_rows
    rows.extend(summary_rows(s))
    num("wall_s", "wall time (loop)", "s")
    num("real_time_factor", "real-time factor")
    for k in ("missed", "late", "dropped", "saturated_steps", "overruns"):
        if s.get(k):
            rows.append((k.replace("_", " "), str(s[k])))
    if "bag_complete" in s:
        n = sum(v["in_bag"] for v in s["messages"].values())
        rows.append(("bag", f"{s['bag']} ({n} messages, "
                            f"{'complete' if s['bag_complete'] else 'INCOMPLETE'})"))
    if s.get("state") != "done" and s.get("reason"):
        rows.append(("reason", s["reason"]))
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"  {k:<{w}}  {v}" for k, v in rows)


def main_from_args(args):
    """Handler of ``flexarm run`` (arguments parsed by ``flexarm_model.cli.run``)."""
    opts = RunOptions(model=args.model, out=args.out, mode=args.mode, rate_hz=args.rate,
                      tail_s=args.tail, duration=args.duration, t_acc=args.t_acc,
                      n_points=args.n_points, beta=args.beta, force_limit=args.force_limit,
                      controller=getattr(args, "controller", "pd"),
                      disturbance=args.disturbance, feedforward=not args.no_feedforward,
                      du_timeout_s=args.du_timeout, executor=args.executor,
                      integrator=getattr(args, "integrator", "trbdf2"),
                      sensor_noise_std=getattr(args, "sensor_noise", None),
                      noise_seed=getattr(args, "noise_seed", 0),
                      lean=not getattr(args, "no_lean", False))
    quiet = getattr(args, "quiet", False)
    res = run_task(opts, progress=None if quiet else print)
    print(f"flexarm run: {res.summary.get('state')}")
    print(format_summary(res.summary))
    print(f"  summary: {res.out_dir / 'summary.json'}")
    return res.exit_code
