"""The ``flexarm`` command line: info, static, simulate; errors as one line, exit status 2.

Most tests call ``flexarm_model.cli.main(argv)`` in-process (fast); a few run the
installed console script in a subprocess to check what a user sees, and that
the ROS-free subcommands never import rclpy.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexarm_model.cli import main, SUBCOMMANDS
from flexarm_model.models import load_model
from flexarm_model import static_equilibrium

FLEXARM = Path(sys.executable).with_name("flexarm")

# A planar flexible cantilever on an (input) hinge with a tip mass: cheap to simulate.
FLEX1 = """\
name: flex1
dim: 2
gravity: [0.0, -9.81]
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}
  P:  {position: [1.0, 0.0]}
  fP: {type: frame}
elements:
  - name: hinge
    type: planar_hinge
    nodes: [fO, f1]
    deformations: {rotation: {role: input, name: theta}}
  - name: beam
    type: planar_beam
    nodes: [O, f1, P, fP]
    section: {EI: 200.0, rhoA: 1.0, rhoI: 1.0e-3}
    damping: 1.0e-3
    deformations: {bending_p: flexible, bending_q: flexible}
masses:
  - {node: P, mass: 2.0}
outputs:
  tip: P
"""


def run_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def run_error(capsys, *argv):
    """Run, expect exit status 2 and one 'flexarm: error:' message on stderr."""
    code = main(list(argv))
    captured = capsys.readouterr()
    assert code == 2, captured
    assert "Traceback" not in captured.err and "Traceback" not in captured.out
    return captured.err


@pytest.fixture
def flex1(tmp_path):
    path = tmp_path / "flex1.yaml"
    path.write_text(FLEX1)
    return str(path)


def test_registry_has_the_core_subcommands():
    assert {".info", ".static", ".simulate"} <= set(SUBCOMMANDS)


def test_info_paper_manipulator_json(capsys):
    """Issue 2: `flexarm info paper_manipulator --json` lists 3 actuators and 9 flexible."""
    info = run_json(capsys, "info", "paper_manipulator")
    assert info["actuators"] == ["e1", "e2", "e3"]
    assert len(info["flexible"]) == 9
    mech = load_model("paper_manipulator")
    for k in ("n_x", "n_q", "n_e", "n_x_calculated"):
        assert info[k] == mech.summary()[k]
    assert info["n_q"] == 12
    assert info["task"]["initial_disturbance"]["e2"] == -0.01


def test_info_text(capsys):
    assert main(["info", "four_bar"]) == 0
    out = capsys.readouterr().out
    assert "actuators: crank" in out and "released:  joint_B, joint_C, rocker" in out


def test_static_json_matches_library(capsys, flex1):
    st = static_equilibrium(load_model(flex1))
    res = run_json(capsys, "static", flex1)
    assert list(res["q"]) == ["theta", "beam.bending_p", "beam.bending_q"]
    assert_allclose(list(res["q"].values()), st.q, rtol=1e-12)
    assert_allclose(res["u"]["theta"], st.u[0], rtol=1e-12)
    assert_allclose(res["tip"], load_model(flex1).output_position(st.x, "tip"), rtol=1e-12)


def test_static_with_actuator_value(capsys):
    """Pendulum held at theta = -pi/2 (hanging): no holding torque, tip at (0, -1)."""
    res = run_json(capsys, "static", "pendulum", "--e", f"theta={-np.pi / 2!r}")
    assert abs(res["u"]["theta"]) < 1e-9
    assert_allclose(res["tip"], [0.0, -1.0], atol=1e-12)


def test_simulate_from_equilibrium_stays_at_rest(capsys, flex1):
    """Started from the static equilibrium with the actuator locked, nothing moves: the
    final tip is the static tip and the deflection stays the static deflection."""
    res = run_json(capsys, "simulate", flex1, "--t-end", "0.3")
    mech = load_model(flex1)
    st = static_equilibrium(mech)
    tip_static = mech.output_position(st.x, "tip")
    assert res["t_final"] == 0.3
    assert res["start"] == "static equilibrium" and res["drive"] == "locked"
    assert_allclose(res["tip_final"], tip_static, atol=1e-8)
    assert res["max_tip_deflection"] == pytest.approx(np.linalg.norm(tip_static - [1.0, 0.0]),
                                                      rel=1e-6)
    assert res["nfev"] > 0 and res["wall_time_s"] > 0
    assert res["real_time_factor"] == pytest.approx(0.3 / res["wall_time_s"], rel=1e-12)
    assert res["cpu_time_s"] > 0


def test_simulate_from_rigid_overshoots_static(capsys, flex1):
    """Released from the undeformed configuration under gravity (actuator locked), the
    lightly damped beam overshoots its static deflection (by nearly 2x undamped)."""
    res = run_json(capsys, "simulate", flex1, "--t-end", "0.3", "--from-rigid")
    mech = load_model(flex1)
    static = np.linalg.norm(mech.output_position(static_equilibrium(mech).x, "tip") - [1.0, 0.0])
    assert res["start"] == "rigid"
    assert 1.5 * static < res["max_tip_deflection"] < 2.0 * static


def test_simulate_force_driven_pendulum_out_file(capsys, tmp_path):
    """Free pendulum (zero torque) from the horizontal: the tip stays on the unit circle
    and the saved arrays are consistent."""
    out = tmp_path / "run.npz"
    res = run_json(capsys, "simulate", "pendulum", "--t-end", "0.5", "--from-rigid",
                   "--drive", "force", "--samples", "11", "--out", str(out))
    data = np.load(out)
    assert data["t"].shape == (11,) and data["q"].shape == (11, 1)
    assert list(data["q_names"]) == ["theta"]
    assert_allclose(np.linalg.norm(data["output_tip"], axis=1), 1.0, rtol=1e-9)
    assert data["q"][-1, 0] < -0.5          # it fell
    assert_allclose(res["tip_final"], data["output_tip"][-1])
    assert res["max_tip_deflection"] == 0.0  # rigid model: no deflection


def test_simulate_compiled_radau_by_default_scipy_on_request(capsys, flex1):
    """The default Radau run is the compiled integrator, with the documented default
    tolerances (rates: atol times --rate-scale); --scipy runs solve_ivp on the same
    problem, and both give the same final tip within the tolerances."""
    from flexarm_model.cli import simulate as sim
    res = run_json(capsys, "simulate", flex1, "--t-end", "0.3", "--from-rigid")
    assert res["integrator"] == "compiled Radau"
    assert (res["rtol"], res["atol"], res["newton_tol"]) == (sim.RTOL, sim.ATOL, sim.NEWTON_TOL)
    assert res["atol_rate"] == pytest.approx(sim.ATOL * sim.RATE_SCALE)
    assert res["solver_stats"]["n_steps"] >= res["solver_stats"]["n_accepted"] > 0
    sp = run_json(capsys, "simulate", flex1, "--t-end", "0.3", "--from-rigid", "--scipy",
                  "--rate-scale", "1")
    assert sp["integrator"] == "scipy Radau" and sp["newton_tol"] is None
    assert sp["atol_rate"] == sp["atol"]
    assert_allclose(res["tip_final"], sp["tip_final"], rtol=0, atol=1e-6)


BAD_ARGS = [
    (["info", "no_such_model"], "'no_such_model' is neither a built-in model"),
    (["info", "/nonexistent/arm.yaml"], "neither a built-in model"),
    (["simulate", "pendulum"], "the following arguments are required: --t-end"),
    (["simulate", "pendulum", "--t-end", "-1"], "must be positive"),
    (["simulate", "pendulum", "--t-end", "1", "--method", "Euler"], "invalid choice: 'Euler'"),
    (["simulate", "pendulum", "--t-end", "1"], "no dynamic degrees of freedom"),
    (["simulate", "pendulum", "--t-end", "1", "--drive", "force", "--newton-tol", "1"],
     "--newton-tol must be < 1"),
    (["simulate", "pendulum", "--t-end", "1", "--rate-scale", "0"], "must be positive"),
    (["static", "pendulum", "--e", "phi=1"], "'phi' is not an actuator; actuators: theta"),
    (["static", "pendulum", "--e", "theta"], "expects NAME=VALUE"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
]


@pytest.mark.parametrize("argv,message", BAD_ARGS, ids=[" ".join(a) for a, _ in BAD_ARGS])
def test_bad_arguments(capsys, argv, message):
    err = run_error(capsys, *argv)
    assert err.startswith("flexarm: error:") or "\nflexarm: error:" in err
    assert message in err


BAD_FILES = [
    ("malformed", "nodes: [a, b\n", ["line 2", "malformed YAML"]),
    ("unknown_type", FLEX1.replace("type: planar_beam", "type: girder"),
     ["elements[1] 'beam'", "field 'type'", "unknown element type 'girder'"]),
    ("missing_field", FLEX1.replace("    nodes: [O, f1, P, fP]\n", ""),
     ["elements[1] 'beam'", "field 'nodes'", "missing required field"]),
    ("negative_stiffness", FLEX1.replace("EI: 200.0", "EI: -200.0"),
     ["elements[1] 'beam'", "field 'section.EI'", "must be positive"]),
    ("zero_length", FLEX1.replace("P:  {position: [1.0, 0.0]}", "P:  {position: [0.0, 0.0]}"),
     ["elements[1] 'beam'", "field 'nodes'", "zero-length element"]),
    ("unknown_node", FLEX1.replace("nodes: [O, f1, P, fP]", "nodes: [O, f1, X, fP]"),
     ["elements[1] 'beam'", "field 'nodes[2]'", "unknown node 'X'"]),
    ("unknown_deformation", FLEX1.replace("bending_q: flexible", "bend_q: flexible"),
     ["elements[1] 'beam'", "field 'deformations.bend_q'", "unknown deformation"]),
    ("over_constrained", FLEX1.replace("masses:", "  - {name: strut, type: truss, nodes: [O, P]}\nmasses:"),
     ["not well posed", "over-constrained", "beam, strut"]),
    ("under_constrained", FLEX1.replace("{rotation: {role: input, name: theta}}",
                                        "{rotation: released}"),
     ["not well posed", "under-constrained", "hinge"]),
]


@pytest.mark.parametrize("label,text,pieces", BAD_FILES, ids=[b[0] for b in BAD_FILES])
@pytest.mark.parametrize("command", ["info", "static"])
def test_bad_model_file_from_the_command_line(capsys, tmp_path, command, label, text, pieces):
    path = tmp_path / f"{label}.yaml"
    path.write_text(text)
    err = run_error(capsys, command, str(path))
    assert err.startswith(f"flexarm: error: {path}: ")
    pos = 0
    for piece in pieces:
        k = err.find(piece, pos)
        assert k >= 0, (piece, err)
        pos = k + len(piece)
    assert err.count("\n") == 1   # one line


def test_console_script_error_no_traceback(tmp_path):
    """The installed `flexarm` prints one error line, exit status 2, no traceback."""
    path = tmp_path / "bad.yaml"
    path.write_text(FLEX1.replace("EI: 200.0", "EI: -1"))
    p = subprocess.run([str(FLEXARM), "info", str(path)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2
    assert p.stderr.startswith(f"flexarm: error: {path}: elements[1] 'beam': field 'section.EI'")
    assert "Traceback" not in p.stderr and p.stdout == ""


def test_console_script_info_json_without_rclpy():
    """info/static/simulate never import ROS code (they must work without rclpy)."""
    code = ("import json, sys; from flexarm_model.cli import main; "
            "rc = main(['info', 'paper_manipulator', '--json']); "
            "assert rc == 0, rc; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'flexarm_bringup')]; "
            "assert not bad, bad")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": ""})
    assert p.returncode == 0, p.stderr
    info = json.loads(p.stdout)
    assert len(info["actuators"]) == 3 and len(info["flexible"]) == 9
