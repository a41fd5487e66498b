"""The simulator node: the nonlinear flexible plant in the loop (thin shell over :mod:`.core`).

Topics (namespace ``/flexarm`` by default; stamps are simulation time)
---------------------------------------------------------------------
Publishes
    ``joint_states`` sensor_msgs/JointState, reliable, volatile, depth 100:
        every generalized coordinate by name, q = (e^m, eps^m): actuator
        coordinates (e1..e3, m or rad) then flexible deformations
        (``<element>.<deformation>``); position q, velocity q_dot, effort:
        the actuator force held over the last step (N, N m) and the elastic
        stress resultant K_eps eps for the flexible entries. One message per
        control step, the first at t = 0.
    ``tip`` geometry_msgs/PointStamped, reliable, volatile, depth 100:
        the measured tip position p_WT (m), frame ``frame_id``.
    ``/clock`` rosgraph_msgs/Clock, reliable, volatile, depth 100:
        the simulation time, once per step (the sim owns time).
    ``markers`` visualization_msgs/MarkerArray, reliable, volatile, depth 100:
        the deformed arm in frame ``frame_id`` every 1/``marker_rate_hz`` of
        simulated time (beams along their shape functions, hinges, cylinders,
        masses, tip path, nominal rigid-link ghost, a text with the time and
        ``deflection_scale``): :mod:`flexarm_sim.markers`.
    ``sim_status`` diagnostic_msgs/DiagnosticArray, reliable, transient_local, depth 1:
        the current state (waiting / ready / running / holding / done / stopped /
        error)
        and its reason, step, time, and the counters: missed, late, stale and
        dropped du messages, dropped and ignored trajectories, saturated steps,
        split steps, watchdog holds, timer overruns, wall time, real-time
        factor. Published on every change of state, when a counter of dropped
        or ignored messages changes (at most every ``STATUS_MIN_S``), and once
        a second while running or holding; depth 1, so a late joiner
        (``ros2 topic echo --once``) gets the current status.
Subscribes
    ``trajectory`` trajectory_msgs/JointTrajectory, reliable, transient_local:
        the plan; u0 per sample is the feed-forward, the start e0(0) sets the
        initial state. Joint names must be the model's actuators.
    ``delta_u`` sensor_msgs/JointState, reliable, volatile, depth 100:
        the feedback correction du (effort, one per actuator), stamped with
        the measurement it answers. Applied as u = u0 + du, held over the
        step (zero-order hold), clipped to ``force_limit``. Only with
        ``drives:=force`` (default).
    ``servo`` sensor_msgs/JointState, reliable, volatile, depth 100 (``drives:=servo``
        instead of ``delta_u``): the servo command for the step from its stamp
        (references at both ends and the gains, layout in
        :mod:`flexarm_ros.joint_states`); the drives apply the PD of eq. 19 inside the
        integration (:mod:`flexarm_model.servo`), plus u0 if ``feedforward``.
Service
    ``~/start`` std_srvs/Trigger: start when ``autostart`` is false.

Modes
-----
(the decisions and their counters: :mod:`flexarm_sim.protocol`, ROS-free)
``lockstep``: after publishing the measurement at t_k the sim waits for du
(or the servo command)
stamped t_k, then integrates to t_{k+1} at once: deterministic, equal bit
for bit to :func:`flexarm_bringup.closed_loop.run_closed_loop`. No du within
``du_timeout_s`` (wall) stops the simulation with an error.
``realtime``: a wall-clock timer steps once per period with the newest du
held; du for t_k not there (delivered to the ``delta_u`` subscription, its
callback run or not) when the step from t_k starts counts as *missed*, one
that arrives after that as *late*. Watchdog: no fresh du (one answering the
current or an earlier measurement newer than the held one) for
``watchdog_s`` (wall) makes the sim *hold*: state ``holding`` with the
reason, the plant frozen at the last step (no more steps; the last
measurement is published again every ``watchdog_s`` so that a restarted
controller can answer it). A du answering that measurement resumes the run;
none within a further ``du_timeout_s`` stops it with an error.

A plant step whose Newton iteration does not converge is redone from the
same state with 2, 4, ... 64 times the substeps (counted as *split steps*);
only if that fails too does the run stop with an error, which in real time
names the missed and late du counts (a closed loop that diverged because its
du came a period late).

Parameters
----------
model (string, read-only): built-in model name or YAML path.
mode (string, read-only): ``lockstep`` or ``realtime``.
rate_hz (double, read-only, Hz): control rate; the period is a whole number of ns.
tail_s (double, read-only, s): simulated time after the end of the plan (settling).
initial_disturbance (double[], read-only, m or rad): de^m added to the plan's start
    (default: the model's ``task.initial_disturbance``, else zeros).
force_limit (double[], N or N m): |u_i| <= limit_i; .inf for no limit.
feedforward (bool): apply u0 from the plan (false: u = du only).
du_timeout_s (double, s): lock-step wait for du before stopping with an error; real time:
    the longest hold of the watchdog before stopping with an error.
watchdog_s (double, s): real time: no fresh du for this long (wall) holds the plant.
drives (string, read-only): ``force`` (u = u0 + du from ``delta_u``, held over the step)
    or ``servo`` (the PD of eq. 19 from ``servo`` commands, in the drives: for pure force
    sources, e.g. paper_manipulator_pure; the controller must run ``controller:=servo``).
    A missed servo command in real time holds the last one's end reference.
integrator (string, read-only): fixed-step method, ``trbdf2`` (L-stable, default) or ``rk4``.
substeps (int, read-only): integrator substeps per period, 0 = automatic (trbdf2: 1;
    rk4: enough for omega_max h <= 2).
sensor_noise_std (double[3], read-only): std of seeded Gaussian noise added to every published
    position q (m, rad), velocity q_dot (per s) and tip coordinate (m); zeros (default): off.
noise_seed (int, read-only): seed of that noise (the same seed gives the same run).
autostart (bool): start once the plan and a controller are there.
wait_for_subscribers (string[], read-only): names of nodes (a recorder, ``recorder``)
    that must subscribe to every topic the sim publishes, each subscription matched on the
    sim's side, before the first step (default: none); nothing they record is then lost at
    the start, however slow discovery is.
exit_when_done (bool, read-only): ``main()`` returns when the run ends (0 done, 1 error).
frame_id (string, read-only): frame of ``tip`` and ``markers``.
publish_markers (bool, read-only): publish ``markers`` (default true).
marker_rate_hz (double, Hz of simulated time): 0 < rate <= rate_hz (default 30).
deflection_scale (double): flexible deformations drawn times this in ``markers`` (>= 0).
"""
import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterType
from rclpy.duration import Duration as RclpyDuration
from rclpy.exceptions import InvalidHandle
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from geometry_msgs.msg import PointStamped

from flexarm_ros import cdr
from flexarm_model import defaults
from flexarm_model.plan_table import task_disturbance  # noqa: F401  (re-exported)
from flexarm_model.timebase import period_ns, to_ns, to_s
from flexarm_ros.topics import (CLOCK, DELTA_U, JOINT_STATES, NAMESPACE, QOS_PLAN_READER, QOS_STATUS,
                                QOS_STREAM, SIM_STATUS, TIP, TRAJECTORY)
from flexarm_ros.messages import BadMessage, point_msg, table_from_trajectory, time_msg
from flexarm_ros.node import FlexarmNode, accept, declare, reject, run_node
from . import core
from . import protocol
from .protocol import MODES
from flexarm_model.servo import ServoCommand
from flexarm_ros.joint_states import DeltaUReader, ServoReader, joint_state_msg
from flexarm_ros.topics import SERVO
from .markers import MarkerStream

#: Actuator drives: force sources fed u0 + du, or servo drives running eq. 19.
DRIVES = ("force", "servo")
#: Longest wait (s) for every known joint_states/delta_u endpoint to match (controller_present).
MATCH_GRACE_S = 2.0
WAITING, READY, RUNNING, HOLDING, DONE, ERROR = ("waiting", "ready", "running", "holding",
                                                 "done", "error")
#: Ended on request (:meth:`SimNode.stop`: flexarm run interrupted by a signal).
STOPPED = "stopped"
ENDED = (DONE, STOPPED, ERROR)
_LEVEL = {WAITING: DiagnosticStatus.OK, READY: DiagnosticStatus.OK, RUNNING: DiagnosticStatus.OK,
          HOLDING: DiagnosticStatus.WARN, DONE: DiagnosticStatus.OK,
          STOPPED: DiagnosticStatus.WARN, ERROR: DiagnosticStatus.ERROR}
#: Longest wait (s) at exit (exit_when_done) for the readers to acknowledge every sample.
EXIT_ACK_WAIT_S = 10.0
#: Shortest interval (s) between two sim_status messages sent for changed counters.
STATUS_MIN_S = 0.2
#: Longest wait for the readers to acknowledge the last sim_status before the next one.
STATUS_ACK_WAIT = RclpyDuration(seconds=0.05)
#: sim_status values (DiagnosticStatus.values keys), in this order.
STATUS_KEYS = ("state", "mode", "steps", "t_s", "t_end_s", "wall_s", "rtf", "ticks", "missed",
               "late", "stale", "dropped", "du_received", "trajectories_dropped",
               "trajectories_ignored", "saturated_steps", "split_steps", "holds", "overruns")
#: Counters whose change is published at once (at most every STATUS_MIN_S).
_DROP_KEYS = ("dropped", "stale", "trajectories_dropped", "trajectories_ignored", "holds")


class SimNode(FlexarmNode):
    """The simulator node (see the module docstring for topics and parameters)."""

    def __init__(self, node_name="sim", namespace=NAMESPACE, lean=False, **kwargs):
        super().__init__(node_name, lean=lean, namespace=namespace, **kwargs)
        self.declare_model()
        m = self.mech
        self.mode = declare(self, "mode", "lockstep", "lockstep (deterministic) or realtime "
                            "(wall-clock timer)", read_only=True)
        if self.mode not in MODES:
            raise ValueError(f"parameter mode: {self.mode!r} is not one of {', '.join(MODES)}")
        self.rate_hz = declare(self, "rate_hz", description="control rate", read_only=True,
                               **defaults.declare_args("rate_hz"))
        self.dt_ns = period_ns(self.rate_hz)
        self.tail_ns = to_ns(declare(self, "tail_s", description="simulated time after the end "
                                     "of the plan", read_only=True,
                                     **defaults.declare_args("tail_s")))
        dist = declare(self, "initial_disturbance", task_disturbance(m).tolist(),
                       "initial actuator-coordinate disturbance de^m added to the plan's start, "
                       "actuator order " + ", ".join(m.input_names), "m or rad",
                       read_only=True, ptype=ParameterType.PARAMETER_DOUBLE_ARRAY)
        self.disturbance = self._check_vector("initial_disturbance", dist, finite=True)
        lim = declare(self, "force_limit", [math.inf] * m.n_m,
                      "actuator force limits |u_i| <= limit_i (.inf: none), actuator order "
                      + ", ".join(m.input_names), "N or N m",
                      ptype=ParameterType.PARAMETER_DOUBLE_ARRAY)
        self.force_limit = self._check_limit(lim)
        self.feedforward = declare(self, "feedforward", True,
                                   "apply the planned feed-forward u0 (u = u0 + du)")
        self.du_timeout_s = declare(self, "du_timeout_s", description="lock-step: longest wait "
                                    "for du before stopping with an error; real time: longest "
                                    "watchdog hold before stopping with an error",
                                    **defaults.declare_args("du_timeout_s"))
        self.watchdog_s = declare(self, "watchdog_s", description="real time: no fresh du for "
                                  "this long holds the plant (frozen at the last step)",
                                  **defaults.declare_args("watchdog_s"))
        self.integrator = declare(self, "integrator", defaults.INTEGRATOR, "fixed-step "
                                  "integrator: trbdf2 (L-stable implicit) or rk4", read_only=True)
        if self.integrator not in core.INTEGRATORS:
            raise ValueError(f"parameter integrator: {self.integrator!r} is not one of "
                             f"{', '.join(core.INTEGRATORS)}")
        self.drives = declare(self, "drives", "force", "actuator drives: force (u = u0 + du "
                              "from delta_u) or servo (the PD of eq. 19 from servo commands, "
                              "inside the integration)", read_only=True)
        if self.drives not in DRIVES:
            raise ValueError(f"parameter drives: {self.drives!r} is not one of "
                             f"{', '.join(DRIVES)}")
        self.servo = self.drives == "servo"
        self.substeps = declare(self, "substeps", 0, "integrator substeps per control period "
                                "(0: automatic; trbdf2 1, rk4 omega_max h <= 2)",
                                read_only=True, low=0, high=100000)
        noise_std = declare(self, "sensor_noise_std", [0.0, 0.0, 0.0],
                            "std of seeded Gaussian noise on every published position, "
                            "velocity and tip coordinate (zeros: off)", "m or rad; per s; m",
                            read_only=True, ptype=ParameterType.PARAMETER_DOUBLE_ARRAY)
        self.noise_seed = declare(self, "noise_seed", 0, "seed of the sensor noise",
                                  read_only=True, low=0, high=2 ** 31 - 1)
        self.sensor_noise_std = core.SensorNoise(noise_std, self.noise_seed).std  # validates
        self.autostart = declare(self, "autostart", True, "start when the plan and a "
                                 "controller are there (false: wait for ~/start)")
        wait_for = declare(self, "wait_for_subscribers", [""], "node names (a recorder) that "
                           "must subscribe to every topic the sim publishes, matched, before "
                           "the first step", read_only=True,
                           ptype=ParameterType.PARAMETER_STRING_ARRAY)
        self.wait_for_subscribers = [n for n in wait_for if n]
        self.exit_when_done = declare(self, "exit_when_done", False,
                                      "main() returns when the run ends", read_only=True)
        self.frame_id = declare(self, "frame_id", "world", "frame of the tip position",
                                read_only=True)
        self.output = declare(self, "output", "tip", "model output point published on tip",
                              read_only=True)
        if self.output not in m.outputs:
            raise ValueError(f"parameter output: model {m.name!r} has no output "
                             f"{self.output!r}; outputs: {', '.join(m.outputs) or 'none'}")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.markers = MarkerStream(self, m, self.rate_hz, self.frame_id, self.output)

        self.names = tuple(m.input_names) + tuple(m.flexible_names)
        # the streams go out as serialized bytes from fixed templates, du comes in raw
        # (flexarm_ros.cdr); None: a codec failed its self-check, plain messages
        log = self.get_logger()
        self._enc_js = cdr.make(cdr.JointStateCodec, self.names, logger=log)
        self._enc_tip = cdr.make(cdr.PointStampedCodec, self.frame_id, logger=log)
        self._enc_clock = cdr.make(cdr.ClockCodec, logger=log)
        self._du_reader = (ServoReader if self.servo else DeltaUReader)(m.input_names,
                                                                         logger=log)
        self.pub_js = self.create_publisher(JointState, JOINT_STATES, QOS_STREAM)
        self.pub_tip = self.create_publisher(PointStamped, TIP, QOS_STREAM)
        self.pub_clock = self.create_publisher(Clock, CLOCK, QOS_STREAM)
        self.pub_status = self.create_publisher(DiagnosticArray, SIM_STATUS, QOS_STATUS)
        self.create_subscription(JointTrajectory, TRAJECTORY, self._on_trajectory,
                                 QOS_PLAN_READER)
        # sub_du: the controller's answers, du or (servo drives) the servo commands
        self.sub_du = self.create_subscription(JointState, SERVO if self.servo else DELTA_U,
                                               self._on_delta_u, QOS_STREAM, raw=True)
        self.create_service(Trigger, "~/start", self._on_start)
        self._supervisor = self.create_timer(0.05, self._supervise)
        self._rt_timer = None
        self._weak_since = None

        self.table = None
        self.core = None
        self.end_ns = None
        self.state = WAITING
        self.reason = "waiting for the trajectory"
        self.start_requested = False
        #: Done (result: the final state) when the run ends; spin_until_future_complete on it.
        self.finished_future = Future()
        self.counts = {"joint_states": 0, "tip": 0, "clock": 0, "sim_status": 0}
        if self.markers.enabled:
            self.counts["markers"] = 0
        self.stats = {"du_received": 0, "dropped": 0, "stale": 0, "missed": 0, "late": 0,
                      "overruns": 0, "ticks": 0, "trajectories_dropped": 0,
                      "trajectories_ignored": 0, "holds": 0}
        #: the stepping decisions and their counters (in self.stats): flexarm_sim.protocol
        self.protocol = protocol.StepProtocol(
            self.mode, to_s(self.dt_ns), self.du_timeout_s, self.watchdog_s,
            held_du=None if self.servo else np.zeros(m.n_m),   # du or ServoCommand
            what="servo command" if self.servo else "delta_u", stats=self.stats)
        self._published_drops = None
        self.wall_start = self.wall_end = None
        self._last_status = 0.0
        self._publish_status()
        self.get_logger().info(
            f"model {m.name!r}: {m.n_m} actuators ({', '.join(m.input_names)}), "
            f"{m.n_eps} flexible; {self.mode} at {self.rate_hz:g} Hz; waiting for the trajectory")

    # ------------------------------------------------------------------ parameters
    def _check_vector(self, name, values, finite):
        v = np.asarray(values, float).reshape(-1)
        if v.shape != (self.mech.n_m,):
            raise ValueError(f"parameter {name}: {v.size} entries, expected {self.mech.n_m} "
                             f"(actuators {', '.join(self.mech.input_names)})")
        if finite and not np.all(np.isfinite(v)):
            raise ValueError(f"parameter {name}: entries must be finite, got {v.tolist()}")
        return v

    def _check_limit(self, values):
        v = self._check_vector("force_limit", values, finite=False)
        if np.any(np.isnan(v)) or np.any(v <= 0):
            raise ValueError(f"parameter force_limit: entries must be > 0 (.inf for no limit), "
                             f"got {v.tolist()}")
        return v

    def _on_set_parameters(self, params):
        for p in params:
            if p.name == "force_limit":
                try:
                    self._check_limit(p.value)
                except ValueError as exc:
                    return reject(str(exc))
        for p in params:
            if p.name == "force_limit":
                self.force_limit = self._check_limit(p.value)
                if self.core is not None:
                    self.core.set_force_limit(self.force_limit)
            elif p.name == "feedforward":
                self.feedforward = bool(p.value)
            elif p.name == "du_timeout_s":
                self.du_timeout_s = self.protocol.du_timeout_s = float(p.value)
            elif p.name == "watchdog_s":
                self.watchdog_s = self.protocol.watchdog_s = float(p.value)
            elif p.name == "autostart":
                self.autostart = bool(p.value)
        return accept()

    # ------------------------------------------------------------------ inputs
    def _on_trajectory(self, msg):
        if self.state in (RUNNING, HOLDING) + ENDED:
            self.stats["trajectories_ignored"] += 1
            self.get_logger().warn("a new trajectory arrived while the simulation is "
                                   f"{self.state}: ignored (restart the sim to use it; "
                                   f"{self.stats['trajectories_ignored']} ignored so far)",
                                   throttle_duration_sec=1.0)
            return
        try:
            table = table_from_trajectory(msg, self.mech.input_names)
        except BadMessage as exc:
            self.stats["trajectories_dropped"] += 1
            self.get_logger().error(f"trajectory dropped: {exc} "
                                    f"({self.stats['trajectories_dropped']} dropped so far)",
                                    throttle_duration_sec=1.0)
            return
        try:
            state0, u0 = core.initial_state(self.mech, table.e[0], self.disturbance)
            sim = core.SimCore(self.mech, self.dt_ns, state0, u0, force_limit=self.force_limit,
                               substeps=self.substeps or None, output=self.output,
                               method=self.integrator,
                               sensor_noise=core.SensorNoise(self.sensor_noise_std,
                                                             self.noise_seed))
        except Exception as exc:  # noqa: BLE001 - a model failure must not kill the node
            self._fail(f"cannot set up the simulation from the trajectory: {exc}")
            return
        self._warm_up(state0, u0, sim.substeps)
        self.table, self.core = table, sim
        self.end_ns = table.end_ns + self.tail_ns
        self.get_logger().info(
            f"trajectory: {len(table.t_ns)} samples, {to_s(table.end_ns):.4g} s + tail "
            f"{to_s(self.tail_ns):.4g} s; {sim.substeps} {self.integrator} substep(s) per period")
        self._set_state(WAITING, "waiting for the controller")

    def _warm_up(self, state0, u0, substeps):
        """One step and one measurement on a throwaway plant (its own workspace: the real
        one is untouched, so the run is the same bit for bit), so that loading the
        compiled kernels (numba's cache: about 0.5 s on the paper arm in a fresh process)
        happens before the run and not in its first step: lock-step wall time, and in real
        time a first step that would overrun by that much."""
        try:
            warm = core.SimCore(self.mech, self.dt_ns, state0, u0, substeps=substeps,
                                output=self.output, method=self.integrator)
            if self.servo:
                warm.advance_servo(ServoCommand.hold(0, state0[:self.mech.n_m]), u0, u0)
            else:
                warm.advance(u0)
            warm.measure()
        except Exception as exc:  # noqa: BLE001 - the real run reports real failures
            self.get_logger().debug(f"warm-up step failed: {exc}")

    def _on_start(self, request, response):
        if self.state in (RUNNING, HOLDING) + ENDED:
            response.success = False
            response.message = f"cannot start: the simulation is {self.state}"
            return response
        self.start_requested = True
        response.success = True
        response.message = "starting as soon as the plan and a controller are there"
        self._supervise()
        return response

    def controller_present(self):
        """A controller (a node that subscribes to joint_states and publishes delta_u) is
        there and matched both ways.

        Matched subscription and publisher counts alone are not enough: a recorder or any
        other listener on joint_states makes the count 1 before the controller's
        subscription is matched, and the first measurement, published then, never reaches
        the controller (lock-step then stops at t = 0 after ``du_timeout_s``). So the
        graph must show a node that does both, and every joint_states subscription and
        delta_u publisher the graph knows must be matched to this node. If an endpoint
        stays unmatched (an incompatible QoS, say) for ``MATCH_GRACE_S`` while a
        controller is there, the sim goes on without it (logged).
        """
        weak = (self.pub_js.get_subscription_count() >= 1
                and self.sub_du.get_publisher_count() >= 1)
        if not weak:
            self._weak_since = None
            return False
        readers = self.get_subscriptions_info_by_topic(self.pub_js.topic_name)
        writers = self.get_publishers_info_by_topic(self.sub_du.topic_name)
        nodes = lambda infos: {(i.node_namespace, i.node_name) for i in infos}  # noqa: E731
        if not nodes(readers) & nodes(writers):
            self._weak_since = None
            return False
        if (self.pub_js.get_subscription_count() >= len(readers)
                and self.sub_du.get_publisher_count() >= len(writers)):
            return True
        now = time.monotonic()
        if self._weak_since is None:
            self._weak_since = now
        if now - self._weak_since < MATCH_GRACE_S:
            return False
        self.get_logger().warn(
            f"starting although not every endpoint is matched: joint_states "
            f"{self.pub_js.get_subscription_count()} of {len(readers)} subscriptions, "
            f"delta_u {self.sub_du.get_publisher_count()} of {len(writers)} publishers",
            throttle_duration_sec=10.0)
        return True

    def published(self):
        """The publishers of the run's data: joint_states, tip, /clock, sim_status, markers."""
        pubs = [self.pub_js, self.pub_tip, self.pub_clock, self.pub_status]
        return pubs + ([self.markers.pub] if self.markers.pub is not None else [])

    def subscribers_present(self):
        """Every node named in ``wait_for_subscribers`` subscribes (in this node's view of
        the graph) to every topic the sim publishes, and each of the sim's publishers is
        matched to every subscription the graph shows on its topic.

        A subscriber seeing the sim's publishers matched is not enough: discovery is not
        symmetric, and until the sim's writer has matched a reader, what it publishes does
        not reach that reader (volatile QoS; a recorder got only the last 3 of 77
        measurements so). True at once when no node is named.
        """
        if not self.wait_for_subscribers:
            return True
        for pub in self.published():
            infos = self.get_subscriptions_info_by_topic(pub.topic_name)
            names = {i.node_name for i in infos}
            missing = [n for n in self.wait_for_subscribers if n not in names]
            if missing or pub.get_subscription_count() < len(infos):
                self.get_logger().info(
                    f"waiting for {', '.join(missing) or 'the subscriptions'} on "
                    f"{pub.topic_name} ({pub.get_subscription_count()} of {len(infos)} "
                    f"matched; wait_for_subscribers)", throttle_duration_sec=5.0)
                return False
        return True

    def start(self):
        """Start stepping now (the plan must be there); used by the all-in-one runner."""
        if self.core is None:
            raise RuntimeError("cannot start the simulation before the trajectory arrived")
        if self.state not in (WAITING, READY):
            raise RuntimeError(f"cannot start: the simulation is {self.state}")
        self._set_state(RUNNING, "running")
        self.wall_start = time.monotonic()
        self._publish_measurement()
        self.protocol.start(self.core.t_ns, self.core.k, time.monotonic())
        # real time: the wall-clock timer starts once the controller has answered this
        # first measurement (_on_delta_u), or after du_timeout_s without it (_supervise):
        # a step never begins before the loop is closed, whatever DDS's matching order

    def abort(self, reason):
        """End the run now with state ``error`` and ``reason`` (a supervisor's verdict, such
        as ``flexarm run``'s foreign-publisher check); nothing if it has ended already."""
        if not self.finished:
            self._fail(reason)

    # ------------------------------------------------------------------ protocol
    @property
    def expect_ns(self):
        """The stamp (ns) of the measurement waiting for its du."""
        return self.protocol.expect_ns

    @property
    def held_du(self):
        """The du (or servo command) applied over the next step."""
        return self.protocol.held_du

    @property
    def held_stamp(self):
        """The stamp (ns) of the measurement the held du answered (-1: none yet)."""
        return self.protocol.held_stamp

    def _act(self, action):
        """Do what the protocol decided (:mod:`flexarm_sim.protocol`)."""
        kind = action.kind
        if kind == protocol.ADVANCE:
            self._advance()
        elif kind == protocol.START_TIMER:
            if action.reason:
                self.get_logger().warn(action.reason)
            if self._rt_timer is None and self.state == RUNNING:
                self._rt_timer = self.create_timer(self.core.dt, self._rt_tick)
        elif kind == protocol.HOLD:
            if self._rt_timer is not None:
                self._rt_timer.cancel()
            self._set_state(HOLDING, action.reason)
            self.get_logger().warn(self.reason)
        elif kind == protocol.RESUME:
            self._set_state(RUNNING, action.reason)
            self.get_logger().info(self.reason)
            if self._rt_timer is not None:
                self._rt_timer.reset()
        elif kind == protocol.REPUBLISH:
            self._publish_measurement()
        elif kind == protocol.FAIL:
            self._fail(action.reason)

    def _on_delta_u(self, data):
        try:
            t_ns, du = self._du_reader.read_raw(data)
        except BadMessage as exc:
            self.stats["dropped"] += 1
            self.get_logger().warn(f"{self.sub_du.topic_name} dropped: {exc} "
                                   f"({self.stats['dropped']} dropped so far)",
                                   throttle_duration_sec=1.0)
            return
        for action in self.protocol.on_du(t_ns, du, time.monotonic()):
            self._act(action)

    # ------------------------------------------------------------------ stepping
    def _advance(self):
        """Integrate from t_k to t_{k+1} with the held du, publish the new measurement."""
        sim = self.core
        t_k = sim.t_ns
        try:
            if self.servo:
                self._advance_servo(sim, t_k)
            else:
                u = self.held_du.copy()
                if self.feedforward:
                    u = self.table.sample(t_k).u0 + u
                sim.advance(u)
        except Exception as exc:  # noqa: BLE001 - numerical failure: report, do not die
            self._fail(f"integration failed at t = {to_s(t_k):.6g} s: {exc}"
                       + self.protocol.miss_note())
            return
        self._publish_measurement()
        if sim.t_ns >= self.end_ns:
            self._finish()
            return
        self.protocol.advanced(sim.t_ns, sim.k, time.monotonic())

    def _advance_servo(self, sim, t_k):
        """The step with the servo drives: the held command (none yet: hold the position)."""
        cmd = self.held_du
        if cmd is None:
            cmd = ServoCommand.hold(t_k, sim.state[:sim.n_m])
        if self.feedforward:
            u0a, u0b = self.table.sample(t_k).u0, self.table.sample(t_k + sim.dt_ns).u0
        else:
            u0a = u0b = np.zeros(sim.n_m)
        sim.advance_servo(cmd, u0a, u0b)

    def _rt_tick(self):
        action = self.protocol.tick(time.monotonic(), self._take_pending_du)
        if action is not None:
            self._act(action)

    def _take_pending_du(self):
        """Handle the delta_u messages that have reached this node's subscription but whose
        callback the executor has not run yet (real time, at the start of a step).

        A du that has arrived when the step begins is not a miss, whatever the order in
        which the executor runs the ready callbacks: the EventsExecutor runs a timer tick
        that is already due before a message callback queued after it, so without this a
        tick that comes late (and the one that catches up after it) counts the du that
        arrived just before it as missed. The executor's own callback then finds nothing.
        """
        sub = self.sub_du
        try:
            with sub.handle:
                for _ in range(QOS_STREAM.depth):
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    self._on_delta_u(got[0])
        except InvalidHandle:
            pass

    def _publish_measurement(self):
        meas = self.core.measure()
        t_ns = meas.t_ns
        if self._enc_clock is not None:
            self.pub_clock.publish(self._enc_clock.encode(t_ns))
        else:
            self.pub_clock.publish(Clock(clock=time_msg(t_ns)))
        self.counts["clock"] += 1
        if self._enc_js is not None:
            self.pub_js.publish(self._enc_js.encode(t_ns, meas.q, meas.q_dot, meas.effort))
        else:
            self.pub_js.publish(joint_state_msg(self.names, meas))
        self.counts["joint_states"] += 1
        if meas.p_WT is not None:
            if self._enc_tip is not None:
                self.pub_tip.publish(self._enc_tip.encode(t_ns, meas.p_WT))
            else:
                self.pub_tip.publish(point_msg(meas.p_WT, t_ns, self.frame_id))
            self.counts["tip"] += 1
        if self.markers.due(t_ns) and self.markers.publish(t_ns, meas.q,
                                                           self.table.sample(t_ns).e,
                                                           seed=self.core.dyn.kin,
                                                           x=self.core.measured_x):
            self.counts["markers"] += 1

    # ------------------------------------------------------------------ supervision
    def _supervise(self):
        now = time.monotonic()
        if self.state in (WAITING, READY) and self.core is not None:
            if self.controller_present() and self.subscribers_present():
                if self.autostart or self.start_requested:
                    self.start()
                elif self.state != READY:
                    self._set_state(READY, "ready: call ~/start")
        elif self.state in (RUNNING, HOLDING):
            action = self.protocol.supervise(now)
            if action is not None:
                self._act(action)
                if action.kind == protocol.FAIL:
                    return
        if self.state in (RUNNING, HOLDING) and now - self._last_status >= 1.0:
            self._publish_status()
        elif (now - self._last_status >= STATUS_MIN_S
              and self._drop_counts() != self._published_drops):
            self._publish_status()

    def _drop_counts(self):
        return tuple(self.stats[k] for k in _DROP_KEYS)

    def _finish(self):
        self.protocol.end()
        self.wall_end = time.monotonic()
        self._stop_timer()
        s = self.summary()
        self._set_state(DONE, f"done: {s['steps']} steps to t = {s['t_s']:.6g} s in "
                              f"{s['wall_s']:.3g} s wall (real-time factor {s['rtf']:.3g}); "
                              f"missed {s['missed']}, late {s['late']}, dropped {s['dropped']}, "
                              f"saturated {s['saturated_steps']}")
        self._resolve()
        self.get_logger().info(self.reason)

    def stop(self, reason):
        """End the run now on request (an interrupt): no further step, state ``stopped``
        with ``reason``; the counters keep what was done so far."""
        if self.state in ENDED:
            return
        self.protocol.end()
        self.wall_end = time.monotonic()
        self._stop_timer()
        self._set_state(STOPPED, reason)
        self._resolve()
        self.get_logger().warn(f"stopped at step {self.core.k if self.core else 0}: {reason}")

    def _fail(self, reason):
        self.protocol.end()
        self.wall_end = time.monotonic()
        self._stop_timer()
        self._set_state(ERROR, reason)
        self._resolve()
        self.get_logger().error(reason)

    def _resolve(self):
        if not self.finished_future.done():
            self.finished_future.set_result(self.state)

    def _stop_timer(self):
        # Cancel only: this runs inside the timer's own callback, where destroying the
        # timer is unsafe with some executors; it goes with the node.
        if self._rt_timer is not None:
            self._rt_timer.cancel()

    @property
    def finished(self):
        return self.state in ENDED

    def summary(self):
        """Counters and timing of the run so far (a dict)."""
        k = self.core.k if self.core is not None else 0
        t_s = to_s(self.core.t_ns) if self.core is not None else 0.0
        wall = 0.0
        if self.wall_start is not None:
            wall = (self.wall_end or time.monotonic()) - self.wall_start
        out = {"state": self.state, "reason": self.reason, "mode": self.mode, "steps": k,
               "t_s": t_s, "t_end_s": to_s(self.end_ns) if self.end_ns is not None else None,
               "wall_s": wall, "rtf": t_s / wall if wall > 0 else 0.0,
               "saturated_steps": self.core.saturated_steps if self.core is not None else 0,
               "split_steps": self.core.split_steps if self.core is not None else 0,
               "published": dict(self.counts)}
        out.update(self.stats)
        return out

    def _has_sim_drops(self):
        return any(self.stats[k] for k in _DROP_KEYS + ("late", "missed"))

    def counter_line(self):
        """'message counters: ...' of the sim's drop and timing counters (the last log line)."""
        keys = ("dropped", "stale", "late", "missed", "trajectories_dropped",
                "trajectories_ignored", "holds")
        split = self.core.split_steps if self.core is not None else 0
        return ("message counters: " + " ".join(f"{k}={self.stats[k]}" for k in keys)
                + f" split_steps={split}")

    def _set_state(self, state, reason):
        self.state, self.reason = state, reason
        self._publish_status()

    def _publish_status(self):
        self._last_status = time.monotonic()
        self._published_drops = self._drop_counts()
        s = self.summary()
        st = DiagnosticStatus(level=_LEVEL[self.state], name=self.get_fully_qualified_name(),
                              message=f"{self.state}: {self.reason}", hardware_id=self.mech.name)
        st.values = [KeyValue(key=k, value=str(s[k])) for k in STATUS_KEYS]
        msg = DiagnosticArray()
        msg.header.stamp = time_msg(self.core.t_ns if self.core is not None else 0)
        msg.status = [st]
        # The status writer keeps one sample (late joiners get the current status only), so
        # a sample that a reader has not acknowledged yet would be replaced by this one:
        # give the readers (a recorder wants every sample) a short time to acknowledge the
        # last one first. Acknowledgements come from DDS's own threads, not this executor.
        if self.counts["sim_status"] and self.pub_status.get_subscription_count():
            self.pub_status.wait_for_all_acked(STATUS_ACK_WAIT)
        self.counts["sim_status"] += 1
        self.pub_status.publish(msg)


def main(args=None):
    """``ros2 run flexarm_sim sim_node [--ros-args -p name:=value ...]``."""
    def finished(node):
        if node.exit_when_done and node.finished:
            # the readers (a recorder) acknowledge every sample before this process ends:
            # a sample lost on the way is resent only while the writer exists
            deadline = time.monotonic() + EXIT_ACK_WAIT_S
            for pub in node.published():
                left = max(0.0, deadline - time.monotonic())
                if not pub.wait_for_all_acked(_seconds(left)):
                    node.get_logger().warn(f"{pub.topic_name}: not every subscription "
                                           f"acknowledged the last messages within "
                                           f"{EXIT_ACK_WAIT_S:g} s; they may have lost some")
            return 0 if node.state == DONE else 1
        return None
    return run_node(lambda: SimNode(), args, finished)


def _seconds(s):
    from rclpy.duration import Duration
    return Duration(seconds=s)


if __name__ == "__main__":
    import sys
    sys.exit(main())
