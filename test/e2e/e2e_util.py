"""Shared helpers of the end-to-end tests (test/e2e)."""
import itertools
import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: The small planar ROS test model with a 0.1 s task (test/ros/models/flex2.yaml).
FLEX2 = str(REPO / "test" / "ros" / "models" / "flex2.yaml")

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      str(REPO / "config" / "fastdds_localhost.xml"))
os.environ.setdefault("ROS_HOME", str(REPO / ".ros_home"))

_domains = itertools.count()


_leases = []


def e2e_domain_id():
    """A ROS domain id that no other process holds, locked for the rest of the session
    (flexarm_bringup.isolation, the allocator of ``flexarm run``): concurrent test
    sessions and runs never share one."""
    from flexarm_bringup.isolation import acquire_domain
    lease = acquire_domain(hint=next(_domains) * 37)
    _leases.append(lease)
    return lease.domain_id


def png_ok(path, min_bytes=5000):
    """A PNG file that exists, has the PNG signature and is not trivially small."""
    p = Path(path)
    return p.is_file() and p.stat().st_size >= min_bytes and \
        p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
