"""The controller node: gain-scheduled PD, LQR or LQG (shell over :mod:`.core`, :mod:`.designs`).

Topics (namespace ``/flexarm`` by default)
------------------------------------------
Subscribes
    ``trajectory`` trajectory_msgs/JointTrajectory, reliable, transient_local:
        the plan; the gain schedule is computed from it (LINEAR at
        ``n_points`` times, paper eq. 20-23) and e0(t), e0_dot(t) are the
        references. Joint names must be the model's actuators.
    ``joint_states`` sensor_msgs/JointState, reliable, volatile, depth 100:
        measured actuator coordinates and velocities, picked by name (pd and
        lqg use only these: collocated actuator feedback; lqr uses every
        coordinate, the flexible ones too: the full state).
    ``tip`` geometry_msgs/PointStamped, reliable, volatile, depth 100:
        only for ``controller:=lqg`` with 'tip' in ``lqg_outputs``: the
        measured tip, paired with joint_states by stamp.
Publishes
    ``delta_u`` sensor_msgs/JointState, reliable, volatile, depth 100:
        du = -Kp de - Kv de_dot (effort, N or N m; names = actuators),
        stamped with the stamp of the measurement it answers. Not with ``servo``.
    ``servo`` sensor_msgs/JointState, reliable, volatile, depth 100 (``controller:=servo``
        instead of ``delta_u``): per measurement at t_k, the command to the sim's servo
        drives (``drives:=servo``) for [t_k, t_{k+1}]: e0 and e0_dot at both ends and
        the scheduled Kp, Kv (eq. 20-21), stamped t_k; layout in
        :mod:`flexarm_ros.joint_states`. The drives evaluate eq. 19 inside the plant's
        integration.

The joint_states subscription and the delta_u publisher are created only
once the schedule exists, so a simulator that sees them knows the
controller can answer.

Bad messages are logged (one line a second) and dropped; a trajectory that
differs from the one in use while measurements are coming in (within
``ACTIVE_S``) is ignored (a second plan mid-run); a measurement older than
the last one is answered and counted. The counters (``joint_states_dropped``,
``joint_states_out_of_order``, ``trajectory_dropped``, ``trajectory_ignored``)
are in ``counters`` and in the node's last log line (``message counters:
...``).

Parameters
----------
model (string, read-only): built-in model name or YAML path (the same as the sim's).
n_points (int, 1..1000 = flexarm_model.limits.MAX_LINEARIZATIONS): number of linearization
    points (the paper's 13).
beta (double, (0, 10]): relative damping of the servo loops (paper 0.7 ... 0.9).
controller (string): pd (eq. 19-23, sampled), lqr or lqg (:mod:`flexarm_control.designs`),
    or servo (eq. 19-23 in the sim's servo drives). Switching between servo and the others
    is refused once the output topic exists (restart the node; the sim's ``drives`` is
    read-only too).
lqr_q (double[], 2 n_q or (2 n_q)^2): LQR state weight Q_x of [dq, dq_dot] (diagonal or
    row-major matrix; SI units^-2).
lqr_r (double[], n_m or n_m^2): LQR input weight R (1/N^2, 1/(N m)^2), positive definite.
lqr_tip (double[], 3 or 9): tip-error weight W_tip (1/m^2), added as C_tip^T W_tip C_tip.
lqg_outputs (string[]): what the Kalman filter measures: actuators (required),
    actuator_rates, tip.
lqg_process_noise (double[], n_q or n_q^2): covariance of a generalized force noise on
    every coordinate (N^2, (N m)^2).
lqg_sensor_noise (double[], n_y or n_y^2): measurement noise covariance, positive definite.
Changing any of these recomputes the schedule and the design and swaps them in between
two messages; a setting that is invalid, a design without a stabilizing solution or with
an unstable sampled loop at some schedule point, or LINEAR failing, is rejected with
the reason naming the parameter, and the node keeps what it had.
"""
import time

import numpy as np
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterType
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexarm_model import defaults
from flexarm_ros import cdr
from flexarm_ros.joint_states import JointStateReader, delta_u_msg, servo_arrays, servo_msg
from flexarm_ros.messages import BadMessage, stamp_ns, table_from_trajectory
from flexarm_ros.node import FlexarmNode, accept, declare, reject, run_node
from flexarm_ros.topics import (DELTA_U, JOINT_STATES, NAMESPACE, QOS_PLAN_READER, QOS_STREAM, SERVO,
                                TIP, TRAJECTORY)
from . import core, designs

_DA = ParameterType.PARAMETER_DOUBLE_ARRAY
_SA = ParameterType.PARAMETER_STRING_ARRAY
#: Parameters that change the design (all are re-validated together).
DESIGN_PARAMS = ("n_points", "beta", "controller", "lqr_q", "lqr_r", "lqr_tip", "lqg_outputs",
                 "lqg_process_noise", "lqg_sensor_noise")

#: A trajectory that arrives within this wall time (s) of the last measurement is a second
#: plan mid-run and is ignored.
ACTIVE_S = 1.0


class ControllerNode(FlexarmNode):
    """The controller node (see the module docstring for topics and parameters)."""

    def __init__(self, node_name="controller", namespace=NAMESPACE, lean=False, **kwargs):
        super().__init__(node_name, lean=lean, namespace=namespace, **kwargs)
        self.declare_model()
        self.n_points = declare(self, "n_points", description="number of linearization points "
                                "of the gain schedule", **defaults.declare_args("n_points"))
        self.beta = declare(self, "beta", description="relative damping of the servo loops "
                            "(paper 0.7 ... 0.9)", **defaults.declare_args("beta"))
        core.validate_settings(self.n_points, self.beta)
        m = self.mech
        d = designs.settings_for(m, "pd")
        self.controller = declare(self, "controller", "pd", "controller type: "
                                  + ", ".join(designs.CONTROLLERS))
        self.lqr_q = declare(self, "lqr_q", np.diag(d.Q).tolist(), "LQR state weight of "
                             "[dq, dq_dot]: diagonal or row-major matrix", "SI^-2", ptype=_DA)
        self.lqr_r = declare(self, "lqr_r", np.diag(d.R).tolist(), "LQR input weight: "
                             "diagonal or row-major matrix", "1/N^2", ptype=_DA)
        self.lqr_tip = declare(self, "lqr_tip", np.diag(d.W_tip).tolist() or [0.0],
                               "LQR tip-error weight through the output matrix", "1/m^2",
                               ptype=_DA)
        self.lqg_outputs = declare(self, "lqg_outputs", list(d.outputs), "LQG measurements: "
                                   + ", ".join(designs.LQG_OUTPUTS), ptype=_SA)
        self.lqg_process_noise = declare(self, "lqg_process_noise", np.diag(d.QN).tolist(),
                                         "LQG generalized force noise covariance", "N^2",
                                         ptype=_DA)
        self.lqg_sensor_noise = declare(self, "lqg_sensor_noise", np.diag(d.RN).tolist(),
                                        "LQG measurement noise covariance", "SI^2", ptype=_DA)
        self.settings = self._settings({})     # raises naming the parameter
        self.add_on_set_parameters_callback(self._on_set_parameters)
        log = self.get_logger()
        # joint_states are taken raw and read at fixed offsets, du goes out as serialized
        # bytes (flexarm_ros.cdr); plain messages if a codec fails its self-check
        names = tuple(m.input_names) + tuple(m.flexible_names)
        self.reader = JointStateReader(m.input_names, names, log)
        self.state_reader = JointStateReader(names, names, log)   # lqr, lqg: every coordinate
        self._enc_du = cdr.make(cdr.JointStateCodec, m.input_names, "", 0, 0, m.n_m, logger=log)
        n = m.n_m
        self._enc_servo = cdr.make(cdr.JointStateCodec, m.input_names, "", 2 * n, 2 * n,
                                   2 * n * n, logger=log)
        self.table = None
        self.core = None
        self.schedule = None
        self.pub_du = None
        self.sub_js = None
        self.sub_tip = None
        self.built = None            # core.Controller: schedule, design and core
        self._tips = {}              # lqg with the tip measured: stamp -> tip
        self._pending = None         # joint_states waiting for its tip
        self.error = None            # why the last trajectory gave no controller
        self.counts = {self._out_topic(self.controller): 0}
        self.dropped = 0
        self.counters = {"joint_states_dropped": 0, "joint_states_out_of_order": 0,
                         "trajectory_dropped": 0, "trajectory_ignored": 0}
        self._last_js_wall = None
        self._last_stamp = None
        #: Why the last trajectory could not be used (None: no error); flexarm run fails
        #: at once on it instead of waiting for a schedule that will not come.
        self.error = None
        self.create_subscription(JointTrajectory, TRAJECTORY, self._on_trajectory,
                                 QOS_PLAN_READER)
        self.get_logger().info(f"model {m.name!r}: waiting for the trajectory")

    @property
    def ready(self):
        return self.core is not None

    @staticmethod
    def _out_topic(controller):
        return SERVO if controller == "servo" else DELTA_U

    @property
    def answered(self):
        """Measurements answered so far (delta_u or servo messages published)."""
        return sum(self.counts.values())

    # ------------------------------------------------------------------ parameters
    def _settings(self, new):
        """designs.Settings of the current parameters with ``new`` (name -> value) applied."""
        v = {k: new.get(k, getattr(self, k)) for k in DESIGN_PARAMS}
        return designs.settings_for(
            self.mech, v["controller"], lqr_q=list(v["lqr_q"]), lqr_r=list(v["lqr_r"]),
            lqr_tip=list(v["lqr_tip"]), lqg_outputs=list(v["lqg_outputs"]),
            lqg_process_noise=list(v["lqg_process_noise"]),
            lqg_sensor_noise=list(v["lqg_sensor_noise"]))

    def _on_set_parameters(self, params):
        new = {p.name: p.value for p in params if p.name in DESIGN_PARAMS}
        if not new:
            return accept()
        n_points, beta = new.get("n_points", self.n_points), new.get("beta", self.beta)
        try:
            core.validate_settings(n_points, beta)
            settings = self._settings(new)
        except ValueError as exc:
            return reject(str(exc))
        if (self.pub_du is not None
                and self._out_topic(settings.controller) != self._out_topic(self.controller)):
            return reject(f"controller: cannot switch from {self.controller!r} to "
                          f"{settings.controller!r} while running: servo publishes "
                          f"{SERVO!r} for servo drives, the others {DELTA_U!r} (restart the "
                          f"controller and the sim with drives:="
                          f"{'servo' if settings.controller == 'servo' else 'force'})")
        if self.table is not None:
            try:
                built = core.build_controller(self.mech, self.table, settings, n_points, beta)
            except designs.DesignError as exc:
                return reject(str(exc))
            except Exception as exc:  # noqa: BLE001 - LINEAR failed: keep the old schedule
                return reject(f"gain schedule with n_points = {n_points}, beta = {beta} "
                              f"failed: {exc}")
            self._use(self.table, built)
            self.get_logger().info(f"new {settings.controller} controller: n_points = "
                                   f"{n_points}, beta = {beta:g}")
        for k, v in new.items():
            setattr(self, k, v)
        self.settings = settings
        return accept()

    # ------------------------------------------------------------------ inputs
    def _on_trajectory(self, msg):
        try:
            table = table_from_trajectory(msg, self.mech.input_names)
        except BadMessage as exc:
            self.error = f"trajectory dropped: {exc}"
            self.count("trajectory_dropped", self.error, "error")
            return
        if self.table is not None and table.same_samples(self.table):
            return                  # the same plan again (a restarted planner): nothing new
        if (self.table is not None and self._last_js_wall is not None
                and time.monotonic() - self._last_js_wall < ACTIVE_S):
            self.count("trajectory_ignored", "a different trajectory arrived while "
                       "measurements are coming in: ignored (a second plan mid-run)")
            return
        try:
            built = core.build_controller(self.mech, table, self.settings, self.n_points,
                                          self.beta)
        except Exception as exc:  # noqa: BLE001 - keep running, report
            self.error = str(exc)
            self.get_logger().error(f"cannot compute the {self.settings.controller} controller "
                                    f"from the trajectory: {exc}")
            return
        self.error = None
        self._use(table, built)
        schedule = built.schedule
        lo = getattr(schedule, "lowest_constrained_hz", None)
        extra = ""
        if lo is not None:
            extra = f"; lowest constrained frequency {min(lo):.4g} ... {max(lo):.4g} Hz"
        if built.radius is not None:
            extra += (f"; {built.settings.controller} loop spectral radius "
                      f"{built.radius.min():.4g} ... {built.radius.max():.4g}")
        self.get_logger().info(f"{self.settings.controller} controller: gain schedule "
                               f"{self.n_points} points, beta {self.beta:g}" + extra)
        if self.pub_du is None:
            # pub_du: the answers, du or (servo drives) the servo commands
            self.pub_du = self.create_publisher(
                JointState, self._out_topic(self.settings.controller), QOS_STREAM)
            self.sub_js = self.create_subscription(JointState, JOINT_STATES, self._on_joint_states,
                                                   QOS_STREAM, raw=True)

    def _use(self, table, built):
        # frozen: swapped whole, read once per message
        self.table, self.schedule, self.built = table, built.schedule, built
        self.core = built.core
        if "tip" in built.settings.outputs and built.settings.controller == "lqg" \
                and self.sub_tip is None:
            self.sub_tip = self.create_subscription(PointStamped, TIP, self._on_tip, QOS_STREAM)

    def _needs_tip(self, ctrl):
        return getattr(ctrl, "uses", "") == "measurements" and "tip" in ctrl.outputs

    def _on_tip(self, msg):
        p = np.array([msg.point.x, msg.point.y, msg.point.z])
        if not np.isfinite(p).all():
            self.dropped += 1
            self.get_logger().warn("tip dropped: not finite", throttle_duration_sec=1.0)
            return
        t_ns = stamp_ns(msg.header.stamp)
        pend = self._pending
        if pend is not None and pend[0] == t_ns:
            self._pending = None
            self._answer(t_ns, pend[1], pend[2], p)
            return
        self._tips[t_ns] = p
        if len(self._tips) > 100:
            self._tips.pop(min(self._tips))

    def _on_joint_states(self, data):
        ctrl = self.core
        full = hasattr(ctrl, "delta_u_meas")
        try:
            if full:
                t_ns, q, q_dot = self.state_reader.read_raw(data)
            else:
                t_ns, q, q_dot = self.reader.read_raw(data)
        except BadMessage as exc:
            self.dropped += 1
            self.count("joint_states_dropped", f"joint_states dropped: {exc}")
            return
        self._last_js_wall = time.monotonic()
        if self._last_stamp is not None and t_ns < self._last_stamp:
            self.count("joint_states_out_of_order")
        self._last_stamp = t_ns
        if full and self._needs_tip(ctrl):
            p = self._tips.pop(t_ns, None)
            if p is None:
                self._pending = (t_ns, q, q_dot)    # answered when its tip arrives
                return
            self._answer(t_ns, q, q_dot, p)
            return
        self._answer(t_ns, q, q_dot, None)

    def _answer(self, t_ns, q, q_dot, p):
        ctrl = self.core
        if hasattr(ctrl, "command"):            # servo drives
            cmd = ctrl.command(t_ns)
            if self._enc_servo is not None:
                self.pub_du.publish(self._enc_servo.encode(t_ns, *servo_arrays(cmd)))
            else:
                self.pub_du.publish(servo_msg(self.mech.input_names, cmd))
            self.counts[SERVO] += 1
            return
        if hasattr(ctrl, "delta_u_meas"):
            du = ctrl.delta_u_meas(t_ns, q, q_dot, p)
        else:
            du = ctrl.delta_u(t_ns, q, q_dot)
        if self._enc_du is not None:
            self.pub_du.publish(self._enc_du.encode(t_ns, effort=du))
        else:
            self.pub_du.publish(delta_u_msg(self.mech.input_names, du, t_ns))
        self.counts["delta_u"] += 1


def main(args=None):
    """``ros2 run flexarm_control controller_node [--ros-args -p name:=value ...]``."""
    return run_node(lambda: ControllerNode(), args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
