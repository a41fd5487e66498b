"""Issue 9, item 2: SIGINT, SIGTERM and SIGHUP end ``flexarm run`` as an interrupt.

A real ``flexarm run`` subprocess gets a real signal, sent once its output shows the
moment wanted (a progress line of the loop, or a start-up line): never after a fixed
sleep. The run must then close the bag with its index and metadata.yaml (readable by
rosbags AND by the ``mcap`` package's reader), write summary.json with
``state: interrupted``, the steps and the message counts so far (equal to what is in the
bag), exit with 128 + the signal number, and print no traceback and no FATAL log.

On the code before the fix: SIGTERM killed the process (rc 143, no summary.json, no
metadata.yaml, a truncated MCAP file); SIGINT mid-loop raised KeyboardInterrupt inside a
node's callback (``[FATAL] ... Exception in 'subscriptions' callback`` with a traceback)
and the summary had no steps or counts; SIGHUP killed the process (rc 129) without output.

The loop runs 30 s of simulated time after the first progress line (at 10 %), far more
than a signal needs to arrive on any machine: the verdict does not depend on its speed.
"""
import json
import signal

import pytest

pytest.importorskip("rclpy")

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STREAMS = ("/clock", "/flexarm/joint_states", "/flexarm/tip")


def _check_clean_output(p):
    text = p.text()
    assert "Traceback" not in text, text
    assert "[FATAL]" not in text and "Exception in" not in text, text


def _check_interrupted(out, sig, bag_counts):
    assert (out / "summary.json").is_file(), f"no summary.json in {out}"
    assert not list(out.parent.glob("*.incomplete-*"))
    s = json.loads((out / "summary.json").read_text())
    assert s["state"] == "interrupted" and s["signal"] == sig.name, s["reason"]
    assert (out / "bag" / "metadata.yaml").is_file()
    via_rosbags, via_mcap = bag_counts(out / "bag")
    assert via_rosbags == via_mcap
    for topic, n in s["messages"].items():
        assert via_rosbags.get(topic, 0) == n["in_bag"] == n["published"], topic
    assert s["bag_complete"] is True
    return s, via_rosbags


@pytest.mark.parametrize("sig, rc", [(signal.SIGTERM, 143), (signal.SIGINT, 130)],
                         ids=["SIGTERM", "SIGINT"])
def test_signal_mid_loop_closes_the_bag_and_writes_the_summary(sig, rc, flexarm_run, flex2,
                                                               tmp_path, bag_counts):
    out = tmp_path / "run"
    p = flexarm_run(["run", flex2, "--out", out, "--tail", "30"])
    p.wait_for_line(r"^  t = .* \(10 %\)")
    p.send(sig)
    assert p.wait(timeout=120) == rc, p.text()
    _check_clean_output(p)
    s, counts = _check_interrupted(out, sig, bag_counts)
    # stopped mid-loop: some steps, not all; one message per measurement (t = 0 included)
    assert 0 < s["steps"] < 15051
    for topic in STREAMS:
        assert counts[topic] == s["steps"] + 1, topic
    assert "flexarm run: interrupted" in p.stdout
    assert p.stdout.splitlines()[-1].startswith("  summary: ")


@pytest.mark.parametrize("sig, rc", [(signal.SIGHUP, 129), (signal.SIGINT, 130)],
                         ids=["SIGHUP", "SIGINT"])
def test_signal_during_start_up_ends_as_interrupted(sig, rc, flexarm_run, flex2, tmp_path,
                                                    bag_counts):
    """The signal comes while the gain schedule is computed (the 'plan:' line is printed
    once the bag is open): interrupted, zero or more steps, counts equal to the bag."""
    out = tmp_path / "run"
    p = flexarm_run(["run", flex2, "--out", out, "--tail", "30"])
    p.wait_for_line(r"^plan: ")
    p.send(sig)
    assert p.wait(timeout=120) == rc, p.text()
    _check_clean_output(p)
    s, counts = _check_interrupted(out, sig, bag_counts)
    assert counts.get("/flexarm/joint_states", 0) in (0, s["steps"] + 1)
