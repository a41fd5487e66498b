"""The pytest plugin of flexarm_bringup (docs/testing.md), used as a user would use it.

The example of docs/testing.md is taken from the page verbatim and run by a separate
pytest process in a fresh directory, so its fixtures can only come from the installed
plugin (entry point ``pytest11``), not from this suite's conftest files.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _example():
    text = (REPO / "docs" / "testing.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1, "docs/testing.md should hold exactly one python example"
    return blocks[0]


def test_the_plugin_is_registered():
    from importlib.metadata import entry_points
    eps = {e.name: e.value for e in entry_points(group="pytest11")}
    assert eps.get("flexarm") == "flexarm_bringup.testing"


@pytest.mark.ros
@pytest.mark.slow
def test_the_docs_example_runs_from_the_installed_plugin(tmp_path):
    (tmp_path / "test_my_pd.py").write_text(_example())
    env = dict(os.environ)
    env.pop("PYTEST_ADDOPTS", None)
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        "--rootdir", str(tmp_path), str(tmp_path / "test_my_pd.py")],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "1 passed" in r.stdout
