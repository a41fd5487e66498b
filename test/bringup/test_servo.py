"""The servo-drive mode on the paper's pure force sources (issue 14, item 2).

paper_manipulator_pure is paper_manipulator without drive inertias. Sampled with a
zero-order hold at 500 Hz the PD of eq. 19 is unstable on it (refused before a run);
evaluated inside the plant's integration by the servo drives it converges with the
paper's gains (eq. 20-23, beta 0.8, 13 points): within 1 mm of STATIC at B with a final
actuator error below 1e-4.
"""
import json
import os
import subprocess

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from flexarm_bringup.closed_loop import LoopSetup
from flexarm_bringup.report import RunData, run_metrics, static_target
from flexarm_bringup.study import model_data, pure_variant
from flexarm_control import designs
from flexarm_control.core import build_controller, build_schedule
from flexarm_model import Dynamics
from flexarm_model.models import load_model
from flexarm_model.plan_table import plan_table
from flexarm_model.timebase import period_ns
from flexarm_sim.core import SimCore, initial_state
from flexarm_sim.node import task_disturbance
from flexarm_model.servo import ServoCommand

from e2e_util import FLEX2, REPO, e2e_domain_id

PURE = "paper_manipulator_pure"


def _strip_drives(data):
    for el in data["elements"]:
        for val in (el.get("deformations") or {}).values():
            if isinstance(val, dict):
                val.pop("drive_inertia", None)
    return data


def test_pure_model_is_paper_manipulator_without_drive_inertias():
    """The built-in file equals paper_manipulator with every drive_inertia removed (apart
    from its name and description), and the study's pure variant is the same mechanism."""
    pure, _ = model_data(PURE)
    paper, _ = model_data("paper_manipulator")
    assert any("drive_inertia" in str(el) for el in paper["elements"])
    assert not any("drive_inertia" in str(el) for el in pure["elements"])
    for d in (pure, paper):
        d.pop("name"), d.pop("description")
    assert pure == _strip_drives(paper)
    a, b = load_model(PURE), pure_variant("paper_manipulator")
    q = np.linspace(-0.02, 0.03, a.n_q)
    assert_array_equal(Dynamics(a).terms(q, 0 * q).Mbar, Dynamics(b).terms(q, 0 * q).Mbar)


def test_callable_u_is_the_held_u_on_the_python_path():
    """Dynamics.step with u(t, state) returning a constant gives the bits of the held u on
    the Python TR-BDF2 stages; the servo law changes them (it is evaluated in the stages)."""
    mech = load_model(FLEX2)
    st0, u0 = initial_state(mech, np.zeros(mech.n_m), [0.0, -0.005])
    held, law, servo = Dynamics(mech), Dynamics(mech), SimCore(mech, 2_000_000, st0, u0)
    held.use_compiled_stages = False
    y1, y2 = st0.copy(), st0.copy()
    for k in range(20):
        y1 = held.step(y1, u0, 0.002, t=0.002 * k)
        y2 = law.step(y2, lambda t, y: u0, 0.002, t=0.002 * k)
    assert_array_equal(y1, y2)
    n = mech.n_m
    cmd = ServoCommand(0, np.zeros((2, n)), np.zeros((2, n)), 100.0 * np.eye(n), 10.0 * np.eye(n))
    u_end = servo.advance_servo(cmd, u0, u0)
    assert not np.array_equal(servo.state, held.step(st0, u0, 0.002))
    e, e_dot = servo.state[:n], servo.state[mech.n_q:mech.n_q + n]
    assert_array_equal(u_end, u0 - 100.0 * e - 10.0 * e_dot)     # the law at t_{k+1}
    assert_array_equal(servo.measure().effort[:n], u_end)


def test_sampled_pd_on_pure_force_sources_is_refused_naming_the_point():
    mech = load_model(PURE)
    table = plan_table(mech, mech.task, period_ns(500.0))
    sch = build_schedule(mech, table, 13, 0.8)
    with pytest.raises(designs.DesignError) as err:
        build_controller(mech, table, designs.settings_for(mech, "pd"), schedule=sch)
    msg = str(err.value)
    assert msg.startswith("controller: the sampled PD loop is unstable at schedule point 0 ")
    assert "spectral radius 4.4" in msg and "controller servo" in msg and "\n" not in msg
    servo = build_controller(mech, table, designs.settings_for(mech, "servo"), schedule=sch)
    assert len(servo.radius) == 13 and servo.radius.max() < 1.0


def test_servo_on_pure_force_sources_converges_with_the_papers_gains():
    """The paper's task (13 points, beta 0.8, the paper's initial disturbance) in the servo
    mode on pure force sources: settled within 1 mm of STATIC at B, final actuator error
    below 1e-4, the vibration at B decayed."""
    mech = load_model(PURE)
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=1.0,
                      disturbance=task_disturbance(mech), n_points=13, beta=0.8,
                      settings=designs.settings_for(mech, "servo"))
    hist = setup.run()
    data = RunData.from_history(hist, setup.table)
    m = run_metrics(data, mech, setup.table.end_ns / 1e9, 1e-3, 0.5,
                    y_s=static_target(mech, data.t, data.e0))
    assert m["final_static_tip_error_m"] < 1e-3
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 0.25
    assert m["final_actuator_error"] < 1e-4
    assert m["residual_vibration_m"] < 0.1 * m["vibration_tail_start_m"]
    assert np.abs(hist.du).max() > 1e3           # the drives corrected the disturbance


def _flexarm(args, tmp_path, timeout=170):
    env = dict(os.environ, ROS_DOMAIN_ID=str(e2e_domain_id()))
    return subprocess.run([str(REPO / ".venv" / "bin" / "flexarm"), "run"] + args, cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.ros
def test_flexarm_run_refuses_an_unstable_design_before_the_run(tmp_path):
    """The sampled PD on pure force sources: one error line with the point and the reason,
    exit status 2, no traceback, no run (no summary)."""
    pytest.importorskip("rclpy")
    out = tmp_path / "refused"
    proc = _flexarm([PURE, "--controller", "pd", "--out", str(out)], tmp_path)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr + proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("flexarm: error: refused before the run (pd on "
                           "paper_manipulator_pure): controller: the sampled PD loop is "
                           "unstable at schedule point 0 (t = "), last
    assert "spectral radius 4.4" in last
    assert "simulating" not in proc.stdout and not (out / "summary.json").exists()


@pytest.mark.ros
@pytest.mark.parametrize("controller,label", [
    ("pd", "sampled PD loop spectral radius"), ("lqr", "LQR loop spectral radius"),
    ("lqg", "LQG loop spectral radius (plant, regulator, filter)"),
    ("servo", "servo PD loop spectral radius (continuous)")])
def test_run_summary_prints_the_radius_of_its_controller(tmp_path, controller, label):
    pytest.importorskip("rclpy")
    from flexarm_bringup.run import RunOptions, format_summary, run_task
    res = run_task(RunOptions(model=FLEX2, out=str(tmp_path / controller), tail_s=0.05,
                              n_points=3, controller=controller),
                   progress=None, domain_id=e2e_domain_id())
    assert res.exit_code == 0, res.summary.get("reason")
    s = res.summary
    assert s["controller"] == controller and max(s["loop_spectral_radius"]) < 1.0
    text = format_summary(s)
    lines = [ln for ln in text.splitlines() if "spectral radius" in ln]
    assert len(lines) == 1 and lines[0].split("  ")[1].strip() == label, lines
    lo, hi = min(s["loop_spectral_radius"]), max(s["loop_spectral_radius"])
    assert f"{lo:.4f} ... {hi:.4f}" in lines[0]
    topics = s["messages"]
    assert ("/flexarm/servo" in topics) == (controller == "servo")
    assert ("/flexarm/delta_u" in topics) == (controller != "servo")
    assert s["bag_complete"]


@pytest.mark.ros
@pytest.mark.slow
def test_flexarm_run_servo_on_pure_force_sources(tmp_path):
    """``flexarm run paper_manipulator_pure --controller servo``: the paper's task through
    the nodes converges (summary computed from the bag read back)."""
    pytest.importorskip("rclpy")
    out = tmp_path / "servo"
    proc = _flexarm([PURE, "--controller", "servo", "--out", str(out)], tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "servo PD loop spectral radius (continuous)" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["state"] == "done" and s["bag_complete"] and s["controller"] == "servo"
    assert s["final_static_tip_error_m"] < 1e-3
    assert s["final_actuator_error"] < 1e-4
    assert s["settling_time_s"] is not None
    assert s["messages"]["/flexarm/servo"]["in_bag"] == s["steps"] + 1


@pytest.mark.parametrize("kw,match", [
    ({"e0": np.zeros(2)}, r"e0 has shape \(2,\), expected \(2, n_m\)"),
    ({"e0_dot": np.zeros((2, 3))}, r"e0_dot has shape \(2, 3\), expected \(2, 2\)"),
    ({"Kv": np.full((2, 2), np.nan)}, "Kv is not finite")])
def test_bad_servo_commands_name_the_field(kw, match):
    args = {"e0": np.zeros((2, 2)), "e0_dot": np.zeros((2, 2)), "Kp": np.eye(2),
            "Kv": np.eye(2)}
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        ServoCommand(0, **args)
