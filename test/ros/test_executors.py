"""The all-in-one run on rclpy's EventsExecutor (the default of ``run_task``).

rclpy 7.1's EventsExecutor busy-waits when it spins without a deadline: events
posted from other threads (timers, messages from other processes, a stop) then
starve. :func:`flexarm_bringup.run.spin_until_finished` therefore always spins
it with a timeout. These runs go in a child process with a wall-clock limit, so
that a livelock fails the test instead of hanging the session.
"""
import json
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("rclpy")

from paths import FLEX2, REPO, fresh_domain_id  # noqa: E402

pytestmark = pytest.mark.ros

RUN = textwrap.dedent("""
    import json, sys
    from flexarm_bringup.run import RunOptions, run_task
    opts = RunOptions(model=sys.argv[1], out=sys.argv[2], mode=sys.argv[3], tail_s=0.1,
                      executor=sys.argv[4])
    res = run_task(opts, progress=None, domain_id=int(sys.argv[5]))
    s = res.summary
    print("RESULT " + json.dumps({k: s.get(k) for k in (
        "state", "reason", "executor", "steps", "missed", "bag_complete")}))
""")


def run_child(tmp_path, mode, executor, timeout=120):
    out = tmp_path / f"{mode}-{executor}"
    p = subprocess.run([sys.executable, "-c", RUN, FLEX2, str(out), mode, executor,
                        str(fresh_domain_id())], capture_output=True, text=True, cwd=REPO,
                       timeout=timeout)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    assert p.returncode == 0 and lines, p.stdout[-2000:] + p.stderr[-2000:]
    return json.loads(lines[-1][len("RESULT "):])


def test_run_task_defaults_to_the_events_executor():
    from flexarm_bringup.run import RunOptions
    assert RunOptions().executor == "events"


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_events_executor_run_completes_with_a_complete_bag(tmp_path, mode):
    """Real time is timer driven: the timer's events come from another thread, the case
    that livelocked without a deadline (the first tick never came)."""
    s = run_child(tmp_path, mode, "events")
    assert s["state"] == "done", s["reason"]
    assert s["executor"] == "events" and s["bag_complete"] is True
    assert s["steps"] >= 100       # 0.1 s task (and a rest point) + 0.1 s tail at 500 Hz
    if mode == "lockstep":
        assert s["missed"] == 0


def test_events_executor_spins_with_a_deadline():
    """spin_until_finished gives the EventsExecutor a finite timeout on every call."""
    from flexarm_bringup import run

    calls = []

    class FakeSim:
        finished_future = object()

        def __init__(self):
            self.n = 0

        @property
        def finished(self):
            return self.n >= 3

    class FakeExecutor:
        def spin_until_future_complete(self, future, timeout_sec=None):
            calls.append(timeout_sec)
            sim.n += 1

    sim = FakeSim()
    run.spin_until_finished(FakeExecutor(), sim)
    assert calls == [run.EVENTS_SPIN_S] * 3 and 0 < run.EVENTS_SPIN_S < 10


def test_a_node_process_with_an_unknown_executor_exits_with_the_reason():
    import os
    env = dict(os.environ, FLEXARM_EXECUTOR="bogus", ROS_DOMAIN_ID=str(fresh_domain_id()))
    p = subprocess.run([sys.executable, "-m", "flexarm_planner.node", "--ros-args", "-p",
                        f"model:={FLEX2}"], capture_output=True, text=True, cwd=REPO,
                       timeout=60, env=env)
    assert p.returncode == 1
    assert "FLEXARM_EXECUTOR: unknown executor 'bogus'; valid: events, single" in p.stderr



def test_matched_waits_for_every_known_counterpart(ros):
    """flexarm_ros.node.matched: a publisher nobody listens to is matched (nothing to wait for);
    one whose listener the graph knows is matched once that listener is."""
    from flexarm_ros.node import matched
    from harness import Probe
    from sensor_msgs.msg import JointState
    a = ros.add(Probe(ros.context, "a"))
    pub = a.publisher("/flexarm/x", JointState)
    assert matched(a, pub)
    b = ros.add(Probe(ros.context, "b"))
    sub = b.listen("/flexarm/x", JointState)
    ros.spin_until(lambda: a.count_subscribers("/flexarm/x") == 1, 10, "graph")
    ros.spin_until(lambda: matched(a, pub) and matched(b, sub), 10, "matched")
    assert pub.get_subscription_count() == 1 and sub.get_publisher_count() == 1
