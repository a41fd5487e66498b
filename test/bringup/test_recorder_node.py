"""recorder_node as its own process records nodes started as separate processes.

planner_node, controller_node, sim_node (exit_when_done) and recorder_node are the venv's
console scripts (what ``ros2 run`` starts), each its own OS process on a fresh domain.
The sim starts (its ~/start service) once the recorder subscribes to every flexarm topic,
and takes its first step only when its own writers have matched the recorder's and the
probe's subscriptions (``wait_for_subscribers``: on a loaded machine the bag once held only
the last 3 of 77 measurements without it, the sim's writers matching the recorder late);
the recorder is stopped with SIGTERM after the sim process has exited and the test's own
listener has every message the nodes published; the bag must then be complete (every
topic's count equal to what was published, and the recorder reporting nothing lost),
readable by rosbags, and usable by the plots' reader and ``flexarm animate``.
"""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from flexarm_ros.topics import QOS_STATUS, QOS_STREAM  # noqa: E402

from paths import FLEX2, REPO, fresh_domain_id  # noqa: E402  (a locked domain id)

BIN = Path(sys.executable).parent
TAIL = 0.05
STREAMS = ("joint_states", "tip", "setpoint", "nominal_tip", "delta_u", "markers")


def expected_markers(n_steps, rate_hz=500.0, marker_hz=30.0):
    """Marker messages of a run with n_steps measurements (t_k = k / rate_hz): one at
    every first step at or after each multiple of the marker period."""
    period = round(1e9 / marker_hz)
    dt = round(1e9 / rate_hz)
    return len({k * dt // period for k in range(n_steps)})


def _wait(pred, timeout, what, spin=None):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        if spin is not None:
            spin()
        else:
            time.sleep(0.05)   # polling a child process, not a test-speed assumption


def test_recorder_node_records_separately_started_nodes(tmp_path):
    import os
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray

    domain = fresh_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    bag = tmp_path / "bag"
    common = ["--ros-args", "-p", f"model:={FLEX2}"]
    cmds = {"recorder": [str(BIN / "recorder_node"), "--ros-args", "-p", f"bag:={bag}"],
            "planner": [str(BIN / "planner_node")] + common,
            "controller": [str(BIN / "controller_node")] + common,
            "sim": [str(BIN / "sim_node")] + common + [
                "-p", f"tail_s:={TAIL}", "-p", "autostart:=false", "-p", "exit_when_done:=true",
                # the sim's writers matched to the recorder and this probe before the first
                # step: the recorder seeing them matched is not enough (asymmetric discovery)
                "-p", "wait_for_subscribers:=[recorder, probe]"]}
    rec_log = tmp_path / "recorder.log"
    logs = {k: tmp_path / f"{k}.log" for k in cmds}      # files, not pipes: a full pipe blocks
    logs["recorder"] = rec_log
    procs = {k: subprocess.Popen(c, env=env, cwd=REPO, text=True, stderr=subprocess.STDOUT,
                                 stdout=open(logs[k], "w"))
             for k, c in cmds.items()}
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = SingleThreadedExecutor(context=ctx)
    probe = Node("probe", context=ctx)
    ex.add_node(probe)
    counts = {}

    def listen(name, cls, qos):
        counts[name] = 0

        def cb(_msg):
            counts[name] += 1
        probe.create_subscription(cls, name if name.startswith("/") else f"/flexarm/{name}",
                                  cb, qos, raw=True)
    for name, cls in (("joint_states", JointState), ("tip", PointStamped),
                      ("setpoint", JointState), ("nominal_tip", PointStamped),
                      ("delta_u", JointState), ("markers", MarkerArray)):
        listen(name, cls, QOS_STREAM)
    listen("/clock", Clock, QOS_STREAM)
    listen("sim_status", DiagnosticArray, QOS_STATUS)
    client = probe.create_client(Trigger, "/flexarm/sim/start")
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    topics = [f"/flexarm/{t}" for t in STREAMS + ("trajectory", "sim_status")] + ["/clock"]

    def recorder_subscribed():
        return all(any(i.node_name == "recorder" for i in
                       probe.get_subscriptions_info_by_topic(t)) for t in topics)
    try:
        _wait(lambda: recorder_subscribed() and client.service_is_ready(), 120,
              "the recorder subscribed to every flexarm topic", spin)
        # and matched to every publisher (its own log says so): nothing published later is lost
        _wait(lambda: "topics matched to every publisher" in rec_log.read_text(), 60,
              "the recorder matched to every publisher", spin)
        # the sim's endpoints matched to the recorder and the probe before it starts
        # the planner's /clock and the controller's joint_states subscriptions are in the
        # graph too: the planner answers each tick, and a tick it does not get is a
        # set-point that nobody publishes (discovery between processes takes time)
        def node_subscribed(topic, node):
            return any(i.node_name == node for i in probe.get_subscriptions_info_by_topic(topic))
        _wait(lambda: node_subscribed("/clock", "planner")
              and node_subscribed("/flexarm/joint_states", "controller"), 60,
              "the planner and the controller subscribed", spin)
        _wait(lambda: probe.count_publishers("/flexarm/markers") == 1
              and all(s.get_publisher_count() >= 1 for s in probe.subscriptions
                      if s.topic_name != "/flexarm/sim_status"), 30, "probe matched", spin)
        fut = None

        def started():
            nonlocal fut
            if fut is None:
                fut = client.call_async(Trigger.Request())
            if fut.done() and not fut.result().success:
                fut = None           # not ready yet (the plan or the controller): ask again
                return False
            return fut.done()
        _wait(started, 60, "the sim accepted ~/start", spin)
        _wait(lambda: procs["sim"].poll() is not None, 120, "the sim process to end", spin)
        assert procs["sim"].returncode == 0, logs["sim"].read_text()[-3000:]
        n = counts["joint_states"]
        assert n > 10
        # the planner and controller answer the last measurement too
        try:
            _wait(lambda: counts["delta_u"] >= n and counts["setpoint"] >= n, 30,
                  "the last answers", spin)
        except AssertionError as exc:
            raise AssertionError(f"{exc}: joint_states {n}, the probe's counts {counts}") from None
        procs["recorder"].send_signal(signal.SIGTERM)
        procs["recorder"].wait(timeout=30)
        out = rec_log.read_text()
        assert procs["recorder"].returncode == 0, out
        assert "recorded " in out and str(bag) in out and "INCOMPLETE" not in out
    finally:
        for pr in procs.values():
            if pr.poll() is None:
                pr.send_signal(signal.SIGINT)
                try:
                    pr.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    pr.kill()
                    pr.wait()
        probe.destroy_node()
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)

    from flexarm_bringup.animate import animate
    from flexarm_bringup.bagio import read_bag
    from flexarm_bringup.report import RunData
    data = read_bag(bag)                       # metadata.yaml written: rosbags reads it
    assert data.storage == "mcap" and data.version == 8
    for name in STREAMS:
        want = expected_markers(n) if name == "markers" else n
        assert data.counts[f"/flexarm/{name}"] == counts[name] == want, name
    assert data.counts["/clock"] == counts["/clock"] == n
    assert data.counts["/flexarm/trajectory"] == 1
    assert data.counts["/flexarm/sim_status"] >= 3
    assert data.types["/flexarm/markers"] == "visualization_msgs/msg/MarkerArray"
    # stamps are simulation time: the first measurement at t = 0
    assert data.stamps_ns["/flexarm/joint_states"][0] == 0
    run = RunData.from_bag(bag)                # the plots' reader
    assert run.n == n
    res = animate(bag, out=tmp_path / "a.gif", max_frames=5, mp4=False)
    assert res["animation_source"] == "markers" and Path(res["animation"]).stat().st_size > 0
