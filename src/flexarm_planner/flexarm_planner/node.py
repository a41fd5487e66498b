"""The planner node: the nominal trajectory and the set-point stream (a shell over the plan table).

At start-up the planner plans the model's task (straight tip line A -> B with
a trapezoidal velocity profile, paper Fig. 5; rigid-link inverse kinematics
and INVDYN, :func:`flexarm_model.plan_table.plan_table`) and publishes the whole
plan once. Then it follows the simulation clock and streams the set-point of
each instant.

Topics (namespace ``/flexarm`` by default; stamps are simulation time)
---------------------------------------------------------------------
Publishes
    ``trajectory`` trajectory_msgs/JointTrajectory, reliable, transient_local, depth 1:
        joint names = actuator names; per point positions e0 (m, rad),
        velocities e0_dot, accelerations e0_dd, effort u0 (feed-forward,
        N or N m), time_from_start = sample time (every 1/rate_hz s).
    ``setpoint`` sensor_msgs/JointState, reliable, volatile, depth 100:
        e0 (position), e0_dot (velocity), u0 (effort) at each /clock tick.
    ``nominal_tip`` geometry_msgs/PointStamped, reliable, volatile, depth 100:
        the nominal tip position y0 (m) at each /clock tick.
Subscribes
    ``/clock`` rosgraph_msgs/Clock, reliable, depth 100: the simulation time.
    A message that cannot be read is dropped (``clock_dropped``); a time before
    the last one is answered and counted (``clock_out_of_order``); both counters
    are in ``counters`` and in the node's last log line (``message counters: ...``).

Parameters (all read-only: restart the planner to plan another task)
--------------------------------------------------------------------
model (string): built-in model name or YAML path.
A, B (double[], m): start and end of the tip line (default: the model's task).
duration (double, s): motion time T. t_acc (double, s): acceleration time, 0 < t_acc <= T/2.
rate_hz (double, Hz): sampling of the plan (the control rate).
tip (string): output point that follows the line. frame_id (string): frame of nominal_tip.
"""
import math

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterType
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexarm_model import defaults
from flexarm_model.plan_table import plan_table
from flexarm_model.timebase import period_ns
from flexarm_ros import cdr
from flexarm_ros.topics import (CLOCK, NAMESPACE, NOMINAL_TIP, QOS_LATCHED, QOS_STREAM, SETPOINT,
                                TRAJECTORY)
from flexarm_ros.messages import point_msg, setpoint_msg, stamp_ns, trajectory_msg
from flexarm_ros.node import FlexarmNode, declare, run_node


class PlannerNode(FlexarmNode):
    """The planner node (see the module docstring for topics and parameters)."""

    def __init__(self, node_name="planner", namespace=NAMESPACE, lean=False, **kwargs):
        super().__init__(node_name, lean=lean, namespace=namespace, **kwargs)
        self.declare_model()
        m = self.mech
        task = dict(getattr(m, "task", None) or {})
        nan = [math.nan] * m.dim
        arr = ParameterType.PARAMETER_DOUBLE_ARRAY
        A = declare(self, "A", [float(v) for v in task.get("A", nan)],
                    "tip start point (default: the model's task.A)", "m", True, ptype=arr)
        B = declare(self, "B", [float(v) for v in task.get("B", nan)],
                    "tip end point (default: the model's task.B)", "m", True, ptype=arr)
        duration = declare(self, "duration", float(task.get("duration", math.nan)),
                           "motion time T", "s", True)
        t_acc = declare(self, "t_acc", float(task.get("t_acc", math.nan)),
                        "acceleration (and deceleration) time, 0 < t_acc <= T/2", "s", True)
        tip = declare(self, "tip", str(task.get("tip", "tip")), "output point that follows "
                      "the line", read_only=True)
        self.rate_hz = declare(self, "rate_hz", description="sampling rate of the plan (the "
                               "control rate)", read_only=True, **defaults.declare_args("rate_hz"))
        self.frame_id = declare(self, "frame_id", "world", "frame of nominal_tip",
                                read_only=True)
        for name, v in (("A", A), ("B", B)):
            if len(v) != m.dim or not all(math.isfinite(c) for c in v):
                raise ValueError(f"parameter {name}: expected {m.dim} finite coordinates (m), "
                                 f"got {list(v)} (the model {m.name!r} has no task.{name}: "
                                 f"set it with -p {name}:=[...])")
        for name, v in (("duration", duration), ("t_acc", t_acc)):
            if not math.isfinite(v):
                raise ValueError(f"parameter {name}: not set and the model {m.name!r} has no "
                                 f"task.{name}")
        task.update(A=list(A), B=list(B), duration=duration, t_acc=t_acc, tip=tip)
        self.task = task
        self.table = plan_table(m, task, period_ns(self.rate_hz))
        self.counts = {"trajectory": 0, "setpoint": 0, "nominal_tip": 0}
        self.counters = {"clock_dropped": 0, "clock_out_of_order": 0}
        self._last_clock = None
        self.pub_traj = self.create_publisher(JointTrajectory, TRAJECTORY, QOS_LATCHED)
        self.pub_sp = self.create_publisher(JointState, SETPOINT, QOS_STREAM)
        self.pub_tip = self.create_publisher(PointStamped, NOMINAL_TIP, QOS_STREAM)
        # the streams go out as serialized bytes from fixed templates, /clock comes in raw
        # (flexarm_ros.cdr); plain messages if a codec fails its self-check
        log = self.get_logger()
        self._enc_sp = cdr.make(cdr.JointStateCodec, self.table.names, logger=log)
        self._enc_tip = cdr.make(cdr.PointStampedCodec, self.frame_id, logger=log)
        self._clock = cdr.make(cdr.ClockCodec, logger=log)
        self.sub_clock = self.create_subscription(Clock, CLOCK, self._on_clock, QOS_STREAM,
                                                  raw=True)
        self.pub_traj.publish(trajectory_msg(self.table, self.frame_id))
        self.counts["trajectory"] += 1
        self.get_logger().info(
            f"planned {m.name!r}: tip {tip!r} from {list(A)} to {list(B)} m in {duration:g} s "
            f"(t_acc {t_acc:g} s), {len(self.table.t_ns)} samples at {self.rate_hz:g} Hz")

    def _on_clock(self, data):
        t_ns = self._clock.decode(data) if self._clock is not None else None
        if t_ns is None:
            try:
                t_ns = stamp_ns(cdr.deserialize(data, Clock).clock)
            except ValueError as exc:
                self.count("clock_dropped", f"/clock dropped: {exc}")
                return
        if self._last_clock is not None and t_ns < self._last_clock:
            self.count("clock_out_of_order")
        self._last_clock = t_ns
        sp = self.table.sample(t_ns)
        if self._enc_sp is not None:
            self.pub_sp.publish(self._enc_sp.encode(t_ns, sp.e, sp.e_dot, sp.u0))
        else:
            self.pub_sp.publish(setpoint_msg(self.table.names, sp))
        self.counts["setpoint"] += 1
        if sp.y0 is not None:
            if self._enc_tip is not None:
                self.pub_tip.publish(self._enc_tip.encode(t_ns, sp.y0))
            else:
                self.pub_tip.publish(point_msg(sp.y0, t_ns, self.frame_id))
            self.counts["nominal_tip"] += 1


def main(args=None):
    """``ros2 run flexarm_planner planner_node [--ros-args -p name:=value ...]``."""
    return run_node(lambda: PlannerNode(), args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
