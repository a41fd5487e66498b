"""``recorder_node``: record topics of separately started nodes into a rosbag2 MCAP bag.

For installs without ``ros2 bag`` (rosbag2 is not on PyPI): ``ros2 run flexarm_bringup
recorder_node --ros-args -p bag:=my_bag`` or ``flexarm record [TOPIC ...] --out my_bag``.

The node waits for each wanted topic to appear in the ROS graph, takes its type from
there (``get_topic_names_and_types``), subscribes with the QoS of the flexarm topics
(the publishers' QoS for other topics: reliable and transient_local if every publisher
is) and writes every message, as received (serialized), into ``bag`` with
:class:`~flexarm_bringup.recorder.BagRecorder` (rosbags, metadata version 8, MCAP).
Bag time: the header stamp (simulation time for the flexarm topics), for a type without
one the last ``/clock`` received, else the wall clock. On SIGINT or SIGTERM it stops
taking messages, writes the index and ``metadata.yaml`` (the bag is complete and readable
by rosbags, ``ros2 bag info``, Foxglove) and prints the count per topic; exit status 0.
The subscriptions are reliable with a KEEP_ALL history (:func:`~flexarm_bringup.recorder.
reader_qos`): a recorder that falls behind drops nothing itself. What it knows it missed
(samples DDS reports lost; fewer measurements than the sim's last ``sim_status`` says it
published, e.g. a sim that started before its writers matched this recorder: give the sim
``-p wait_for_subscribers:="[recorder]"``) is printed after the counts under
``INCOMPLETE bag``, and the exit status is then 2.

Parameters
----------
bag (string, read-only): bag directory to create (must not exist; default
    ``flexarm-<date-time>``).
topics (string[], read-only): absolute topic names; empty (default) for every flexarm
    topic of ``flexarm_namespace`` (trajectory, setpoint, nominal_tip, joint_states, tip,
    delta_u, sim_status, markers and /clock).
flexarm_namespace (string, read-only): namespace of the flexarm nodes (default flexarm).
"""
import datetime
import importlib
import signal
import sys
import time
from pathlib import Path

from rcl_interfaces.msg import ParameterType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from flexarm_ros import topics
from flexarm_ros.topics import QOS_LATCHED, QOS_STATUS, QOS_STREAM
from flexarm_ros.node import declare
from .recorder import BagRecorder

#: Exit status when the bag was closed but the recorder knows it lost messages.
EXIT_INCOMPLETE = 2
#: How often the graph is searched for topics not yet recorded (s).
DISCOVERY_PERIOD_S = 0.2


def flexarm_topics(namespace=topics.NAMESPACE):
    """{absolute topic: QoS} of the flexarm topics (types come from the graph)."""
    from flexarm_sim.markers import MARKERS
    ns = "/" + namespace.strip("/")
    rel = {topics.TRAJECTORY: QOS_LATCHED, topics.SETPOINT: QOS_STREAM,
           topics.NOMINAL_TIP: QOS_STREAM, topics.JOINT_STATES: QOS_STREAM,
           topics.TIP: QOS_STREAM, topics.DELTA_U: QOS_STREAM, topics.SIM_STATUS: QOS_STATUS,
           MARKERS: QOS_STREAM}
    out = {f"{ns}/{name}": qos for name, qos in rel.items()}
    out[topics.CLOCK] = QOS_STREAM
    return out


def message_class(type_name):
    """The rclpy message class of 'pkg/msg/Name' (ImportError/AttributeError if unknown)."""
    parts = type_name.split("/")
    if len(parts) != 3:
        raise ValueError(f"type {type_name!r} is not of the form pkg/msg/Name")
    return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])


def default_bag():
    return f"flexarm-{datetime.datetime.now().strftime('%Y%m%d-%H%M%S')}"


class RecorderNode(BagRecorder):
    """Records the wanted topics as they appear in the graph (see the module docstring)."""

    def __init__(self, node_name="recorder", **kwargs):
        from rclpy.node import Node
        # parameters first (a bare Node would do, but BagRecorder opens the bag in __init__)
        probe = Node(f"{node_name}_params", **{k: v for k, v in kwargs.items()
                                               if k in ("context", "parameter_overrides",
                                                        "cli_args", "namespace")})
        try:
            bag = declare(probe, "bag", default_bag(), "bag directory to create",
                          read_only=True)
            wanted = declare(probe, "topics", [""], "absolute topic names to record (empty: "
                             "the flexarm topics)", read_only=True,
                             ptype=ParameterType.PARAMETER_STRING_ARRAY)
            ns = declare(probe, "flexarm_namespace", topics.NAMESPACE,
                         "namespace of the flexarm nodes", read_only=True)
        finally:
            probe.destroy_node()
        wanted = [t for t in wanted if t]
        for t in wanted:
            if not t.startswith("/"):
                raise ValueError(f"parameter topics: {t!r} is not an absolute topic name "
                                 f"(start it with /)")
        if Path(bag).exists():
            raise ValueError(f"parameter bag: {bag} exists already; choose a new directory")
        super().__init__(bag, [], node_name=node_name, **kwargs)
        self.declare_parameter("bag", bag)
        self.declare_parameter("topics", wanted or [""])
        self.declare_parameter("flexarm_namespace", ns)
        self.hints = flexarm_topics(ns)
        self.wanted = wanted or list(self.hints)
        self.all_matched = False
        self.create_timer(DISCOVERY_PERIOD_S, self.discover)
        self.get_logger().info(f"recording to {bag}: waiting for "
                               f"{', '.join(self.wanted)}")

    def discover(self):
        """Subscribe to every wanted topic that the graph now knows with a type."""
        if self.closed:
            return
        known = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic in self.subscriptions_by_topic or topic not in known:
                continue
            types = known[topic]
            if len(types) != 1:
                self.get_logger().warn(f"{topic} has several types {types}: not recorded",
                                       throttle_duration_sec=10.0)
                continue
            try:
                cls = message_class(types[0])
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().warn(f"{topic}: type {types[0]} is not installed here "
                                       f"({exc}): not recorded", throttle_duration_sec=10.0)
                continue
            qos = self.hints.get(topic) or self._publisher_qos(topic)
            self.add_topic(topic, cls, qos)
            self.get_logger().info(f"recording {topic} ({types[0]})")
        if not self.all_matched and self.matched_all_known():
            self.all_matched = True
            self.get_logger().info(f"all {len(self.wanted)} topics matched to every publisher "
                                   f"the graph shows: nothing they publish from now on is missed")

    def matched_all_known(self):
        """Every wanted topic is subscribed, and each subscription is matched to every
        publisher of its topic that the graph knows (discovery can show a publisher before
        it is matched, and what it publishes before then does not reach this node)."""
        subs = self.subscriptions_by_topic
        return all(t in subs and subs[t].get_publisher_count() >= max(1, self.count_publishers(t))
                   for t in self.wanted)

    def _publisher_qos(self, topic):
        infos = self.get_publishers_info_by_topic(topic)
        rel = (ReliabilityPolicy.RELIABLE if infos and all(
            i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            else ReliabilityPolicy.BEST_EFFORT)
        dur = (DurabilityPolicy.TRANSIENT_LOCAL if infos and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            else DurabilityPolicy.VOLATILE)
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=rel,
                          durability=dur)

    def fallback_stamp_ns(self, topic):
        """No header: the last /clock received (simulation time), else the wall clock."""
        t = self.last_stamp.get(topics.CLOCK)
        return time.time_ns() if t is None else t

    def drain(self):
        """Write the messages that have reached the subscriptions but whose callbacks have
        not run (at stop: nothing delivered to this node is left out of the bag)."""
        from rclpy.exceptions import InvalidHandle
        n = 0
        for sub in self.subscriptions_by_topic.values():
            try:
                with sub.handle:
                    while True:
                        got = sub.handle.take_message(sub.msg_type, sub.raw)
                        if got is None:
                            break
                        sub.callback(got[0])
                        n += 1
            except InvalidHandle:
                pass
        return n

    def report(self):
        """One line per topic: messages recorded."""
        n = sum(self.counts.values())
        lines = [f"recorded {n} messages into {self.path}"]
        lines += [f"  {t}: {c}" for t, c in sorted(self.counts.items())]
        missing = [t for t in self.wanted if t not in self.counts]
        if missing and self.wanted:
            lines.append(f"  never seen: {', '.join(missing)}")
        lost = self.losses()
        if lost:
            lines.append("INCOMPLETE bag: messages were lost")
            lines += [f"  {line}" for line in lost]
        return "\n".join(lines)


def main(args=None, topics_=None, bag=None):
    """``ros2 run flexarm_bringup recorder_node [--ros-args -p bag:=DIR -p topics:=[...]]``.

    Runs until SIGINT or SIGTERM, then closes the bag; exit status 0 (1 if the node
    could not be made, e.g. the bag exists; 2 if the bag is closed but the recorder knows
    it lost messages).
    """
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from flexarm_ros.node import make_executor
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def on_signal(signum, frame):
        stop.append(signum)
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        over = []
        if bag is not None:
            over.append(Parameter("bag", value=str(bag)))
        if topics_:
            over.append(Parameter("topics", value=list(topics_)))
        try:
            node = RecorderNode(parameter_overrides=over)
        except Exception as exc:  # noqa: BLE001 - a bad parameter: one line, status 1
            print(f"[ERROR] {exc}", file=sys.stderr)
            return 1
        executor = make_executor("single")
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        node.drain()
        node.close()
        print(node.report(), flush=True)
        return EXIT_INCOMPLETE if node.losses() else 0
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)


def main_from_args(args):
    """Handler of ``flexarm record`` (arguments parsed by ``flexarm_bringup.cli_record``)."""
    return main(None, topics_=args.topics, bag=args.out or default_bag())


if __name__ == "__main__":
    sys.exit(main())
