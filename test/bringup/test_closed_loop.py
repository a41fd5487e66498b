"""The lock-step closed loop through the three nodes equals the in-process loop of the same cores.

Reference: :func:`flexarm_bringup.closed_loop.run_closed_loop` with the cores built
as the nodes build them (:class:`flexarm_bringup.closed_loop.LoopSetup`). The
lock-step loop is deterministic by construction (docs/ros.md), so the tip
trajectories agree bit for bit; the requirement is 1e-9 m.
"""
import signal
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from flexarm_bringup.closed_loop import LoopSetup  # noqa: E402
from flexarm_control import designs  # noqa: E402
from flexarm_control.node import ControllerNode  # noqa: E402
from flexarm_model.models import load_model  # noqa: E402
from flexarm_ros.messages import stamp_ns  # noqa: E402
from flexarm_planner.node import PlannerNode  # noqa: E402
from flexarm_sim.node import SimNode  # noqa: E402

from flexarm_ros import cdr  # noqa: E402

from paths import FLEX2, REPO  # noqa: E402
from flexarm_bringup.testing import RosSession as Ros  # noqa: E402
from harness import Probe  # noqa: E402

pytestmark = pytest.mark.ros
TAIL = 0.1
TIP_TOL = 1e-9   # m


def reference(disturbance=(0.0, -0.005), n_points=13, beta=0.8, tail=TAIL, controller="pd",
              **weights):
    mech = load_model(FLEX2)
    settings = designs.settings_for(mech, controller, **weights)
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=tail, disturbance=disturbance,
                      n_points=n_points, beta=beta, settings=settings)
    return setup, setup.run()


def tips(probe):
    msgs = probe.msgs["/flexarm/tip"]
    return (np.array([stamp_ns(m.header.stamp) for m in msgs]),
            np.array([[m.point.x, m.point.y, m.point.z] for m in msgs]))


@pytest.fixture
def codecs(request):
    """cdr.ENABLED set to the parameter for the test (nodes made inside it)."""
    old, cdr.ENABLED = cdr.ENABLED, request.param
    try:
        yield request.param
    finally:
        cdr.ENABLED = old


@pytest.mark.parametrize("executor,codecs,lean", [
    ("single", True, False), ("events", True, True), ("events", True, False),
    ("single", False, False)], indirect=["codecs"],
    ids=["single", "events-lean", "events", "single-plain-messages"])
def test_lockstep_through_three_nodes_equals_in_process_loop(executor, codecs, lean):
    """With either executor, lean or not, and with the serialized fast path of
    flexarm_ros.cdr or rclpy messages only."""
    ros = Ros(executor)
    try:
        _lockstep_equals_in_process(ros, lean)
    finally:
        ros.close()


def _lockstep_equals_in_process(ros, lean):
    P = lambda **kw: [Parameter("model", value=FLEX2)] + [  # noqa: E731
        Parameter(k, value=v) for k, v in kw.items()]
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/tip", PointStamped)
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=P(), lean=lean))
    ctrl = ros.add(ControllerNode(context=ros.context, parameter_overrides=P(), lean=lean))
    sim = ros.add(SimNode(context=ros.context,
                          parameter_overrides=P(tail_s=TAIL, autostart=False), lean=lean))
    fast = cdr.ENABLED
    assert (sim._enc_js is not None) == fast and (ctrl._enc_du is not None) == fast
    assert (planner._enc_sp is not None) == fast
    ros.spin_until(lambda: ctrl.ready and sim.core is not None and sim.controller_present()
                   and probe.matched(), 30, "nodes ready")
    sim.start()
    ros.spin_until(lambda: sim.finished, 60, "end of the run")
    assert sim.state == "done", sim.reason
    ros.spin_for_count(lambda: probe.count("/flexarm/tip"), sim.counts["tip"], what="tips")

    setup, ref = reference()
    assert setup.table.same_samples(planner.table)
    t_ns, p = tips(probe)
    assert_array_equal(t_ns, ref.t_ns)
    assert_allclose(p, ref.p_WT, rtol=0, atol=TIP_TOL)
    assert_array_equal(p, ref.p_WT)                   # deterministic: bit for bit
    assert sim.stats["stale"] == 0 and sim.stats["dropped"] == 0
    if fast:      # every du and all but the first joint_states (learns the layout) were fast
        ros.spin_until(lambda: ctrl.counts["delta_u"] >= sim.counts["joint_states"], 10,
                       "the controller's answer to the last measurement")
        assert sim._du_reader.fast == sim.stats["du_received"] == sim.core.k
        assert ctrl.reader.fast == sim.counts["joint_states"] - 1
    # the loop did something: the disturbance was corrected, the tip moved A -> B
    assert np.linalg.norm(p[-1, :2] - np.array(setup.mech.task["B"])) < 2e-3
    assert np.abs(ref.du).max() > 1.0


@pytest.mark.parametrize("controller,extra", [
    ("lqr", {}), ("lqg", {}),
    ("lqg", {"lqg_outputs": ["actuators", "actuator_rates", "tip"],
             "lqg_sensor_noise": [1e-12] * 2 + [1e-8] * 2 + [1e-8] * 2})],
    ids=["lqr", "lqg", "lqg-tip"])
def test_state_feedback_lockstep_equals_in_process_loop(ros, controller, extra):
    """controller:=lqr / lqg through the three nodes in lock-step equals the in-process loop
    with the same design, bit for bit (the LQG filter state runs in the controller node;
    with the tip measured the node pairs tip and joint_states by stamp)."""
    P = lambda **kw: [Parameter("model", value=FLEX2)] + [  # noqa: E731
        Parameter(k, value=v) for k, v in kw.items()]
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/tip", PointStamped)
    ros.add(PlannerNode(context=ros.context, parameter_overrides=P()))
    ctrl = ros.add(ControllerNode(context=ros.context,
                                  parameter_overrides=P(controller=controller, **extra)))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=P(tail_s=TAIL,
                                                                     autostart=False)))
    ros.spin_until(lambda: ctrl.ready and sim.core is not None and sim.controller_present()
                   and probe.matched() and (ctrl.sub_tip is None
                                            or ctrl.sub_tip.get_publisher_count() > 0),
                   60, "nodes ready")
    assert ctrl.built.design.controller == controller
    sim.start()
    ros.spin_until(lambda: sim.finished, 60, "end of the run")
    assert sim.state == "done", sim.reason
    ros.spin_for_count(lambda: probe.count("/flexarm/tip"), sim.counts["tip"], what="tips")
    setup, ref = reference(controller=controller, **extra)
    assert type(setup.controller) is type(ctrl.core)
    t_ns, p = tips(probe)
    assert_array_equal(t_ns, ref.t_ns)
    assert_array_equal(p, ref.p_WT)                   # deterministic: bit for bit
    assert np.abs(ref.du).max() > 1.0
    assert np.all(ctrl.built.radius < 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["events", "single"])
def test_lockstep_in_three_processes_completes_and_matches(ros, executor):
    """planner_node, controller_node and sim_node as three OS processes (``python -m``,
    what ``ros2 run`` starts; their executor from FLEXARM_EXECUTOR, events by default);
    the test process listens, starts the sim through its ~/start service, and compares
    the tip with the in-process loop."""
    env = ros.env()
    env["FLEXARM_EXECUTOR"] = executor
    common = ["--ros-args", "-p", f"model:={FLEX2}"]
    cmds = {"planner": [sys.executable, "-m", "flexarm_planner.node"] + common,
            "controller": [sys.executable, "-m", "flexarm_control.node"] + common,
            "sim": [sys.executable, "-m", "flexarm_sim.node"] + common + [
                "-p", f"tail_s:={TAIL}", "-p", "autostart:=false", "-p", "exit_when_done:=true"]}
    procs = {k: subprocess.Popen(c, env=env, cwd=REPO, stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True) for k, c in cmds.items()}
    try:
        probe = ros.add(Probe(ros.context))
        probe.listen("/flexarm/tip", PointStamped)
        probe.listen("/flexarm/sim_status", DiagnosticArray, latched=True)
        client = probe.create_client(Trigger, "/flexarm/sim/start")

        def status():
            msgs = probe.msgs["/flexarm/sim_status"]
            return msgs[-1].status[0].message if msgs else ""
        ros.spin_until(lambda: status().startswith("ready") and probe.matched()
                       and client.service_is_ready(), 90, "sim ready in its process")
        fut = client.call_async(Trigger.Request())
        ros.spin_until(fut.done, 10, "start service")
        assert fut.result().success
        ros.spin_until(lambda: status().startswith(("done", "error")), 60, "end of the run")
        assert status().startswith("done"), status()
        assert procs["sim"].wait(timeout=20) == 0, procs["sim"].stdout.read()

        setup, ref = reference()
        ros.spin_until(lambda: probe.count("/flexarm/tip") >= len(ref.t_ns), 10, "all tips")
        t_ns, p = tips(probe)
        assert_array_equal(t_ns, ref.t_ns)
        assert_allclose(p, ref.p_WT, rtol=0, atol=TIP_TOL)
        for name in ("planner", "controller"):        # Ctrl-C: clean exit
            procs[name].send_signal(signal.SIGINT)
            assert procs[name].wait(timeout=20) == 0, procs[name].stdout.read()
    finally:
        for pr in procs.values():
            if pr.poll() is None:
                pr.kill()
                pr.wait()


def test_paper_manipulator_through_the_three_nodes(ros):
    """The default model (paper_manipulator: 3 actuators, 9 flexible coordinates) through the
    nodes on a short move near A: joint names as documented, tip equal to the in-process loop."""
    mech = load_model("paper_manipulator")
    A = list(mech.task["A"])
    B = [A[0] - 0.02, A[1] + 0.02, A[2] + 0.02]
    plan = [Parameter("B", value=B), Parameter("duration", value=0.2),
            Parameter("t_acc", value=0.05)]
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/tip", PointStamped)
    from sensor_msgs.msg import JointState
    probe.listen("/flexarm/joint_states", JointState)
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=plan))
    ctrl = ros.add(ControllerNode(context=ros.context))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
        Parameter("tail_s", value=0.05), Parameter("autostart", value=False)]))
    ros.spin_until(lambda: ctrl.ready and sim.core is not None and sim.controller_present()
                   and probe.matched(), 120, "nodes ready")
    sim.start()
    ros.spin_until(lambda: sim.finished, 120, "end of the run")
    assert sim.state == "done", sim.reason
    ros.spin_for_count(lambda: probe.count("/flexarm/tip"), sim.counts["tip"], what="tips")
    names = list(probe.msgs["/flexarm/joint_states"][0].name)
    assert names == ["e1", "e2", "e3"] + list(mech.flexible_names) and len(names) == 12
    setup = LoopSetup(mech, planner.task, rate_hz=500.0, tail_s=0.05,
                      disturbance=sim.disturbance)
    ref = setup.run()
    _, p = tips(probe)
    assert_allclose(p, ref.p_WT, rtol=0, atol=TIP_TOL)
    assert_array_equal(sim.disturbance, [0.0, -0.01, -0.005])    # the paper's, by default
