"""Concurrent runs do not talk to each other; a foreign publisher fails a run (issue 9, item 6).

Two ``flexarm run`` processes at once, each isolated by default (its own locked ROS domain
id), or on one given domain in two namespaces: both end ``done`` with complete bags of
their own messages only (the counts in the bag equal what the run's nodes published, one
trajectory each). A run that sees a publisher on its topics that is not one of its nodes
ends ``error`` with the reason.
"""
import json
import subprocess

import pytest

pytest.importorskip("rclpy")
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_bringup.isolation import acquire_domain, try_lock_domain  # noqa: E402

from nodes_util import BIN, FLEX2, REPO, Session, wait_or_dump  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN_TIMEOUT_S = 300


def start_run(out, *extra, env=None, tail="0.3"):
    log = open(f"{out}.log", "w")
    p = subprocess.Popen([str(BIN / "flexarm"), "run", FLEX2, "--tail", tail, "--out",
                          str(out), "--quiet", *extra], cwd=REPO, env=env, stdout=log,
                         stderr=subprocess.STDOUT, text=True)
    log.close()
    return p


def finish(p, out):
    rc = wait_or_dump(p, RUN_TIMEOUT_S, f"{out}.log")
    text = open(f"{out}.log").read()
    summary = json.loads((out / "summary.json").read_text())
    return rc, text, summary


def assert_own_messages_only(summary, ns="/flexarm"):
    msgs = summary["messages"]
    assert summary["bag_complete"], msgs
    for topic, m in msgs.items():
        assert m["published"] == m["recorded"] == m["in_bag"], (topic, m)
    assert msgs[f"{ns}/trajectory"]["in_bag"] == 1
    steps = summary["steps"]
    assert msgs[f"{ns}/joint_states"]["in_bag"] == steps + 1       # t = 0 and every step
    assert msgs[f"{ns}/delta_u"]["in_bag"] == steps + 1
    assert summary["stale"] == 0 and summary["dropped"] == 0
    assert "foreign_publishers" not in summary


@pytest.mark.parametrize("how", ["domains", "namespaces"])
def test_two_concurrent_runs_keep_to_themselves(tmp_path, how):
    outs = [tmp_path / "a", tmp_path / "b"]
    if how == "domains":
        extra = [[], []]                  # the default: a free domain id each
        lease = None
    else:
        lease = acquire_domain()          # one domain for both, kept from other tests
        extra = [["--domain", str(lease.domain_id), "--namespace", f"run_{k}"] for k in "ab"]
    try:
        procs = [start_run(o, *e) for o, e in zip(outs, extra)]
        results = [finish(p, o) for p, o in zip(procs, outs)]
    finally:
        if lease is not None:
            lease.release()
    isos = []
    for (rc, text, summary), k in zip(results, "ab"):
        assert rc == 0 and summary["state"] == "done", (summary.get("reason"), text[-2000:])
        iso = summary["isolation"]
        isos.append(iso)
        ns = "/flexarm" if how == "domains" else f"/run_{k}"
        assert iso["namespace"] == ns
        assert_own_messages_only(summary, ns)
    if how == "domains":
        assert isos[0]["domain_id"] != isos[1]["domain_id"]
        assert isos[0]["domain_locked"] and isos[1]["domain_locked"]
    else:
        assert isos[0]["domain_id"] == isos[1]["domain_id"]
        assert {i["clock_topic"] for i in isos} == {"/run_a/clock", "/run_b/clock"}


def test_foreign_publisher_fails_the_run(tmp_path):
    """A node of the test process publishes on /flexarm/delta_u of the run's domain (it never
    sends a message: being there is enough)."""
    s = Session()
    try:
        node = s.probe("intruder")
        node.publisher("/flexarm/delta_u", JointState)
        out = tmp_path / "run"
        # a 20 s tail: the run's graph learns of the intruder through DDS discovery, which
        # between processes takes a few seconds, more on a loaded machine (a 2 s tail was
        # once over before it); the watch looks every 0.25 s and stops the run at once,
        # so the tail is only spent if the intruder is never seen
        p = start_run(out, "--domain", str(s.domain_id), tail="20.0")
        rc, text, summary = finish(p, out)
    finally:
        s.close()
    assert rc == 1, text[-2000:]
    assert summary["state"] == "error"
    assert "foreign publisher" in summary["reason"], summary["reason"]
    assert "/flexarm/delta_u has 2 publishers" in summary["reason"], summary["reason"]
    # the intruder by name, or DDS's placeholder where its node name had not arrived yet
    # (endpoints are announced before node names; the watch renames as they come)
    assert "/intruder" in summary["reason"] or "_NODE_NAME_UNKNOWN_" in summary["reason"]
    assert summary["foreign_publishers"]
    assert "flexarm run: error" in text


def test_domain_locks_exclude_each_other():
    """The allocator never hands out a domain id that a lease holds, in this process or in
    another (flock on one lock file per id)."""
    a = acquire_domain()
    try:
        assert try_lock_domain(a.domain_id) is None
        code = ("from flexarm_bringup.isolation import try_lock_domain as t; "
                f"import sys; sys.exit(0 if t({a.domain_id}) is None else 1)")
        assert subprocess.run([str(BIN / "python"), "-c", code], timeout=60).returncode == 0
        b = acquire_domain()
        assert b.domain_id != a.domain_id
        b.release()
    finally:
        a.release()
    again = try_lock_domain(a.domain_id)
    assert again is not None
    again.release()
