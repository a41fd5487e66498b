"""Test-side ROS helpers of this suite; the probe node is the plugin's (flexarm_bringup.testing)."""
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from flexarm_bringup.testing import Probe  # noqa: F401  (the plugin's, for `from harness import Probe`)
from flexarm_ros.topics import QOS_STREAM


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
    from flexarm_ros.joint_states import delta_u_msg
    from flexarm_ros.messages import stamp_ns

    def reply(msg):
        return [delta_u_msg(names, [0.0] * len(names), stamp_ns(msg.header.stamp))]
    return reply
