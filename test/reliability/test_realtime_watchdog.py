"""Real time with separately started nodes: the watchdog holds the plant when the controller
stops, and a plant step adapts instead of failing (issue 9, item 7).

The nodes are the venv's ``planner_node``, ``controller_node`` and ``sim_node`` as three
processes (``mode:=realtime``); the controller process is stopped mid-run (SIGTERM or
SIGKILL). Within ``watchdog_s`` of wall time without a fresh du the sim must say
``holding`` with the reason on sim_status and in its log, and hold the safe state: the
plant frozen at the last step (steps and time stand still; measurements published again
carry that same time). A controller started again answers the republished measurement
and the run resumes and ends ``done``, or, where the machine is too loaded to answer
within each 2 ms period, fails naming the steps that missed their du (the verdict must
not depend on the machine's speed; a failure for any other reason fails the test).
"""
import signal

import numpy as np
import pytest

pytest.importorskip("rclpy")
from geometry_msgs.msg import PointStamped  # noqa: E402

from flexarm_model.models import load_model  # noqa: E402
from flexarm_model.plan_table import plan_table  # noqa: E402
from flexarm_model.timebase import period_ns  # noqa: E402
from flexarm_ros.messages import stamp_ns  # noqa: E402
from flexarm_sim import core  # noqa: E402

from nodes_util import FLEX2, START_S, WAIT_S, NodeProcs, Session, SimStatus  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
WATCHDOG_S = 0.5
TAIL_S = 6.0
Q_TOL = 0.05      # relative, see test_plant_step_splits_instead_of_failing


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_watchdog_holds_the_plant_when_the_controller_stops(tmp_path, sig):
    s = Session()
    sim_params = {"mode": "realtime", "tail_s": TAIL_S, "watchdog_s": WATCHDOG_S,
                  "du_timeout_s": 600.0, "exit_when_done": True}
    procs = NodeProcs(s, tmp_path, params={"sim": sim_params})
    try:
        probe = s.probe()
        status = SimStatus(probe)
        probe.listen("/flexarm/tip", PointStamped)
        tips = probe.msgs["/flexarm/tip"]
        s.spin_until(lambda: status.state() == "running" and len(tips) >= 20, START_S,
                     "the real-time run under way")
        procs.stop("controller", sig)
        s.spin_until(lambda: status.state() in ("holding", "done", "error"), WAIT_S,
                     "the watchdog")
        hold = status.last()
        assert hold["state"] == "holding", hold["message"]
        assert "watchdog" in hold["message"] and "watchdog_s = 0.5 s" in hold["message"]
        assert "frozen" in hold["message"] and int(hold["holds"]) == 1
        t_hold, k_hold = float(hold["t_s"]), int(hold["steps"])
        assert 0 < t_hold < TAIL_S                               # stopped mid-run
        # the safe state is held: two more (once a second) statuses, nothing moved
        n = len(status)
        s.spin_until(lambda: len(status) >= n + 2, WAIT_S, "statuses while holding")
        for m in status.all()[n - 1:]:
            assert m["state"] == "holding" and int(m["steps"]) == k_hold
            assert float(m["t_s"]) == t_hold
        t_ns_hold = stamp_ns(tips[-1].header.stamp)
        assert t_ns_hold == round(t_hold * 1e9)
        assert procs.alive("sim")
        assert "real-time watchdog" in procs.log("sim")
        if sig == signal.SIGKILL:
            # a controller started again answers the republished measurement: the run resumes
            procs.start("controller")
            s.spin_until(lambda: status.state() in ("done", "error"), START_S + TAIL_S,
                         "the resumed run's end")
            assert any(m["message"].startswith("running: running (resumed")
                       for m in status.all()), [m["message"] for m in status.all()]
            last = status.last()
            if last["state"] == "error":
                # real time on a machine too loaded to answer every 2 ms: the loop ran on
                # du a period old and diverged; the sim must say so (and fail), never
                # report a run it did not have. Any other error fails the test.
                assert "missed their du" in last["message"], last["message"]
                assert procs.procs["sim"].wait(timeout=30) != 0
            else:
                assert last["state"] == "done", last["message"]
                assert procs.procs["sim"].wait(timeout=30) == 0
    finally:
        procs.close()
        s.close()


def test_plant_step_splits_instead_of_failing():
    """A bounded input for which one TR-BDF2 substep per period does not converge (flex2,
    1500 N m on the shoulder and -1500 N m on the elbow, from rest): the core splits those
    steps into more substeps and goes on. The result agrees with a run of 64 substeps
    throughout to within Q_TOL of the largest coordinate: the discretization error of the
    steps taken with one 2 ms substep in a violent motion (the arm turns by radians in
    24 ms), measured about 1.1 %."""
    mech = load_model(FLEX2)
    dt_ns = period_ns(500.0)
    table = plan_table(mech, dict(mech.task), dt_ns)
    state0, u0 = core.initial_state(mech, table.e[0])
    u = u0 + 1500.0 * np.array([1.0, -1.0])
    n_steps = 12
    plain = core.SimCore(mech, dt_ns, state0, u0)
    with pytest.raises(core.ConvergenceError):      # the step as it was: 1 substep, no split
        for k in range(n_steps):
            plain.state = plain.dyn.step(plain.state, u, plain.dt, t=k * plain.dt)
            if not np.all(np.isfinite(plain.state)):
                raise core.ConvergenceError("not finite")
    sim = core.SimCore(mech, dt_ns, state0, u0)
    ref = core.SimCore(mech, dt_ns, state0, u0, substeps=64)
    for _ in range(n_steps):
        sim.advance(u)
        ref.advance(u)
    assert sim.split_steps > 0 and sim.max_split > 1
    assert ref.split_steps == 0
    n = mech.n_q
    q_err = np.abs(sim.state[:n] - ref.state[:n]).max()
    assert q_err < Q_TOL * max(1.0, np.abs(ref.state[:n]).max()), q_err
