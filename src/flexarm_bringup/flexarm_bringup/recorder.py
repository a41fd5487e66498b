"""Record topics into a rosbag2 bag (MCAP storage, metadata version 8) without ``ros2 bag``.

rosbag2 is not on PyPI; the ``rosbags`` library writes the same directory
layout (``metadata.yaml`` + ``.mcap``) from the serialized messages that rclpy
subscriptions deliver with ``raw=True`` (no deserialization on the way).
The bag timestamp of a message is its header stamp (all flexarm topics carry
simulation time there, ``/clock`` in its ``clock`` field), as
``ros2 bag record --use-sim-time`` would give with the sim owning the clock.
"""
import struct

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexarm_ros.messages import NS_PER_S
from flexarm_ros.node import FlexarmNode

from .bagio import marker_array_stamp

_CDR_LE, _CDR_BE = b"\x00\x01", b"\x00\x00"
#: Least history depth of the recorder's subscriptions (:func:`reader_qos`).
READER_DEPTH = 100


def ros_type_name(msg_class):
    """'sensor_msgs/msg/JointState' of an rclpy message class."""
    pkg = msg_class.__module__.split(".")[0]
    return f"{pkg}/msg/{msg_class.__name__}"


def raw_stamp_ns(data, offset=0):
    """Integer ns of the leading builtin_interfaces/Time of a CDR message (header.stamp, clock).

    Every flexarm message type starts with a Time (a std_msgs/Header, or
    rosgraph_msgs/Clock's ``clock``); ``offset`` (bytes after the 4-byte
    encapsulation header) skips what comes before it (4 for a sequence of
    stamped messages: its count).
    """
    kind = bytes(data[0:2])
    fmt = "<iI" if kind == _CDR_LE else ">iI" if kind == _CDR_BE else None
    if fmt is None:
        raise ValueError(f"not a plain CDR message (encapsulation {kind!r})")
    sec, nsec = struct.unpack_from(fmt, data, 4 + offset)
    return sec * NS_PER_S + nsec


def stamp_reader(type_name):
    """Function serialized message -> header stamp (ns, or None if it has none) of a type
    ('pkg/msg/Name'): the leading Time of the flexarm types, the first marker's stamp of a
    MarkerArray, None for any other type (the caller uses its own clock)."""
    if type_name == "visualization_msgs/msg/MarkerArray":
        return marker_array_stamp
    if type_name in STAMP_FIRST:
        return raw_stamp_ns
    return lambda data: None


#: Types whose CDR starts with a builtin_interfaces/Time (a std_msgs/Header or the clock).
STAMP_FIRST = frozenset((
    "sensor_msgs/msg/JointState", "geometry_msgs/msg/PointStamped",
    "trajectory_msgs/msg/JointTrajectory", "diagnostic_msgs/msg/DiagnosticArray",
    "rosgraph_msgs/msg/Clock", "visualization_msgs/msg/Marker",
    "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped",
    "std_msgs/msg/Header", "sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/TwistStamped"))


def _rosbags_qos(q):
    def t(d):
        ns = d.nanoseconds
        return QosTime(sec=ns // NS_PER_S, nsec=ns % NS_PER_S)
    hist = {HistoryPolicy.KEEP_LAST: QosHistory.KEEP_LAST,
            HistoryPolicy.KEEP_ALL: QosHistory.KEEP_ALL}.get(q.history, QosHistory.SYSTEM_DEFAULT)
    rel = {ReliabilityPolicy.RELIABLE: QosReliability.RELIABLE,
           ReliabilityPolicy.BEST_EFFORT: QosReliability.BEST_EFFORT}.get(
        q.reliability, QosReliability.SYSTEM_DEFAULT)
    dur = {DurabilityPolicy.TRANSIENT_LOCAL: QosDurability.TRANSIENT_LOCAL,
           DurabilityPolicy.VOLATILE: QosDurability.VOLATILE}.get(
        q.durability, QosDurability.SYSTEM_DEFAULT)
    return Qos(history=hist, depth=q.depth, reliability=rel, durability=dur,
               deadline=t(q.deadline), lifespan=t(q.lifespan),
               liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=t(q.liveliness_lease_duration),
               avoid_ros_namespace_conventions=False)


def reader_qos(qos, depth=READER_DEPTH):
    """The recorder's subscription QoS for publishers offering ``qos``: the same reliability
    and durability with a KEEP_ALL history (``depth`` is kept for the profile's depth field).

    A KEEP_LAST reader drops its oldest sample, silently, when the executor falls that far
    behind the arrivals; a reliable KEEP_ALL reader drops nothing: when its DDS resource
    limits fill, it stops acknowledging and the writer's own history is what bounds the
    backlog (a writer that then overwrites an unacknowledged sample makes DDS report it
    lost, which the recorder counts: ``BagRecorder.lost``). Reliability, durability and
    history are compatible with any publisher offering ``qos``; a latched status (depth 1
    on the publisher's side, for late joiners) keeps every sample that arrives.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=max(int(qos.depth), depth),
                      reliability=qos.reliability, durability=qos.durability)


def _status_values(data):
    """{key: value} of the first status of a serialized DiagnosticArray (sim_status)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    msg = deserialize_message(bytes(data), DiagnosticArray)
    return {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}


#: States of sim_status after which the sim publishes no more measurements.
_ENDED = ("done", "stopped", "error")


class BagRecorder(FlexarmNode):
    """A node that writes every message of the given topics to a bag.

    Parameters
    ----------
    path : str or Path
        Bag directory to create (must not exist).
    topics : sequence of (topic, msg_class, qos)
        Absolute topic names, rclpy message classes and the QoS to subscribe
        with (the publishers' QoS; written to the metadata as offered QoS).
    lean : bool
        No parameter services and QoS-event handlers (:class:`FlexarmNode`).
    """

    def __init__(self, path, topics, node_name="recorder", lean=False, **kwargs):
        super().__init__(node_name, lean=lean, **kwargs)
        self.path = path
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(path, version=8, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.counts = {}
        #: topic -> callable(stamp_ns), called after each message of that topic is written
        #: (flexarm run's progress follows the recorded /clock)
        self.stamp_hooks = {}
        self.last_stamp = {}
        self.out_of_order = {}
        self.subscriptions_by_topic = {}
        #: topic -> samples DDS reported lost on the way to this recorder (not lean only)
        self.lost = {}
        #: topics whose writers keep only their newest sample (status: a latest value by
        #: design, QOS_STATUS); DDS losses there are counted in ``lost`` but are no gap
        self.latest_value = set()
        self._last_status = {}
        self.closed = False
        for topic, cls, qos in topics:
            self.add_topic(topic, cls, qos)

    def add_topic(self, topic, cls, qos):
        """Record ``topic`` (absolute name) of message class ``cls``, subscribed with ``qos``."""
        conn = self.writer.add_connection(topic, ros_type_name(cls), typestore=self.typestore,
                                          offered_qos_profiles=[_rosbags_qos(qos)])
        self.counts[topic] = 0
        self.out_of_order[topic] = 0
        self.lost[topic] = 0
        from rclpy.qos import HistoryPolicy
        if qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 1:
            self.latest_value.add(topic)
        kwargs = {}
        if not self._lean:     # a lean node has no QoS-event handlers (FlexarmNode)
            from rclpy.event_handler import SubscriptionEventCallbacks

            def on_lost(info, topic=topic):
                self.lost[topic] += info.total_count_change
            kwargs["event_callbacks"] = SubscriptionEventCallbacks(message_lost=on_lost)
        write = self._writer_for(topic, conn, stamp_reader(ros_type_name(cls)))
        if ros_type_name(cls) == "diagnostic_msgs/msg/DiagnosticArray":
            plain = write

            def write(data, topic=topic):
                if not self.closed:
                    self._last_status[topic] = data
                plain(data)
        try:
            sub = self.create_subscription(cls, topic, write, reader_qos(qos), raw=True,
                                           **kwargs)
        except Exception:  # noqa: BLE001 - an RMW without the lost-message event
            sub = self.create_subscription(cls, topic, write, reader_qos(qos), raw=True)
        self.subscriptions_by_topic[topic] = sub

    def fallback_stamp_ns(self, topic):
        """Bag time of a message without a header stamp: the topic's last stamp."""
        return self.last_stamp.get(topic, 0)

    def _writer_for(self, topic, conn, stamp=raw_stamp_ns):
        def write(data):
            if self.closed:
                return
            t = stamp(data)
            if t is None:
                t = self.fallback_stamp_ns(topic)
            if t < self.last_stamp.get(topic, t):
                self.out_of_order[topic] += 1
            self.last_stamp[topic] = t
            self.writer.write(conn, t, data)
            self.counts[topic] += 1
            hook = self.stamp_hooks.get(topic)
            if hook is not None:
                hook(t)
        return write

    def matched(self):
        """True when every recorded topic has at least one publisher."""
        return all(sub.get_publisher_count() >= 1 for sub in self.subscriptions_by_topic.values())

    def losses(self):
        """What this recorder knows it missed, one line each (empty: nothing known missing).

        Two sources: DDS's lost-message events (``lost``; not on a latest-value topic such as
        ``sim_status``, whose writer keeps only its newest sample, so a sample superseded
        before it reached this recorder is by design), and the sim's last recorded
        ``sim_status``: after a run ended (done, stopped, error) at step k the sim has
        published k + 1 measurements on joint_states, tip and /clock (its namespace), so
        fewer in the bag means some were lost (at the start, before the sim's writers
        matched this recorder, or on the way).
        """
        out = [f"{t}: {n} message(s) lost on the way (DDS)" for t, n in
               sorted(self.lost.items()) if n and t not in self.latest_value]
        for topic, data in sorted(self._last_status.items()):
            if not topic.endswith("/sim_status"):
                continue
            try:
                values = _status_values(data)
                steps = int(values.get("steps", ""))
            except Exception:  # noqa: BLE001 - not the sim's status: nothing to compare
                continue
            if values.get("state") not in _ENDED:
                continue
            ns = topic[:-len("sim_status")]
            for t in (ns + "joint_states", ns + "tip", "/clock"):
                if t in self.counts and self.counts[t] < steps + 1:
                    out.append(f"{t}: {self.counts[t]} of the {steps + 1} measurements "
                               f"the sim published ({values['state']} after {steps} steps "
                               f"by {topic})")
        return out

    def close(self):
        """Write the index and metadata.yaml; further messages are ignored."""
        if not self.closed:
            self.closed = True
            self.writer.close()
