"""colcon builds the workspace against the venv; ament index and executables resolve.

Runs scripts/colcon_check.sh (build into a temporary directory, source
install/setup.bash, check get_package_share_directory and
install/<pkg>/lib/<pkg>/<exe>, start each node and stop it with SIGINT -> exit 0).
"""
import os
import shutil
import subprocess

import pytest

from paths import REPO, fresh_domain_id, release_domain_id

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_colcon_build_index_and_executables():
    if shutil.which("bash") is None:
        pytest.skip("needs bash")
    domain = fresh_domain_id()          # the nodes it starts must not hear other runs
    try:
        p = subprocess.run(["bash", str(REPO / "scripts" / "colcon_check.sh")],
                           capture_output=True, text=True, timeout=280, cwd=REPO,
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    finally:
        release_domain_id(domain)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out[-4000:]
    assert "colcon_check: OK" in out
    for exe in ("planner_node", "controller_node", "sim_node", "recorder_node"):
        assert f"/{exe}: started, stopped cleanly on SIGINT" in out, exe
