"""The nodes on two "hosts": the sim in one network namespace, planner and controller in
another, joined only by a veth pair (addresses from 198.18.0.0/15, the range reserved for
network tests), discovery across by static peers (``ROS_STATIC_PEERS``) with automatic
discovery kept to each host (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: no multicast;
``OFF`` would also switch off the static peers, as the ROS 2 docs say), Fast DDS over UDP
only (config/fastdds_udp_peers.xml: no shared memory between the namespaces). The
lock-step run must give the tip trajectory of the in-process loop of the same cores, bit
for bit (test/ros/test_closed_loop.py shows the one-host lock-step run equals it).

The namespaces and the veth pair are made and removed by the fixture (needs root and
iproute2's ``ip``); where they cannot be made the test is skipped with the reason.
Nothing is sent outside the pair: each namespace has only its loopback and its veth end.
"""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from paths import FLEX2, REPO  # noqa: E402

PROFILE = str(REPO / "config" / "fastdds_udp_peers.xml")
BIN = Path(sys.executable).parent
TAIL = 0.1
ADDR = {"sim": "198.18.0.1", "ctl": "198.18.0.2"}


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


@pytest.fixture
def namespaces():
    """Two network namespaces joined by a veth pair; removed afterwards."""
    if shutil.which("ip") is None:
        pytest.skip("network namespaces: iproute2's 'ip' is not installed")
    if os.geteuid() != 0:
        pytest.skip("network namespaces: 'ip netns add' needs root")
    tag = f"{os.getpid() % 100000}"
    ns = {"sim": f"fa-sim-{tag}", "ctl": f"fa-ctl-{tag}"}
    veth = {"sim": f"fas{tag}", "ctl": f"fac{tag}"}
    made = []
    try:
        for side in ("sim", "ctl"):
            r = _ip("netns", "add", ns[side], check=False)
            if r.returncode != 0:
                pytest.skip(f"network namespaces cannot be made here: {r.stderr.strip()}")
            made.append(ns[side])
        r = _ip("link", "add", veth["sim"], "type", "veth", "peer", "name", veth["ctl"],
                check=False)
        if r.returncode != 0:
            pytest.skip(f"a veth pair cannot be made here: {r.stderr.strip()}")
        for side in ("sim", "ctl"):
            _ip("link", "set", veth[side], "netns", ns[side])
            _ip("-n", ns[side], "addr", "add", f"{ADDR[side]}/30", "dev", veth[side])
            _ip("-n", ns[side], "link", "set", veth[side], "up")
            _ip("-n", ns[side], "link", "set", "lo", "up")
        yield ns
    finally:
        for n in made:          # deleting a namespace deletes the veth end inside it
            _ip("netns", "delete", n, check=False)


def _env(tmp_path, side, domain):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "FASTRTPS_",
                                                                    "FASTDDS_"))}
    other = ADDR["ctl" if side == "sim" else "sim"]
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_STATIC_PEERS=other, FASTRTPS_DEFAULT_PROFILES_FILE=PROFILE,
               ROS_HOME=str(tmp_path / f"ros_home_{side}"), PYTHONUNBUFFERED="1")
    return env


def _wait(pred, timeout, what):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def test_sim_and_controller_in_two_namespaces_give_the_one_host_trajectory(namespaces,
                                                                          tmp_path):
    from flexarm_bringup.closed_loop import LoopSetup
    from flexarm_model.models import load_model
    domain = 210 + os.getpid() % 20
    out = tmp_path / "tips.npz"
    procs = {}

    def start(name, side, argv):
        log = open(tmp_path / f"{name}.log", "w")
        procs[name] = (subprocess.Popen(["ip", "netns", "exec", namespaces[side]] + argv,
                                        env=_env(tmp_path, side, domain), stdout=log,
                                        stderr=subprocess.STDOUT, start_new_session=True), log)
    model = ["-p", f"model:={FLEX2}"]
    try:
        start("sim", "sim", [str(BIN / "sim_node"), "--ros-args", *model,
                             "-p", f"tail_s:={TAIL}", "-p", "exit_when_done:=true",
                             "-p", "autostart:=false", "-p", "du_timeout_s:=30.0"])
        start("planner", "ctl", [str(BIN / "planner_node"), "--ros-args", *model])
        start("controller", "ctl", [str(BIN / "controller_node"), "--ros-args", *model])
        start("recorder", "ctl", [sys.executable, str(Path(__file__).with_name(
            "tip_recorder.py")), str(out)])
        sim = procs["sim"][0]
        _wait(lambda: sim.poll() is not None, 240, "the sim to finish its lock-step run")
        assert sim.returncode == 0, (tmp_path / "sim.log").read_text()[-2000:]
        rec = procs["recorder"][0]
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=30)
        assert "started" in (tmp_path / "recorder.log").read_text()
    finally:
        for p, log in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()
            log.close()
    got = np.load(out)
    mech = load_model(FLEX2)
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=TAIL,
                      disturbance=(0.0, -0.005))
    hist = setup.run()
    assert_array_equal(got["t_ns"], hist.t_ns)
    assert_array_equal(got["p"], hist.p_WT)       # bit for bit
