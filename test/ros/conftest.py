"""Fixtures for the rclpy integration tests.

Every test gets a private rclpy Context on a fresh ROS_DOMAIN_ID with DDS on
loopback, and spins a SingleThreadedExecutor (or, where a test asks for it,
rclpy's EventsExecutor) until a predicate or a deadline (never a fixed sleep).
"""
import itertools
import os
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
MODELS = Path(__file__).resolve().parent / "models"
#: The small planar test model with a 0.1 s task (test/ros/models/flex2.yaml).
FLEX2 = str(MODELS / "flex2.yaml")

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      str(REPO / "config" / "fastdds_localhost.xml"))
os.environ.setdefault("ROS_HOME", str(REPO / ".ros_home"))

_domains = itertools.count()
_leases = {}


def fresh_domain_id():
    """A domain id that no other process holds: locked (flexarm_bringup.isolation, the
    allocator of ``flexarm run``) until :func:`release_domain_id` or the end of the session,
    so that concurrent test sessions and runs never share one."""
    from flexarm_bringup.isolation import acquire_domain
    lease = acquire_domain(hint=next(_domains) * 37)
    _leases[lease.domain_id] = lease
    return lease.domain_id


def release_domain_id(domain_id):
    lease = _leases.pop(domain_id, None)
    if lease is not None:
        lease.release()


class Ros:
    """A private context, its domain id and an executor: SingleThreadedExecutor
    (``executor='single'``) or EventsExecutor (``'events'``)."""

    def __init__(self, executor="single"):
        self.domain_id = fresh_domain_id()
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        if executor == "single":
            self.executor = SingleThreadedExecutor(context=self.context)
        else:
            from flexarm_bringup.run import make_executor
            self.executor = make_executor(executor, self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout=10.0, what="condition"):
        """Spin until predicate() is true; fail the test naming ``what`` at the deadline."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for_count(self, get, n, timeout=10.0, what="messages"):
        self.spin_until(lambda: get() >= n, timeout, what)

    def env(self):
        """Environment for a child process on the same domain."""
        return dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id))

    def close(self):
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
        release_domain_id(self.domain_id)


@pytest.fixture
def ros():
    r = Ros()
    try:
        yield r
    finally:
        r.close()
