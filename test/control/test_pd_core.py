"""The ROS-free core of the controller (flexarm_control.core): the PD law of eq. 19."""
import numpy as np
import pytest

from flexarm_model.timebase import to_ns



def test_pd_law_opposes_the_error_and_the_loop_converges(mech, table):
    """du = -Kp de - Kv de_dot with Kp positive definite: a position error alone gets a
    correction against it (de . du < 0); the in-process loop from the paper-style
    disturbance brings the actuator error down by more than 10x over a 0.4 s tail."""
    from flexarm_bringup.closed_loop import LoopSetup
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=0.4, disturbance=[0.0, -0.005],
                      table=table)
    ctrl = setup.controller
    sp = table.sample(0)
    for de in ([1e-3, 0.0], [0.0, -2e-3], [1e-3, 1e-3]):
        du = ctrl.delta_u(0, sp.e + de, sp.e_dot)
        assert np.dot(de, du) < 0
    hist = setup.run()
    err0 = np.abs(hist.q[0, :2] - table.sample(hist.t_ns[0]).e).max()
    err_end = np.abs(hist.q[-1, :2] - table.sample(hist.t_ns[-1]).e).max()
    assert err0 == pytest.approx(0.005)
    assert err_end < err0 / 10
    assert len(hist.t_ns) == (table.end_ns + to_ns(0.4)) // 2_000_000 + 1
    # at rest at B the feedback is only what the static deflection asks for
    assert np.abs(hist.du[-1]).max() < 0.01 * np.abs(table.u0[-1]).max()
