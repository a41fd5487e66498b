"""A recorder that missed messages says so; the sim can wait for a recorder's subscriptions.

* ``BagRecorder.losses``: a probe publishes 3 measurements (joint_states, tip, /clock) and
  then the sim's final status ``done`` after 4 steps (5 measurements published): the
  recorder names the 2 it never got on each topic; with the status of 2 steps it claims
  nothing. Its subscriptions keep every sample (KEEP_ALL history).
* ``SimNode.subscribers_present``: with ``wait_for_subscribers: [rec]`` the sim does not
  take its first step while no node ``rec`` subscribes to its topics, and does once that
  node's subscriptions are matched to every sim publisher.
"""
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.qos import HistoryPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_bringup.recorder import BagRecorder  # noqa: E402
from flexarm_ros.topics import QOS_STATUS, QOS_STREAM  # noqa: E402

from paths import FLEX2  # noqa: E402

MEAS = (("/flexarm/joint_states", JointState), ("/flexarm/tip", PointStamped),
        ("/clock", Clock))


def status(state, steps):
    msg = DiagnosticArray()
    msg.status = [DiagnosticStatus(name="sim", message=state, values=[
        KeyValue(key="state", value=state), KeyValue(key="steps", value=str(steps))])]
    return msg


def stamped(cls, k):
    msg = cls()
    t = msg.clock if cls is Clock else msg.header.stamp
    t.nanosec = 2_000_000 * k
    return msg


@pytest.mark.parametrize("steps, lost", [(4, 2), (2, 0)])
def test_recorder_names_what_it_missed(ros_session, probe, tmp_path, steps, lost):
    topics = [(t, cls, QOS_STREAM) for t, cls in MEAS] + [
        ("/flexarm/sim_status", DiagnosticArray, QOS_STATUS)]
    rec = ros_session.add(BagRecorder(tmp_path / "bag", topics, context=ros_session.context))
    assert all(s.qos_profile.history == HistoryPolicy.KEEP_ALL
               for s in rec.subscriptions_by_topic.values())
    pubs = {t: probe.publisher(t, cls) for t, cls in MEAS}
    pubs["/flexarm/sim_status"] = probe.publisher("/flexarm/sim_status", DiagnosticArray,
                                                  qos=QOS_STATUS)
    ros_session.spin_until(lambda: rec.matched() and probe.matched()
                           and all(p.get_subscription_count() >= 1 for p in pubs.values()),
                           what="recorder matched")
    for k in range(3):
        for t, cls in MEAS:
            pubs[t].publish(stamped(cls, k))
    pubs["/flexarm/sim_status"].publish(status("done", steps))
    ros_session.spin_until(lambda: all(rec.counts[t] == 3 for t, _ in MEAS)
                           and rec.counts["/flexarm/sim_status"] == 1, what="all recorded")
    got = rec.losses()
    rec.close()
    if lost:
        assert len(got) == 3, got
        for t, _ in MEAS:
            assert any(line.startswith(f"{t}: 3 of the {steps + 1} measurements")
                       for line in got), got
    else:
        assert got == []


def test_sim_waits_for_the_named_subscribers(ros_session, tmp_path):
    from rclpy.parameter import Parameter
    from flexarm_sim.node import SimNode
    sim = ros_session.add(SimNode(context=ros_session.context, parameter_overrides=[
        Parameter("model", value=FLEX2), Parameter("wait_for_subscribers", value=["rec"])]))
    assert not sim.subscribers_present()        # no node 'rec' in the graph
    topics = [(p.topic_name, cls, qos) for p, cls, qos in (
        (sim.pub_js, JointState, QOS_STREAM), (sim.pub_tip, PointStamped, QOS_STREAM),
        (sim.pub_clock, Clock, QOS_STREAM), (sim.pub_status, DiagnosticArray, QOS_STATUS))]
    assert sim.markers.pub is not None          # the markers are on by default: wanted too
    from visualization_msgs.msg import MarkerArray
    rec = ros_session.add(BagRecorder(tmp_path / "bag", topics[:3], node_name="rec",
                                      context=ros_session.context))
    ros_session.spin_until(lambda: rec.matched(), what="rec matched to the sim")
    assert not sim.subscribers_present()        # rec does not subscribe to every sim topic
    rec.add_topic(sim.pub_status.topic_name, DiagnosticArray, QOS_STATUS)
    rec.add_topic(sim.markers.pub.topic_name, MarkerArray, QOS_STREAM)
    ros_session.spin_until(sim.subscribers_present, what="the sim to see rec matched")
    rec.close()
