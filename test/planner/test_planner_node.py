"""The planner node: its topics, types, QoS and joint names; parameters; set-points on /clock."""
import pytest
from numpy.testing import assert_allclose, assert_array_equal

pytest.importorskip("rclpy")
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from flexarm_model import TrajectoryError  # noqa: E402
from flexarm_ros.messages import stamp_ns, table_from_trajectory, time_msg  # noqa: E402
from flexarm_planner.node import PlannerNode  # noqa: E402

from paths import FLEX2  # noqa: E402
from harness import Probe, is_latched, is_reliable  # noqa: E402

pytestmark = pytest.mark.ros


def planner(ros, **params):
    over = [Parameter("model", value=FLEX2)] + [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(PlannerNode(context=ros.context, parameter_overrides=over))


def test_topics_types_qos_and_joint_names(ros):
    probe = ros.add(Probe(ros.context))
    node = planner(ros)
    probe.listen("/flexarm/trajectory", JointTrajectory, latched=True)
    probe.listen("/flexarm/setpoint", JointState)
    probe.listen("/flexarm/nominal_tip", PointStamped)
    clock = probe.publisher("/clock", Clock)
    ros.spin_until(probe.matched, what="planner topics matched")
    want = {"/flexarm/trajectory": ("trajectory_msgs/msg/JointTrajectory", True),
            "/flexarm/setpoint": ("sensor_msgs/msg/JointState", False),
            "/flexarm/nominal_tip": ("geometry_msgs/msg/PointStamped", False)}
    for topic, (typ, latched) in want.items():
        infos = [i for i in probe.get_publishers_info_by_topic(topic) if i.node_name == "planner"]
        assert len(infos) == 1, topic
        assert infos[0].node_namespace == "/flexarm"
        assert infos[0].topic_type == typ
        assert is_reliable(infos[0].qos_profile)
        assert is_latched(infos[0].qos_profile) == latched, topic
    subs = [i for i in probe.get_subscriptions_info_by_topic("/clock") if i.node_name == "planner"]
    assert subs and subs[0].topic_type == "rosgraph_msgs/msg/Clock"

    # latched: the probe got the plan although it subscribed after it was published
    ros.spin_for_count(lambda: probe.count("/flexarm/trajectory"), 1, what="trajectory")
    traj = probe.msgs["/flexarm/trajectory"][0]
    assert list(traj.joint_names) == ["e1", "e2"]
    tab = table_from_trajectory(traj, ["e1", "e2"])
    assert tab.same_samples(node.table)
    assert stamp_ns(traj.points[-1].time_from_start) == 100_000_000 + 2_000_000

    # one set-point and one nominal tip per /clock tick, stamped with it, equal to the plan
    for t_ns in (0, 40_000_000, 41_000_000, 500_000_000):
        clock.publish(Clock(clock=time_msg(t_ns)))
    ros.spin_for_count(lambda: probe.count("/flexarm/nominal_tip"), 4, what="set-points")
    ros.spin_for_count(lambda: probe.count("/flexarm/setpoint"), 4, what="set-points")
    sps = probe.msgs["/flexarm/setpoint"]
    assert [stamp_ns(m.header.stamp) for m in sps] == [0, 40_000_000, 41_000_000, 500_000_000]
    assert list(sps[1].name) == ["e1", "e2"]
    k = 20                                     # 40 ms = sample 20: the row itself
    assert_array_equal(sps[1].position, node.table.e[k])
    assert_array_equal(sps[1].velocity, node.table.e_dot[k])
    assert_array_equal(sps[1].effort, node.table.u0[k])
    assert_array_equal(sps[3].effort, node.table.u0[-1])     # after the end: held at rest
    tip = probe.msgs["/flexarm/nominal_tip"][1]
    assert_allclose([tip.point.x, tip.point.y, tip.point.z], node.table.y0[k], rtol=0, atol=0)
    assert tip.header.frame_id == "world"


def test_parameter_overrides_change_the_plan(ros):
    node = planner(ros, duration=0.08, t_acc=0.02, rate_hz=250.0, B=[0.56, 0.51])
    assert node.table.end_ns == 80_000_000 + 4_000_000
    assert len(node.table.t_ns) == 80 // 4 + 2
    assert_allclose(node.table.y0[-1, :2], [0.56, 0.51], atol=1e-9)
    desc = node.describe_parameter("duration")
    assert "motion time" in desc.description and "[s]" in desc.description and desc.read_only


def test_parameters_are_read_only_and_bad_values_are_rejected(ros):
    node = planner(ros)
    res = node.set_parameters([Parameter("duration", value=0.5)])[0]
    assert not res.successful and "read-only" in res.reason
    with pytest.raises(TrajectoryError, match="t_acc = 0.06 s is longer than half"):
        planner(ros, t_acc=0.06)
    with pytest.raises(ValueError, match="parameter A: expected 2 finite coordinates"):
        planner(ros, A=[0.6, 0.5, 0.0])
    with pytest.raises(InvalidParameterValueException, match="rate_hz"):
        planner(ros, rate_hz=0.0)
    with pytest.raises(TrajectoryError, match="not reachable"):
        planner(ros, B=[3.0, 3.0])
