"""Topic names, QoS profiles and message conversions shared by the flexarm nodes.

All topics are relative to the node namespace (``/flexarm`` by default)
except ``/clock``. Every header stamp is simulation time in integer
nanoseconds (:mod:`flexarm_planner.core`); a stamp converts to ns and back
without loss.
"""
import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PointStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .core import NS_PER_S, PlanTable

# ---------------------------------------------------------------------- topics
TRAJECTORY = "trajectory"       # trajectory_msgs/JointTrajectory, latched
SETPOINT = "setpoint"           # sensor_msgs/JointState: e0, e0_dot, u0
NOMINAL_TIP = "nominal_tip"     # geometry_msgs/PointStamped: y0
JOINT_STATES = "joint_states"   # sensor_msgs/JointState: e^m and eps^m
TIP = "tip"                     # geometry_msgs/PointStamped: measured tip
DELTA_U = "delta_u"             # sensor_msgs/JointState, effort only
SIM_STATUS = "sim_status"       # diagnostic_msgs/DiagnosticArray, latched
CLOCK = "/clock"                # rosgraph_msgs/Clock

#: Default namespace of the nodes.
NAMESPACE = "flexarm"

# ---------------------------------------------------------------------- QoS
#: The whole plan, once: late joiners (a recorder, a restarted controller) get it.
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Status (the sim's publisher): latched with depth 1, so that a late joiner
#: (``ros2 topic echo --once``) gets the current status and nothing older. Published on
#: every change of state or counters (at most every STATUS_MIN_S) and once a second.
QOS_STATUS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Status for a subscriber that wants every sample (a recorder): compatible with
#: QOS_STATUS, a deeper history on the reader's side, so that two samples arriving
#: between two takes are both kept (a late joiner still gets only the newest).
QOS_STATUS_ALL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Streams at the control rate: reliable with a deep history (measured lossless at
#: 0.5-1 kHz with depth 100, lossy with depth 10; ENVIRONMENT.md).
QOS_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


class BadMessage(ValueError):
    """A message that cannot be used; the text says why. Logged and dropped by the nodes."""


# ---------------------------------------------------------------------- time
def time_msg(t_ns):
    """builtin_interfaces/Time from integer ns."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def duration_msg(t_ns):
    """builtin_interfaces/Duration from integer ns."""
    t_ns = int(t_ns)
    return Duration(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def stamp_ns(stamp):
    """Integer ns of a Time or Duration message."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


# ---------------------------------------------------------------------- trajectory
def trajectory_msg(table, frame_id="world", stamp=0):
    """The whole plan as a JointTrajectory (joint names = actuator names).

    Each point has positions e0, velocities e0_dot, accelerations e0_dd and
    effort u0 (feed-forward force); time_from_start = the sample time. The
    header stamp is the simulation time at which the motion starts.
    """
    msg = JointTrajectory()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.joint_names = list(table.names)
    pts = []
    for k in range(len(table.t_ns)):
        p = JointTrajectoryPoint()
        p.positions = table.e[k].tolist()
        p.velocities = table.e_dot[k].tolist()
        p.accelerations = table.e_dd[k].tolist()
        p.effort = table.u0[k].tolist()
        p.time_from_start = duration_msg(table.t_ns[k])
        pts.append(p)
    msg.points = pts
    return msg


def table_from_trajectory(msg, expected_names=None):
    """PlanTable from a JointTrajectory; raises :class:`BadMessage` with the reason.

    Parameters
    ----------
    expected_names : sequence of str, optional
        The actuator names of the receiving node's model; the trajectory must
        name exactly these joints, in this order.
    """
    names = list(msg.joint_names)
    if expected_names is not None and names != list(expected_names):
        raise BadMessage(f"trajectory joint names {names} differ from the model's actuators "
                         f"{list(expected_names)}: planner and this node use different models")
    if not msg.points:
        raise BadMessage("trajectory has no points")
    n = len(names)
    fields = {"positions": [], "velocities": [], "accelerations": [], "effort": []}
    t_ns = []
    for k, p in enumerate(msg.points):
        for key, rows in fields.items():
            v = getattr(p, key)
            if len(v) != n:
                raise BadMessage(f"trajectory point {k}: {len(v)} {key}, expected {n} "
                                 f"(one per joint)")
            rows.append(np.asarray(v, float))
        t_ns.append(stamp_ns(p.time_from_start))
    try:
        return PlanTable(names, np.array(t_ns, np.int64), np.array(fields["positions"]),
                         np.array(fields["velocities"]), np.array(fields["accelerations"]),
                         np.array(fields["effort"]))
    except ValueError as exc:
        raise BadMessage(f"trajectory rejected: {exc}") from None


# ---------------------------------------------------------------------- set-points
def setpoint_msg(names, sp, frame_id=""):
    """JointState of the nominal set-point: position e0, velocity e0_dot, effort u0."""
    msg = JointState()
    msg.header.stamp = time_msg(sp.t_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = sp.e.tolist()
    msg.velocity = sp.e_dot.tolist()
    msg.effort = sp.u0.tolist()
    return msg


def point_msg(p, t_ns, frame_id="world"):
    """PointStamped at p (3,) (m)."""
    msg = PointStamped()
    msg.header.stamp = time_msg(t_ns)
    msg.header.frame_id = frame_id
    msg.point.x, msg.point.y, msg.point.z = (float(c) for c in p)
    return msg
