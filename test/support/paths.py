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

_leases = []


def fresh_domain_id():
    """A ROS domain id that no other process on this machine holds, kept for the rest of this
    test session (:class:`flexarm_ros.domains.DomainLease`), so two calls never return the
    same id and a concurrent test session or ``flexarm run`` never shares it."""
    from flexarm_ros.domains import DomainLease
    lease = DomainLease(1, 200)
    _leases.append(lease)
    return lease.domain_id
