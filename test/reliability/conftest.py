"""Shared fixtures of the reliability tests (test/reliability).

Every test here drives real ``flexarm`` processes: :func:`flexarm_run` starts
``flexarm run`` (or any ``flexarm`` subcommand) as a subprocess on a domain of
its own, collects its output line by line in a background thread, and lets the
test wait for a line (a condition with a deadline, never a fixed sleep) before
it sends a real signal. Bags are read back with two independent readers
(:func:`bag_counts`: ``rosbags`` and the ``mcap`` package).

Fixtures
--------
flexarm_run
    Factory: ``proc = flexarm_run(["run", FLEX2, "--out", out, ...])`` ->
    :class:`FlexarmProcess`; every process still alive at teardown is killed.
domain_id
    A ROS domain id of its own for the test, locked against every other flexarm process
    (:func:`paths.fresh_domain_id`).
flex2
    Path of the small planar test model (test/support/models/flex2.yaml, a 0.1 s task).
bag_counts
    ``bag_counts(bag_dir) -> (rosbags_counts, mcap_counts)``, messages per topic.
compiled_kernels
    Session: loads (or compiles) the numba kernels the run uses, in this process, so
    that a timed bound in a test never includes a first compilation.
"""
import os
import re
import subprocess
import threading
import time
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FLEXARM = REPO / ".venv" / "bin" / "flexarm"
from paths import FLEX2, fresh_domain_id  # noqa: E402,F401  (test/support: a locked domain id)


class FlexarmProcess:
    """A running ``flexarm`` subprocess whose stdout and stderr are read as they come.

    Attributes
    ----------
    lines : list of (stream, text)
        Every line so far, in arrival order (``'out'`` or ``'err'``).
    """

    def __init__(self, args, env, cwd):
        self.args = [str(a) for a in args]
        self.lines = []
        self._cond = threading.Condition()
        self.proc = subprocess.Popen([str(FLEXARM)] + self.args, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)
        self._readers = [threading.Thread(target=self._read, args=(s, name), daemon=True)
                         for s, name in ((self.proc.stdout, "out"), (self.proc.stderr, "err"))]
        for t in self._readers:
            t.start()

    def _read(self, stream, name):
        for line in stream:
            with self._cond:
                self.lines.append((name, line.rstrip("\n")))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for_line(self, pattern, timeout=180.0):
        """Wait until a line matches ``pattern`` (a regex); return it.

        Fails the test at the deadline, or when the process ends without such a line.
        """
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for _, line in self.lines:
                    if rx.search(line):
                        return line
                if self.proc.poll() is not None and not any(t.is_alive()
                                                            for t in self._readers):
                    raise AssertionError(f"flexarm ended (rc {self.proc.returncode}) without a "
                                         f"line matching {pattern!r}:\n{self.text()}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"no line matching {pattern!r} within {timeout} s:\n"
                                         f"{self.text()}")
                self._cond.wait(min(left, 0.5))

    def send(self, sig):
        self.proc.send_signal(sig)

    def wait(self, timeout=120.0):
        """Wait for the exit (fails the test after ``timeout``); return the exit status."""
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"flexarm did not end within {timeout} s:\n"
                                 f"{self.text()}") from None
        for t in self._readers:
            t.join(timeout=10)
        return rc

    def text(self, stream=None):
        with self._cond:
            return "\n".join(line for s, line in self.lines if stream in (None, s))

    @property
    def stdout(self):
        return self.text("out")

    @property
    def stderr(self):
        return self.text("err")

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)


@pytest.fixture
def domain_id():
    return fresh_domain_id()


@pytest.fixture
def flex2():
    return FLEX2


@pytest.fixture
def flexarm_run(domain_id):
    """Start ``flexarm ARGS...`` (each call on the test's domain unless ``domain=`` says
    otherwise); kill what is still running at teardown."""
    procs = []

    def start(args, domain=None, env=None, cwd=None):
        e = dict(os.environ, ROS_DOMAIN_ID=str(domain_id if domain is None else domain),
                 PYTHONUNBUFFERED="1")
        e.update(env or {})
        p = FlexarmProcess(args, e, cwd or REPO)
        procs.append(p)
        return p
    yield start
    for p in procs:
        p.kill()


def _rosbags_counts(bag):
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        counts = Counter({c.topic: 0 for c in reader.connections})
        for conn, _, _ in reader.messages():
            counts[conn.topic] += 1
    return dict(counts)


def _mcap_counts(bag):
    from mcap.reader import make_reader
    files = sorted(Path(bag).glob("*.mcap"))
    assert len(files) == 1, f"expected one .mcap file in {bag}, got {files}"
    counts = Counter()
    with open(files[0], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, f"{files[0]} has no summary section (not closed)"
        for ch in summary.channels.values():
            counts[ch.topic] += 0
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] += 1
    return dict(counts)


@pytest.fixture
def bag_counts():
    """``bag_counts(bag_dir)``: (rosbags counts, mcap counts) of messages per topic."""
    return lambda bag: (_rosbags_counts(bag), _mcap_counts(bag))


@pytest.fixture(scope="session")
def compiled_kernels():
    """Compile (or load from numba's cache) the kernels a run of the paper arm and of
    flex2 uses: planning, the gain schedule and a plant step, as the nodes do."""
    from flexarm_control.core import build_schedule
    from flexarm_model.models import load_model
    from flexarm_model.plan_table import plan_table
    from flexarm_model.timebase import period_ns
    from flexarm_sim import core as sim_core
    for model in ("paper_manipulator", FLEX2):
        mech = load_model(model)
        dt_ns = period_ns(500.0)
        table = plan_table(mech, dict(mech.task), dt_ns)
        build_schedule(mech, table, 2, 0.8)
        for method in ("trbdf2", "rk4"):
            state0, u0 = sim_core.initial_state(mech, table.e[0])
            sim = sim_core.SimCore(mech, dt_ns, state0, u0, method=method)
            sim.advance(u0)
            sim.measure()
    return True
