"""``flexarm run`` through the ROS nodes: what it leaves in the output directory.

Fast: the small planar ROS test model (0.1 s task). Slow (marked): the paper's full task,
the README's run command, with the convergence requirements checked on the summary that
was computed from the bag read back.
"""
import json
import subprocess

import pytest
from scipy.io import loadmat

pytest.importorskip("rclpy")
from flexarm_bringup.run import RunOptions, run_task  # noqa: E402

from e2e_util import FLEX2, REPO, e2e_domain_id, png_ok  # noqa: E402

pytestmark = pytest.mark.ros

#: summary.json keys the issue asks for.
REQUIRED = ("n_linearizations", "max_tip_error_m", "final_tip_error_m", "final_actuator_error",
            "settling_time_s", "peak_force", "wall_s", "real_time_factor")
PLOTS = ("actuators", "tip", "deflections", "frequencies", "overview")


def _check_outputs(out, s, n_points, names):
    for k in REQUIRED:
        assert k in s, k
    assert s["n_linearizations"] == n_points
    assert set(s["peak_force"]) == set(names)
    assert all(v > 0 for v in s["peak_force"].values())
    assert s["wall_s"] > 0 and s["real_time_factor"] > 0
    assert (out / "bag" / "metadata.yaml").is_file()
    for p in PLOTS:
        assert png_ok(out / f"{p}.png"), p
        assert s["plots"][p] == str(out / f"{p}.png")
    mat = loadmat(out / "linear_models.mat")
    n_q = len(mat["q_names"].ravel())
    assert mat["A"].shape == (n_points, 2 * n_q, 2 * n_q)
    assert mat["Kp"].shape == (n_points, len(names), len(names))
    assert [str(v[0]) for v in mat["input_names"].ravel()] == [f"u_{n}" for n in names]


def test_flex2_run_writes_summary_mat_and_plots(tmp_path):
    out = tmp_path / "flex2"
    res = run_task(RunOptions(model=FLEX2, out=str(out), tail_s=0.3, n_points=5),
                   progress=None, domain_id=e2e_domain_id())
    assert res.exit_code == 0, res.summary.get("reason")
    s = json.loads((out / "summary.json").read_text())
    assert "outputs_error" not in s
    _check_outputs(out, s, 5, ["e1", "e2"])
    # the metrics are the bag's: the summary's own tip error (run.summarize) agrees with
    # report.run_metrics on the same data
    assert s["bag_complete"]
    assert len(s["sampled_loop_radius"]) == 5


@pytest.mark.slow
def test_full_paper_run_through_ros(tmp_path):
    """The README's run command (scripts/run.sh = flexarm run) on the paper's task; the
    requirements of issue 5 on the summary computed from the bag read back."""
    out = tmp_path / "paper"
    env = dict(__import__("os").environ, ROS_DOMAIN_ID=str(e2e_domain_id()))
    proc = subprocess.run([str(REPO / "scripts" / "run.sh"), "--out", str(out)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=170)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    for label in ("max tip error", "final tip error", "settling time", "peak actuator forces",
                  "lowest constrained freq.", "wall time", "real-time factor",
                  "tip deviation of the disturbance"):
        assert label in proc.stdout, label
    # progress follows simulated time: one line at every 10 % of it, and a last one
    # (the same on a fast or a slow machine)
    progress = [line for line in proc.stdout.splitlines() if line.startswith("  t = ")]
    assert [line.split("(")[1].split(")")[0] for line in progress] == \
        [f"{k} %" for k in range(10, 100, 10)] + ["100 %"], progress
    assert progress[-1].endswith("; done")
    s = json.loads((out / "summary.json").read_text())
    assert s["state"] == "done" and s["bag_complete"]
    _check_outputs(out, s, 13, ["e1", "e2", "e3"])
    assert s["final_actuator_error"] < 1e-4
    assert s["final_static_tip_error_m"] < 1e-3
    assert s["settling_time_s"] is not None and s["settling_time_s"] < 0.25
    assert s["residual_vibration_m"] < 0.1 * s["vibration_tail_start_m"]
    lo, hi = s["lowest_constrained_hz_range"]
    assert 1.0 < lo <= hi < 20.0
    assert max(s["sampled_loop_radius"]) < 1.0
