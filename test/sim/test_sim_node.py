"""The simulator node: topics, types, QoS, joint names, stamps; parameters; faults.

The sim is driven here by the real planner and, where the sim alone is under
test, by a responder that answers each measurement with a given du (zero, or
bad messages first); the real controller is used for the real-time faults.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_bringup.closed_loop import run_closed_loop  # noqa: E402
from flexarm_control.node import ControllerNode  # noqa: E402
from flexarm_ros.messages import stamp_ns  # noqa: E402
from flexarm_planner.node import PlannerNode  # noqa: E402
from flexarm_sim.core import SimCore, initial_state  # noqa: E402
from flexarm_ros.joint_states import delta_u_msg  # noqa: E402
from flexarm_sim.node import SimNode  # noqa: E402

from paths import FLEX2  # noqa: E402
from harness import Probe, Responder, is_latched, is_reliable, zero_du  # noqa: E402

pytestmark = pytest.mark.ros
NAMES = ["e1", "e2", "upper.bending_q", "fore.bending_q"]
DT = 2_000_000


def P(**kw):
    return [Parameter("model", value=FLEX2)] + [Parameter(k, value=v) for k, v in kw.items()]


def start_sim(ros, probe=None, **sim_params):
    """Planner + sim (autostart off) in the test's executor; start once everything matched."""
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=P(
        rate_hz=sim_params.get("rate_hz", 500.0))))
    sim_params.setdefault("tail_s", 0.02)
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=P(autostart=False,
                                                                     **sim_params)))
    return planner, sim


def go(ros, sim, probe=None, timeout=30.0):
    ros.spin_until(lambda: sim.core is not None and sim.controller_present()
                   and (probe is None or probe.matched()), timeout, "sim ready")
    sim.start()
    ros.spin_until(lambda: sim.finished, timeout, "sim finished")


def listen_all(probe):
    probe.listen("/flexarm/joint_states", JointState)
    probe.listen("/flexarm/tip", PointStamped)
    probe.listen("/clock", Clock)
    probe.listen("/flexarm/sim_status", DiagnosticArray, latched=True)


def reference_open_loop(sim_node, table, disturbance):
    """The same plant stepped in-process with du = 0 (controller None)."""
    state0, u_hold = initial_state(sim_node.mech, table.e[0], disturbance)
    core = SimCore(sim_node.mech, DT, state0, u_hold, force_limit=sim_node.force_limit)
    return run_closed_loop(core, None, table, sim_node.end_ns)


def tips(probe):
    return np.array([[m.point.x, m.point.y, m.point.z] for m in probe.msgs["/flexarm/tip"]])


def test_topics_types_qos_names_stamps_and_open_loop_equals_in_process(ros):
    """With du = 0 the lock-step sim is the in-process plant stepped with u0: bit for bit."""
    probe = ros.add(Probe(ros.context))
    listen_all(probe)
    planner, sim = start_sim(ros)
    ros.add(Responder(ros.context, zero_du(["e1", "e2"])))
    go(ros, sim, probe)
    for topic in ("/flexarm/joint_states", "/flexarm/tip", "/clock"):
        name = topic.rsplit("/", 1)[1]
        ros.spin_for_count(lambda: probe.count(topic), sim.counts[name], what=topic)

    want = {"/flexarm/joint_states": ("sensor_msgs/msg/JointState", False),
            "/flexarm/tip": ("geometry_msgs/msg/PointStamped", False),
            "/clock": ("rosgraph_msgs/msg/Clock", False),
            "/flexarm/sim_status": ("diagnostic_msgs/msg/DiagnosticArray", True)}
    for topic, (typ, latched) in want.items():
        infos = [i for i in probe.get_publishers_info_by_topic(topic) if i.node_name == "sim"]
        assert len(infos) == 1 and infos[0].topic_type == typ, topic
        assert is_reliable(infos[0].qos_profile) and is_latched(infos[0].qos_profile) == latched
    for topic, typ, latched in (("/flexarm/trajectory", "trajectory_msgs/msg/JointTrajectory",
                                 True), ("/flexarm/delta_u", "sensor_msgs/msg/JointState", False)):
        infos = [i for i in probe.get_subscriptions_info_by_topic(topic) if i.node_name == "sim"]
        assert len(infos) == 1 and infos[0].topic_type == typ, topic
        assert is_latched(infos[0].qos_profile) == latched

    js = probe.msgs["/flexarm/joint_states"]
    n = (planner.table.end_ns + 20_000_000) // DT + 1
    assert len(js) == n == sim.counts["joint_states"] == sim.core.k + 1
    assert all(list(m.name) == NAMES and len(m.position) == len(m.velocity) == len(m.effort) == 4
               for m in js)
    stamps = [stamp_ns(m.header.stamp) for m in js]
    assert stamps == [k * DT for k in range(n)]
    assert [stamp_ns(m.clock) for m in probe.msgs["/clock"]] == stamps
    assert [stamp_ns(m.header.stamp) for m in probe.msgs["/flexarm/tip"]] == stamps
    assert all(m.header.frame_id == "world" for m in probe.msgs["/flexarm/tip"])
    # latched with depth 1: intermediate states may be superseded, the last one arrives
    ros.spin_until(lambda: probe.count("/flexarm/sim_status") and "done" in
                   probe.msgs["/flexarm/sim_status"][-1].status[0].message, what="done status")
    status = probe.msgs["/flexarm/sim_status"][-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == DiagnosticStatus.OK and values["state"] == "done"
    assert values["steps"] == str(n - 1) and values["stale"] == "0"

    ref = reference_open_loop(sim, planner.table, sim.disturbance)
    assert_array_equal(tips(probe), ref.p_WT)
    assert_array_equal([m.position for m in js], ref.q)
    assert_array_equal([m.effort for m in js], ref.effort)
    assert_allclose(ref.q[0, :2], planner.table.e[0] + sim.disturbance, rtol=0, atol=0)


def test_bad_delta_u_is_dropped_and_the_run_goes_on(ros):
    """NaN, wrong-sized and unknown-joint du are logged and dropped; the valid du that
    follows is used, so the run equals the clean open loop."""
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/tip", PointStamped)
    planner, sim = start_sim(ros)

    def reply(msg):
        t = stamp_ns(msg.header.stamp)
        return [delta_u_msg(["e1", "e2"], [math.nan, 0.0], t),
                delta_u_msg(["e1", "e2", "e3"], [0.0, 0.0, 0.0], t),
                delta_u_msg(["e1", "wrist"], [0.0, 0.0], t),
                delta_u_msg(["e1", "e2"], [0.0, 0.0], t)]
    ros.add(Responder(ros.context, reply))
    go(ros, sim, probe)
    ros.spin_for_count(lambda: probe.count("/flexarm/tip"), sim.counts["tip"], what="tips")
    assert sim.state == "done"
    assert sim.stats["dropped"] >= 3 * sim.core.k
    assert sim.stats["du_received"] >= sim.core.k
    ref = reference_open_loop(sim, planner.table, sim.disturbance)
    assert_array_equal(tips(probe), ref.p_WT)


def test_lockstep_stops_with_a_clear_error_when_the_controller_stops(ros):
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/sim_status", DiagnosticArray, latched=True)
    planner, sim = start_sim(ros, du_timeout_s=0.3)
    ros.add(Responder(ros.context, zero_du(["e1", "e2"]), stop_after=5))
    go(ros, sim, probe)
    assert sim.state == "error"
    assert "no valid delta_u for t = 0.01 s within du_timeout_s = 0.3 s" in sim.reason
    assert "stopped at step 5" in sim.reason
    ros.spin_until(lambda: probe.count("/flexarm/sim_status") and
                   probe.msgs["/flexarm/sim_status"][-1].status[0].level == DiagnosticStatus.ERROR,
                   what="error status")
    # the node is alive and still answers the graph and its parameters
    assert sim.get_parameter("du_timeout_s").value == 0.3
    ros.executor.spin_once(timeout_sec=0.05)
    assert sim.summary()["state"] == "error"


def test_realtime_holds_the_last_du_counts_misses_and_limits_force(ros):
    """The real controller is destroyed after 10 steps: the real-time sim goes on to the end
    with the last du held (u - u0 constant), counts the misses, and clips e2 at 2 N m."""
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/joint_states", JointState)
    probe.listen("/flexarm/delta_u", JointState)
    rate = 100.0
    dt = 10_000_000
    planner, sim = start_sim(ros, mode="realtime", rate_hz=rate, tail_s=0.2,
                             force_limit=[math.inf, 2.0])
    # beta 0.3: the sampled PD at 100 Hz is stable on flex2 (spectral radius 0.993; with
    # beta 0.8 it is 2.68 and the controller refuses it)
    ctrl = ros.add(ControllerNode(context=ros.context, parameter_overrides=P(beta=0.3)))
    ros.spin_until(lambda: sim.core is not None and sim.controller_present() and probe.matched(),
                   30, "ready")
    sim.start()
    ros.spin_until(lambda: sim.core.k >= 10, 10, "10 steps")
    ros.executor.remove_node(ctrl)
    ros.nodes.remove(ctrl)
    ctrl.destroy_node()
    k_kill = sim.core.k
    ros.spin_until(lambda: sim.finished, 20, "end of the real-time run")
    ros.spin_for_count(lambda: probe.count("/flexarm/joint_states"), sim.counts["joint_states"],
                       what="joint states")
    s = sim.summary()
    assert sim.state == "done", sim.reason
    steps = s["steps"]
    assert steps == (planner.table.end_ns + 200_000_000) // dt
    assert s["missed"] >= steps - k_kill - 1
    assert s["saturated_steps"] >= 1
    js = probe.msgs["/flexarm/joint_states"]
    u = np.array([m.effort[:2] for m in js])
    assert np.all(np.abs(u[:, 1]) <= 2.0) and np.isclose(np.abs(u[:, 1]).max(), 2.0)
    # after the kill: u applied over step k (reported at k+1) = u0(t_k) + last du, e1 unclipped
    last = probe.msgs["/flexarm/delta_u"][-1]
    t_last = stamp_ns(last.header.stamp)
    held = [k for k in range(len(js) - 1) if stamp_ns(js[k].header.stamp) > t_last]
    assert len(held) >= steps - k_kill - 2
    for k in held:
        u0 = planner.table.sample(stamp_ns(js[k].header.stamp)).u0
        assert_allclose(u[k + 1, 0] - u0[0], last.effort[0], rtol=0, atol=1e-9)


def test_realtime_step_takes_a_du_that_has_arrived_before_its_callback_ran(ros):
    """A du delivered to the sim before a real-time step begins is used and not missed,
    even if the executor has not run its callback yet (the EventsExecutor runs a due timer
    tick before message callbacks queued after it); one that is not there is missed."""
    probe = ros.add(Probe(ros.context))
    pub = probe.publisher("/flexarm/delta_u", JointState)
    probe.listen("/flexarm/joint_states", JointState)
    planner, sim = start_sim(ros, mode="realtime", rate_hz=50.0)
    ros.spin_until(lambda: sim.core is not None and sim.controller_present() and probe.matched(),
                   30, "ready")
    sim.start()                      # no spinning from here on: callbacks do not run
    t0 = sim.expect_ns
    pub.publish(delta_u_msg(["e1", "e2"], [0.5, -0.25], t0))
    sim._rt_tick()                   # what the timer does at the start of the step
    assert sim.stats["missed"] == 0 and sim.stats["du_received"] == 1
    assert sim.core.k == 1 and sim.held_stamp == t0
    assert sim.core.u_applied.tolist() == (planner.table.sample(t0).u0 + [0.5, -0.25]).tolist()
    sim._rt_tick()                   # nothing for t1
    assert sim.stats["missed"] == 1 and sim.core.k == 2
    ros.executor.spin_once(timeout_sec=0.05)     # the executor finds the du taken: no-op
    assert sim.stats["du_received"] == 1 and sim.stats["dropped"] == 0


def test_a_listener_on_joint_states_is_not_a_controller(ros):
    """A recorder or probe on joint_states makes the publisher's count 1 before the
    controller is matched; the sim waits for a node that subscribes to joint_states and
    publishes delta_u, matched both ways."""
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/joint_states", JointState)
    planner, sim = start_sim(ros)
    ros.spin_until(lambda: sim.core is not None and probe.matched()
                   and sim.pub_js.get_subscription_count() >= 1, 30, "listener matched")
    assert not sim.controller_present()
    ros.add(Responder(ros.context, zero_du(["e1", "e2"])))
    ros.spin_until(sim.controller_present, 30, "controller matched")
    assert sim.pub_js.get_subscription_count() == 2


def test_realtime_timer_starts_with_the_first_answer_or_after_the_timeout(ros):
    """No step begins before the controller has answered the first measurement; a
    controller that never answers delays the start by du_timeout_s, then every step misses."""
    planner, sim = start_sim(ros, mode="realtime", rate_hz=100.0, du_timeout_s=0.3)
    ros.add(Responder(ros.context, zero_du(["e1", "e2"]), stop_after=0))
    ros.spin_until(lambda: sim.core is not None and sim.controller_present(), 30, "ready")
    sim.start()
    ros.executor.spin_once(timeout_sec=0.05)
    assert sim._rt_timer is None and sim.core.k == 0
    ros.spin_until(lambda: sim._rt_timer is not None, 10, "timer after du_timeout_s")
    ros.spin_until(lambda: sim.finished, 30, "end of the run")
    s = sim.summary()
    assert s["state"] == "done" and s["missed"] == s["ticks"] == s["steps"] > 0


def test_trajectory_of_another_model_is_dropped(ros):
    """A plan whose joint names are not this model's actuators is logged and dropped; the
    sim keeps waiting (and takes the right plan when it comes)."""
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    probe = ros.add(Probe(ros.context))
    pub = probe.publisher("/flexarm/trajectory", JointTrajectory, latched=True)
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=P(autostart=False)))
    ros.spin_until(probe.matched, what="sim subscribed")
    bad = JointTrajectory(joint_names=["theta1", "theta2"],
                          points=[JointTrajectoryPoint(positions=[0.0, 0.0], velocities=[0.0, 0.0],
                                                       accelerations=[0.0, 0.0],
                                                       effort=[0.0, 0.0])])
    pub.publish(bad)
    ros.spin_until(lambda: sim.stats["trajectories_dropped"] == 1, what="the bad plan dropped")
    assert sim.core is None and sim.state == "waiting"
    ros.add(PlannerNode(context=ros.context, parameter_overrides=P()))
    ros.spin_until(lambda: sim.core is not None, what="the planner's trajectory")


def test_parameters_validated_and_rejected_with_reasons(ros):
    _, sim = start_sim(ros)
    bad = sim.set_parameters([Parameter("force_limit", value=[1.0])])[0]
    assert not bad.successful and "1 entries, expected 2" in bad.reason
    bad = sim.set_parameters([Parameter("force_limit", value=[1.0, -2.0])])[0]
    assert not bad.successful and "must be > 0" in bad.reason
    ok = sim.set_parameters([Parameter("force_limit", value=[50.0, 5.0])])[0]
    assert ok.successful
    ros.spin_until(lambda: sim.core is not None, what="trajectory")
    assert_array_equal(sim.core.force_limit, [50.0, 5.0])
    ro = sim.set_parameters([Parameter("tail_s", value=3.0)])[0]
    assert not ro.successful and "read-only" in ro.reason
    bad = sim.set_parameters([Parameter("du_timeout_s", value=-1.0)])[0]
    assert not bad.successful
    desc = sim.describe_parameter("force_limit")
    assert "[N or N m]" in desc.description and "e1, e2" in desc.description
    with pytest.raises(ValueError, match="mode: 'fast' is not one of lockstep, realtime"):
        SimNode(context=ros.context, parameter_overrides=P(mode="fast"))
    with pytest.raises(ValueError, match="initial_disturbance: 3 entries, expected 2"):
        SimNode(context=ros.context, parameter_overrides=P(initial_disturbance=[0.0, 0.0, 0.0]))
    with pytest.raises(InvalidParameterValueException, match="rate_hz"):
        SimNode(context=ros.context, parameter_overrides=P(rate_hz=-5.0))
    with pytest.raises(ValueError, match="has no output 'wrist'"):
        SimNode(context=ros.context, parameter_overrides=P(output="wrist"))
