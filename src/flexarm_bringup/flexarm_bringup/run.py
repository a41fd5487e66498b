"""``flexarm run``: planner, simulator and controller in one process, recorded to a bag.

The three nodes and a :class:`~flexarm_bringup.recorder.BagRecorder` share
one rclpy Context and one single-threaded executor (rclpy's EventsExecutor by
default, or the SingleThreadedExecutor; no launch files). The run:

1. builds the nodes from :class:`RunOptions` (as ROS parameter overrides, so
   the nodes see exactly what ``--ros-args -p`` would give them); each checks
   its parameters, so bad settings are refused before anything is written;
2. opens the bag in a staging directory beside the output directory
   (:mod:`.outdir`) and spins until the plan is published, the controller has
   its gain schedule, and the recorder is matched to every topic; a node's
   error ends the run here at once (:class:`RunFailed`);
3. starts the simulator and spins until it is done, fails or is asked to stop
   (:mod:`.stop`: SIGINT, SIGTERM, SIGHUP), printing progress at every 10 % of
   the simulated time (:class:`SimTimeProgress`);
4. spins until the bag holds every message that was published, closes it,
   reads it back, writes ``summary.json`` and moves the directory into place.

:func:`run_task` does all that and returns a :class:`RunResult`; the command
line (``flexarm run``) is :func:`main_from_args`.
"""
import json
import re
import signal
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from flexarm_control.designs import DesignError
from flexarm_control.node import ControllerNode
from flexarm_model import defaults
from flexarm_model.errors import ConvergenceError
from flexarm_planner.node import PlannerNode
from flexarm_ros import topics
from flexarm_ros.node import EXECUTORS, make_executor, matched  # noqa: F401
from flexarm_ros.topics import QOS_LATCHED, QOS_STATUS, QOS_STREAM, SERVO
from flexarm_sim.markers import MARKERS
from flexarm_sim.node import SimNode
from .bagio import read_bag
from .isolation import ForeignWatch, Isolation
from .outputs import jsonable
from .outdir import StagedOutput, default_out_dir  # noqa: F401 (default_out_dir re-exported)
from .recorder import BagRecorder
from .stall import STALL_S, StallGuard
from .stop import StopRequest, StopSignals


def topic_list(namespace=topics.NAMESPACE, clock=topics.CLOCK, markers=True, servo=False):
    """(absolute topic, message class, QoS) of every flexarm topic (``clock``: the clock
    topic, /clock unless remapped, :class:`flexarm_bringup.isolation.Isolation`;
    ``markers``: with the sim's visualization_msgs/MarkerArray; ``servo``: the servo
    commands instead of delta_u, controller servo)."""
    ns = "/" + namespace.strip("/")
    rel = [(MARKERS, MarkerArray, QOS_STREAM)] if markers else []
    rel += [(topics.TRAJECTORY, JointTrajectory, QOS_LATCHED),
           (topics.SETPOINT, JointState, QOS_STREAM),
           (topics.NOMINAL_TIP, PointStamped, QOS_STREAM),
           (topics.JOINT_STATES, JointState, QOS_STREAM),
           (topics.TIP, PointStamped, QOS_STREAM),
           (SERVO if servo else topics.DELTA_U, JointState, QOS_STREAM),
           (topics.SIM_STATUS, DiagnosticArray, QOS_STATUS)]
    return [(f"{ns}/{name}", cls, qos) for name, cls, qos in rel] + [(clock, Clock, QOS_STREAM)]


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
        Lean nodes (:class:`flexarm_ros.node.FlexarmNode`): no parameter
        services, type description services or QoS-event handlers in this
        process, which roughly halves rclpy's cost per step (default True).
    domain : int or None
        ROS domain id (``--domain``); None: a free one, locked for the run
        (:mod:`flexarm_bringup.isolation`).
    namespace : str or None
        Namespace of the nodes (``--namespace``); None: ``/flexarm``.
    markers : bool
        The sim publishes ``markers`` (the deformed arm, :mod:`flexarm_sim.markers`),
        recorded in the bag (default True).
    marker_rate_hz, deflection_scale : float
        Marker rate in simulated time (Hz, <= rate_hz) and deflection exaggeration.
    animation : bool
        Write ``animation.gif`` (and ``.mp4`` with ffmpeg) from the bag (default True).
    executor : {'events', 'single'}
        ``events`` (default): rclpy's EventsExecutor (``rclpy.experimental``; C++,
        single-threaded: every callback runs in the spinning thread), several times
        less overhead per message than ``single``, rclpy's SingleThreadedExecutor
        (see bench/bench_ros.py and :func:`spin_until_finished`).
    stall_s : float
        Hang guard (:class:`~flexarm_bringup.stall.StallGuard`): from the start of the
        loop to the end of the shutdown, a process whose executor has run no timer for
        ``stall_s`` of wall time (default 120 s) prints the stacks of its threads and ends
        with exit status 1, its output left incomplete; during the start-up the bound is
        ``start_timeout_s + stall_s``.
    """

    def __init__(self, **kw):
        self.model = "paper_manipulator"
        self.out = None
        self.mode = "lockstep"
        self.rate_hz = defaults.RATE_HZ
        self.tail_s = defaults.TAIL_S
        self.duration = self.t_acc = self.A = self.B = None
        self.n_points = defaults.N_POINTS
        self.beta = defaults.BETA
        self.controller = "pd"
        self.force_limit = None
        self.disturbance = None
        self.feedforward = True
        self.du_timeout_s = defaults.DU_TIMEOUT_S
        self.substeps = 0
        self.integrator = defaults.INTEGRATOR
        self.sensor_noise_std = None
        self.noise_seed = 0
        self.start_timeout_s = defaults.START_TIMEOUT_S
        self.executor = "events"
        self.lean = True
        self.domain = None
        self.namespace = None
        self.markers = True
        self.marker_rate_hz = defaults.MARKER_RATE_HZ
        self.deflection_scale = defaults.DEFLECTION_SCALE
        self.animation = True
        self.stall_s = STALL_S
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
        sim += marker_overrides(self)
        if self.force_limit is not None:
            sim.append(P("force_limit", value=[float(v) for v in self.force_limit]))
        if self.disturbance is not None:
            sim.append(P("initial_disturbance", value=[float(v) for v in self.disturbance]))
        if self.sensor_noise_std is not None:
            sim.append(P("sensor_noise_std", value=[float(v) for v in self.sensor_noise_std]))
            sim.append(P("noise_seed", value=int(self.noise_seed)))
        return planner, controller, sim


def marker_summary(summary, opts, iso=None):
    """The ``markers`` entry of summary.json: topic, rate, scale and message counts."""
    if not opts.markers:
        return None
    topic = _abs(MARKERS, iso)
    counts = (summary.get("messages") or {}).get(topic, {})
    return {"topic": topic, "type": "visualization_msgs/msg/MarkerArray",
            "rate_hz": float(opts.marker_rate_hz), "deflection_scale": float(opts.deflection_scale),
            "published": counts.get("published"), "in_bag": counts.get("in_bag")}


def marker_overrides(opts):
    """Sim parameters of the markers (:mod:`flexarm_sim.markers`) from the run options."""
    P = Parameter
    out = [P("publish_markers", value=bool(opts.markers))]
    if opts.markers:
        out += [P("marker_rate_hz", value=float(opts.marker_rate_hz)),
                P("deflection_scale", value=float(opts.deflection_scale))]
    return out


class RunResult:
    """Outcome of :func:`run_task`: ``summary`` (dict), ``out_dir``, ``bag_path``,
    ``exit_code``."""

    def __init__(self, summary, out_dir, bag_path, exit_code):
        self.summary, self.out_dir, self.bag_path, self.exit_code = (summary, out_dir, bag_path,
                                                                     exit_code)


class RunRefused(ValueError):
    """The settings were refused before anything was written (a node could not be built
    from them: unknown model, a vector of the wrong length, a model without a task ...)."""


class RunFailed(RuntimeError):
    """The run could not start: a node reported an error, or the nodes were not ready in
    time. Nothing is left in the output directory."""


def _os_message(exc):
    """One line for an OSError of a model file (as the other commands word it)."""
    if isinstance(exc, FileNotFoundError) and exc.filename and not exc.args[1:]:
        return f"no such file: {exc.filename}"
    if exc.filename:
        return f"{exc.strerror or exc}: {exc.filename}"
    return str(exc)


class _StoppedBeforeStart(Exception):
    """A stop request while the nodes were built: the run ends with nothing written."""


#: Exceptions of a node's constructor that mean "bad settings" (one line, nothing written).
_REFUSALS = (ValueError, ConvergenceError, ParameterException)


def run_task(opts, progress=print, domain_id=None, stop=None):
    """Run the closed loop through the three nodes; record; summarize.

    The nodes are built first (each checks its parameters), so bad settings are
    refused (:class:`RunRefused`) before anything is written. Then the bag and,
    at the end, summary.json are written into a staging directory beside the
    output directory, which is moved into place when summary.json is there
    (:class:`~flexarm_bringup.outdir.StagedOutput`). A node's error during
    start-up, or nodes not ready within ``start_timeout_s``, raise
    :class:`RunFailed` at once and leave nothing. A stop request (``stop``, set
    by SIGINT, SIGTERM or SIGHUP in ``flexarm run``) ends the run as
    ``interrupted``: the simulator stops, the bag is drained and closed, and
    summary.json holds the steps and message counts so far.

    Parameters
    ----------
    opts : RunOptions
    progress : callable(str) or None
        Receives progress lines (one at every 10 % of the simulated time, and a last one).
    domain_id : int, optional
        ROS domain (default: ``opts.domain``, else a free one, see
        :func:`isolate`).
    stop : flexarm_bringup.stop.StopRequest, optional
        Checked between start-up callbacks and by a timer in the loop
        (:func:`watch_stop`); :class:`~flexarm_bringup.stop.StopSignals` sets it.

    Returns
    -------
    RunResult
        ``out_dir`` and ``bag_path`` are None for a run interrupted before anything was
        written.

    Raises
    ------
    RunRefused, RunFailed, flexarm_bringup.outdir.OutputExists
    """
    say = progress or (lambda s: None)
    stop = stop if stop is not None else StopRequest()
    try:
        iso = isolate(opts, domain_id)    # first: a bad --namespace writes nothing
    except ValueError as exc:
        raise RunRefused(str(exc)) from None
    staged = StagedOutput(opts.out or default_out_dir(opts.model), default=not opts.out)
    p_over, c_over, s_over = opts.overrides()
    ctx = rclpy.Context()
    # a non-default context: rclpy installs no signal handlers of its own (stop.py)
    rclpy.init(context=ctx, domain_id=iso.domain_id)
    node_kw = {"context": ctx, "namespace": iso.namespace.lstrip("/"),
               "cli_args": iso.node_args()}
    nodes, executor, recorder, watch = [], None, None, None
    guard = StallGuard(opts.stall_s)
    t_begin = time.monotonic()
    state, reason = "error", ""
    collected = None
    failed = None
    try:
        executor = make_executor(opts.executor, ctx)
        lean = bool(opts.lean)
        say(f"planning the task of {opts.model!r} ...")
        # the recorder first, in the staging directory: the nodes publish their first
        # status while they are built, and sim_status keeps only its newest sample for
        # late joiners. A refused run discards the staging directory: nothing is left.
        bag_path = staged.open() / "bag"
        recorder = BagRecorder(str(bag_path), topic_list(iso.namespace, iso.clock,
                                                         markers=bool(opts.markers),
                                                         servo=opts.controller == "servo"),
                               context=ctx, lean=lean)
        nodes.append(recorder)
        try:
            planner = PlannerNode(parameter_overrides=p_over, lean=lean, **node_kw)
            nodes.append(planner)
            controller = ControllerNode(parameter_overrides=c_over, lean=lean, **node_kw)
            nodes.append(controller)
            sim = SimNode(parameter_overrides=s_over, lean=lean, **node_kw)
            nodes.append(sim)
        except _REFUSALS as exc:
            raise RunRefused(str(exc)) from None
        except OSError as exc:   # a model file that does not exist or cannot be read
            raise RunRefused(_os_message(exc)) from None
        if stop.requested:
            raise _StoppedBeforeStart()
        watch = watch_foreign(recorder, sim, iso)
        for n in (recorder, planner, controller, sim):
            executor.add_node(n)
        say(f"plan: {len(planner.table.t_ns)} samples over {planner.table.t[-1]:.4g} s; "
            f"computing the gain schedule ({opts.n_points} linearizations) ...")
        # start-up callbacks can be long (the gain schedule): its own bound is far above
        # the start timeout, which a spin that never returns could not enforce itself
        guard.arm("the start-up", opts.start_timeout_s + opts.stall_s)
        if wait_until_ready(executor, planner, controller, sim, recorder, opts.start_timeout_s,
                            stop, iso, beat=guard.beat):
            say(f"ready after {time.monotonic() - t_begin:.1f} s; simulating "
                f"{sim.end_ns / 1e9:.4g} s ({opts.mode}, {opts.rate_hz:g} Hz, "
                f"{sim.core.substeps} {opts.integrator} substep(s) per step)")
            report = SimTimeProgress(say, sim)
            recorder.stamp_hooks[iso.clock] = report
            watch_stop(recorder, stop, sim, beat=guard.beat)
            guard.arm("the closed loop")
            sim.start()
            spin_until_finished(executor, sim, stop)
            if not sim.finished:
                sim.stop(stop.reason)
            report.last()
        elif not sim.finished:
            sim.stop(stop.reason + " during start-up")
        state, reason = sim.state, sim.reason
        if stop.requested:
            state, reason = "interrupted", stop.reason + ("" if sim.wall_start is not None
                                                          else " during start-up")
        guard.arm("the drain of the last messages")
        drain(executor, planner, controller, sim, recorder, iso, beat=guard.beat)
        collected = collect(planner, controller, sim, recorder, iso)
        watch.check()
        watch.check_counts(collected["published"], collected["recorded"])
        if watch.reason() and state == "done":
            state, reason = "error", watch.reason()
    except (RunFailed, DesignError, RunRefused) as exc:
        failed = exc
    except _StoppedBeforeStart:
        failed = _StoppedBeforeStart()
    except (KeyboardInterrupt, ExternalShutdownException):
        # without StopSignals (run_task called from Python): Ctrl-C lands anywhere
        stop.request(signal.SIGINT)
        state, reason = "interrupted", stop.reason
    finally:
        if guard.phase is not None:
            guard.arm("the shutdown of the nodes")
        if recorder is not None:
            recorder.close()
        for n in nodes:
            if executor is not None:
                executor.remove_node(n)
            n.destroy_node()
            guard.beat()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=ctx)
        guard.disarm()
        iso.release()
    if failed is not None:
        staged.discard()
        if isinstance(failed, _StoppedBeforeStart):
            return RunResult({"model": str(opts.model), "state": "interrupted",
                              "reason": stop.reason + " before anything was written"},
                             None, None, stop.exit_code)
        raise failed
    summary = {"model": str(opts.model), "mode": opts.mode, "rate_hz": opts.rate_hz,
               "executor": opts.executor, "lean": bool(opts.lean),
               "state": state, "reason": reason, "isolation": iso.record()}
    if watch is not None and watch.found:
        summary["foreign_publishers"] = list(watch.found)
    if stop.signal_name is not None:
        summary["signal"] = stop.signal_name
    stage = staged.path
    if stage is None:                  # Ctrl-C (KeyboardInterrupt) while building the nodes
        summary["reason"] = reason + " before anything was written"
        return RunResult(summary, None, None, stop.exit_code)
    bag_path = stage / "bag"
    c = collected
    if c is not None:
        summary.update(summarize(bag_path, c["table"], c["sim_summary"], c["published"],
                                 c["recorded"], c["schedule"], c["out_of_order"], iso))
        if state != "interrupted" and c["gains"] is not None:
            # metrics from the bag read back, linear_models.mat and the plots (report.py)
            from .outputs import write_run_outputs
            try:
                summary.update(write_run_outputs(
                    stage, bag_path, c["mech"], c["table"], c["gains"], opts.rate_hz,
                    say=lambda line: say(line.replace(str(stage), str(staged.out))),
                    namespace=iso.namespace))
            except Exception as exc:  # a partial bag of a failed run: keep the summary
                summary["outputs_error"] = f"{type(exc).__name__}: {exc}"
        summary["markers"] = marker_summary(summary, opts, iso)
        if state != "interrupted" and c["gains"] is not None and opts.animation:
            from .animate import animate   # animation.gif (and .mp4) from the bag
            try:
                summary.update(animate(stage, model=str(opts.model),
                                       say=lambda line: say(line.replace(str(stage),
                                                                         str(staged.out)))))
            except Exception as exc:  # noqa: BLE001 - the run's other outputs stand
                summary["animation_error"] = f"{type(exc).__name__}: {exc}"
    summary["total_wall_s"] = time.monotonic() - t_begin

    def write_summary(final):
        s = _relocate(summary, str(stage), str(final))
        s.update(out_dir=str(final), bag=str(final / "bag"))
        (stage / "summary.json").write_text(json.dumps(jsonable(s), indent=2) + "\n")
        summary.clear()
        summary.update(s)
    out_dir = staged.commit(write_summary)
    code = 0 if state == "done" else (stop.exit_code if state == "interrupted" else 1)
    return RunResult(summary, out_dir, out_dir / "bag", code)


def wait_until_ready(executor, planner, controller, sim, recorder, timeout_s, stop, iso=None,
                     beat=None):
    """Spin until the plan is out, the controller has its schedule, the sim is set up and
    every endpoint is matched (True), or a stop is requested (False).

    Raises
    ------
    RunFailed
        At once when the sim or the controller reports an error (the sim cannot set up
        from the trajectory, the gain schedule fails), or after ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    beat = beat or (lambda: None)

    def ready():
        return (controller.ready and sim.core is not None and sim.controller_present()
                and recorder.matched() and recorder.counts[_abs(topics.TRAJECTORY, iso)] >= 1
                and loop_matched(planner, controller, sim))
    while not ready():
        if stop.requested:
            return False
        if sim.state == "error":
            raise RunFailed(f"the simulator could not start: {sim.reason}")
        if getattr(controller, "error", None):   # a refused design: before the run starts
            raise DesignError(f"refused before the run ({controller.settings.controller} on "
                              f"{controller.mech.name}): {controller.error}")
        if time.monotonic() > deadline:
            raise RunFailed(f"the nodes were not ready within {timeout_s:g} s "
                            f"(schedule: {controller.ready}, sim: {sim.core is not None}, "
                            f"recorder matched: {recorder.matched()})")
        executor.spin_once(timeout_sec=0.05)
        beat()
    return True


def drain(executor, planner, controller, sim, recorder, iso=None, timeout_s=10.0,
          beat=None):
    """After the loop: planner and controller answer the last tick (unless the loop broke),
    then spin until the bag holds every message that was published (or ``timeout_s``).
    ``beat`` (a :meth:`StallGuard.beat`) is called after every spin."""
    beat = beat or (lambda: None)
    deadline = time.monotonic() + timeout_s

    def answered():   # a controller that broke the loop (sim error) may never answer
        return (planner.counts["setpoint"] >= sim.counts["clock"]
                and (controller.answered >= sim.counts["joint_states"]
                     or sim.state == "error"))

    def recorded():
        published = _published(planner, controller, sim, iso)
        return all(recorder.counts[t] >= n for t, n in published.items())
    while not answered() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        beat()
    while not recorded() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        beat()


def collect(planner, controller, sim, recorder, iso=None):
    """What the summary needs from the nodes (a dict), taken before they are destroyed."""
    lo = getattr(controller.schedule, "lowest_constrained_hz", None)
    sched = {"n_points": controller.n_points, "beta": controller.beta,
             "lowest_constrained_hz": None if lo is None else [float(v) for v in lo]}
    if sim.core is not None and getattr(controller, "built", None) is not None:
        sched.update(_stability(controller, sim.core.dt))
    return {"table": planner.table, "sim_summary": sim.summary(),
            "published": _published(planner, controller, sim, iso),
            "recorded": dict(recorder.counts), "schedule": sched,
            "out_of_order": dict(recorder.out_of_order),
            "mech": sim.mech,
            "gains": controller.schedule}


class SimTimeProgress:
    """Progress lines at every 10 % of the SIMULATED time (a /clock stamp hook of the
    recorder), and a last line when the loop ends: the same lines on a fast or a slow
    machine."""

    def __init__(self, say, sim, parts=10):
        self.say, self.sim = say, sim
        self.end_ns = int(sim.end_ns)
        self.marks = [self.end_ns * k // parts for k in range(1, parts)]
        self.i = 0
        self.t_ns = 0

    def __call__(self, t_ns):
        self.t_ns = t_ns
        if self.i < len(self.marks) and t_ns >= self.marks[self.i]:
            while self.i < len(self.marks) and t_ns >= self.marks[self.i]:
                self.i += 1
            self.line(t_ns)

    def line(self, t_ns, tail=""):
        s = self.sim.summary()
        t, end = t_ns / 1e9, self.end_ns / 1e9
        self.say(f"  t = {t:.3f} / {end:.3f} s ({100 * t / end:.0f} %), "
                 f"real-time factor {s['rtf']:.3g}{tail}")

    def last(self):
        """The closing line: where the loop ended, and how."""
        t_ns = self.sim.core.t_ns if self.sim.core is not None else self.t_ns
        self.line(t_ns, f"; {self.sim.state}")


def loop_matched(planner, controller, sim):
    """Every control-rate publisher and subscription of the three nodes is matched to every
    counterpart the ROS graph knows (the recorder's included), so that the first messages
    of the run reach every listener (:func:`flexarm_ros.node.matched`)."""
    return (matched(sim, sim.pub_js, sim.pub_tip, sim.pub_clock, sim.sub_du)
            and matched(controller, controller.pub_du, controller.sub_js)
            and matched(planner, planner.pub_sp, planner.pub_tip, planner.sub_clock))


#: Longest single wait of an EventsExecutor spin (s); see :func:`spin_until_finished`.
EVENTS_SPIN_S = 0.5


def spin_until_finished(executor, sim, stop=None):
    """Spin until the sim's run ends, or ``stop.requested`` (a StopRequest).

    SingleThreadedExecutor: spin_until_future_complete without a timeout (a
    timeout makes rclpy build a timer on every spin_once).

    EventsExecutor: spin_until_future_complete *with* a timeout, in a loop. The
    EventsExecutor of rclpy 7.1 (Jazzy) busy-waits when it spins without a
    deadline (``spin()``, or ``spin_until_future_complete``/``spin_once``
    without ``timeout_sec``): events posted from other threads (every timer, a
    message from another process, a stop request) then starve, so a real-time
    run never gets its first timer tick and the process livelocks at 100 % CPU.
    With a finite deadline it waits properly (test/ros/test_executors.py). Each
    call runs callbacks until the run ends or, when it runs out of work, until
    ``EVENTS_SPIN_S`` has passed: a busy lock-step loop stays inside one call, so a
    stop request reaches the loop through :func:`watch_stop` (a timer that stops
    the sim, which completes ``sim.finished_future``), not through this loop.
    """
    if stop is None:
        stop = StopRequest()
    if isinstance(executor, SingleThreadedExecutor):
        executor.spin_until_future_complete(sim.finished_future)
    else:
        while not sim.finished and not stop.requested:
            executor.spin_until_future_complete(sim.finished_future, timeout_sec=EVENTS_SPIN_S)


#: Period (s, wall) of the stop-request check of :func:`watch_stop`.
STOP_CHECK_S = 0.05


def watch_stop(node, stop, sim, period_s=STOP_CHECK_S, beat=None):
    """A timer on ``node`` that stops ``sim`` (:meth:`SimNode.stop`) once ``stop`` is
    requested, and calls ``beat`` (a :meth:`~flexarm_bringup.stall.StallGuard.beat`) on
    every tick: the tick proves that the executor still runs its timers.

    The signal handler only sets a flag (:mod:`flexarm_bringup.stop`); the stop itself
    runs here, as an ordinary callback of the executor, between two other callbacks.
    Timers get their turn on both executors even while the lock-step loop keeps them
    busy (rclpy's EventsExecutor supports no guard conditions, which would otherwise do).
    """
    beat = beat or (lambda: None)

    def check():
        beat()
        if stop.requested and not sim.finished:
            sim.stop(stop.reason)
    return node.create_timer(period_s, check)


def isolate(opts, domain_id=None):
    """The :class:`~flexarm_bringup.isolation.Isolation` of a run: ``domain_id`` (the
    argument of :func:`run_task`), else ``opts.domain``, else a free domain id locked
    for the run; ``opts.namespace`` or /flexarm."""
    domain = domain_id if domain_id is not None else opts.domain
    return Isolation(domain, opts.namespace, default_namespace=topics.NAMESPACE)


#: Period (s) of the foreign-publisher check during a run.
FOREIGN_CHECK_S = 0.25


def watch_foreign(node, sim, iso):
    """A :class:`~flexarm_bringup.isolation.ForeignWatch` of the run's topics, checked every
    FOREIGN_CHECK_S on a timer of ``node``: a foreign publisher stops the sim with the reason
    (the run then ends ``error``)."""
    own = {iso.topic(t): 1 for t in (topics.TRAJECTORY, topics.SETPOINT, topics.NOMINAL_TIP,
                                     topics.JOINT_STATES, topics.TIP, topics.DELTA_U,
                                     SERVO, topics.SIM_STATUS, topics.CLOCK)}
    watch = ForeignWatch(node, own)

    def tick():
        if watch.check() and not sim.finished:
            sim.abort(watch.reason())
    node.create_timer(FOREIGN_CHECK_S, tick)
    return watch


def _abs(name, iso=None):
    if iso is not None:
        return iso.topic(name)
    return name if name.startswith("/") else f"/{topics.NAMESPACE}/{name}"


def _published(planner, controller, sim, iso=None):
    out = {}
    for node in (planner, controller, sim):
        for name, n in node.counts.items():
            out[_abs(topics.CLOCK if name == "clock" else name, iso)] = n
    return out


def _stability(controller, h):
    """Controller type, weights and the sampled closed-loop spectral radius at every point."""
    built = controller.built
    if built.radius is not None:
        radius = built.radius
    else:
        from .stability import schedule_loop_radii
        radius = schedule_loop_radii(built.schedule, h)
    return {"controller": built.settings.controller, "weights": built.settings.describe(),
            "loop_spectral_radius": [float(r) for r in radius],
            "loop_spectral_radius_max": float(max(radius))}


def summarize(bag_path, table, sim_summary, published, recorded, schedule, out_of_order,
              iso=None):
    """Headline figures of a run from its bag (read back) and the nodes' counters."""
    data = read_bag(bag_path)
    js = data.joint.get(_abs(topics.JOINT_STATES, iso))
    sp = data.joint.get(_abs(topics.SETPOINT, iso))
    tip = data.point.get(_abs(topics.TIP, iso))
    y0 = data.point.get(_abs(topics.NOMINAL_TIP, iso))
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


def _relocate(obj, old, new):
    """``obj`` with every string that starts with the path ``old`` moved to ``new``."""
    if isinstance(obj, dict):
        return {k: _relocate(v, old, new) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_relocate(v, old, new) for v in obj]
    if isinstance(obj, str) and (obj == old or obj.startswith(old + "/")):
        return new + obj[len(old):]
    return obj


# ---------------------------------------------------------------------- command line
def format_summary(s):
    """The summary table printed at the end of a run."""
    rows = [("state", s.get("state")), ("model", s.get("model")),
            ("mode", f"{s.get('mode')} at {s.get('rate_hz'):g} Hz")]
    if s.get("isolation"):
        iso = s["isolation"]
        rows.append(("isolation", f"ROS domain {iso['domain_id']}, namespace "
                                  f"{iso['namespace']}, clock {iso['clock_topic']}"))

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
    from .outputs import summary_rows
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


#: ``flexarm run`` option of each node parameter, to name it in a refusal.
_OPTION_OF = {"force_limit": "--force-limit", "initial_disturbance": "--disturbance",
              "duration": "--duration", "t_acc": "--t-acc", "rate_hz": "--rate",
              "tail_s": "--tail", "n_points": "--n-points", "beta": "--beta",
              "du_timeout_s": "--du-timeout", "integrator": "--integrator", "mode": "--mode",
              "model": "MODEL"}


def refusal_message(exc):
    """A node's parameter error in the words of the command line, on one line:
    ``parameter force_limit:`` becomes ``--force-limit (parameter force_limit):``, and
    rclpy's range errors name the parameter first."""
    text = " ".join(str(exc).split())
    m = re.search(r"Parameter (\w+) out of range\. Min: (\S+), Max: (\S+), value: (\S+?):", text)
    if m:
        text = f"parameter {m.group(1)}: {m.group(4)} is out of range [{m.group(2)}, {m.group(3)}]"
    # the planner's hint for ros2 run; flexarm run has no option for the task's points
    text = re.sub(r": set it with -p \w+:=\[\.\.\.\]\)", "; give the model a task: section)",
                  text)

    def name(m):
        opt = _OPTION_OF.get(m.group(1))
        return f"{opt} (parameter {m.group(1)})" if opt else m.group(0)
    return re.sub(r"\bparameter (\w+)", name, text, count=1)


def _say(line):
    print(line, flush=True)     # progress reaches a pipe (tee, a supervisor's log) at once


def main_from_args(args):
    """Handler of ``flexarm run`` (arguments parsed by :mod:`flexarm_bringup.cli_run`).

    SIGINT, SIGTERM and SIGHUP end the run as an interrupt (:mod:`flexarm_bringup.stop`);
    the exit status is then 128 + the signal number.
    """
    opts = RunOptions(model=args.model, out=args.out, mode=args.mode, rate_hz=args.rate,
                      tail_s=args.tail, duration=args.duration, t_acc=args.t_acc,
                      n_points=args.n_points, beta=args.beta, force_limit=args.force_limit,
                      controller=getattr(args, "controller", "pd"),
                      disturbance=args.disturbance, feedforward=not args.no_feedforward,
                      du_timeout_s=args.du_timeout, executor=args.executor,
                      integrator=getattr(args, "integrator", defaults.INTEGRATOR),
                      lean=not getattr(args, "no_lean", False),
                      sensor_noise_std=getattr(args, "sensor_noise", None),
                      noise_seed=getattr(args, "noise_seed", 0),
                      start_timeout_s=getattr(args, "start_timeout", defaults.START_TIMEOUT_S),
                      domain=getattr(args, "domain", None),
                      namespace=getattr(args, "namespace", None),
                      markers=not getattr(args, "no_markers", False),
                      marker_rate_hz=getattr(args, "marker_rate", defaults.MARKER_RATE_HZ),
                      deflection_scale=getattr(args, "deflection_scale",
                                               defaults.DEFLECTION_SCALE),
                      animation=not getattr(args, "no_animation", False))
    quiet = getattr(args, "quiet", False)
    with StopSignals() as stop:
        try:
            res = run_task(opts, progress=None if quiet else _say, stop=stop)
        except RunRefused as exc:
            raise RunRefused(refusal_message(exc)) from None
        except RunFailed as exc:
            print(f"flexarm run: error: {' '.join(str(exc).split())}", file=sys.stderr,
                  flush=True)
            return 1
    print(f"flexarm run: {res.summary.get('state')}")
    if res.out_dir is None:
        print(f"  reason  {res.summary.get('reason')}")
        return res.exit_code
    print(format_summary(res.summary))
    print(f"  summary: {res.out_dir / 'summary.json'}")
    return res.exit_code
