"""Fixtures of the visualization tests (markers, animation, recorder)."""
import numpy as np
import pytest


@pytest.fixture
def rng(request):
    """A generator seeded from the test's node id: reproducible, different per test."""
    seed = sum(ord(c) * (i + 1) for i, c in enumerate(request.node.nodeid)) % (2 ** 32)
    return np.random.default_rng(seed)
