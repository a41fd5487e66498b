"""Shared helpers of the end-to-end tests of flexarm run and the study."""
from pathlib import Path

from paths import FLEX2, REPO, fresh_domain_id  # noqa: F401  (shared with the e2e tests)


def e2e_domain_id():
    """A leased ROS domain id (:func:`paths.fresh_domain_id`)."""
    return fresh_domain_id()


def png_ok(path, min_bytes=5000):
    """A PNG file that exists, has the PNG signature and is not trivially small."""
    p = Path(path)
    return p.is_file() and p.stat().st_size >= min_bytes and \
        p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
