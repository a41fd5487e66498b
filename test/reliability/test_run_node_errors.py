"""Issue 9, item 3: a node's error at start-up reaches ``flexarm run`` at once.

``--disturbance 0.5,-0.5,3`` puts the paper arm's start out of reach: the sim logs
``cannot set up the simulation from the trajectory: singular configuration``. Before the
fix the run still waited for its whole start timeout (300 s), then died with a
RuntimeError traceback. Now it fails within seconds with one line, a non-zero status and
nothing written. The bound (30 s from the 'plan:' line, i.e. after the imports and the
plan; the kernels are compiled beforehand by the ``compiled_kernels`` fixture) is ten
times what the failure takes here: not a timing race, and on the old code the run is
still waiting when the bound is reached.
"""
import time

import pytest

pytest.importorskip("rclpy")

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _one_error_line(p, prefix):
    errors = [line for line in p.stderr.splitlines() if line.startswith("flexarm")]
    assert len(errors) == 1 and errors[0].startswith(prefix), p.stderr
    assert "Traceback" not in p.text()
    return errors[0]


def test_unreachable_disturbance_fails_at_once(flexarm_run, tmp_path, compiled_kernels):
    out = tmp_path / "run"
    p = flexarm_run(["run", "paper_manipulator", "--disturbance", "0.5,-0.5,3",
                     "--out", out])
    p.wait_for_line(r"^plan: ")
    t0 = time.monotonic()
    rc = p.wait(timeout=30)
    assert time.monotonic() - t0 < 30
    assert rc == 1, p.text()
    line = _one_error_line(p, "flexarm run: error: the simulator could not start: ")
    # the static start names how far the disturbed start assembles (issue 9 item 5)
    assert "out of reach" in line and "singular" in line
    assert not out.exists() and not list(tmp_path.iterdir())


def test_nodes_not_ready_in_time_is_one_line(flexarm_run, flex2, tmp_path):
    """The start-timeout path: one line, status 1, no traceback, nothing written (before:
    a RuntimeError traceback; ``--start-timeout`` is new)."""
    out = tmp_path / "run"
    p = flexarm_run(["run", flex2, "--out", out, "--start-timeout", "0.001"])
    assert p.wait(timeout=120) == 1, p.text()
    _one_error_line(p, "flexarm run: error: the nodes were not ready within 0.001 s")
    assert not list(tmp_path.iterdir())
