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
SERVO = "servo"                 # sensor_msgs/JointState: servo references and gains
SIM_STATUS = "sim_status"       # diagnostic_msgs/DiagnosticArray, latched
CLOCK = "/clock"                # rosgraph_msgs/Clock

#: Default namespace of the nodes.
NAMESPACE = "flexarm"

# ---------------------------------------------------------------------- QoS
#: The whole plan, once: late joiners (a recorder, a restarted controller) get it.
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The plan's readers (sim, controller): latched like the writer, but a queue of plans,
#: so that plans arriving faster than the node takes them are each checked (and counted
#: if dropped or ignored) instead of the newest replacing one not yet taken. A late
#: joiner still gets only the writer's last plan (its depth is 1).
QOS_PLAN_READER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=16,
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
