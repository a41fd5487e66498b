"""The sim node with a flexible hinge and a spring_damper: their deformations are joint_states
entries like every flexible coordinate (names = the model's q_names, effort K_eps eps), and
the lock-step run equals the in-process plant bit for bit (as for flex2 in test_sim_node).

Model: test/support/models/flex2_joint.yaml (flex2 with a flexible elbow joint behind the
actuator e2 and a spring_damper vibration absorber at the tip)."""
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from flexarm_model.modelfile import load_file
from paths import MODELS

FLEX2_JOINT = str(MODELS / "flex2_joint.yaml")
NAMES = ["e1", "e2", "upper.bending_q", "elbow_joint.rotation", "fore.bending_q",
         "absorber.elongation"]
DT = 2_000_000


def test_sim_core_measures_the_new_deformations_and_their_stress():
    """ROS-free: SimCore's measurement carries the joint rotation and the spring elongation in
    the model's order, with effort = K_eps eps (the joint moment k theta, the spring force
    k e)."""
    from flexarm_sim.core import SimCore, initial_state
    from flexarm_model.plan_table import plan_table
    from flexarm_model.timebase import period_ns
    mech = load_file(FLEX2_JOINT)
    assert mech.q_names == NAMES
    table = plan_table(mech, mech.task, period_ns(500.0))
    state0, u_hold = initial_state(mech, table.e[0], np.array([0.0, -0.005]))
    core = SimCore(mech, DT, state0, u_hold)
    meas = core.measure()
    eps = meas.q[mech.n_m:]
    assert np.all(eps != 0.0)                 # gravity deflects every flexible coordinate
    assert_array_equal(meas.effort[mech.n_m:], mech.K_eps @ eps)
    j = NAMES.index("elbow_joint.rotation") - mech.n_m
    s = NAMES.index("absorber.elongation") - mech.n_m
    assert meas.effort[mech.n_m + j] == 200.0 * eps[j]
    assert meas.effort[mech.n_m + s] == 500.0 * eps[s]


@pytest.mark.ros
def test_joint_states_name_the_new_deformations_and_equal_the_in_process_plant(ros):
    pytest.importorskip("rclpy")
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from flexarm_bringup.closed_loop import run_closed_loop
    from flexarm_planner.node import PlannerNode
    from flexarm_sim.core import SimCore, initial_state
    from flexarm_sim.node import SimNode
    from harness import Probe, Responder, zero_du

    def P(**kw):
        return [Parameter("model", value=FLEX2_JOINT)] + [Parameter(k, value=v)
                                                          for k, v in kw.items()]
    probe = ros.add(Probe(ros.context))
    probe.listen("/flexarm/joint_states", JointState)
    planner = ros.add(PlannerNode(context=ros.context, parameter_overrides=P(rate_hz=500.0)))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=P(autostart=False,
                                                                     tail_s=0.02)))
    ros.add(Responder(ros.context, zero_du(["e1", "e2"])))
    ros.spin_until(lambda: sim.core is not None and sim.controller_present() and probe.matched(),
                   30.0, "sim ready")
    sim.start()
    ros.spin_until(lambda: sim.finished, 30.0, "sim finished")
    ros.spin_for_count(lambda: probe.count("/flexarm/joint_states"), sim.counts["joint_states"],
                       what="joint_states")
    js = probe.msgs["/flexarm/joint_states"]
    assert len(js) == sim.counts["joint_states"] > 1
    assert all(list(m.name) == NAMES and len(m.position) == len(m.effort) == 6 for m in js)
    state0, u_hold = initial_state(sim.mech, planner.table.e[0], sim.disturbance)
    core = SimCore(sim.mech, DT, state0, u_hold, force_limit=sim.force_limit)
    ref = run_closed_loop(core, None, planner.table, sim.end_ns)
    assert_array_equal([m.position for m in js], ref.q)
    assert_array_equal([m.effort for m in js], ref.effort)
    # the joint and the absorber moved during the run (not a trivially constant entry)
    q = np.array([m.position for m in js])
    assert np.ptp(q[:, 3]) > 0 and np.ptp(q[:, 5]) > 0
