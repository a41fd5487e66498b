"""The servo mode through the nodes: controller:=servo and sim drives:=servo in lock-step.

The controller publishes one servo command per measurement (references at both ends of the
period and the scheduled gains, flexarm_ros.joint_states); the sim's drives evaluate eq. 19
inside the integration. Through the nodes this must equal the in-process loop of the same
cores (flexarm_bringup.closed_loop with ServoCore), bit for bit.
"""
import numpy as np
import pytest
from numpy.testing import assert_array_equal

pytest.importorskip("rclpy")
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_bringup.closed_loop import LoopSetup  # noqa: E402
from flexarm_control import designs  # noqa: E402
from flexarm_control.core import ServoCore  # noqa: E402
from flexarm_control.node import ControllerNode  # noqa: E402
from flexarm_model.models import load_model  # noqa: E402
from flexarm_ros import cdr  # noqa: E402
from flexarm_ros.messages import stamp_ns  # noqa: E402
from flexarm_planner.node import PlannerNode  # noqa: E402
from flexarm_ros.joint_states import parse_servo  # noqa: E402
from flexarm_sim.node import SimNode  # noqa: E402

from paths import FLEX2  # noqa: E402
from harness import Probe  # noqa: E402

pytestmark = pytest.mark.ros
TAIL = 0.1


@pytest.fixture
def codecs(request):
    old, cdr.ENABLED = cdr.ENABLED, request.param
    try:
        yield request.param
    finally:
        cdr.ENABLED = old


def _run(ros, model, plan=(), sim_extra=(), tail=TAIL, timeout=120):
    P = lambda *extra, **kw: ([Parameter("model", value=model)] + list(extra)  # noqa: E731
                              + [Parameter(k, value=v) for k, v in kw.items()])
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/tip", PointStamped)
    probe.listen("/flexarm/servo", JointState)
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=P(*plan)))
    ctrl = ros.add(ControllerNode(context=ros.context,
                                  parameter_overrides=P(controller="servo")))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=P(
        *sim_extra, tail_s=tail, autostart=False, drives="servo")))
    ros.spin_until(lambda: ctrl.ready and sim.core is not None and sim.controller_present()
                   and probe.matched(), timeout, "nodes ready")
    assert isinstance(ctrl.core, ServoCore)
    assert ctrl.pub_du.topic_name == "/flexarm/servo" == sim.sub_du.topic_name
    sim.start()
    ros.spin_until(lambda: sim.finished, timeout, "end of the run")
    assert sim.state == "done", sim.reason
    ros.spin_for_count(lambda: probe.count("/flexarm/tip"), sim.counts["tip"], what="tips")
    ros.spin_for_count(lambda: probe.count("/flexarm/servo"), sim.core.k, what="commands")
    msgs = probe.msgs["/flexarm/tip"]
    t_ns = np.array([stamp_ns(m.header.stamp) for m in msgs])
    p = np.array([[m.point.x, m.point.y, m.point.z] for m in msgs])
    return planner, ctrl, sim, probe, t_ns, p


@pytest.mark.parametrize("codecs", [True, False], indirect=True, ids=["cdr", "messages"])
def test_servo_lockstep_through_the_nodes_equals_in_process_loop(ros, codecs):
    """flex2 (no drive inertias) with the PD in the drives: tips bit for bit equal to the
    in-process loop; every command answered, stamped with its measurement, in the
    documented layout (2 n_m references, 2 n_m rates, Kp and Kv row-major)."""
    planner, ctrl, sim, probe, t_ns, p = _run(ros, FLEX2)
    mech = load_model(FLEX2)
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=TAIL, disturbance=(0.0, -0.005),
                      settings=designs.settings_for(mech, "servo"))
    assert_array_equal(sim.disturbance, [0.0, -0.005])
    ref = setup.run()
    assert setup.table.same_samples(planner.table)
    assert_array_equal(t_ns, ref.t_ns)
    assert_array_equal(p, ref.p_WT)                       # deterministic: bit for bit
    assert sim.stats["stale"] == 0 and sim.stats["dropped"] == 0
    assert sim.stats["du_received"] == sim.core.k
    if codecs:
        assert sim._du_reader.fast == sim.core.k
    cmds = probe.msgs["/flexarm/servo"]
    assert [stamp_ns(m.header.stamp) for m in cmds[:sim.core.k]] == ref.t_ns[:-1].tolist()
    n = mech.n_m
    m0 = cmds[0]
    assert (len(m0.position), len(m0.velocity), len(m0.effort)) == (2 * n, 2 * n, 2 * n * n)
    cmd = parse_servo(m0, mech.input_names)
    want = setup.controller.command(0)
    for key in ("e0", "e0_dot", "Kp", "Kv"):
        assert_array_equal(getattr(cmd, key), getattr(want, key))
    assert np.abs(want.Kp).max() > 0
    assert np.abs(ref.du).max() > 1.0                      # the drives corrected something


def test_paper_manipulator_pure_servo_through_the_nodes(ros):
    """The paper arm with pure force sources (no drive inertias), servo drives, on a short
    move near A: equal to the in-process loop bit for bit."""
    mech = load_model("paper_manipulator_pure")
    A = list(mech.task["A"])
    B = [A[0] - 0.02, A[1] + 0.02, A[2] + 0.02]
    plan = [Parameter("B", value=B), Parameter("duration", value=0.2),
            Parameter("t_acc", value=0.05)]
    planner, ctrl, sim, probe, t_ns, p = _run(ros, "paper_manipulator_pure", plan, tail=0.05)
    assert ctrl.built.radius.max() < 1.0
    setup = LoopSetup(mech, planner.task, rate_hz=500.0, tail_s=0.05,
                      disturbance=sim.disturbance, settings=designs.settings_for(mech, "servo"))
    ref = setup.run()
    assert_array_equal(t_ns, ref.t_ns)
    assert_array_equal(p, ref.p_WT)


def test_controller_refuses_switching_between_servo_and_delta_u(ros):
    """Once its output topic exists, the controller keeps servo (or delta_u) and says why."""
    P = lambda **kw: [Parameter("model", value=FLEX2)] + [  # noqa: E731
        Parameter(k, value=v) for k, v in kw.items()]
    ros.add(PlannerNode(context=ros.context, parameter_overrides=P()))
    ctrl = ros.add(ControllerNode(context=ros.context, parameter_overrides=P(controller="servo")))
    ros.spin_until(lambda: ctrl.ready, 60, "servo controller ready")
    res = ctrl.set_parameters([Parameter("controller", value="pd")])[0]
    assert not res.successful
    assert "controller: cannot switch from 'servo' to 'pd'" in res.reason
    assert "\n" not in res.reason
    assert ctrl.controller == "servo" and isinstance(ctrl.core, ServoCore)
    res = ctrl.set_parameters([Parameter("beta", value=0.7)])[0]    # servo to servo: fine
    assert res.successful and isinstance(ctrl.core, ServoCore)


def test_sensor_noise_through_the_nodes_equals_the_in_process_loop(ros):
    """sensor_noise_std / noise_seed on the sim node: the noisy lock-step LQG loop through the
    nodes equals the in-process loop with the same seed, bit for bit."""
    std, seed = [1e-6, 1e-4, 1e-4], 5
    P = lambda **kw: [Parameter("model", value=FLEX2)] + [  # noqa: E731
        Parameter(k, value=v) for k, v in kw.items()]
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/tip", PointStamped)
    ros.add(PlannerNode(context=ros.context, parameter_overrides=P()))
    ctrl = ros.add(ControllerNode(context=ros.context, parameter_overrides=P(controller="lqg")))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=P(
        tail_s=TAIL, autostart=False, sensor_noise_std=std, noise_seed=seed)))
    ros.spin_until(lambda: ctrl.ready and sim.core is not None and sim.controller_present()
                   and probe.matched(), 60, "nodes ready")
    sim.start()
    ros.spin_until(lambda: sim.finished, 60, "end of the run")
    assert sim.state == "done", sim.reason
    ros.spin_for_count(lambda: probe.count("/flexarm/tip"), sim.counts["tip"], what="tips")
    msgs = probe.msgs["/flexarm/tip"]
    p = np.array([[m.point.x, m.point.y, m.point.z] for m in msgs])
    mech = load_model(FLEX2)
    ref = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=TAIL, disturbance=(0.0, -0.005),
                    settings=designs.settings_for(mech, "lqg"), sensor_noise_std=std,
                    noise_seed=seed).run()
    assert_array_equal(p, ref.p_WT)
    assert not np.array_equal(ref.p_WT, ref.p_true)      # the noise is there


def test_servo_messages_round_trip_and_bad_ones_are_named():
    from rclpy.serialization import serialize_message
    from flexarm_ros.messages import BadMessage
    from flexarm_ros.joint_states import ServoReader, servo_msg
    from flexarm_model.servo import ServoCommand
    names = ("e1", "e2")
    cmd = ServoCommand(123_456_789, [[1.0, 2.0], [3.0, 4.0]], [[5.0, 6.0], [7.0, 8.0]],
                       [[9.0, 10.0], [11.0, 12.0]], [[13.0, 14.0], [15.0, 16.0]])
    msg = servo_msg(names, cmd)
    reader = ServoReader(names)
    t_ns, back = reader.read_raw(serialize_message(msg))
    assert t_ns == cmd.t_ns and reader.fast == 1
    for key in ("e0", "e0_dot", "Kp", "Kv"):
        assert_array_equal(getattr(back, key), getattr(cmd, key))
    bad = servo_msg(names, cmd)
    bad.effort = bad.effort[:-1]
    with pytest.raises(BadMessage, match="servo has 7 effort entries, expected 8"):
        reader.read_raw(serialize_message(bad))
    bad = servo_msg(("e2", "e1"), cmd)
    with pytest.raises(BadMessage, match="servo names"):
        reader.read_raw(serialize_message(bad))
    bad = servo_msg(names, cmd)
    bad.position = [float("nan")] + list(bad.position[1:])
    with pytest.raises(BadMessage, match="e0 is not finite"):
        reader.read_raw(serialize_message(bad))
