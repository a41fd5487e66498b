"""The controller node: topics, types, QoS; du stamps; parameters; bad input."""
import math

import pytest
import numpy as np
from numpy.testing import assert_array_equal

pytest.importorskip("rclpy")
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_control.core import PDCore, build_schedule  # noqa: E402
from flexarm_control.node import ControllerNode  # noqa: E402
from flexarm_ros.messages import stamp_ns, time_msg  # noqa: E402
from flexarm_planner.node import PlannerNode  # noqa: E402

from paths import FLEX2  # noqa: E402
from harness import Probe, is_latched, is_reliable  # noqa: E402

pytestmark = pytest.mark.ros
NAMES = ["e1", "e2", "upper.bending_q", "fore.bending_q"]


def P(**kw):
    return [Parameter("model", value=FLEX2)] + [Parameter(k, value=v) for k, v in kw.items()]


@pytest.fixture
def loop(ros):
    """Planner and controller up, a probe that can publish joint_states and hears delta_u."""
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=P()))
    ctrl = ros.add(ControllerNode(context=ros.context, parameter_overrides=P()))
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/delta_u", JointState)
    js = probe.publisher("/flexarm/joint_states", JointState)
    ros.spin_until(lambda: ctrl.ready, 30, "gain schedule")
    ros.spin_until(probe.matched, 10, "controller topics matched")
    return planner, ctrl, probe, js


def measurement(t_ns, q, q_dot, names=NAMES):
    m = JointState(name=names, position=list(q), velocity=list(q_dot), effort=[0.0] * len(names))
    m.header.stamp = time_msg(t_ns)
    return m


def test_topics_types_qos_and_du_stamped_with_the_measurement(ros, loop):
    planner, ctrl, probe, js = loop
    infos = [i for i in probe.get_publishers_info_by_topic("/flexarm/delta_u")
             if i.node_name == "controller"]
    assert len(infos) == 1 and infos[0].topic_type == "sensor_msgs/msg/JointState"
    assert infos[0].node_namespace == "/flexarm" and is_reliable(infos[0].qos_profile)
    for topic, latched in (("/flexarm/joint_states", False), ("/flexarm/trajectory", True)):
        subs = [i for i in probe.get_subscriptions_info_by_topic(topic)
                if i.node_name == "controller"]
        assert len(subs) == 1 and is_latched(subs[0].qos_profile) == latched, topic

    table = planner.table
    ref = PDCore(table, build_schedule(ctrl.mech, table, 13, 0.8))
    cases = [(0, [0.0, -0.005, 1e-4, 0.0], [0.0] * 4),
             (50_000_000, list(table.e[25] + [1e-3, -2e-3]) + [0.0, 0.0], [0.1, 0.0, 0.0, 0.0]),
             (10_000_000_000, list(table.e[-1]) + [0.0, 0.0], [0.0] * 4)]
    for t, q, qd in cases:
        js.publish(measurement(t, q, qd))
    ros.spin_for_count(lambda: probe.count("/flexarm/delta_u"), 3, what="du")
    for (t, q, qd), du in zip(cases, probe.msgs["/flexarm/delta_u"]):
        assert stamp_ns(du.header.stamp) == t
        assert list(du.name) == ["e1", "e2"] and not du.position and not du.velocity
        assert_array_equal(du.effort, ref.delta_u(t, q[:2], qd[:2]))
    assert ctrl.counts["delta_u"] == 3


def test_bad_joint_states_are_dropped_and_the_controller_goes_on(ros, loop):
    _, ctrl, probe, js = loop
    js.publish(measurement(0, [math.nan, 0.0, 0.0, 0.0], [0.0] * 4))
    js.publish(measurement(0, [0.0, 0.0, 0.0], [0.0] * 3, names=["e1", "e2", "wrist"]))
    js.publish(measurement(0, [0.0], [0.0], names=["e1"]))
    js.publish(measurement(2_000_000, [0.0] * 4, [0.0] * 4))
    ros.spin_for_count(lambda: probe.count("/flexarm/delta_u"), 1, what="du")
    ros.spin_until(lambda: ctrl.dropped == 3, what="three drops")
    assert [stamp_ns(m.header.stamp) for m in probe.msgs["/flexarm/delta_u"]] == [2_000_000]


def test_schedule_parameters_override_rejection_and_swap(ros, loop):
    planner, ctrl, _, _ = loop
    assert ctrl.schedule.n == 13
    bad = ctrl.set_parameters([Parameter("n_points", value=0)])[0]
    assert not bad.successful and "n_points" in bad.reason
    bad = ctrl.set_parameters([Parameter("beta", value=-0.5)])[0]
    assert not bad.successful and "beta" in bad.reason
    assert ctrl.schedule.n == 13                       # unchanged after the rejections
    ok = ctrl.set_parameters([Parameter("n_points", value=5), Parameter("beta", value=0.7)])
    assert all(r.successful for r in ok)
    assert ctrl.schedule.n == 5
    assert_array_equal(ctrl.schedule.beta, [0.7, 0.7])
    ref = build_schedule(ctrl.mech, planner.table, 5, 0.7)
    assert_array_equal(ctrl.schedule.Kp, ref.Kp)
    desc = ctrl.describe_parameter("beta")
    assert "relative damping" in desc.description
    assert desc.floating_point_range[0].to_value == 10.0
    with pytest.raises(InvalidParameterValueException, match="n_points"):
        ControllerNode(context=ros.context, parameter_overrides=P(n_points=-3))


def test_core_validation_reasons():
    from flexarm_control.core import validate_settings
    with pytest.raises(ValueError, match=r"n_points must be an integer in \[1, 1000\]"):
        validate_settings(2.5, 0.8)
    with pytest.raises(ValueError, match="beta must be a positive relative damping"):
        validate_settings(13, float("nan"))


def test_controller_type_and_weights_rejected_naming_the_parameter(ros, loop):
    """controller / weights through set_parameters (what ``ros2 param set`` calls): a bad
    value is rejected with a one-line reason naming the parameter and the node keeps its
    controller; a good one swaps in the new design."""
    _, ctrl, _, _ = loop
    before = ctrl.built
    cases = [([Parameter("controller", value="pid")], "controller: unknown controller 'pid'"),
             ([Parameter("controller", value="lqr"), Parameter("lqr_q", value=[1.0] * 5)],
              "lqr_q: 5 entries, expected 8"),
             ([Parameter("controller", value="lqr"), Parameter("lqr_r", value=[1.0, -1.0])],
              "lqr_r: must be positive definite"),
             ([Parameter("controller", value="lqg"),
               Parameter("lqg_outputs", value=["actuator_rates"])],
              "lqg_outputs: lqg needs the actuator positions"),
             ([Parameter("controller", value="lqr"), Parameter("lqr_q", value=[0.0] * 8),
               Parameter("lqr_tip", value=[0.0, 0.0]), Parameter("lqr_r", value=[1e30, 1e30])],
              None)]
    for params, reason in cases:
        res = ctrl.set_parameters_atomically(params)
        if reason is None:      # may be a stable design on this plant; if refused, named
            if not res.successful:
                assert res.reason.startswith("lqr_q/lqr_r:"), res.reason
                assert ctrl.built is before
            continue
        assert not res.successful and res.reason.startswith(reason), res.reason
        assert "\n" not in res.reason
        assert ctrl.built is before and ctrl.controller == "pd"
    ok = ctrl.set_parameters_atomically([Parameter("controller", value="lqr"),
                                         Parameter("lqr_q", value=[1e6] * 8)])
    assert ok.successful, ok.reason
    assert ctrl.built is not before and ctrl.built.design.controller == "lqr"
    assert ctrl.core is ctrl.built.core and np.all(ctrl.built.radius < 1.0)
