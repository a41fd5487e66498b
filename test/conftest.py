"""Fixtures shared by the whole suite.

The ROS fixtures (``ros_session``, ``probe``, ``flexarm_nodes``) come from flexarm's own
pytest plugin, ``flexarm_bringup.testing``, the one users get (docs/testing.md); ``ros``
is this suite's short name for ``ros_session``. Plain helpers are modules in
test/support/ (on sys.path through pytest.ini): paths, modelkit, linear_models, harness,
e2e_util.
"""
import numpy as np
import pytest

import paths  # sets the loopback DDS environment before any test runs


@pytest.fixture
def rng(request):
    """A generator seeded from the test's node id: reproducible, different per test."""
    seed = sum(ord(c) * (i + 1) for i, c in enumerate(request.node.nodeid)) % (2 ** 32)
    return np.random.default_rng(seed)


@pytest.fixture(scope="session")
def mech():
    """The small planar test model (test/support/models/flex2.yaml, a 0.1 s task)."""
    from flexarm_model.models import load_model
    return load_model(paths.FLEX2)


@pytest.fixture(scope="session")
def table(mech):
    """The plan table of ``mech``'s task at 500 Hz."""
    from flexarm_model.plan_table import plan_table
    from flexarm_model.timebase import period_ns
    return plan_table(mech, mech.task, period_ns(500.0))


@pytest.fixture
def ros(ros_session):
    """A private rclpy context on a leased domain with a SingleThreadedExecutor."""
    return ros_session


def pytest_sessionstart(session):
    """Compile (or load from the shared cache) every kernel path once, before the first
    test: on a cold cache (a fresh machine, a changed kernel source) the compile then
    costs the session's start, not the time limit of whichever test happens to come first.
    Warm, it is a load of under a few seconds."""
    from flexarm_model.warmup import load_kernels
    load_kernels(path="all")
