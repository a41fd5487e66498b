"""Topic names and QoS profiles of the flexarm nodes.

All topics are relative to the node namespace (``/flexarm`` by default)
except ``/clock``.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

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
#: Status: latched for late joiners, with a history deep enough that a recorder that is
#: there from the start gets every state change (published on changes and once a second).
QOS_STATUS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Streams at the control rate: reliable with a deep history (measured lossless at
#: 0.5-1 kHz with depth 100, lossy with depth 10; ENVIRONMENT.md).
QOS_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
