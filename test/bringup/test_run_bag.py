"""``flexarm run``: the all-in-one run and its bag, read back with rosbags.

The bag must hold every message that was published (counts equal), with header
stamps increasing on every stream, the documented JointState names, MCAP storage
and version 8 metadata; its tip trajectory is the in-process loop's.
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

pytest.importorskip("rclpy")
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from flexarm_bringup.closed_loop import LoopSetup  # noqa: E402
from flexarm_bringup.run import RunOptions, run_task  # noqa: E402
from flexarm_model.models import load_model  # noqa: E402

from paths import FLEX2, REPO, fresh_domain_id  # noqa: E402

pytestmark = pytest.mark.ros
TOPICS = {"/flexarm/trajectory", "/flexarm/setpoint", "/flexarm/nominal_tip", "/flexarm/markers",
          "/flexarm/joint_states", "/flexarm/tip", "/flexarm/delta_u", "/flexarm/sim_status",
          "/clock"}
STREAMS = TOPICS - {"/flexarm/trajectory", "/flexarm/sim_status", "/flexarm/markers"}
NAMES = {"/flexarm/joint_states": ["e1", "e2", "upper.bending_q", "fore.bending_q"],
         "/flexarm/setpoint": ["e1", "e2"], "/flexarm/delta_u": ["e1", "e2"]}


@pytest.fixture(scope="module", params=["events", "single"])
def run(request, tmp_path_factory):
    """A full run on each executor (the EventsExecutor is run_task's default)."""
    out = tmp_path_factory.mktemp("run") / "flex2"
    res = run_task(RunOptions(model=FLEX2, out=str(out), tail_s=0.1, executor=request.param),
                   progress=None, domain_id=fresh_domain_id())
    assert res.summary["executor"] == request.param
    return res


def read_all(bag):
    ts = get_typestore(Stores.ROS2_JAZZY)
    msgs = {}
    with Reader(bag) as reader:
        topics = {c.topic: c for c in reader.connections}
        for conn, t, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append((t, ts.deserialize_cdr(raw, conn.msgtype)))
    return topics, msgs


def stamp(msg):
    s = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return s.sec * 1_000_000_000 + s.nanosec


def test_run_completes_and_writes_the_summary(run):
    assert run.exit_code == 0, run.summary.get("reason")
    s = json.loads((run.out_dir / "summary.json").read_text())
    assert s["state"] == "done"
    for key in ("n_linearizations", "max_tip_error_m", "final_tip_error_m",
                "final_actuator_error", "peak_force", "wall_s", "real_time_factor", "messages"):
        assert key in s, key
    assert s["n_linearizations"] == 13
    assert set(s["peak_force"]) == {"e1", "e2"}
    assert s["bag_complete"] is True
    assert s["missed"] == s["dropped"] == s["stale"] == 0
    assert s["real_time_factor"] > 0


def test_bag_holds_every_published_message_in_order_with_documented_names(run):
    topics, msgs = read_all(run.bag_path)
    assert set(topics) == TOPICS
    assert topics["/flexarm/joint_states"].msgtype == "sensor_msgs/msg/JointState"
    assert topics["/clock"].msgtype == "rosgraph_msgs/msg/Clock"
    meta = (run.bag_path / "metadata.yaml").read_text()
    assert "version: 8" in meta and "storage_identifier: mcap" in meta
    counts = run.summary["messages"]
    for topic in TOPICS:
        assert len(msgs.get(topic, [])) == counts[topic]["published"] > 0, topic
    steps = run.summary["steps"]
    for topic in STREAMS:
        n = steps + 1                       # one per measurement, t = 0 included
        st = [stamp(m) for _, m in msgs[topic]]
        assert len(st) == n, topic
        assert np.all(np.diff(st) > 0), f"{topic} stamps not increasing"
        assert [t for t, _ in msgs[topic]] == st      # bag time = simulation stamp
    st = [stamp(m) for _, m in msgs["/flexarm/sim_status"]]
    assert np.all(np.diff(st) >= 0)
    for topic, names in NAMES.items():
        assert all(list(m.name) == names for _, m in msgs[topic]), topic
    last = msgs["/flexarm/sim_status"][-1][1].status[0]
    assert last.message.startswith("done")


def test_bag_content_is_the_in_process_loop(run):
    """The tip recorded in the bag is the in-process closed loop's, and the summary's tip
    errors are those of that loop against the plan's y0."""
    _, msgs = read_all(run.bag_path)
    tip = np.array([[m.point.x, m.point.y, m.point.z] for _, m in msgs["/flexarm/tip"]])
    mech = load_model(FLEX2)
    setup = LoopSetup(mech, mech.task, tail_s=0.1, disturbance=[0.0, -0.005])
    ref = setup.run()
    assert_array_equal(tip, ref.p_WT)
    y0 = np.array([setup.table.sample(t).y0 for t in ref.t_ns])
    err = np.linalg.norm(ref.p_WT - y0, axis=1)
    assert_allclose(run.summary["max_tip_error_m"], err.max(), rtol=1e-12)
    assert_allclose(run.summary["final_tip_error_m"], err[-1], rtol=1e-12)
    de = ref.q[-1, :2] - setup.table.sample(ref.t_ns[-1]).e
    assert_allclose(run.summary["final_actuator_error"], np.abs(de).max(), rtol=1e-12)


def test_flexarm_cli_works_without_rclpy_and_run_says_why(tmp_path):
    """`flexarm info` never imports rclpy; `flexarm run` without it fails with a reason."""
    code = ("import sys; sys.modules['rclpy'] = None\n"
            "from flexarm_model.cli import main\n"
            "print('INFO', main(['info', 'pendulum']))\n"
            "print('RUN', main(['run', 'pendulum', '--out', sys.argv[1]]))\n")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "x")], capture_output=True,
                       text=True, cwd=REPO, timeout=120)
    assert "INFO 0" in p.stdout, p.stderr
    assert "RUN 2" in p.stdout
    assert "flexarm run needs ROS 2 (rclpy)" in p.stderr


@pytest.mark.slow
def test_flexarm_run_command_line(tmp_path):
    """The console command end to end: exit 0, the table, summary.json and the bag."""
    out = tmp_path / "cli"
    env = dict(__import__("os").environ, ROS_DOMAIN_ID=str(fresh_domain_id()))
    p = subprocess.run([str(REPO / ".venv" / "bin" / "flexarm"), "run", FLEX2, "--out", str(out),
                        "--tail", "0.05"], capture_output=True, text=True, cwd=REPO,
                       timeout=180, env=env)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "flexarm run: done" in p.stdout
    assert "max tip error" in p.stdout and "real-time factor" in p.stdout
    assert (out / "summary.json").is_file() and (out / "bag" / "metadata.yaml").is_file()
