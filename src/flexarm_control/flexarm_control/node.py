"""The controller node: gain-scheduled PD on the actuator coordinates (shell over :mod:`.core`).

Topics (namespace ``/flexarm`` by default)
------------------------------------------
Subscribes
    ``trajectory`` trajectory_msgs/JointTrajectory, reliable, transient_local:
        the plan; the gain schedule is computed from it (LINEAR at
        ``n_points`` times, paper eq. 20-23) and e0(t), e0_dot(t) are the
        references. Joint names must be the model's actuators.
    ``joint_states`` sensor_msgs/JointState, reliable, volatile, depth 100:
        measured actuator coordinates and velocities, picked by name (the
        flexible entries are not used: collocated actuator feedback).
Publishes
    ``delta_u`` sensor_msgs/JointState, reliable, volatile, depth 100:
        du = -Kp de - Kv de_dot (effort, N or N m; names = actuators),
        stamped with the stamp of the measurement it answers.

The joint_states subscription and the delta_u publisher are created only
once the schedule exists, so a simulator that sees them knows the
controller can answer.

Parameters
----------
model (string, read-only): built-in model name or YAML path (the same as the sim's).
n_points (int, 1..1000 = flexarm_model.limits.MAX_LINEARIZATIONS): number of linearization
    points (the paper's 13).
beta (double, (0, 10]): relative damping of the servo loops (paper 0.7 ... 0.9).
Changing n_points or beta recomputes the schedule and swaps it in between two
messages; a setting that is invalid, or for which LINEAR fails, is rejected
with the reason.
"""
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexarm_model.limits import MAX_LINEARIZATIONS
from flexarm_planner import cdr
from flexarm_planner.messages import (DELTA_U, JOINT_STATES, NAMESPACE, QOS_LATCHED, QOS_STREAM,
                                      TRAJECTORY, BadMessage, table_from_trajectory)
from flexarm_planner.node_util import FlexarmNode, accept, declare, reject, run_node
from flexarm_sim.messages import JointStateReader, delta_u_msg
from . import core


class ControllerNode(FlexarmNode):
    """The controller node (see the module docstring for topics and parameters)."""

    def __init__(self, node_name="controller", namespace=NAMESPACE, lean=False, **kwargs):
        super().__init__(node_name, lean=lean, namespace=namespace, **kwargs)
        self.declare_model()
        self.n_points = declare(self, "n_points", 13, "number of linearization points of the "
                                "gain schedule", low=1, high=MAX_LINEARIZATIONS)
        self.beta = declare(self, "beta", 0.8, "relative damping of the servo loops "
                            "(paper 0.7 ... 0.9)", low=1e-6, high=10.0)
        core.validate_settings(self.n_points, self.beta)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        m = self.mech
        log = self.get_logger()
        # joint_states are taken raw and read at fixed offsets, du goes out as serialized
        # bytes (flexarm_planner.cdr); plain messages if a codec fails its self-check
        self.reader = JointStateReader(m.input_names,
                                       tuple(m.input_names) + tuple(m.flexible_names), log)
        self._enc_du = cdr.make(cdr.JointStateCodec, m.input_names, "", 0, 0, m.n_m, logger=log)
        self.table = None
        self.core = None
        self.schedule = None
        self.pub_du = None
        self.sub_js = None
        self.counts = {"delta_u": 0}
        self.dropped = 0
        self.create_subscription(JointTrajectory, TRAJECTORY, self._on_trajectory, QOS_LATCHED)
        self.get_logger().info(f"model {m.name!r}: waiting for the trajectory")

    @property
    def ready(self):
        return self.core is not None

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        n_points, beta = self.n_points, self.beta
        touched = False
        for p in params:
            if p.name == "n_points":
                n_points, touched = p.value, True
            elif p.name == "beta":
                beta, touched = p.value, True
        if not touched:
            return accept()
        try:
            core.validate_settings(n_points, beta)
        except ValueError as exc:
            return reject(str(exc))
        if self.table is not None:
            try:
                schedule = core.build_schedule(self.mech, self.table, n_points, beta)
            except Exception as exc:  # noqa: BLE001 - LINEAR failed: keep the old schedule
                return reject(f"gain schedule with n_points = {n_points}, beta = {beta} "
                              f"failed: {exc}")
            self._use(self.table, schedule)
            self.get_logger().info(f"new gain schedule: n_points = {n_points}, beta = {beta:g}")
        self.n_points, self.beta = n_points, beta
        return accept()

    # ------------------------------------------------------------------ inputs
    def _on_trajectory(self, msg):
        try:
            table = table_from_trajectory(msg, self.mech.input_names)
        except BadMessage as exc:
            self.get_logger().error(f"trajectory dropped: {exc}")
            return
        try:
            schedule = core.build_schedule(self.mech, table, self.n_points, self.beta)
        except Exception as exc:  # noqa: BLE001 - keep running, report
            self.get_logger().error(f"cannot compute the gain schedule from the trajectory: {exc}")
            return
        self._use(table, schedule)
        lo = getattr(schedule, "lowest_constrained_hz", None)
        extra = ""
        if lo is not None:
            extra = f"; lowest constrained frequency {min(lo):.4g} ... {max(lo):.4g} Hz"
        self.get_logger().info(f"gain schedule: {self.n_points} points, beta {self.beta:g}"
                               + extra)
        if self.pub_du is None:
            self.pub_du = self.create_publisher(JointState, DELTA_U, QOS_STREAM)
            self.sub_js = self.create_subscription(JointState, JOINT_STATES, self._on_joint_states,
                                                   QOS_STREAM, raw=True)

    def _use(self, table, schedule):
        self.table, self.schedule = table, schedule
        self.core = core.PDCore(table, schedule)   # frozen: swapped whole, read once per message

    def _on_joint_states(self, data):
        ctrl = self.core
        try:
            t_ns, e, e_dot = self.reader.read_raw(data)
        except BadMessage as exc:
            self.dropped += 1
            self.get_logger().warn(f"joint_states dropped: {exc}", throttle_duration_sec=1.0)
            return
        du = ctrl.delta_u(t_ns, e, e_dot)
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
