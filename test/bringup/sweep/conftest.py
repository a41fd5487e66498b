"""A LocalCluster of 2 worker processes (one thread each) shared by the sweep tests."""
import pytest

from paths import FLEX2


@pytest.fixture(scope="session")
def warm_kernels():
    """Run a short loop here first, so that the numba cache on disk is filled (compiled
    once, in this process) before any worker starts: the workers must then only load it."""
    from flexarm_bringup.sweep.job import warm_up
    from flexarm_bringup.sweep.spec import load_spec
    spec = load_spec({"model": FLEX2, "cases": [{"key": "a"}]})
    warm_up(spec.job, spec.model_data, spec.settings(spec.rows[0]), FLEX2)
    for integrator in ("rk4",):
        warm_up(spec.job, spec.model_data, {"loop.integrator": integrator}, FLEX2)


@pytest.fixture(scope="module")
def client(warm_kernels):
    from flexarm_bringup.sweep.execute import open_client
    c, cluster = open_client(workers=2, dashboard=None)     # the cluster flexarm sweep makes
    yield c
    c.close()
    cluster.close()
