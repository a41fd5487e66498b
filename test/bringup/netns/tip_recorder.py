"""Record /flexarm/tip until SIGINT, then save stamps and points to an .npz (test helper).

Usage: ``python tip_recorder.py OUT.npz``. Once the sim's tip publisher is matched it calls
the sim's ``/flexarm/sim/start`` (the sim runs with ``autostart:=false``), so that no tip
message is published before this subscription is there. Prints ``started`` when the sim
accepted the start.
"""
import sys

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger


def main():
    out = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("tip_recorder")
    stamps, points = [], []

    def on_tip(m):
        stamps.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
        points.append((m.point.x, m.point.y, m.point.z))
    sub = node.create_subscription(PointStamped, "/flexarm/tip", on_tip,
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    start = node.create_client(Trigger, "/flexarm/sim/start")
    state = {"future": None}

    def tick():
        if state["future"] is None and sub.get_publisher_count() > 0 \
                and start.service_is_ready():
            state["future"] = start.call_async(Trigger.Request())
            state["future"].add_done_callback(
                lambda f: print("started" if f.result().success else
                                f"start refused: {f.result().message}", flush=True))
    node.create_timer(0.05, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        np.savez(out, t_ns=np.array(stamps, dtype=np.int64), p=np.array(points, float))
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
