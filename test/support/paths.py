"""Paths and ROS domain ids shared by the tests (on sys.path through pytest.ini)."""
import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MODELS = Path(__file__).resolve().parent / "models"
#: The small planar test model with a 0.1 s task (test/support/models/flex2.yaml).
FLEX2 = str(MODELS / "flex2.yaml")

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      str(REPO / "config" / "fastdds_localhost.xml"))
os.environ.setdefault("ROS_HOME", str(REPO / ".ros_home"))

_leases = {}
_hints = iter(range(0, 10**6, 37))


def fresh_domain_id():
    """A ROS domain id that no other process on this machine holds, locked until
    :func:`release_domain_id` or the end of the test session
    (:func:`flexarm_ros.domains.acquire_domain`, the allocator of ``flexarm run``), so
    concurrent test sessions and runs never share one."""
    from flexarm_ros.domains import acquire_domain
    lease = acquire_domain(hint=next(_hints))
    _leases[lease.domain_id] = lease
    return lease.domain_id


def release_domain_id(domain_id):
    lease = _leases.pop(domain_id, None)
    if lease is not None:
        lease.release()
