"""Test-side ROS helpers: a probe node that records what it receives and can inject messages."""
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from flexarm_planner.messages import QOS_LATCHED, QOS_STATUS_ALL, QOS_STREAM


class Probe(Node):
    """Subscribes to topics and keeps every message; publishes on demand.

    ``probe.listen(topic, cls, latched=False)``; received messages are in
    ``probe.msgs[topic]``.
    """

    def __init__(self, context, name="probe"):
        super().__init__(name, context=context)
        self.msgs = {}
        self._subs = {}
        self._pubs = {}

    def listen(self, topic, cls, latched=False):
        self.msgs[topic] = []
        # latched: a deep reader history (every sample that arrives is kept; a late
        # joiner still gets only what the publisher keeps, depth 1 for sim_status)
        self._subs[topic] = self.create_subscription(
            cls, topic, self.msgs[topic].append, QOS_STATUS_ALL if latched else QOS_STREAM)
        return self._subs[topic]

    def publisher(self, topic, cls, latched=False):
        if topic not in self._pubs:
            self._pubs[topic] = self.create_publisher(cls, topic,
                                                      QOS_LATCHED if latched else QOS_STREAM)
        return self._pubs[topic]

    def matched(self):
        """Every subscription has a publisher and every publisher a subscriber."""
        return (all(s.get_publisher_count() >= 1 for s in self._subs.values())
                and all(p.get_subscription_count() >= 1 for p in self._pubs.values()))

    def count(self, topic):
        return len(self.msgs[topic])


def is_reliable(qos):
    return qos.reliability == ReliabilityPolicy.RELIABLE


def is_latched(qos):
    return qos.durability == DurabilityPolicy.TRANSIENT_LOCAL


class Responder(Node):
    """Answers each joint_states message on delta_u with the messages ``reply(msg)`` returns.

    A stand-in for the controller when the simulator alone is under test (and a way to
    inject bad du messages). ``stop_after``: answer only the first n measurements.
    """

    def __init__(self, context, reply, stop_after=None, name="responder"):
        super().__init__(name, context=context)
        from sensor_msgs.msg import JointState
        self.reply, self.stop_after = reply, stop_after
        self.seen = 0
        self.pub = self.create_publisher(JointState, "/flexarm/delta_u", QOS_STREAM)
        self.sub = self.create_subscription(JointState, "/flexarm/joint_states", self._on_js,
                                            QOS_STREAM)

    def _on_js(self, msg):
        self.seen += 1
        if self.stop_after is not None and self.seen > self.stop_after:
            return
        for out in self.reply(msg):
            self.pub.publish(out)


def zero_du(names):
    """reply function: du = 0 stamped with the measurement."""
    from flexarm_sim.messages import delta_u_msg
    from flexarm_planner.messages import stamp_ns

    def reply(msg):
        return [delta_u_msg(names, [0.0] * len(names), stamp_ns(msg.header.stamp))]
    return reply
