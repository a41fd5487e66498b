"""sim_status gives a late joiner the current status (issue 9, item 8).

The three nodes run as separate processes; after the run has ended, a subscriber that
joins late (what ``ros2 topic echo --once /flexarm/sim_status`` is) must get the final
state and nothing older: sim_status is transient_local with depth 1 and published on
every change of state.
"""
import pytest

pytest.importorskip("rclpy")

from std_srvs.srv import Trigger  # noqa: E402

from nodes_util import START_S, NodeProcs, Session, SimStatus  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_late_joiner_gets_the_final_state(tmp_path):
    s = Session()
    # the sim waits for ~/start, so that the early observer is matched to sim_status before
    # the run begins (discovery between processes can take seconds on a loaded machine)
    procs = NodeProcs(s, tmp_path, params={"sim": {"tail_s": 0.1, "autostart": False}})
    try:
        early_probe = s.probe("early")
        early = SimStatus(early_probe)
        client = early_probe.create_client(Trigger, "/flexarm/sim/start")
        s.spin_until(lambda: client.service_is_ready()
                     and early_probe.count("/flexarm/sim_status") >= 1, START_S,
                     "the sim's start service and its first status")
        fut = [None]

        def started():
            if fut[0] is None:
                fut[0] = client.call_async(Trigger.Request())
            if fut[0].done() and not fut[0].result().success:
                fut[0] = None          # the plan or the controller is not there yet: again
                return False
            return fut[0].done()
        s.spin_until(started, START_S, "the sim accepted ~/start")
        s.spin_until(lambda: early.state() in ("done", "error"), START_S, "end of the run")
        assert early.state() == "done", early.last()
        assert procs.alive("sim")                       # exit_when_done is false: it stays up
        states = [m["state"] for m in early.all()]
        assert states[-1] == "done" and "running" in states, states  # every change was sent

        late = SimStatus(s.probe("late"))
        s.spin_until(lambda: len(late) >= 1, 30, "the latched status for the late joiner")
        first = late.all()[0]
        assert first["state"] == "done", first["message"]
        assert first["message"].startswith("done:") and "waiting" not in first["message"]
        assert first["steps"] == early.last()["steps"] and int(first["steps"]) > 0
        assert len(late) == 1, [m["message"] for m in late.all()]   # depth 1: nothing older
        assert procs.alive("sim")
    finally:
        procs.close()
        s.close()
