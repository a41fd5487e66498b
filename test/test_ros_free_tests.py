"""The tests of the ROS-free cores run where rclpy cannot be imported.

A child pytest runs the core tests with a stand-in ``rclpy`` first on the path that
raises ImportError, as on a machine without ROS: they must all pass, none skipped.
"""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORE_TESTS = ["test/model/test_plan_table.py", "test/sim/test_sim_core.py",
              "test/sim/test_protocol.py",
              "test/control/test_pd_core.py"]


def test_core_tests_pass_without_rclpy(tmp_path):
    fake = tmp_path / "rclpy"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('rclpy is not installed here')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(tmp_path)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    check = subprocess.run([sys.executable, "-c", "import rclpy"], env=env, capture_output=True,
                           text=True, timeout=60)
    assert "rclpy is not installed here" in check.stderr   # the stand-in is what loads
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs",
                        *CORE_TESTS], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-3000:]
    assert "skipped" not in r.stdout and " passed" in r.stdout, r.stdout[-2000:]
