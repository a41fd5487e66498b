"""Bad model files and out-of-range requests: one line naming file, entry and field.

Each case of issue 9 item 5 is a built-in model with one edit; ``flexarm`` must exit
with status 2 and print exactly one line ``flexarm: error: FILE: ENTRY: field 'F': ...
expected ... got ...`` (no traceback), and never print a result that is not finite
or not physical. docs/model-files.md "Validated ranges and limits" lists the bounds.
"""
import math

import numpy as np
import pytest

from flexarm_model import ModelError
from flexarm_model.cli import main
from flexarm_model.errors import ConvergenceError
from flexarm_model.modelfile import load_file, load_string
from flexarm_model.models import builtin_path

# The paper arm's forearm E -> T, shortened to 1e-6 m along its own direction.
_E = np.array([0.982982, 0.0, 1.288292])
_T = np.array([2.070552, 0.0, 0.781150])
_T_SHORT = (_E + 1e-6 * (_T - _E) / np.linalg.norm(_T - _E)).tolist()

PAPER_T = "T:   {position: [2.070552, 0.000000, 0.781150]}"
PEND_LINK = """  - name: link                # rigid: all three deformations rigid (the default)
    type: planar_beam
    nodes: [O, f1, P, fP]
"""

# (label, built-in model, old text, new text, pieces of the one-line message)
CASES = [
    ("dim-float", "pendulum", "\ndim: 2\n", "\ndim: 2.0\n",
     ["field 'dim'", "expected the integer 2 (planar) or 3 (spatial)", "got a number 2.0"]),
    ("type-list", "pendulum", "    type: planar_beam", "    type: [planar_beam]",
     ["elements[1] 'link'", "field 'type'", "unknown element type ['planar_beam']",
      "valid: truss"]),
    ("tube-overflow", "paper_manipulator", "outer_diameter: 0.12", "outer_diameter: 1.0e200",
     ["elements[4] 'upper_arm'", "field 'tube.outer_diameter'", "expected a value in [1e-06, 100] m",
      "got 1e+200"]),
    ("node-huge", "paper_manipulator", PAPER_T, "T:   {position: [-3.4e301, 0.0, 0.78115]}",
     ["nodes 'T'", "field 'position[0]'", "expected a value in [-10000, 10000] m",
      "got -3.4e+301"]),
    ("E-huge", "paper_manipulator", "E: 210.0e9, nu: 0.3, rho: 7850.0}\n    tube: {outer_diameter: 0.12",
     "E: 1e300, nu: 0.3, rho: 7850.0}\n    tube: {outer_diameter: 0.12",
     ["elements[4] 'upper_arm'", "field 'material.E'", "expected a value in [1000, 1e+13] Pa",
      "got 1e+300"]),
    ("gravity-huge", "paper_manipulator", "gravity: [0.0, 0.0, -9.81]",
     "gravity: [0.0, 0.0, 1.0e300]",
     ["field 'gravity[2]'", "expected a value in [-1000, 1000] m/s^2", "got 1e+300"]),
    ("duration-string", "paper_manipulator", "duration: 2.0 ", "duration: long ",
     ["task: field 'duration'", "expected a number", "got a string 'long'"]),
    ("t_acc-long", "paper_manipulator", "t_acc: 0.5 ", "t_acc: 1.5 ",
     ["task: field 't_acc'", "expected at most half the duration", "got 1.5 s"]),
    ("n_linearizations-huge", "paper_manipulator", "n_linearizations: 13",
     "n_linearizations: 100000",
     ["task: field 'n_linearizations'", "expected an integer in [1, 1000]", "got 100000"]),
    ("disturbance-name", "paper_manipulator", "initial_disturbance: {e1: 0.0,",
     "initial_disturbance: {e9: 0.0,",
     ["task: field 'initial_disturbance.e9'", "expected an actuator name (e1, e2, e3)"]),
    ("beam-1e-11", "pendulum", "P:   {position: [1.0, 0.0]}", "P:   {position: [1.0e-11, 0.0]}",
     ["elements[1] 'link'", "field 'nodes'", "degenerate element",
      "expected a length of at least 1e-06 m", "got 1e-11 m"]),
    ("forearm-1e-6", "paper_manipulator", PAPER_T,
     f"T:   {{position: [{_T_SHORT[0]!r}, 0.0, {_T_SHORT[2]!r}]}}",
     ["elements[6] 'forearm'", "field 'nodes'", "degenerate element",
      "0.001 x the model's size", "got 1e-06 m"]),
    ("flexible-massless", "pendulum", PEND_LINK,
     PEND_LINK + "    section: {EA: 1.0e6, EI: 100.0}\n"
                 "    deformations: {bending_p: flexible, bending_q: flexible}\n",
     ["flexible deformation(s) link.bending_q carry no mass", "expected a positive definite",
      "got a singular one"]),
]


def edited(tmp_path, model, old, new, name="bad.yaml"):
    text = open(builtin_path(model), encoding="utf-8").read()
    assert text.count(old) == 1, old
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def one_line_error(capsys, argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 2, (rc, out, err)
    assert out == "", f"a result was printed despite the error: {out!r}"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flexarm: error: "), err
    return lines[0]


@pytest.mark.parametrize("label,model,old,new,pieces", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("command", ["info", "static", "modes"])
def test_bad_model_gives_one_line_naming_file_entry_field(tmp_path, capsys, label, model, old,
                                                          new, pieces, command):
    path = edited(tmp_path, model, old, new)
    line = one_line_error(capsys, [command, path])
    assert f"{path}: " in line, line
    for p in pieces:
        assert p in line, f"{p!r} not in {line!r}"


@pytest.mark.timeout(60)   # "must not hang": it used to simulate for minutes
def test_short_forearm_is_refused_before_simulating(tmp_path, capsys):
    """The 1e-6 m forearm made `simulate --t-end 0.1` run for minutes; now it never starts."""
    path = edited(tmp_path, "paper_manipulator", PAPER_T,
                  f"T:   {{position: [{_T_SHORT[0]!r}, 0.0, {_T_SHORT[2]!r}]}}")
    line = one_line_error(capsys, ["simulate", path, "--t-end", "0.1"])
    assert "degenerate element" in line and "'forearm'" in line


def test_stroke_out_of_reach_is_named(capsys):
    line = one_line_error(capsys, ["static", "paper_manipulator", "--e", "e1=0.5"])
    assert "actuators out of reach" in line and "e1 = 0.5" in line, line
    assert "assembles up to e1 = 0.18" in line, line
    assert "redundant" not in line, line


def test_invdyn_coarse_dt_says_what_is_wrong(capsys):
    line = one_line_error(capsys, ["invdyn", "paper_manipulator", "--dt", "100"])
    assert "sampling interval dt: expected a value in (0, 0.5] s" in line, line
    assert "got 100 s" in line and "singular" not in line, line


def test_model_file_size_is_limited(tmp_path, capsys):
    """A 50 MB file is refused from its size alone, unread (it was parsed for minutes)."""
    from flexarm_model.modelfile import MAX_FILE_BYTES
    path = tmp_path / "big.yaml"
    with open(path, "wb") as fh:
        fh.truncate(50 * 2 ** 20)   # sparse: the size counts, not the content
    line = one_line_error(capsys, ["info", path])
    assert f"{path}: file of {50 * 2 ** 20} bytes is larger than the limit of " \
           f"{MAX_FILE_BYTES} bytes" in line, line
    with pytest.raises(ModelError, match="larger than the limit"):
        load_string("#" * (MAX_FILE_BYTES + 1), source="big")


def test_binary_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    line = one_line_error(capsys, ["info", path])
    assert "not a UTF-8 text file" in line


def test_modulus_range_edge(tmp_path):
    """Just above the modulus range is refused; its edge loads and gives finite, positive
    constrained modes (the range is where the numbers are still resolved)."""
    from flexarm_model.linear import linearize
    from flexarm_model.statics import static_equilibrium
    text = open(builtin_path("paper_manipulator"), encoding="utf-8").read()
    path = tmp_path / "stiff.yaml"
    path.write_text(text.replace("E: 210.0e9", "E: 1.01e13"))
    with pytest.raises(ModelError, match=r"'material.E': expected a value in \[1000, 1e\+13\] Pa"):
        load_file(path)
    path.write_text(text.replace("E: 210.0e9", "E: 1.0e13"))
    mech = load_file(path)
    st = static_equilibrium(mech)
    z = np.zeros(mech.n_q)
    f, _ = linearize(mech, st.q, z, z).constrained_modes()
    assert np.all(np.isfinite(f)) and f.min() > 0


def test_round_off_negative_eigenvalue_is_an_error():
    """-8.1e138 Hz next to 1.5e291 Hz (E: 1e300) is round-off, not an unstable mode."""
    from flexarm_model.linear import _check_resolved
    with pytest.raises(ConvergenceError, match="round-off level"):
        _check_resolved(np.array([-(2 * math.pi * 8.1e138) ** 2, 1.0e290]), "constrained modes")
    with pytest.raises(ConvergenceError, match="not finite"):
        _check_resolved(np.array([1.0, np.inf]), "constrained modes")
    _check_resolved(np.array([-4.0, 1.0, 1e6]), "constrained modes")  # resolved: kept
